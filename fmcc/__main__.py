"""The ``fmcc`` command ([project.scripts] in pyproject.toml) and ``python -m
fmcc``: :func:`fmcc.cli.main`, with Ctrl-C at any moment one line and exit
130. fmcc.cli catches it inside its ``main``; this catches it while fmcc.cli
and what it imports load (NumPy, SciPy, CasADi: the first second of every
command), which no handler in fmcc.cli can.

A Ctrl-C is remembered when it is pressed, not only when its
KeyboardInterrupt reaches a handler, because on the way it can be lost:

- in the import system's module-lock weakref callback, which cannot raise:
  CPython prints ``Exception ignored … KeyboardInterrupt`` and goes on;
- in a pybind11 module's initialisation (mujoco._specs, SciPy's), which
  turns it into ``ImportError: initialization failed``, a traceback, or,
  under a library's ``try: import … except ImportError:``, nothing at all
  (the command then ran to its end).

After a press, every later import raises KeyboardInterrupt again (the
finder below), so a lost one comes back at the next import; any exception
after a press is the interrupt's; and a command that returns after one
still ends with the one line and 130."""

# _signal, the C module, is loaded with the interpreter: the handler goes in
# before this module imports anything (signal.py and threading take a few
# milliseconds each, and a press there would be CPython's traceback)
import _signal
import sys

from fmcc import PRESSED as _PRESSED   # the package, already loaded: no import runs
#: True once main's handlers are in place: a press before (while this module
#: loads) is only remembered, and main ends the command at its first line
_ARMED: list[bool] = []


def _on_sigint(signum, frame) -> None:
    _PRESSED.append(True)
    if _ARMED:
        raise KeyboardInterrupt


# only where Ctrl-C is Python's own: a command its parent started with
# SIGINT ignored (``fmcc … &`` from a script, a runner) keeps ignoring it
if _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler:
    _signal.signal(_signal.SIGINT, _on_sigint)


class _InterruptAtImport:
    """A meta-path finder that finds nothing, and raises KeyboardInterrupt
    once Ctrl-C was pressed: an interrupt a library lost comes back at the
    next import."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        # the main thread's: a worker thread importing after the press would
        # die with a traceback of its own (the main thread ends the command);
        # no threading imported, no other thread (and no import here: it
        # would come back to this finder)
        threading = sys.modules.get("threading")
        if _PRESSED and (threading is None or threading.current_thread() is threading.main_thread()):
            raise KeyboardInterrupt
        return None


def _keep_quiet_on_lost_interrupts(unraisable) -> None:
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        return        # remembered in _PRESSED by the handler that raised it
    sys.__unraisablehook__(unraisable)


sys.meta_path.insert(0, _InterruptAtImport)
sys.unraisablehook = _keep_quiet_on_lost_interrupts

# OpenBLAS single-threaded, unless the user chose (read when NumPy loads, so
# here, before it does; os came with the interpreter). fmcc's matrices are at
# most a few hundred rows: OpenBLAS's threads spin against the one that
# works, grasp18's check took 10.3 s with them and 7.9 s without (user time
# 15.5 s → 7.7 s), and a threaded sum's rounding would depend on the
# machine's core count (benchmarks/scale.py does the same)
import os
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> int:
    import fmcc
    debug = "--debug" in sys.argv[1:]
    try:
        _ARMED.append(True)
        if _PRESSED:
            raise KeyboardInterrupt   # pressed while this module loaded
        from fmcc.cli import main as run
        code = run()
        _quiet_exit(debug)
        if _PRESSED and code != fmcc.INTERRUPTED:
            raise KeyboardInterrupt   # pressed, and lost on the way
    except BaseException as exc:
        if debug or not (isinstance(exc, KeyboardInterrupt) or _PRESSED):
            _stop_raising_at_import()     # the traceback's own imports
            raise
        _quiet_exit(debug)
        code = fmcc.interrupted(sys.argv[1:])
    return code


def _stop_raising_at_import() -> None:
    if _InterruptAtImport in sys.meta_path:
        sys.meta_path.remove(_InterruptAtImport)


def _quiet_exit(debug: bool) -> None:
    """The command is over and its exit code decided: a Ctrl-C while Python
    shuts down (joining threads, atexit handlers) would print ``Exception
    ignored … KeyboardInterrupt``, and a library's warnings at exit (an
    unclosed resource) come after fmcc's last line; neither may change
    what the command said. Nor may an import at exit raise the interrupt
    again."""
    _signal.signal(_signal.SIGINT, _signal.SIG_IGN)
    _stop_raising_at_import()
    import warnings     # after the finder went: an import may not raise the interrupt again
    if not debug:
        warnings.simplefilter("ignore")


if __name__ == "__main__":
    sys.exit(main())
