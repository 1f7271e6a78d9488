"""``fmcc check / compile / simulate / bench`` for a virtual-arm spec.

:mod:`fmcc.cli` sends a spec here when its top-level ``scheme`` key says
``virtual_arms``; the function scheme's commands are untouched.
"""

from __future__ import annotations

import json
import tempfile
import time

import numpy as np

from fmcc.codegen.write import write_directory
from fmcc.varm.analysis import report_dict, report_text
from fmcc.varm.pipeline import analyse, generate_files
from fmcc.varm.simulate import Trajectory, simulate
from fmcc.verify.build import build, run_harness


def is_varm(spec_path: str, overrides=()) -> bool:
    """True when the spec's top-level ``scheme`` key is present (located
    errors of an unreadable file surface here as for any spec)."""
    from fmcc.spec.load import apply_override
    from fmcc.spec.yamlload import read_yaml
    document = read_yaml(spec_path)
    for text in overrides:
        if text.split("=", 1)[0].strip() == "scheme":
            document = apply_override(document, text)
    return isinstance(document.data, dict) and "scheme" in document.data


def check(args) -> int:
    analysed = analyse(args.spec, args.set)
    report = report_dict(analysed.system, analysed.cases)
    print(json.dumps(report, indent=2) if args.json else report_text(report))
    return 0


def compile_spec(args) -> int:
    files = generate_files(analyse(args.spec, args.set))
    write_directory(files, args.output)
    print(f"wrote {len(files)} files to {args.output}")
    return 0


def figures(analysed, trajectory: Trajectory) -> dict:
    """The run's measured figures (``fmcc simulate --json``)."""
    system = analysed.system
    m = system.m
    theta = trajectory.theta(m)
    error = np.linalg.norm(trajectory.points[-1] - trajectory.desired[-1], axis=1)
    H_tol = 1e-9 * max(1.0, abs(float(trajectory.H[0])))
    rise = float(np.max(np.diff(trajectory.H))) if len(trajectory.H) > 1 else 0.0
    return {
        "spec": system.name, "duration": system.duration, "step": system.step,
        "final_q": theta[-1].tolist(), "final_x": trajectory.points[-1][-1].tolist(),
        "final_points": {a.name: trajectory.points[-1][i].tolist() for i, a in enumerate(system.arms)},
        "end_point_errors": {a.name: float(error[i]) for i, a in enumerate(system.arms)},
        "final_speed": float(np.max(np.abs(trajectory.dtheta(m)[-1]))),
        "H_initial": float(trajectory.H[0]), "H_final": float(trajectory.H[-1]),
        "H_largest_rise": rise, "H_tolerance": H_tol,
        "H_nonincreasing": bool(rise <= H_tol),
        "joint_travel": (np.max(theta, axis=0) - np.min(theta, axis=0)).tolist(),
        "cases": {c.configuration: c.case for c in analysed.cases},
    }


def simulate_on_mujoco(args) -> int:
    """``simulate --plant mujoco``: fmcc/varm/mujoco_loop.py."""
    import importlib.util
    import sys
    if importlib.util.find_spec("mujoco") is None:
        print("--plant mujoco needs the mujoco package: pip install 'mujoco>=3.1'", file=sys.stderr)
        return 2
    if args.csv or args.plot:
        print("--csv and --plot are for fmcc's own simulator, not --plant mujoco", file=sys.stderr)
        return 2
    from fmcc.varm.mujoco_loop import compare_spec
    result = compare_spec(args.spec, args.set)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"MuJoCo {result['mujoco_version']} ({result['integrator']}, step {result['timestep']} s):"
              f" final q = {np.round(result['final_q'], 6).tolist()},"
              f" end-effector {np.round(result['final_x'], 6).tolist()}")
        for name, e in result["end_point_errors"].items():
            print(f"  {name}: end-point error {e:.4g} m")
        print(f"fmcc's simulator: final q = {np.round(result['fmcc_final_q'], 6).tolist()};"
              f" largest |q difference| {result['q_difference']:.3g} rad,"
              f" end points {result['x_difference']:.3g} m")
    return 0


def simulate_spec(args) -> int:
    if getattr(args, "plant", "fmcc") == "mujoco":
        return simulate_on_mujoco(args)
    analysed = analyse(args.spec, args.set)
    trajectory = simulate(analysed.system)
    result = figures(analysed, trajectory)
    if args.csv:
        m = analysed.system.m
        names = (["t"] + [f"theta{k + 1}" for k in range(m)] + [f"dtheta{k + 1}" for k in range(m)]
                 + ["s", "H"])
        table = np.column_stack([trajectory.t, trajectory.state, trajectory.H])
        np.savetxt(args.csv, table, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
    if args.plot:
        from fmcc.varm.plot import plot
        plot(analysed.system, trajectory, args.plot)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"final q = {np.round(result['final_q'], 6).tolist()}, end-effector {np.round(result['final_x'], 6).tolist()}")
        for name, e in result["end_point_errors"].items():
            print(f"  {name}: end-point error {e:.4g} m")
        print(f"H {result['H_initial']:.6g} -> {result['H_final']:.6g}, largest rise {result['H_largest_rise']:.3g}"
              f" (non-increasing: {result['H_nonincreasing']})")
    return 0 if result["H_nonincreasing"] or not analysed.system.desired_constant else 1


def bench(args) -> int:
    start = time.perf_counter()
    analysed = analyse(args.spec, args.set)
    files = generate_files(analysed)
    compile_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        out = f"{tmp}/generated"
        write_directory(files, out)
        start = time.perf_counter()
        build(out)
        gcc_s = time.perf_counter() - start
        run = run_harness(out, "--bench", str(args.steps))
    fields = run.stdout.split()
    measured = dict(zip(fields[0::2], fields[1::2]))
    from fmcc.varm import reference as ref
    system = analysed.system
    theta, dtheta = np.array(system.q0), np.array(system.dq0)
    xdes = ref.desired(system, 0.0)
    samples = []
    for _ in range(500):
        t0 = time.perf_counter_ns()
        ref.control(system, theta, dtheta, system.s0, xdes)
        samples.append(time.perf_counter_ns() - t0)
    step_ns = float(measured["median_ns"])
    numpy_ns = float(np.median(samples))
    result = {"step_ns_median": step_ns, "step_ns_p999": float(measured["p999_ns"]),
              "step_pl_ns_median": None, "dense_lu_ns_median": None,
              "numpy_ns_median": numpy_ns, "numpy_over_step": numpy_ns / step_ns,
              "compile_s": compile_s, "gcc_s": gcc_s, "steps": int(measured["steps"])}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0


COMMANDS = {"check": check, "compile": compile_spec, "simulate": simulate_spec, "bench": bench}
