"""fmcc verify's throughput, back to back on this machine (docs/verify.md):
the same samples run by a plain loop in this process (no Dask), by a
LocalCluster of 1 worker, and of 2 workers.

    python benchmarks/verify_throughput.py specs/grasp18.yaml [--samples 200] [--rounds 3]
    python benchmarks/verify_throughput.py specs/two_robot_1d.yaml --plant mujoco

Prints samples per second of each, the speed-up of 2 workers over 1, and
Dask's overhead: its 1-worker wall time over the plain loop's, less one. The
three run in turn, ``--rounds`` times, and the figures are the medians (a
2-core machine's run-to-run noise is of the order of 10 %, as large as the
overhead measured). The clusters' start-up is timed apart (it is paid once
per campaign). The harness is built once, from fmcc's cache; with
``--plant mujoco`` the samples run on MuJoCo (docs/verify.md), the program
the workers get built once as well.
"""

from __future__ import annotations

import argparse
import io
import statistics
import tempfile
import time
from pathlib import Path

from fmcc import campaign
from fmcc.progress import progress_bar
from fmcc.schemes import load
from fmcc.schemes.function_modes.verify.uncertainty import draw, inertia_scale
from fmcc.schemes.function_modes.verify.campaign import built_program, header, parse_output


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("spec")
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--plant", choices=("fmcc", "mujoco"), default="fmcc")
    args = parser.parse_args()
    loaded = load(args.spec)
    on_mujoco = loaded.scheme.campaign_plant(args.plant)
    program, ir = built_program(loaded, lambda: loaded.scheme.analyse(loaded), on_mujoco)
    section = loaded.spec.uncertainty
    scale = inertia_scale(ir, section)

    def job(i):
        return campaign.Job(i, tuple(draw(section, ir.M, args.seed, i).harness_arguments(ir.M, scale)))
    jobs = [job(i) for i in range(args.samples)]   # the plain loop's; the campaign draws its own
    walls: dict[str, list[float]] = {"plain": [], 1: [], 2: []}
    for round_ in range(1, args.rounds + 1):
        start = time.perf_counter()
        campaign.run_batch(program, program.digest(), jobs, parse_output)
        walls["plain"].append(time.perf_counter() - start)
        for workers in (1, 2):
            with tempfile.TemporaryDirectory() as scratch:
                results = campaign.ResultsFile(Path(scratch) / "r.jsonl", header(loaded, args.seed, args.plant),
                                               False)
                start = time.perf_counter()
                connection = campaign.connect(None, workers)
                startup = time.perf_counter() - start
                ran = campaign.run(args.samples, job, program, parse_output, results, connection, None,
                                   progress_bar(args.samples, "samples", io.StringIO()))   # no bar
            walls[workers].append(ran["wall_s"])
        print(f"round {round_}: plain loop {walls['plain'][-1]:.2f} s, Dask 1 worker {walls[1][-1]:.2f} s, "
              f"2 workers {walls[2][-1]:.2f} s (the last cluster's start-up {startup:.2f} s)")
    median = {key: statistics.median(values) for key, values in walls.items()}
    for key, label in (("plain", "plain loop"), (1, "Dask, 1 worker"), (2, "Dask, 2 workers")):
        print(f"{label}: {args.samples} samples in {median[key]:.2f} s (median of {args.rounds}; "
              f"{min(walls[key]):.2f}-{max(walls[key]):.2f}), {args.samples / median[key]:.2f} samples/s")
    print(f"speed-up of 2 workers over 1: {median[1] / median[2]:.2f}x")
    print(f"Dask's overhead (1 worker against the plain loop): {100 * (median[1] / median['plain'] - 1):.1f} %")

if __name__ == "__main__":
    main()
