"""Work done beside the caller, in a forked child process (issue 30).

A check spends most of its time in analyses that do not need each other:
grasp18's fallback table (2 s) against its stability and robustness (3 s),
its singular set (1 s) against both. :class:`Pending` starts one in a child
made by ``fork``, which has everything the caller computed so far, while the
caller goes on with the others; :meth:`Pending.result` then reads the
child's value from an unnamed temporary file it wrote (pickled: the process
is fmcc's own).

The value is the same either way. Where forking is not safe, or the child
fails in any way (an error in the work, a value pickle cannot hold, a killed
process), the caller computes it itself: the same function on the same
inputs, so the same bits (BLAS is single-threaded, fmcc/__main__.py), and
an error in it is raised by the caller, located as ever. Forking is not
safe beside other threads (a lock one held at the fork is never released in
the child: pytest-xdist's workers, Dask's; counted by the kernel, since
execnet's and OpenBLAS's are not in ``threading``'s list), off Linux (macOS forbids fork in
a process that loaded its frameworks), or with ``FMCC_JOBS=1``; then the
work is done serially, in :meth:`Pending.result`.

The child says nothing: its stdout and stderr go to /dev/null, it ignores
Ctrl-C (the caller prints the one line and exits 130), it dies with the
caller (``PR_SET_PDEATHSIG``) and, where the caller stops waiting for it,
is killed. It writes no file but its value's, which has no name.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
from typing import Callable, Generic, TypeVar

T = TypeVar("T")

#: what the caller reads from a child that did not finish its work
_FAILED = object()
#: prctl's option: the signal a process gets when its parent ends (linux/prctl.h)
PR_SET_PDEATHSIG = 1


def forking_allowed() -> bool:
    """Whether :class:`Pending` may start a child here (module docstring)."""
    return (sys.platform.startswith("linux") and hasattr(os, "fork")
            and os.environ.get("FMCC_JOBS") != "1" and _threads() == 1)


def _threads() -> int:
    """The process's threads, as the kernel counts them: Python's, those
    started through ``_thread`` that ``threading`` does not list (pytest-xdist's
    execnet), and C libraries' (OpenBLAS's, where more than one is asked
    for); 0 where that cannot be read."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return 0


class Pending(Generic[T]):
    """``compute()``, started in a child process now where that is allowed,
    its value given by :meth:`result` (computed there, serially, otherwise)."""

    def __init__(self, compute: Callable[[], T]):
        self._compute: Callable[[], T] | None = compute
        self._value: T | None = None
        self._done = False
        self._child = None      # (pid, the file it writes its value to)
        if forking_allowed():
            self._child = _start(compute)

    def __del__(self):
        # a value never asked for: its child is not left to run on, nor as a zombie
        child = getattr(self, "_child", None)
        if child is not None:
            self._child = None
            _kill(child[0])
            child[1].close()

    def result(self) -> T:
        """The value of ``compute()``, once (later calls give the same object)."""
        if not self._done:
            value = _FAILED
            if self._child is not None:
                child, self._child = self._child, None
                value = _collect(*child)
            if value is _FAILED:
                value = self._compute()
            self._value, self._done, self._compute = value, True, None
        return self._value


def _start(compute):
    """(the child's pid, the file its value is written to), or None where
    the fork or the file failed (too many processes, no temporary
    directory: the work is then the caller's)."""
    import ctypes
    import tempfile
    # prctl found here, so that the child imports and loads nothing
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    # a file, not a pipe: a child whose value is never asked for ends, where
    # one writing into a full pipe would wait on it for the caller's life
    try:
        spool = tempfile.TemporaryFile()
    except OSError:
        return None     # no temporary directory to write to: the caller's work
    # SIGINT blocked across the fork: a press in the child before it ignores
    # Ctrl-C would raise there, in a copy of the caller's stack, which
    # would print the caller's "interrupted" line a second time
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        parent = os.getpid()
        try:
            pid = os.fork()
        except OSError:
            spool.close()
            return None
        if pid == 0:
            _child(compute, spool.fileno(), blocked, parent, prctl)    # never returns
        return pid, spool
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def _child(compute, spool: int, mask, parent: int, prctl) -> None:
    code = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)    # killed when the caller ends
        if os.getppid() != parent:
            return      # the caller ended before the request reached the kernel (or before it)
        quiet = os.open(os.devnull, os.O_WRONLY)
        os.dup2(quiet, 1)
        os.dup2(quiet, 2)
        data = memoryview(pickle.dumps(compute(), protocol=pickle.HIGHEST_PROTOCOL))
        while data:
            data = data[os.write(spool, data):]
        code = 0
    except BaseException:   # noqa: BLE001 — any failure is the caller's to redo
        pass
    finally:
        os._exit(code)    # no atexit handler, no flush of the caller's buffers


def _collect(pid: int, spool):
    """The child's value, or _FAILED; the child reaped either way (killed
    first where the caller stops waiting: Ctrl-C), and its file closed."""
    reaped = False
    try:
        _, status = os.waitpid(pid, 0)
        reaped = True
        if os.waitstatus_to_exitcode(status) != 0:
            return _FAILED
        spool.seek(0)
        return pickle.load(spool)
    except Exception:   # noqa: BLE001 — a file or a value that failed: the caller redoes the work
        return _FAILED
    finally:
        if not reaped:
            _kill(pid)
        spool.close()


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    except (OSError, ChildProcessError):
        pass
