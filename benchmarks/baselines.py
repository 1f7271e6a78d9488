"""The paper's controller beside two baselines (issue 29; docs/grasp18.md):
per task step, the interference ratio and the grasp force error of

* the DOB (the spec as written: the paper's controller);
* DOB off (``observers.disturbance.enabled=false``): τ = J_n q̈_ref alone;
* computed torque with the same PD laws and no DOB: τ = M̂ q̈_ref + ĥ + ĝ +
  friction, from the nominal model (fmcc/schemes/function_modes/reference/baselines.py).

All three run on the NumPy reference against the spec's plant, so that they
differ only in the controller.

    python benchmarks/baselines.py [SPEC] [--set PATH=VALUE ...] [--json]
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@functools.lru_cache(maxsize=4)
def _analysed(spec: Path, overrides: tuple[str, ...]):
    """The analysed spec, once for DOB off and computed torque (the same spec)."""
    from fmcc.schemes import load
    loaded = load(spec, list(overrides))
    return loaded.scheme.analyse(loaded)


def run(spec: Path, overrides: list[str], controller: str) -> dict:
    from fmcc.schemes.function_modes.engines.measure import simulation_run
    from fmcc.schemes.function_modes.reference.baselines import ComputedTorque
    from fmcc.schemes.function_modes.reference.simulate import simulate
    if controller != "dob":
        overrides = overrides + ["observers.disturbance.enabled=false"]
    analysed = _analysed(Path(spec), tuple(overrides))
    baseline = ComputedTorque(analysed.ir, analysed.tuning) if controller == "computed_torque" else None
    trajectory = simulate(analysed.derived, analysed.tuning, controller=baseline)
    figures = simulation_run(analysed.ir, trajectory, controller).figures
    return {"controller": controller, "passed": figures.get("passed"),
            "steps": [{"name": s["name"], "interference_ratio": s["interference_ratio"],
                       "grasp_force_error": s["grasp_force_error"]} for s in figures["steps"]]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("spec", nargs="?", default=str(ROOT / "specs" / "grasp18.yaml"))
    parser.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [run(Path(args.spec), args.set, c) for c in ("dob", "dob_off", "computed_torque")]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    show = lambda v, scale=1.0, unit="": "—" if v is None else f"{v * scale:.3g}{unit}"  # noqa: E731
    print(f"{'step':<14}" + "".join(f"{r['controller']:>34}" for r in rows))
    for k, step in enumerate(rows[0]["steps"]):
        cells = [f"{show(r['steps'][k]['interference_ratio'], 100, ' %')} / "
                 f"{show(r['steps'][k]['grasp_force_error'], 1, ' N')}" for r in rows]
        print(f"{step['name']:<14}" + "".join(f"{c:>34}" for c in cells))
    print("(each cell: interference ratio / grasp force error, mean over the step)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
