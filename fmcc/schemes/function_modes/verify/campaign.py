"""``fmcc verify`` for a function-scheme spec (docs/verify.md): samples of
the spec's ``uncertainty:`` section run by the generated harness
(``--sample``), on Dask (:mod:`fmcc.campaign`). With ``--plant mujoco`` each
sample is the harness with MuJoCo as its plant, the model perturbed by the
draw (mujoco/loop.py, ``perturb_model``), and MuJoCo's verdict on the held
object is one more check.

A sample's result is what its harness prints: every PASS/FAIL line is a
check, and the figures are read from the lines: each tracking check's worst
error, each limit's worst excursion, and each step's interference ratio and
grasp-force error.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from fmcc import campaign, campaign_file
from fmcc.errors import Refused, SpecError, SpecErrors
from fmcc.schemes.function_modes.verify.uncertainty import draw, inertia_scale, torque_constant_scale, validate

#: "PASS name: detail": a name may hold ": " (a step's check), a detail never
#: does (fmcc/runtime/fmcc_modes_harness.c), so the detail is after the last one
_CHECK = re.compile(r"^(PASS|FAIL) (.+?)(?:: ([^:]*))?$")
_STEP = re.compile(r"^step (\S+): interference ratio (\S+?)(?:, grasp force error (\S+) \(mean\))?$")
_WORST = re.compile(r"worst error (\S+), tolerance")
_EXCURSION = re.compile(r"^worst excursion (\S+) beyond its bound")


def _number(text: str) -> float | None:
    try:
        return float(text.rstrip(","))
    except ValueError:
        return None


def parse_output(stdout: str, returncode: int) -> dict:
    """A sample's checks and figures from its harness's output."""
    checks, figures = {}, {}
    for line in stdout.splitlines():
        check = _CHECK.match(line)
        if check:
            name, detail = check.group(2), check.group(3) or ""
            checks[name] = check.group(1) == "PASS"
            worst = _WORST.search(detail)
            if worst:
                figures[f"worst error: {name}"] = _number(worst.group(1))
            excursion = _EXCURSION.match(detail)
            if excursion and name.startswith("limit ") and name.endswith(" held"):
                figures[f"excursion: {name[6:-5]}"] = _number(excursion.group(1))
            continue
        step = _STEP.match(line)
        if step:
            figures[f"interference ratio: {step.group(1)}"] = _number(step.group(2))
            if step.group(3):
                figures[f"grasp force error: {step.group(1)}"] = _number(step.group(3))
    passed = returncode == 0 and bool(checks) and all(checks.values())
    result = {"passed": passed, "checks": checks, "figures": figures}
    if returncode not in (0, 1):
        result["error"] = f"harness exit {returncode}"
    return result


def _require(loaded, plant: str = "fmcc") -> None:
    spec = loaded.spec
    if plant == "mujoco":
        from fmcc.scheme import require_mujoco
        require_mujoco()
    if spec.simulation is None:
        raise Refused("fmcc verify needs a simulation section (the scenario each sample runs)")
    try:
        validate(spec.uncertainty, True)
    except (SpecError, SpecErrors) as error:
        raise loaded.locate(error) from None


def header(loaded, seed: int, plant: str = "fmcc") -> dict:
    """What a results file belongs to (fmcc.campaign_file.identity): the
    spec's bytes, its overrides and the files it names, the seed, fmcc's
    version, and the uncertainty section; on another plant than fmcc's,
    that plant and its version (a header of fmcc's plant is as before)."""
    section = loaded.spec.uncertainty.model_dump(mode="json") if loaded.spec.uncertainty else None
    identity = campaign_file.identity(loaded, seed, section)
    if plant == "mujoco":
        import mujoco
        identity["plant"] = {"name": "mujoco", "version": mujoco.__version__}
    return identity


def built_harness(loaded, analyse):
    """The spec's harness from the engine's cache (built on a miss, from
    ``analyse()``), and the IR its figures read (c_engine.figure_view): a
    warm cache analyses nothing."""
    from fmcc.engine import cached_harness
    from fmcc.schemes.function_modes.engines.c import entry_of
    harness, plan = cached_harness(loaded.path, loaded.overrides, lambda: entry_of(analyse()))
    return harness, plan.plan


def built_program(loaded, analyse, on_mujoco):
    """What the workers run (:class:`fmcc.campaign.Program`) and the IR:
    the harness alone, or on MuJoCo (``on_mujoco``: the module
    mujoco/loop.py, handed in by the scheme) the harness's library, the C
    plant, the model and its plan."""
    if on_mujoco is not None:
        return on_mujoco.sample_program(loaded, analyse)
    path, ir = built_harness(loaded, analyse)
    return campaign.Program.harness(path.read_bytes()), ir


def verify(loaded, analyse, samples: int, seed: int, scheduler: str | None, workers: int | None,
           batch: int | None, results_path: Path, resume: bool,
           timeout: float = campaign.CONNECT_TIMEOUT, on_mujoco=None) -> dict:
    """The campaign (module docstring): its statistics and how it ran. The
    results file is locked and read, and the scheduler checked, before the
    harness is built; the lock is held until the last result is written."""
    from fmcc.progress import progress_bar
    plant = "fmcc" if on_mujoco is None else "mujoco"
    _require(loaded, plant)
    with campaign.ResultsFile.open(results_path, header(loaded, seed, plant), resume, samples) as results:
        connection = campaign.connect(scheduler, workers, timeout)
        try:
            program, ir = built_program(loaded, analyse, on_mujoco)
        except BaseException:
            connection[0].close()
            if connection[1] is not None:
                connection[1].close()
            raise
        M, section = ir.M, loaded.spec.uncertainty
        scale, torque_scale = inertia_scale(ir, section), torque_constant_scale(ir, section)

        def job(index: int) -> campaign.Job:
            """Sample ``index``, drawn when its batch is submitted (fmcc.campaign.batches)."""
            return campaign.Job(index, tuple(draw(section, M, seed, index).harness_arguments(M, scale,
                                                                                              torque_scale)))

        progress = progress_bar(samples, f"{loaded.spec.name}: samples")
        ran = campaign.run(samples, job, program, parse_output, results, connection, batch, progress)
        # every index read or run is below samples (fmcc.campaign_file.read)
        finished = [results.done[i] for i in sorted(results.done)]
    summary = campaign.statistics(finished, seed)
    summary.update({"spec": loaded.spec.name, "plant": plant, "seed": seed, "requested": samples,
                    "scheduler": scheduler or "LocalCluster", **ran,
                    "samples_per_s": ran["ran"] / ran["wall_s"] if ran["wall_s"] > 0 else None,
                    "results": str(results_path)})
    return summary


def replay(loaded, analyse, seed: int, index: int, on_mujoco=None):
    """Sample ``index`` of campaign ``seed`` alone, with its trajectory:
    the :class:`~fmcc.scheme.SimulationRun` of fmcc simulate, and the draw
    (on MuJoCo, ``on_mujoco`` as :func:`built_program` takes it, MuJoCo's
    figures under ``mujoco``)."""
    import subprocess
    from fmcc.scheme import SimulationRun
    from fmcc.schemes.function_modes.engines.c import trajectory_of
    from fmcc.schemes.function_modes.engines.measure import simulation_run
    from fmcc.trajectory import read_trajectory
    plant = "fmcc" if on_mujoco is None else "mujoco"
    _require(loaded, plant)
    section = loaded.spec.uncertainty
    with tempfile.TemporaryDirectory(prefix="fmcc-replay-") as scratch:
        path = Path(scratch) / "trajectory"
        harness, ir = built_harness(loaded, analyse)
        drawn = draw(section, ir.M, seed, index)
        arguments = drawn.harness_arguments(ir.M, inertia_scale(ir, section), torque_constant_scale(ir, section))
        if on_mujoco is not None:
            done, measured, ir = on_mujoco.run_sample(loaded, analyse, arguments, path)
        else:
            done = subprocess.run([str(harness), "--sample", str(path), *arguments],
                                  capture_output=True, text=True)
            measured = None
        run = simulation_run(ir, trajectory_of(ir, read_trajectory(path)), f"sample {seed}:{index}")
    parsed = parse_output(done.stdout, done.returncode)
    figures = {**run.figures, "sample": f"{seed}:{index}", "plant": plant, "draw": drawn.values,
               "harness": parsed}
    if measured is not None:
        figures["mujoco"] = measured
    lines = done.stdout.splitlines()
    text = "\n".join([f"sample {seed}:{index}: " + ", ".join(f"{k} {v}" for k, v in drawn.values.items()),
                      run.text, *[l for l in lines if l.startswith("FAIL")],
                      *[l for l in lines if re.fullmatch(r"\d+ passed, \d+ failed", l)][-1:],
                      *[l for l in lines if " object held on MuJoCo: " in l]])
    return SimulationRun(figures, parsed["passed"], text, run.columns, run.table, run.plot)


#: figures drawn as histograms, and worst samples replayed with plots, in the report
REPORT_HISTOGRAMS = 12
REPORT_REPLAYS = 3


def _histograms(results: list[dict], names: list[str], path: str) -> None:
    import math
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    columns = 3
    rows = max(1, math.ceil(len(names) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(12, 2.8 * rows), squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        values = [r["figures"][name] for r in results if r["figures"].get(name) is not None]
        ax.hist(values, bins=30, color="#4a78b5")
        ax.set_title(name, fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def report_page(loaded, analyse, summary: dict, results_path: Path, on_mujoco=None) -> str:
    """``--report``: the pass-rate table, the figures' histograms and the
    worst samples replayed with their plots, as one self-contained page."""
    import json
    from fmcc.report import e, page, png_of, table
    lines = Path(results_path).read_text(encoding="utf-8").splitlines()[1:]
    results = [json.loads(line) for line in lines if line.strip()]
    low, high = summary["ci95"]
    on = "" if on_mujoco is None else ", on MuJoCo"
    parts = [f"<h2>Campaign: {summary['samples']} samples, seed {summary['seed']}{on}</h2>",
             f"<p>All checks passed in {summary['passed']} of {summary['samples']} samples: "
             f"{100 * summary['rate']:.1f} % (95 % Wilson interval {100 * low:.1f}–{100 * high:.1f} %). "
             f"{summary['ran']} samples run in {summary['wall_s']:.1f} s on {summary['workers']} workers "
             f"({e(summary['scheduler'])}).</p>",
             table(["check", "passed", "samples", "rate", "95 % interval"],
                   [[c["check"], c["passed"], c["samples"], f"{100 * c['rate']:.1f} %",
                     f"{100 * c['ci95'][0]:.1f}–{100 * c['ci95'][1]:.1f} %"] for c in summary["checks"]]),
             table(["figure", "min", "5 %", "median", "95 %", "max", "worst sample"],
                   [[name, f"{f['min']:.4g}", f"{f['p5']:.4g}", f"{f['median']:.4g}", f"{f['p95']:.4g}",
                     f"{f['max']:.4g}", f["worst"]] for name, f in summary["figures"].items()])]
    names = list(summary["figures"])[:REPORT_HISTOGRAMS]
    if names:
        parts.append(png_of(lambda path: _histograms(results, names, path)))
    for worst in summary["worst_samples"][:REPORT_REPLAYS]:
        seed, index = (int(v) for v in worst["sample"].split(":"))
        run = replay(loaded, analyse, seed, index, on_mujoco)
        parts.append(f"<h2>Sample {e(worst['sample'])}: fails {e(', '.join(worst['failed']))}</h2>")
        parts.append(f"<pre>{e(run.text.splitlines()[0])}</pre>")
        parts.append(png_of(run.plot))
    return page(f"{loaded.spec.name} campaign", loaded.document.file, parts)
