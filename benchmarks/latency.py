"""How long a user waits (issue 30): per spec, the wall time of ``fmcc
check`` cold (a fresh cache: the whole analysis) and warm (the report from
the cache), of ``fmcc compile`` into a new directory (cold: its files are
not in the cache) against ``make`` building the harness from its output
(gcc's time on it, in the same run), and of Python's start with fmcc's
command-line imports alone (``fmcc --help``). ``FMCC_JOBS=1`` in the
environment measures the analysis serially (fmcc/parallel.py). With
``--simulate``, also ``fmcc simulate`` warm (its harness built by a first
run) on fmcc's plant and on MuJoCo, and their ratio in the same run.

    python benchmarks/latency.py [SPEC ...]    (default: two_robot_1d, grasp18, panda_pair_carry)
    python benchmarks/latency.py --simulate --json

Each figure is the median of ``--repeat`` runs (default 3; a cold check is
one run per fresh cache). The cache is a temporary directory, so a user's
cache is neither used nor touched.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ("two_robot_1d", "grasp18", "panda_pair_carry")


def _wall(args: list[str], env: dict) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "fmcc", *args], env=env, cwd=ROOT, check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def _make(directory: Path) -> float:
    start = time.perf_counter()
    subprocess.run(["make", "-s", "-C", str(directory), "harness"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def measure(spec: Path, repeat: int, simulate: bool) -> dict:
    cold, warm, compiled, built, on_fmcc, on_mujoco = [], [], [], [], [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as scratch:
            cache = Path(scratch) / "cache"
            cache.mkdir(mode=0o700)
            env = {**os.environ, "FMCC_CACHE_DIR": str(cache)}
            cold.append(_wall(["check", str(spec)], env))
            warm.append(_wall(["check", str(spec)], env))
            compiled.append(_wall(["compile", str(spec), "-o", str(Path(scratch) / "out")], env))
            built.append(_make(Path(scratch) / "out"))
            if simulate:
                for plant, times in (("fmcc", on_fmcc), ("mujoco", on_mujoco)):
                    _wall(["simulate", str(spec), "--plant", plant], env)   # builds the entry
                    times.append(_wall(["simulate", str(spec), "--plant", plant], env))
    row = {"spec": spec.stem, "check_cold_s": statistics.median(cold),
           "check_warm_s": statistics.median(warm), "compile_s": statistics.median(compiled),
           "make_s": statistics.median(built),
           "compile_to_make": statistics.median(c / b for c, b in zip(compiled, built))}
    if simulate:
        row.update(simulate_fmcc_s=statistics.median(on_fmcc), simulate_mujoco_s=statistics.median(on_mujoco),
                   mujoco_to_fmcc=statistics.median(m / f for m, f in zip(on_mujoco, on_fmcc)))
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("specs", nargs="*", help="spec files (default: a small, the flagship and a URDF spec)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--simulate", action="store_true", help="also simulate, warm, on fmcc's plant and MuJoCo")
    args = parser.parse_args()
    specs = [Path(s).resolve() for s in args.specs] or [ROOT / "specs" / f"{name}.yaml" for name in DEFAULT]
    start = statistics.median(_wall(["--help"], dict(os.environ)) for _ in range(args.repeat))
    rows = [measure(spec, args.repeat, args.simulate) for spec in specs]
    if args.json:
        print(json.dumps({"start_s": start, "specs": rows}, indent=2))
        return 0
    print(f"python -m fmcc --help: {start:.2f} s (Python's start and the command line's imports)")
    print(f"{'spec':<20} {'check cold':>11} {'check warm':>11} {'compile':>9} {'make':>8} {'ratio':>6}"
          + (f" {'sim fmcc':>9} {'sim mujoco':>11} {'ratio':>6}" if args.simulate else ""))
    for row in rows:
        print(f"{row['spec']:<20} {row['check_cold_s']:>9.2f} s {row['check_warm_s']:>9.2f} s "
              f"{row['compile_s']:>7.2f} s {row['make_s']:>6.2f} s {row['compile_to_make']:>5.2f}×"
              + (f" {row['simulate_fmcc_s']:>7.2f} s {row['simulate_mujoco_s']:>9.2f} s {row['mujoco_to_fmcc']:>5.1f}×"
                 if args.simulate else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
