"""fmcc identify against the truth (issue 32): logs simulated on true plants
off nominal, with the sensors' noise drawn again and again, and the
estimates and 95 % intervals of docs/logs.md against the truth.

    python benchmarks/identify.py [--draws N] [--json]

Cases: the 1-D pair of tests/function_modes/specs/excite_pair.yaml (the
motors and true plant of two_robot_1d) at three truths, from inertia x0.7
to x1.5 and friction x0.5 to x2; and the UR5 of specs/ur5_reach.yaml with
its links 20 % heavier under gravity, moved along multisines in every tool
coordinate; and grasp18 (rotors x1.3, links x1.1) on the plan of `fmcc
excite` (60 s), since its own scenario grasps an object. With force sensors:
the pair pushing load cells against springs with its torque constants x1.15
and x0.85 (tests/function_modes/specs/excite_pair_sensor.yaml), and
two_robot_1d's own grasp. Noise: 1e-6 and 1e-5 rad
(or m) on the encoders, and 0.1 % of each motor's current limit on its
current (0.025 A for the pair's, 5 mA for grasp18's 5 A motors), and on its
force sensor 0.1 % of the force that limit makes (0.05 N for the pair's). It prints, per case and parameter, the truth, the worst relative
error over the draws and how often the interval covered the truth.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
PAIR = ROOT / "tests" / "function_modes" / "specs" / "excite_pair.yaml"
SENSOR_PAIR = ROOT / "tests" / "function_modes" / "specs" / "excite_pair_sensor.yaml"
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
UR5 = ROOT / "specs" / "ur5_reach.yaml"
GRASP18 = ROOT / "specs" / "grasp18.yaml"
R = "simulation.references"
#: the current sensors' noise: its standard deviation, a fraction of each motor's current limit
CURRENT_NOISE = 1e-3
UR5_SETS = ["simulation.duration=20", "simulation.plant.link_mass_factor=1.2",
            f"{R}.tool_x=0.4869 + 0.06*sin(2*pi*0.5*t) + 0.02*sin(2*pi*1.7*t)",
            f"{R}.tool_y=0.10915 + 0.06*sin(2*pi*0.6*t+1) + 0.02*sin(2*pi*2.1*t)",
            f"{R}.tool_z=0.43186 + 0.06*sin(2*pi*0.8*t+2) + 0.02*sin(2*pi*2.9*t)",
            f"{R}.tool_roll=0.2*sin(2*pi*0.45*t) + 0.05*sin(2*pi*1.9*t)",
            f"{R}.tool_pitch=0.2*sin(2*pi*0.55*t+1) + 0.05*sin(2*pi*2.3*t)",
            f"{R}.tool_yaw=0.2*sin(2*pi*0.65*t+2) + 0.05*sin(2*pi*3.3*t)"]


def pair_case(truth):
    sets = [f"simulation.plant.motors.{m}.{key}={value}" for m, values in truth.items()
            for key, value in zip(("inertia", "viscous", "coulomb"), values)]
    return PAIR, sets, {m: dict(zip(("inertia", "viscous", "coulomb"), v)) for m, v in truth.items()}, None


CASES = {
    "pair, as two_robot_1d (x1.2 and x0.8)": pair_case({"A": (0.6, 2.0, 0.5), "B": (0.4, 3.0, 0.8)}),
    "pair, x0.7 / x1.5, friction x0.5 / x2": pair_case({"A": (0.35, 1.0, 0.25), "B": (0.75, 6.0, 1.6)}),
    "pair, x1.0 / x1.2, friction x2 / x0.5": pair_case({"A": (0.5, 4.0, 1.0), "B": (0.6, 1.5, 0.4)}),
    "UR5, rotors x1.1, links x1.2, 20 s": (UR5, UR5_SETS, None, 10.0),
    "grasp18, fmcc excite's plan": (GRASP18, (), None, None),
    "pair with force sensors, K_t x1.15 / x0.85": (SENSOR_PAIR, (), {
        "A": {"inertia": 0.6, "viscous": 2.0, "coulomb": 0.5, "torque_constant": 2.3},
        "B": {"inertia": 0.4, "viscous": 3.0, "coulomb": 0.8, "torque_constant": 1.7}}, None),
    "two_robot_1d's grasp with force sensors": (TWO_ROBOT, (), {
        "A": {"inertia": 0.6, "viscous": 2.0, "coulomb": 0.5, "torque_constant": 2.0},
        "B": {"inertia": 0.4, "viscous": 3.0, "coulomb": 0.8, "torque_constant": 2.0}}, None),
}


def run_case(spec, sets, truth, cutoff, draws: int, folder: Path) -> list[dict]:
    from fmcc.cli import main
    from fmcc.logs import read_log
    from fmcc.schemes import load
    from fmcc.schemes.function_modes.identify import DEFAULT_CUTOFF_HZ, identify
    from fmcc.schemes.function_modes.pipeline import resolve_loaded
    import contextlib
    import io
    path, simulated = folder / "log.csv", spec
    if spec == GRASP18:   # its scenario grasps an object: the excitation plan instead
        simulated = folder / "plan.yaml"
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["excite", str(spec), "-o", str(simulated), "--duration", "60"]) == 0
    args = ["simulate", str(simulated), *[a for s in sets for a in ("--set", s)], "--log", str(path)]
    with contextlib.redirect_stdout(io.StringIO()):
        main(args)
    ir = resolve_loaded(load(spec, []))
    if truth is None:   # the UR5's and grasp18's motor_defaults and link factors
        J, b, c, links = (0.55, 0.5, 0.2, 1.2) if spec == UR5 else (0.65, 0.002, 0.01, 1.1)
        truth = {m: {"inertia": J, "viscous": b, "coulomb": c} for m in ir.r_names}
        truth["links"] = {"link_mass_factor": links, "gravity": links * 9.81}
    log = read_log(path, list(ir.r_names), [r.name for r in ir.roles], ir.sample_time)
    current_noise = CURRENT_NOISE * np.array([m.current_limit for m in ir.motors])
    force_noise = current_noise * np.array([m.torque_constant for m in ir.motors])
    rows = []
    for noise in (1e-6, 1e-5):
        found = {}
        for seed in range(draws):
            rng = np.random.default_rng(seed)
            noisy = dataclasses.replace(log, q=log.q + rng.normal(0, noise, log.q.shape),
                                        current=log.current + rng.normal(0, 1, log.current.shape) * current_noise,
                                        force=None if log.force is None else
                                        log.force + rng.normal(0, 1, log.force.shape) * force_noise)
            result = identify(ir, [noisy], cutoff or DEFAULT_CUTOFF_HZ)
            entries = {m["name"]: m for m in result["motors"]}
            if result["links"]:
                entries["links"] = result["links"]
            for name, values in truth.items():
                for key, value in values.items():
                    e = entries[name]
                    low, high = e[f"{key}_ci"]
                    found.setdefault((name, key, value), []).append((e[key] / value - 1, low <= value <= high))
        for (name, key, value), draws_ in found.items():
            errors = [abs(error) for error, _ in draws_]
            rows.append({"noise": noise, "entry": name, "parameter": key, "truth": value,
                         "worst_error": max(errors), "mean_error": float(np.mean([e for e, _ in draws_])),
                         "coverage": float(np.mean([c for _, c in draws_]))})
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", type=int, default=20)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--case", default="", help="only the cases whose name holds this")
    args = parser.parse_args()
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        for name, (spec, sets, truth, cutoff) in CASES.items():
            if args.case not in name:
                continue
            results[name] = run_case(spec, sets, truth, cutoff, args.draws, Path(folder))
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    for name, rows in results.items():
        print(f"\n{name} ({args.draws} draws of the noise)")
        print(f"  {'noise':>7}  {'entry':<24} {'parameter':<17} {'truth':>8}  {'worst':>7}  {'mean':>8}  covered")
        for r in rows:
            print(f"  {r['noise']:>7.0e}  {r['entry']:<24} {r['parameter']:<17} {r['truth']:>8.4g}  "
                  f"{100 * r['worst_error']:>6.2f}%  {100 * r['mean_error']:>+7.2f}%  {100 * r['coverage']:>5.0f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
