"""The command line (DESIGN.md, "Interfaces"): it parses arguments and calls
the pipeline's stages, nothing else.

Exit codes: 0 ok; 1 the spec is valid but a verification fails; 2 invalid
spec or usage, printed as ``FILE:LINE:COL: PATH: message`` without traceback
(``--debug`` shows it). Generated C that this machine cannot build or run
(no compiler, a failed ``make``: fmcc.build) is exit 2 as well, one line
``DIR: make TARGET failed: <first compiler error line>``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import fmcc
from fmcc import jsonout

from fmcc.errors import (BuildError, EngineError, LogError, OutputError, Refused, SpecError, SpecErrors,
                         VerificationError)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fmcc", description="Function-mode controller compiler")
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True)

    def spec_command(name, help_text):
        p = sub.add_parser(name, help=help_text)
        p.add_argument("spec")
        p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                       help="override one spec field for this run")
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS)
        return p

    check = spec_command("check", "validate, rank per role, fallback table")
    check.add_argument("--json", action="store_true")
    check.add_argument("--depth", type=int, default=2, help="largest set of simultaneous limits")
    comp = spec_command("compile", "write the generated directory, all or nothing")
    comp.add_argument("-o", "--output", required=True)
    comp.add_argument("--force", action="store_true", help="rebuild even when fmcc.hash matches")
    sim = spec_command("simulate", "closed-loop simulation: the generated C (cached), or the NumPy reference")
    sim.add_argument("--engine", choices=("c", "reference", "both"), default="c",
                     help="c: the generated controller and plant, built once into the cache "
                          "(FMCC_CACHE_DIR); reference: the NumPy reference; both: run both and "
                          "compare every figure and the trajectory (exit 1 when they disagree)")
    sim.add_argument("--csv")
    sim.add_argument("--log", metavar="FILE",
                     help="the run as a log (docs/logs.md): CSV, or HDF5 for a .h5 or .hdf5 name")
    sim.add_argument("--plot")
    sim.add_argument("--json", action="store_true")
    sim.add_argument("--plant", choices=("fmcc", "mujoco"), default="fmcc",
                     help="mujoco: the generated C controller drives the generated MuJoCo model "
                          "(docs/mujoco.md)")
    sim.add_argument("--frames", metavar="DIR",
                     help="with --plant mujoco: a rendered frame per role switch and at the end")
    sim.add_argument("--drives", action="store_true",
                     help="with --plant mujoco: the limit drives after the scenario")
    bench = spec_command("bench", "time the generated step")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--steps", type=int, default=100_000)
    from fmcc.targets import TARGETS
    bench.add_argument("--target", choices=tuple(TARGETS),
                       help="the controller cross-compiled: text, data, bss, state, stack and "
                            "instructions per step (docs/targets.md)")
    report = spec_command("report", "one self-contained HTML page: summary, fTr, ranks, "
                          "fallbacks, simulation plots")
    report.add_argument("-o", "--output", required=True, metavar="report.html")
    report.add_argument("--plant", choices=("fmcc", "mujoco"), default="fmcc",
                        help="mujoco: the run on MuJoCo as well, with its rendered frames (docs/mujoco.md)")
    verify = spec_command("verify", "a Monte Carlo campaign of the spec's uncertainty section on "
                          "Dask (docs/verify.md)")
    # the numbers are read and bounded by _verify, so that a bad one is one
    # line (argparse's own errors print its usage too)
    verify.add_argument("--samples", metavar="N", help="how many samples, 1 to 10^9 (with --replay: none)")
    verify.add_argument("--seed", metavar="S", default="0",
                        help="the campaign's seed, 0 to 2^63-1 (default 0)")
    verify.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="an existing Dask cluster (default: a LocalCluster, one worker per core)")
    verify.add_argument("--workers", metavar="K",
                        help="the LocalCluster's workers (default: one per core; at most four per core)")
    verify.add_argument("--batch", metavar="B",
                        help="samples per task, 1 to 10000 (default: 32 tasks per worker, at most 64 each)")
    verify.add_argument("--connect-timeout", default="10", metavar="S",
                        help="how long to wait for --scheduler to answer (default 10 s, at most 3600)")
    verify.add_argument("--results", metavar="FILE",
                        help="the results, written as they arrive (default: NAME.campaign.jsonl)")
    verify.add_argument("--resume", action="store_true", help="continue the campaign in --results")
    verify.add_argument("--json", action="store_true")
    verify.add_argument("--report", metavar="campaign.html", help="a self-contained HTML report")
    verify.add_argument("--replay", metavar="SEED:INDEX", help="rerun one sample with its trajectory")
    verify.add_argument("--plant", choices=("fmcc", "mujoco"), default="fmcc",
                        help="the plant each sample runs on: fmcc's own, or MuJoCo's model perturbed by the "
                             "draw (docs/verify.md)")
    verify.add_argument("--plot", metavar="FILE", help="with --replay: the sample's plots")
    ident = spec_command("identify", "the motors' inertia and friction, and the links' mass and "
                         "gravity, estimated from logs (docs/logs.md)")
    ident.add_argument("logs", nargs="+", metavar="LOG")
    ident.add_argument("--json", action="store_true")
    ident.add_argument("--cutoff", metavar="HZ", default=None,
                       help="the low-pass filter of positions and currents (default 20 Hz)")
    ident.add_argument("--write", metavar="SPEC_OUT",
                       help="a copy of the spec with the identified values in motors[] and "
                            "observers.reaction_force, all else (comments too) kept")
    excite = spec_command("excite", "an excitation plan for fmcc identify: a spec whose one role moves "
                          "every arm coordinate along its own multisine (docs/logs.md)")
    excite.add_argument("-o", "--output", required=True, metavar="PLAN.yaml")
    excite.add_argument("--duration", default="20", metavar="S", help="seconds of excitation (default 20)")
    excite.add_argument("--band", default="0.2:3", metavar="LOW:HIGH", help="the tones' band in Hz (default 0.2:3)")
    excite.add_argument("--amplitude", default="0.05", metavar="A",
                        help="each coordinate's peak excursion, in its unit (default 0.05)")
    excite.add_argument("--bandwidth", default=None, metavar="HZ",
                        help="the position loops' bandwidth (default: twice the band's top, at least 5 Hz)")
    replay = spec_command("replay", "a log's positions through the generated step, sample by sample: "
                          "currents, observers, limits, and where they differ from the log's (docs/logs.md)")
    replay.add_argument("log", metavar="LOG")
    replay.add_argument("--json", action="store_true")
    replay.add_argument("--csv", metavar="OUT", help="the step's outputs per sample")
    replay.add_argument("--tolerance", metavar="A", default="0",
                        help="how far a replayed current may be from the log's (default 0: bit for bit)")
    schema = sub.add_parser("schema", help="JSON Schema of the spec format")
    schema.add_argument("--debug", action="store_true", default=argparse.SUPPRESS)
    return parser


def _load(args):
    """Read the spec once; its scheme comes with it (fmcc.schemes)."""
    from fmcc.schemes import load
    return load(args.spec, args.set)


def _check(args) -> int:
    from fmcc.engine import cached_report, source_digests
    from fmcc.scheme import Options
    from fmcc.schemes import scheme_named

    def analysed():
        loaded = _load(args)
        scheme = loaded.scheme
        sources = source_digests(scheme.sources(loaded))    # as read, before the analysis
        return scheme.name, scheme.check_report(scheme.analyse(loaded, Options(depth=args.depth))), sources
    # an unchanged spec's report comes from the cache (fmcc.engine): instant
    name, report = cached_report(args.spec, args.set, f"{args.spec}\0depth {args.depth}", analysed)
    scheme = scheme_named(name)
    print(jsonout.dumps(report, indent=2) if args.json else scheme.check_text(report))
    for line in scheme.check_failures(report):
        print(line, file=sys.stderr)
    return 0 if scheme.check_passed(report) else 1


def _compile(args) -> int:
    from fmcc.codegen.fingerprint import fingerprint, up_to_date
    from fmcc.engine import cached_files, source_digests
    from fmcc.codegen.write import recover, write_directory
    from fmcc.scheme import compile_files
    loaded = _load(args)
    recover(args.output)   # what a killed compile left, before "up to date" looks
    if not args.force and up_to_date(args.output, fingerprint(loaded.spec, loaded.scheme.sources(loaded))):
        print(f"{args.output} is up to date (fmcc.hash and every file it lists match; "
              "--force rebuilds)")
        return 0
    def generated():
        sources = source_digests(loaded.scheme.sources(loaded))    # as read, before the analysis
        return loaded.scheme.name, compile_files(loaded.scheme.analyse(loaded)), sources
    # an unchanged spec's files come from the cache (fmcc.engine): a copy;
    # --force generates them again (and keeps them)
    files = cached_files(args.spec, args.set, generated, fresh=args.force)
    write_directory(files, args.output)
    print(f"wrote {len(files)} files to {args.output}")
    return 0


def _simulate(args) -> int:
    from fmcc.outputs import check_outputs
    # every output checked before the run (fmcc.outputs: the one rule)
    check_outputs([("--csv", args.csv, "csv"), ("--log", args.log, "log"), ("--plot", args.plot, "plot"),
                   ("--frames", args.frames, "frames")], [args.spec])
    args.reads = [args.spec]
    run = None
    if args.engine == "c" and args.plant == "fmcc" and not (args.frames or args.drives):
        # a warm cache runs without loading the spec (fmcc.engine: the key
        # is made of the file's bytes, where it is, the overrides and what
        # fmcc and the compiler are; the bytes are read once, for the loader too)
        from fmcc.engine import run_cached
        from fmcc.schemes import scheme_named
        run = run_cached(args.spec, args.set,
                         before_run=lambda plan: _require_log(args, scheme_named(plan.scheme)))
    if run is not None:
        return _print_run(args, [run])
    loaded = _load(args)
    scheme = loaded.scheme
    _require_log(args, scheme)
    args.reads = [args.spec, *scheme.sources(loaded)]
    check_outputs([("--csv", args.csv, "csv"), ("--log", args.log, "log"), ("--plot", args.plot, "plot"),
                   ("--frames", args.frames, "frames")], args.reads)
    if args.plant not in scheme.plants:
        from fmcc.schemes import all_schemes
        others = [s.name for s in all_schemes() if args.plant in s.plants]
        raise Refused(f"--plant {args.plant} does not apply to a {scheme.name} spec (its plants: "
                      f"{', '.join(scheme.plants)}; {args.plant} is for {', '.join(others)} specs)")
    if args.plant != "fmcc" and (args.csv or args.log or args.plot):
        raise Refused("--csv, --log and --plot are for fmcc's own plant, not --plant " + args.plant)
    if args.plant != "fmcc" and args.engine != "c":
        raise Refused(f"--engine {args.engine} is for fmcc's own plant, not --plant {args.plant}")
    if args.plant == "fmcc" and (args.frames or args.drives):
        raise Refused("--frames and --drives are for --plant mujoco")
    engines = ("c", "reference") if args.engine == "both" else (args.engine,)
    return _print_run(args, [scheme.simulate(loaded, plant=args.plant, engine=engine, frames=args.frames,
                                             drives=args.drives) for engine in engines])


def _require_log(args, scheme) -> None:
    """``--log`` where the scheme's runs have no log (virtual arms): refused
    before the run, not after it."""
    if args.log:
        from fmcc.scheme import LOG, require
        require(scheme, LOG, "fmcc simulate --log")


def _print_run(args, runs) -> int:
    """What ``simulate`` prints and writes of its run (the first) or, for
    ``--engine both``, the comparison of the two."""
    from fmcc.outputs import writing
    run = runs[0]
    if args.csv:
        import numpy as np
        # 17 significant digits: every double reads back as itself (a
        # swept-sine fit of a 1e-10 m response, a replayed log, lose nothing)
        with writing("--csv", args.csv, "csv", args.reads) as temporary:
            np.savetxt(temporary, run.table, delimiter=",", header=",".join(run.columns),
                       comments="", fmt="%.17g")
    if args.log:
        from fmcc.logs import write_log
        if not any(c.startswith("q_") for c in run.columns):
            raise Refused("--log: this run has no motors' positions and currents to log")
        with writing("--log", args.log, "log", args.reads) as temporary:
            write_log(temporary, run.columns, run.table)
    if args.plot:
        with writing("--plot", args.plot, "plot", args.reads) as temporary:
            run.plot(str(temporary))
    if len(runs) == 2:
        from fmcc.compare import compare_runs, comparison_text
        result = compare_runs(*runs)
        print(jsonout.dumps(result, indent=2) if args.json else run.text + "\n" + comparison_text(result))
        return 0 if result["agree"] and run.passed else 1
    print(jsonout.dumps(run.figures, indent=2) if args.json else run.text)
    return 0 if run.passed else 1


def _bench(args) -> int:
    import time
    start = time.perf_counter()
    loaded = _load(args)
    scheme = loaded.scheme
    analysed = scheme.analyse(loaded)
    files = scheme.generate(analysed)
    compile_s = time.perf_counter() - start
    if args.target:
        from fmcc.targets import TARGETS, TargetUnavailable
        try:
            figures = scheme.bench_target(analysed, files, TARGETS[args.target])
        except TargetUnavailable as missing:
            print(f"error: {missing}", file=sys.stderr)
            return 2
    else:
        figures = {**scheme.bench(analysed, files, args.steps), "compile_s": compile_s}
    if args.json:
        print(jsonout.dumps(figures, indent=2))
    else:
        for key, value in figures.items():
            print(f"{key}: {value}")
    return 0


def _report(args) -> int:
    from fmcc.outputs import check_outputs
    from fmcc.report import page, write_report
    check_outputs([("-o", args.output, "html")], [args.spec])   # before the minutes of analysis
    loaded = _load(args)
    scheme = loaded.scheme
    analysed = scheme.analyse(loaded)
    check = scheme.check_report(analysed)
    text = page(check["spec"], loaded.document.file, scheme.report_sections(analysed, check, args.plant))
    write_report(text, args.output, "-o", [args.spec, *scheme.sources(loaded)])
    print(f"wrote {args.output}")
    return 0


def _whole(option: str, text: str | None, low: int, high: int, high_text: str | None = None) -> int | None:
    """``option``'s whole number, from ``low`` to ``high``, or a Refused
    (one line); None when not given. ASCII digits only: ``int`` would take
    ``1_000`` and other scripts' digits."""
    import re
    if text is None:
        return None
    if not re.fullmatch(r"[0-9]{1,20}", text) or not low <= int(text) <= high:
        raise Refused(f"{option} takes a whole number from {low} to {high_text or high}, not {text[:40]!r}")
    return int(text)


def _seconds(option: str, text: str, high: float, unit: str = "seconds") -> float:
    """``option``'s seconds (or ``unit``): a finite number > 0, at most ``high``."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= high):
        raise Refused(f"{option} takes {unit}, a finite number > 0 and at most {high:g}, not {text[:40]!r}")
    return value


def _verify_numbers(args) -> None:
    """verify's numbers read and bounded (fmcc.campaign's limits), before the spec is read."""
    from fmcc import campaign
    args.samples = _whole("--samples", args.samples, 1, campaign.MAX_SAMPLES, "10^9")
    args.seed = _whole("--seed", args.seed, 0, campaign.MAX_SEED, "2^63-1")
    args.batch = _whole("--batch", args.batch, 1, campaign.MAX_BATCH)
    args.connect_timeout = _seconds("--connect-timeout", args.connect_timeout, campaign.MAX_CONNECT_TIMEOUT)
    if args.scheduler is not None:
        campaign.check_address(args.scheduler)
        if args.workers is not None:
            raise Refused("--workers is for the LocalCluster: a --scheduler's cluster has the workers started on it")
    most = campaign.max_workers()
    args.workers = _whole("--workers", args.workers, 1, most, f"{most} (four per core here)")


def _replay_of(text: str) -> tuple[int, int]:
    """--replay's SEED:INDEX, each within a campaign's bounds."""
    import re
    from fmcc import campaign
    match = re.fullmatch(r"([0-9]{1,20}):([0-9]{1,20})", text)
    if not match or int(match[1]) > campaign.MAX_SEED or int(match[2]) >= campaign.MAX_SAMPLES:
        raise Refused(f"--replay takes SEED:INDEX, a seed from 0 to 2^63-1 and an index from 0 to "
                      f"10^9-1, not {text[:60]!r}")
    return int(match[1]), int(match[2])


def _verify(args) -> int:
    from pathlib import Path
    from fmcc.outputs import check_outputs
    replay = _replay_of(args.replay) if args.replay else None
    if not replay:
        _verify_numbers(args)
    loaded = _load(args)
    scheme = loaded.scheme
    from fmcc.scheme import VERIFY, require
    require(scheme, VERIFY, "fmcc verify")
    if args.plant not in scheme.plants:
        raise Refused(f"--plant {args.plant} does not apply to a {scheme.name} spec (its plants: "
                      f"{', '.join(scheme.plants)})")
    reads = [args.spec, *scheme.sources(loaded)]
    on = "" if args.plant == "fmcc" else f".{args.plant}"
    results = Path(args.results or f"{loaded.spec.name}{on}.campaign.jsonl")
    # every output checked before the campaign (fmcc.outputs: the one rule)
    check_outputs([("--plot", args.plot, "plot")] if args.replay else
                  [("--results", results, "results"), ("--report", args.report, "html")], reads)
    analyse = lambda: scheme.analyse(loaded)  # noqa: E731
    if replay:
        run = scheme.replay(loaded, analyse, *replay, plant=args.plant)
        if args.plot:
            from fmcc.outputs import writing
            with writing("--plot", args.plot, "plot", reads) as temporary:
                run.plot(str(temporary))
        print(jsonout.dumps(run.figures, indent=2) if args.json else run.text)
        return 0 if run.passed else 1
    if args.samples is None:
        raise Refused("fmcc verify needs --samples N (N ≥ 1), or --replay SEED:INDEX")
    summary = scheme.verify(loaded, analyse, args.samples, args.seed, args.scheduler, args.workers,
                            args.batch, results, args.resume, args.connect_timeout, plant=args.plant)
    if args.report:
        from fmcc.report import write_report
        write_report(scheme.verify_report(loaded, analyse, summary, results, plant=args.plant),
                     args.report, "--report", reads)
    from fmcc.campaign import summary_text
    print(jsonout.dumps(summary, indent=2) if args.json else summary_text(summary))
    if summary["interrupted"]:
        return 130
    return 0 if summary["passed"] == summary["samples"] == summary["requested"] else 1


def _identify(args) -> int:
    from fmcc.outputs import check_outputs, writing
    from fmcc.scheme import IDENTIFY, require
    cutoff = None if args.cutoff is None else _seconds("--cutoff", args.cutoff, 1e6, "hertz")
    reads = [args.spec, *args.logs]
    check_outputs([("--write", args.write, "spec")], reads)
    loaded = _load(args)
    scheme = loaded.scheme
    require(scheme, IDENTIFY, "fmcc identify")
    result = scheme.identify(loaded, args.logs, cutoff)
    print(jsonout.dumps(result, indent=2) if args.json else scheme.identify_text(result))
    if args.write:
        from fmcc.schemes import load
        text, notes = scheme.identified_spec(loaded, result)
        with writing("--write", args.write, "spec", reads) as temporary:
            temporary.write_text(text, encoding="utf-8")
            _loads(load, temporary, "--write")    # the copy is a valid spec, or nothing is written
        for note in notes:
            print(f"--write: {note}", file=sys.stderr)
    return 0


def _loads(load, path, option: str) -> None:
    """A spec fmcc wrote loads, or the command fails writing nothing: fmcc's
    mistake, not the user's, named as such (the file it would name is gone)."""
    try:
        load(path, [])
    except (SpecError, SpecErrors) as error:
        first = error.errors[0] if isinstance(error, SpecErrors) else error
        raise EngineError(f"{option}: the spec fmcc made does not load ({first.message}); "
                          "nothing is written") from None


def _excite(args) -> int:
    from fmcc.outputs import check_outputs, writing
    from fmcc.scheme import EXCITE, require
    duration = _seconds("--duration", args.duration, 3600.0)
    amplitude = _seconds("--amplitude", args.amplitude, 1e3, "a size")
    bandwidth = None if args.bandwidth is None else _seconds("--bandwidth", args.bandwidth, 1e4, "hertz")
    low, _, high = args.band.partition(":")
    try:
        band = (float(low), float(high))
    except ValueError:
        band = (math.nan, math.nan)
    if not (math.isfinite(band[0]) and math.isfinite(band[1]) and 0 < band[0] < band[1]):
        raise Refused(f"--band takes LOW:HIGH in hertz, 0 < LOW < HIGH, not {args.band[:40]!r}")
    check_outputs([("-o", args.output, "plan")], [args.spec])
    loaded = _load(args)
    scheme = loaded.scheme
    require(scheme, EXCITE, "fmcc excite")
    text = scheme.excitation_plan(loaded, duration, band, amplitude, bandwidth)
    from fmcc.schemes import load
    with writing("-o", args.output, "plan", [args.spec, *scheme.sources(loaded)]) as temporary:
        temporary.write_text(text, encoding="utf-8")
        _loads(load, temporary, "-o")    # the plan is a valid spec, or nothing is written
    print(f"wrote {args.output}: the role 'excite' of {loaded.spec.name}'s arm coordinates "
          f"({duration:g} s, {band[0]:g} to {band[1]:g} Hz)")
    return 0


def _replay(args) -> int:
    from fmcc.outputs import check_outputs, writing
    from fmcc.scheme import REPLAY, require
    try:
        tolerance = float(args.tolerance)
    except ValueError:
        tolerance = math.nan
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise Refused(f"--tolerance takes amperes, a finite number >= 0, not {args.tolerance[:40]!r}")
    reads = [args.spec, args.log]
    check_outputs([("--csv", args.csv, "csv")], reads)
    loaded = _load(args)
    scheme = loaded.scheme
    require(scheme, REPLAY, "fmcc replay")
    result, text, (columns, table) = scheme.replay_log(loaded, args.log, tolerance)
    if args.csv:
        import numpy as np
        with writing("--csv", args.csv, "csv", reads) as temporary:
            np.savetxt(temporary, table, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    print(jsonout.dumps(result, indent=2) if args.json else text)
    return 0 if result["mismatches"] == 0 else 1


def _schema(args) -> int:
    from fmcc.schemes import all_schemes
    from fmcc.spec.schema import json_schema
    print(json.dumps(json_schema([scheme.spec_model for scheme in all_schemes()]), indent=2))
    return 0


COMMANDS = {"check": _check, "compile": _compile, "simulate": _simulate, "bench": _bench,
            "report": _report, "verify": _verify, "identify": _identify, "excite": _excite, "replay": _replay,
            "schema": _schema}


def _one_line(message: str) -> str:
    """One error, one line: a spec's own line breaks and control characters
    (in a key or a name it quotes) are printed escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


def main(argv: list[str] | None = None) -> int:
    """The command line: an exit code, and on an error one line on stderr.
    Ctrl-C, wherever it lands, is one line (``fmcc CMD: interrupted``) and
    130 (fmcc verify's campaign turns it into a summary of its own, 130 as
    well). Libraries' warnings (NumPy's overflow in a run that blows up,
    SciPy's, pydantic's) are not shown before or instead of fmcc's line: what
    they warn of is checked and reported by fmcc itself (a non-finite run is
    bad steps, a non-finite matrix a located error); ``--debug`` shows them."""
    import fmcc
    import warnings
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    try:
        with warnings.catch_warnings():
            if not debug:
                warnings.simplefilter("ignore")
            return _run(argv)
    except KeyboardInterrupt:
        if debug:
            raise
        return fmcc.interrupted(argv)


def _run(argv: list[str]) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    # each command is a run of its own: it reads its spec afresh, and once
    # (the cache key, the loader and every later stage see the same bytes)
    from fmcc.spec.yamlload import forget_spec_bytes
    forget_spec_bytes()
    try:
        try:
            return COMMANDS[args.command](args)
        except Exception:
            # after Ctrl-C an error is the interrupt's: a library turned it
            # into one (pydantic-core's pattern check: "string should match
            # pattern '<unprintable str object>'"), not the spec's
            if fmcc.PRESSED:
                raise KeyboardInterrupt from None
            raise
    except BrokenPipeError:
        # the reader went away (``fmcc check … | head``): stop quietly, and
        # keep Python from reporting the pipe again when it flushes at exit
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except LogError as exc:
        # a log that cannot be read for its spec: located in the log
        if args.debug:
            raise
        print(_one_line(str(exc)), file=sys.stderr)
        return 2
    except (Refused, OutputError) as exc:
        # usage, not the spec: a command that does not apply, an unwritable output
        if args.debug:
            raise
        print(_one_line(f"fmcc {args.command}: error: {exc}"), file=sys.stderr)
        return 2
    except EngineError as exc:
        # the machine (or fmcc), not the spec: no C compiler, a failed make
        # (BuildError: one located line, DIR: make TARGET failed: …), an
        # unwritable cache; with --debug the compiler's whole output and the
        # traceback
        if args.debug:
            if isinstance(exc, BuildError) and exc.output:
                print(exc.output, file=sys.stderr)
            raise
        print(f"fmcc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SpecErrors as exc:
        if args.debug:
            raise
        for error in exc.errors:
            print(_one_line(str(error)), file=sys.stderr)
        return 2
    except SpecError as exc:
        if args.debug:
            raise
        print(_one_line(str(exc)), file=sys.stderr)
        return 2
    except VerificationError as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
