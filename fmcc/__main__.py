"""The ``fmcc`` command ([project.scripts] in pyproject.toml) and ``python -m
fmcc``: :func:`fmcc.cli.main`, with Ctrl-C at any moment one line and exit
130. fmcc.cli catches it inside its ``main``; this catches it while fmcc.cli
and what it imports load (NumPy, SciPy, CasADi: the first second of every
command), which no handler in fmcc.cli can."""

import sys

#: a Ctrl-C that CPython could not raise: it landed in a callback that
#: cannot raise (the import system's module-lock weakref callback, while a
#: module loads), and CPython would print ``Exception ignored … KeyboardInterrupt``
#: and go on as if no key were pressed
_SWALLOWED: list[bool] = []


def _keep_swallowed_interrupts(unraisable) -> None:
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _SWALLOWED.append(True)
        return
    sys.__unraisablehook__(unraisable)


sys.unraisablehook = _keep_swallowed_interrupts


def main() -> int:
    import fmcc
    debug = "--debug" in sys.argv[1:]
    try:
        from fmcc.cli import main as run
        if _SWALLOWED:
            raise KeyboardInterrupt   # pressed while fmcc.cli loaded
        code = run()
        _quiet_exit(debug)
        if _SWALLOWED:
            raise KeyboardInterrupt   # pressed while the command imported a library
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
