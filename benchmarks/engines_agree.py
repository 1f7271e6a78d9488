"""``fmcc simulate --engine both`` on every example spec (or those named),
one line each: how many figures and trajectory columns were compared, and
the comparison closest to its tolerance (difference / tolerance), for
docs/engines.md.

    python benchmarks/engines_agree.py [SPEC ...]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def agreement(spec: Path) -> str:
    with tempfile.TemporaryDirectory(prefix="fmcc-agree-") as cache:
        run = subprocess.run([sys.executable, "-m", "fmcc", "simulate", str(spec), "--engine", "both", "--json"],
                             capture_output=True, text=True, env={**os.environ, "FMCC_CACHE_DIR": cache})
    if run.returncode not in (0, 1):
        return f"{spec.stem}: exit {run.returncode} {run.stderr[-300:]}"
    result = json.loads(run.stdout)
    parts = [f"{spec.stem}: agree {result['agree']}"]
    for kind, key in (("figures", "figure"), ("trajectory", "column")):
        numeric = [r for r in result[kind] if r["difference"] is not None]
        top = max(numeric, key=lambda r: r["difference"] / r["tolerance"])
        parts.append(f"{len(result[kind])} {kind}, closest {top[key]}: {top['difference']:.2g} / "
                     f"{top['tolerance']:.2g}")
    return "; ".join(parts)


def main(argv: list[str]) -> int:
    specs = [ROOT / "specs" / f"{n}.yaml" for n in argv] or sorted((ROOT / "specs").glob("*.yaml"))
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for line in pool.map(agreement, specs):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
