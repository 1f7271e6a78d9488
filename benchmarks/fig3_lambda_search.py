"""Grid search over the λ dynamics (eqs. 17–19) of a Fig. 3 spec with the C harness.

For every (g_max, s0, α, duration) of the grid this writes a copy of the spec with
those values, compiles it (`fmcc compile`), runs the generated harness (`--csv`)
and prints one line: the hand's final error |X* − X(t_f)|, the range of θ3 along
the run (links 2 and 3 overlap when θ3 reaches ±π), the largest rise of H between
recorded samples, λ(t_f) and the harness's own checks. Used to choose the values in
specs/planar3_fig3b.yaml and planar3_fig3c.yaml (docs/virtual-arms.md):

    python benchmarks/fig3_lambda_search.py specs/planar3_fig3b.yaml \
        --g-max 50 100 --s0 0.1 2 --alpha 0.01 0.1 --duration 20
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml


def hand_position(lengths: list[float], theta: np.ndarray) -> np.ndarray:
    phi = np.cumsum(theta)
    return np.array([np.dot(lengths, np.cos(phi)), np.dot(lengths, np.sin(phi))])


def run_one(spec: dict, workdir: Path, fmcc: str) -> dict:
    spec_path = workdir / f"{spec['name']}.yaml"
    spec_path.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = workdir / "gen"
    subprocess.run([fmcc, "compile", str(spec_path), "-o", str(out)], check=True,
                   capture_output=True)
    subprocess.run(["make", "-s", "-C", str(out)], check=True, capture_output=True)
    trajectory = workdir / "run.csv"
    checks = subprocess.run([str(out / "harness"), "--csv", str(trajectory)],
                            capture_output=True, text=True)
    with trajectory.open() as f:
        rows = [[float(v) for v in row] for row in list(csv.reader(f))[1:]]
    data = np.array(rows)
    m = len(spec["links"])
    theta3 = data[:, m]
    lengths = [link["length"] for link in spec["links"]]
    error = np.linalg.norm(np.array(spec["virtual_arms"][0]["desired"], dtype=float)
                           - hand_position(lengths, data[-1, 1:m + 1]))
    lam = spec["lambda_dynamics"]
    s_final = data[-1, 2 * m + 1]
    return {
        "error": float(error), "theta3_min": float(theta3.min()), "theta3_max": float(theta3.max()),
        "H_rise": float(np.max(np.diff(data[:, -1]))),
        "lambda_final": lam["g_max"] / (1.0 + math.exp(-s_final)),
        "checks": checks.stdout.strip().splitlines()[-1],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec", type=Path)
    parser.add_argument("--g-max", type=float, nargs="+", required=True)
    parser.add_argument("--s0", type=float, nargs="+", required=True)
    parser.add_argument("--alpha", type=float, nargs="+", required=True)
    parser.add_argument("--duration", type=float, nargs="+", required=True)
    parser.add_argument("--alpha-constant", action="store_true",
                        help="α constant instead of α·g'(s)")
    parser.add_argument("--fmcc", default=str(Path(sys.executable).with_name("fmcc")))
    args = parser.parse_args(argv)
    base = yaml.safe_load(args.spec.read_text())
    print("g_max s0 lambda0 alpha duration | error theta3_min theta3_max H_rise lambda_final | checks")
    with tempfile.TemporaryDirectory() as tmp:
        for g_max, s0, alpha, duration in itertools.product(args.g_max, args.s0, args.alpha,
                                                             args.duration):
            spec = dict(base)
            spec["lambda_dynamics"] = {"g_max": g_max, "s0": s0, "alpha": alpha,
                                       "alpha_scaled_by_gprime": not args.alpha_constant}
            spec["simulation"] = dict(base["simulation"], duration=duration)
            r = run_one(spec, Path(tmp), args.fmcc)
            lam0 = g_max / (1.0 + math.exp(-s0))
            print(f"{g_max:g} {s0:g} {lam0:.2f} {alpha:g} {duration:g} | {r['error']:.2e} "
                  f"{r['theta3_min']:.3f} {r['theta3_max']:.3f} {r['H_rise']:.1e} "
                  f"{r['lambda_final']:.3g} | {r['checks']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
