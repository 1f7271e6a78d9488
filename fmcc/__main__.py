"""The ``fmcc`` command ([project.scripts] in pyproject.toml) and ``python -m
fmcc``: :func:`fmcc.cli.main`, with Ctrl-C at any moment one line and exit
130. fmcc.cli catches it inside its ``main``; this catches it while fmcc.cli
and what it imports load (NumPy, SciPy, CasADi: the first second of every
command), which no handler in fmcc.cli can."""

import sys


def main() -> int:
    import fmcc
    debug = "--debug" in sys.argv[1:]
    try:
        from fmcc.cli import main as run
        code = run()
        _quiet_exit(debug)
    except KeyboardInterrupt:
        if debug:
            raise
        code = fmcc.interrupted(sys.argv[1:])
        _quiet_exit(debug)
    return code


def _quiet_exit(debug: bool) -> None:
    """The command is over and its exit code decided: a Ctrl-C while Python
    shuts down (joining threads, atexit handlers) would print ``Exception
    ignored … KeyboardInterrupt``, and a library's warnings at exit (an
    unclosed resource) come after fmcc's last line; neither may change
    what the command said."""
    import signal
    import warnings
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if not debug:
        warnings.simplefilter("ignore")


if __name__ == "__main__":
    sys.exit(main())
