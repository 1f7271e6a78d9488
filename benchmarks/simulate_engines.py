"""``fmcc simulate``'s engines side by side, back to back on one machine
(issue 14): per spec, the wall time of ``fmcc simulate --json`` with a warm
cache, with a cold one (analysis, codegen and gcc included) and with
``--engine reference``; and, in one process, the closed loop alone: the
generated harness's run against the NumPy reference's ``simulate``.

    python benchmarks/simulate_engines.py [SPEC ...]     (default: every spec)
    python benchmarks/simulate_engines.py --json

Each wall time is one run (the reference takes minutes); the C loop is the
median of five (the harness's run and the reading of its trajectory). The
warm run's time less the C loop's is Python's start, its imports and the
figures. The cache is a fresh temporary directory, so a user's cache is
neither used nor touched.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _wall(args: list[str], env: dict) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "fmcc", *args], env=env, check=False,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def _loops(spec: Path, env: dict) -> tuple[float, float]:
    """(C loop s, NumPy loop s) in this process: the harness run alone, and
    the reference simulation alone (analysis excluded from both)."""
    os.environ["FMCC_CACHE_DIR"] = env["FMCC_CACHE_DIR"]
    import importlib
    from fmcc.engine import cached_harness, run_trajectory
    from fmcc.spec.load import load
    loaded = load(spec)
    analysed = loaded.scheme.analyse(loaded)
    entry_of = importlib.import_module(f"fmcc.schemes.{loaded.scheme.name}.c_engine").entry_of
    harness, _ = cached_harness(loaded.path, loaded.overrides, lambda: entry_of(analysed))
    c_times = []
    for _ in range(5):
        start = time.perf_counter()
        run_trajectory(harness, 1, "bench")
        c_times.append(time.perf_counter() - start)
    start = time.perf_counter()
    if loaded.scheme.name == "virtual_arms":
        from fmcc.schemes.virtual_arms.reference.simulate import simulate
        simulate(analysed.system)
    else:
        from fmcc.schemes.function_modes.reference.simulate import simulate
        simulate(analysed.derived)
    return statistics.median(c_times), time.perf_counter() - start


def main(argv: list[str]) -> int:
    as_json = "--json" in argv
    names = [a for a in argv if not a.startswith("--")]
    specs = [ROOT / "specs" / f"{n}.yaml" for n in names] or sorted((ROOT / "specs").glob("*.yaml"))
    rows = []
    for spec in specs:
        with tempfile.TemporaryDirectory(prefix="fmcc-bench-cache-") as cache:
            env = {**os.environ, "FMCC_CACHE_DIR": cache}
            cold = _wall(["simulate", str(spec), "--json"], env)
            warm = min(_wall(["simulate", str(spec), "--json"], env) for _ in range(3))
            reference = _wall(["simulate", str(spec), "--json", "--engine", "reference"], env)
            c_loop, numpy_loop = _loops(spec, env)
        row = {"spec": spec.stem, "warm_s": warm, "cold_s": cold, "reference_s": reference,
               "reference_over_warm": reference / warm,
               "c_loop_s": c_loop, "start_imports_figures_s": warm - c_loop, "numpy_loop_s": numpy_loop,
               "loop_speedup": numpy_loop / c_loop}
        rows.append(row)
        if not as_json:
            print(f"{row['spec']:16s} warm {warm:6.2f} s  cold {cold:6.1f} s  reference {reference:7.1f} s"
                  f"  ratio {row['reference_over_warm']:6.1f}  | start+imports+figures {warm - c_loop:4.2f} s  loop C "
                  f"{c_loop * 1e3:7.1f} ms  NumPy {numpy_loop:6.1f} s  speed-up {row['loop_speedup']:7.0f}x",
                  flush=True)
    if as_json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
