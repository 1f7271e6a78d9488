"""The swept-sine agreement table (issue 31): each role's modal interference
responses, linearised (analysis/interference.py), against the generated C
run with multisines in its references (engines/swept_sine.py), at the
scenario's last role.

    python benchmarks/swept_sine.py [SPEC ...] [--substeps N] [--json]
        (default: bilateral_1d, two_robot_1d, grasp18; N: the plant's
         substeps a sample, default the spec's)

It prints, per spec, one row per compared entry of G at each tone, and the
largest errors in dB and degrees.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
DEFAULT = ("bilateral_1d", "two_robot_1d", "grasp18")


def main() -> int:
    from fmcc.schemes.function_modes.engines.swept_sine import agreement, table
    from fmcc.schemes.function_modes.scheme import analyse
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("specs", nargs="*", default=DEFAULT)
    parser.add_argument("--substeps", type=int)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    found = {}
    for name in args.specs:
        path = Path(name) if name.endswith(".yaml") else ROOT / "specs" / f"{name}.yaml"
        start = time.perf_counter()
        rows = agreement(analyse(path, [f"simulation.substeps={args.substeps}"] if args.substeps else []))
        wall = time.perf_counter() - start
        found[path.stem] = {"rows": [{"hz": r.hz, "output": r.output, "input": r.input,
                                      "db_error": r.db_error, "degree_error": r.degree_error} for r in rows],
                            "worst_db": max(abs(r.db_error) for r in rows),
                            "worst_degrees": max(abs(r.degree_error) for r in rows), "wall_s": wall}
        if not args.json:
            print(f"## {path.stem}\n\n{table(rows)}\n")
            print(f"worst: {found[path.stem]['worst_db']:.3f} dB, {found[path.stem]['worst_degrees']:.2f} deg "
                  f"({len(rows)} entries, {wall:.1f} s)\n")
    if args.json:
        print(json.dumps(found, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
