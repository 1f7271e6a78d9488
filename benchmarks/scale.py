"""Scaling benchmark: compile and step times of K copies of grasp18's cell.

    python benchmarks/scale.py 1,2,5,10 [--steps N] [--json]   (--json: one object a line)

Each K is one ``fmcc bench`` of the synthetic spec of fmcc/schemes/function_modes/bench/scale.py.
BLAS runs single-threaded (unless OPENBLAS_NUM_THREADS is set): the compile's
fallback table makes tens of thousands of small solves, which OpenBLAS's
threads make about 8 times slower on this shared 2-core machine.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402  (after the BLAS setting, before NumPy loads)
import json  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from fmcc.schemes.function_modes.bench.scale import scale  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("counts", help="comma-separated K, e.g. 1,2,5,10")
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    base = None
    if not args.json:
        print("K    M  compile_s  gcc_s  step_ns_median  step_ns_p999  t(K)/t(first)", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for r in scale([int(k) for k in args.counts.split(",")], Path(tmp), args.steps):
            if args.json:
                print(json.dumps(r), flush=True)    # one object a line, as each K ends
                continue
            base = base or r["step_ns_median"]
            print(f"{r['K']:<3} {r['M']:>4} {r['compile_s']:>9.2f} {r['gcc_s']:>6.2f} "
                  f"{r['step_ns_median']:>15.0f} {r['step_ns_p999']:>13.0f} "
                  f"{r['step_ns_median'] / base:>14.2f}", flush=True)


if __name__ == "__main__":
    main()
