"""The command line (DESIGN.md, "Interfaces"): it parses arguments and calls
the pipeline's stages, nothing else.

Exit codes: 0 ok; 1 the spec is valid but a verification fails; 2 invalid
spec or usage, printed as ``FILE:LINE:COL: PATH: message`` without traceback
(``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import json
import sys

from fmcc.errors import SpecError, SpecErrors, VerificationError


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
    sim = spec_command("simulate", "closed-loop simulation with the NumPy reference")
    sim.add_argument("--csv")
    sim.add_argument("--plot")
    sim.add_argument("--json", action="store_true")
    sim.add_argument("--plant", choices=("fmcc", "mujoco"), default="fmcc",
                     help="mujoco: the generated C controller drives the generated MuJoCo model"
                          " (virtual-arm specs)")
    bench = spec_command("bench", "time the generated step")
    bench.add_argument("--json", action="store_true")
    bench.add_argument("--steps", type=int, default=100_000)
    report = spec_command("report", "one self-contained HTML page: summary, fTr, ranks, "
                          "fallbacks, simulation plots")
    report.add_argument("-o", "--output", required=True, metavar="report.html")
    schema = sub.add_parser("schema", help="JSON Schema of the spec format")
    schema.add_argument("--debug", action="store_true", default=argparse.SUPPRESS)
    return parser


def _check(args) -> int:
    from fmcc.analysis.report import check_report, check_text
    from fmcc.pipeline import analyse
    from fmcc.analysis.singular import singular_set
    analysed = analyse(args.spec, args.set, depth=args.depth)
    report = check_report(analysed)
    report["singular_set"] = [{"coordinates": list(b.coordinates), "motors": list(b.motors),
                               "determinant": b.determinant, "factors": list(b.factors)}
                              for b in singular_set(analysed.ir)]
    print(json.dumps(report, indent=2) if args.json else check_text(report))
    fine = (all(e["rank_ok"] for e in report["fallbacks"])
            and all(r["workspace"]["ok"] for r in report["roles"]))
    return 0 if fine else 1


def _compile(args) -> int:
    from fmcc.codegen.fingerprint import fingerprint, up_to_date
    from fmcc.codegen.write import OutputError, write_directory
    from fmcc.pipeline import analyse, generate_files
    from fmcc.spec.load import load
    if not args.force and up_to_date(args.output, fingerprint(load(args.spec, args.set).spec)):
        print(f"{args.output} is up to date (fmcc.hash matches; --force rebuilds)")
        return 0
    files = generate_files(analyse(args.spec, args.set))
    try:
        write_directory(files, args.output)
    except OutputError as exc:
        print(f"fmcc compile: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {len(files)} files to {args.output}")
    return 0


def _simulate(args) -> int:
    from fmcc.pipeline import analyse
    from fmcc.reference.measure import measure, plot
    from fmcc.reference.simulate import simulate
    if args.plant != "fmcc":
        print(f"{args.spec}: --plant {args.plant} needs a virtual-arm spec (scheme: virtual_arms)",
              file=sys.stderr)
        return 2
    analysed = analyse(args.spec, args.set)
    if analysed.ir.simulation is None:
        raise SpecError(("simulation",), "the spec has no simulation section",
                        location=analysed.loaded.document.locate(()))
    trajectory = simulate(analysed.derived)
    figures = measure(analysed.derived, trajectory)
    if args.csv:
        import numpy as np
        names, table = trajectory.columns(analysed.ir)
        np.savetxt(args.csv, table, delimiter=",", header=",".join(names), comments="", fmt="%.10g")
    if args.plot:
        plot(analysed.derived, trajectory, args.plot)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for limit in figures["limits"]:
            print(f"limit {limit['name']}: engaged {limit['engaged']}, displaced "
                  f"{limit['displaced'] or '-'}, worst excursion {limit['max_excursion']:.3g}")
        for check in figures["checks"]:
            print(f"{check['kind']} of {check['function']}: worst error {check['worst_error']:.4g} "
                  f"(tolerance {check['tolerance']:g})")
        number = lambda v, fmt: "-" if v is None else format(v, fmt)
        for step in figures["steps"]:
            print(f"step {step['name']} [{step['start']:g}, {step['stop']:g}] s: interference ratio "
                  f"{number(step['interference_ratio'], '.4f')}, grasp force error "
                  f"{number(step['grasp_force_error'], '.4g')} N (mean)")
        for switch in figures["switches"]:
            print(f"switch to {switch['to']} at {switch['t']:g} s: largest current jump "
                  f"{switch['current_jump']:.4g} A (elsewhere at most "
                  f"{figures['largest_other_current_jump']:.4g} A)")
    return 0 if all(c["passed"] for c in figures["checks"]) else 1


def _bench(args) -> int:
    from fmcc.verify.bench import bench
    figures = bench(args.spec, args.set, args.steps)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        for key, value in figures.items():
            print(f"{key}: {value}")
    return 0


def _report(args) -> int:
    from fmcc.pipeline import analyse
    from pathlib import Path
    from fmcc.report import write_report
    if not Path(args.output).resolve().parent.is_dir():
        # before the minutes of analysis and simulation
        print(f"fmcc report: error: cannot write {args.output}: no such directory", file=sys.stderr)
        return 2
    analysed = analyse(args.spec, args.set)
    try:
        write_report(analysed, args.output)
    except OSError as exc:
        print(f"fmcc report: error: cannot write {args.output}: {exc.strerror}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}")
    return 0


def _schema(args) -> int:
    from fmcc.spec.schema import json_schema
    print(json.dumps(json_schema(), indent=2))
    return 0


def _by_scheme(command):
    """Send a virtual-arm spec (top-level ``scheme`` key) to fmcc.varm.commands;
    the function scheme's command runs unchanged otherwise."""
    def run(args) -> int:
        from fmcc.varm import commands
        if commands.is_varm(args.spec, args.set):
            return commands.COMMANDS[args.command](args)
        return command(args)
    return run


COMMANDS = {"check": _by_scheme(_check), "compile": _by_scheme(_compile),
            "simulate": _by_scheme(_simulate), "bench": _by_scheme(_bench), "report": _report,
            "schema": _schema}


def _one_line(message: str) -> str:
    """One error, one line: a spec's own line breaks and control characters
    (in a key or a name it quotes) are printed escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        return COMMANDS[args.command](args)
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
