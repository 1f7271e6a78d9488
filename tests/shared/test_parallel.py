"""fmcc.parallel: work in a forked child gives the caller's value, or the
caller computes it; the child says nothing, ignores Ctrl-C, and does not
outlive the caller.

Each case runs in a fresh single-threaded Python (pytest-xdist's workers
have threads, where forking is not allowed and the work is serial).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork is used on Linux only")


def _run(body: str, env: dict | None = None, **kwargs) -> subprocess.CompletedProcess:
    script = "import json, os, sys\nfrom fmcc.parallel import Pending, forking_allowed\n" + textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, **(env or {})}, timeout=60, **kwargs)


def test_the_value_is_computed_in_a_child_and_given_to_the_caller():
    done = _run("""
        pending = Pending(lambda: (os.getpid(), [1.5, "x", {"k": (2, 3)}]))
        pid, value = pending.result()
        assert pending.result()[1] is value          # once
        print(json.dumps({"allowed": forking_allowed(), "elsewhere": pid != os.getpid(), "value": value}))
    """)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == {"allowed": True, "elsewhere": True, "value": [1.5, "x", {"k": [2, 3]}]}
    assert done.stderr == ""


@pytest.mark.parametrize("work, why", [
    ("lambda: 1 / 0", "an error in the work"),
    ("lambda: (lambda: None)", "a value pickle cannot hold"),
])
def test_where_the_child_fails_the_caller_computes_and_raises_as_ever(work, why):
    done = _run(f"""
        calls = []
        def compute():
            calls.append(os.getpid())
            return ({work})()
        pending = Pending(compute)
        try:
            value = pending.result()
        except ZeroDivisionError:
            value = "raised"
        print(json.dumps({{"callers": calls.count(os.getpid()), "value": repr(value)[:9]}}))
    """)
    assert done.returncode == 0, done.stderr
    # the caller ran it once itself; the child's output (a traceback) went nowhere
    found = json.loads(done.stdout)
    assert found["callers"] == 1, why
    assert found["value"] == ("'raised'" if why == "an error in the work" else "<function")
    assert "Traceback" not in done.stderr


def test_a_killed_child_is_redone_by_the_caller():
    done = _run("""
        parent = os.getpid()
        pending = Pending(lambda: os.kill(os.getpid(), 9) if os.getpid() != parent else "mine")
        print(pending.result())
    """)
    assert (done.returncode, done.stdout.strip()) == (0, "mine"), done.stderr


def test_fmcc_jobs_1_and_other_threads_keep_the_work_serial():
    body = """
        pending = Pending(lambda: os.getpid())
        print(forking_allowed(), pending.result() == os.getpid())
    """
    assert _run(body, {"FMCC_JOBS": "1"}).stdout.split() == ["False", "True"]
    threaded = _run("import threading, time\n"
                    "threading.Thread(target=time.sleep, args=(2,), daemon=True).start()\n"
                    + textwrap.dedent(body))
    assert threaded.stdout.split() == ["False", "True"], threaded.stderr
    # a thread threading does not list (execnet's, in pytest-xdist's workers)
    unlisted = _run("import _thread, threading, time\n"
                    "_thread.start_new_thread(time.sleep, (2,))\n"
                    "assert threading.active_count() == 1\n"
                    + textwrap.dedent(body))
    assert unlisted.stdout.split() == ["False", "True"], unlisted.stderr
    # OpenBLAS's own threads, where the user asks for more than one
    blas = _run("import numpy\n" + textwrap.dedent(body), {"OPENBLAS_NUM_THREADS": "2"})
    assert blas.stdout.split() == ["False", "True"], blas.stderr


def test_the_suites_workers_do_not_fork():
    """pytest-xdist's worker (this test, where it runs under -n): its
    analyses are serial, and no child is left behind by a value the
    suite's cached analyses never ask for."""
    from fmcc.parallel import forking_allowed
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        pytest.skip("not in a pytest-xdist worker")
    assert not forking_allowed()


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def _child_pid(tmp_path: Path, process) -> int:
    marker = tmp_path / "child"
    deadline = time.monotonic() + 30
    while not marker.exists() or not marker.read_text().strip():
        assert process.poll() is None and time.monotonic() < deadline, process.communicate()
        time.sleep(0.05)
    return int(marker.read_text())


SLOW_CHILD = """
    import signal, time
    def work():
        with open(sys.argv[1], "w") as marker:
            marker.write(str(os.getpid()))
        time.sleep(60)
    pending = Pending(work)
    print("waiting", flush=True)
    pending.result()
"""


def test_ctrl_c_while_the_caller_waits_kills_the_child(tmp_path):
    script = "import json, os, sys\nfrom fmcc.parallel import Pending\n" + textwrap.dedent(SLOW_CHILD)
    process = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "child")], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    child = _child_pid(tmp_path, process)
    os.kill(child, signal.SIGINT)          # the child ignores Ctrl-C ...
    time.sleep(0.3)
    assert _alive(child)
    process.send_signal(signal.SIGINT)     # ... the caller's ends it
    _, err = process.communicate(timeout=30)
    # Python's own end of an uncaught KeyboardInterrupt: killed by SIGINT
    assert process.returncode == -signal.SIGINT and err.rstrip().endswith("KeyboardInterrupt")
    assert not _alive(child)


def test_the_child_dies_with_its_caller(tmp_path):
    script = "import json, os, sys\nfrom fmcc.parallel import Pending\n" + textwrap.dedent(SLOW_CHILD)
    process = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "child")], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    child = _child_pid(tmp_path, process)
    process.kill()
    process.communicate(timeout=30)
    deadline = time.monotonic() + 10
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child)


def test_a_value_never_asked_for_leaves_no_child(tmp_path):
    done = _run("""
        import gc, time
        def work():
            time.sleep(60)
        pending = Pending(work)
        pid = pending._child[0]
        del pending
        gc.collect()
        try:
            os.waitpid(pid, os.WNOHANG)
            print("still a child")
        except ChildProcessError:
            print("reaped")
    """)
    assert done.stdout.strip() == "reaped", done.stderr


@pytest.mark.slow   # two cold checks of a URDF pair
def test_the_command_forks_and_says_what_it_says_serially(tmp_path):
    """``fmcc check`` as a user runs it may fork (no thread of its own
    beside the main one once the analysis is loaded), and its report is the
    same with FMCC_JOBS=1: ur5_pair_carry, whose table is made in two parts
    by role and whose singular set is computed beside them."""
    loaded = _run("""
        import fmcc.cli, fmcc.schemes.function_modes.pipeline, fmcc.schemes.function_modes.report.check
        from fmcc.schemes import load
        load("specs/ur5_pair_carry.yaml", [])
        print(forking_allowed())
    """)
    assert loaded.stdout.strip() == "True", loaded.stderr
    reports = []
    for jobs in ("1", ""):
        cache = tmp_path / f"cache{jobs}"
        cache.mkdir(mode=0o700)
        done = subprocess.run([sys.executable, "-m", "fmcc", "check", "specs/ur5_pair_carry.yaml", "--json"],
                              capture_output=True, text=True, cwd=ROOT, timeout=300,
                              env={**os.environ, "FMCC_JOBS": jobs, "FMCC_CACHE_DIR": str(cache)})
        assert done.returncode in (0, 1), done.stderr
        reports.append((done.returncode, done.stdout, done.stderr))
    assert reports[0] == reports[1]
    assert json.loads(reports[0][1])["singular_set"]


def test_a_large_value_never_asked_for_does_not_keep_its_child_waiting():
    """The child writes its value to a file, not a pipe, so it ends with a
    value larger than a pipe holds while the caller never reads it."""
    done = _run("""
        import time
        pending = Pending(lambda: bytes(8 << 20))
        pid = pending._child[0]
        for _ in range(200):
            with open(f"/proc/{pid}/stat") as stat:
                state = stat.read().split(") ")[1][0]
            if state == "Z":
                break
            time.sleep(0.05)
        print(state, len(pending.result()))
    """)
    assert done.stdout.split() == ["Z", str(8 << 20)], done.stderr


def test_no_temporary_file_keeps_the_work_the_callers():
    done = _run("""
        import tempfile
        def refused():
            raise OSError(28, "No space left on device")
        tempfile.TemporaryFile = refused
        pending = Pending(lambda: os.getpid())
        print(pending._child is None, pending.result() == os.getpid())
    """)
    assert done.stdout.split() == ["True", "True"], done.stderr
