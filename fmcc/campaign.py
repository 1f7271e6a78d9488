"""``fmcc verify``'s engine (docs/verify.md): a campaign of closed-loop
samples of a built harness on Dask, and its statistics; its results file is
:mod:`fmcc.campaign_file`'s.

* **Dask.** Without a scheduler address, a ``LocalCluster`` of one
  single-threaded worker process per core; with one (``tcp://`` only), that
  cluster. The harness's bytes (:class:`Program`: with MuJoCo as the plant,
  its libraries, model and plan) are scattered to the workers once; each task
  runs a batch of samples (:data:`BATCHES_PER_WORKER` batches per worker, so
  that the scheduler's overhead per task is shared by many samples and the
  last batches still balance the load).
* **Memory does not grow with the samples asked for.** The samples are
  drawn batch by batch as the batches are submitted, and only
  :data:`IN_FLIGHT_PER_WORKER` batches per worker are in flight: a campaign
  of 10^9 samples starts at once, as one of 10 does. (The results that
  finish are kept, for the statistics.)
* **Nothing finished is lost.** Each batch's results are appended to the
  results file (JSON lines, a header first) as it arrives. On Ctrl-C the
  campaign stops, cancels what is pending and keeps the file; ``--resume``
  reads it and runs only the samples it lacks.
* **Statistics.** The pass rate of every check with its 95 % Wilson interval
  (scipy's ``binomtest``); percentiles of every figure; the worst samples.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import re
import signal
import stat
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterator

from fmcc.campaign_file import FORMAT, MAX_SAMPLES, ResultsFile  # noqa: F401  (the campaign's file)
from fmcc.errors import Refused

#: batches per worker (module docstring)
BATCHES_PER_WORKER = 32
#: a default batch's samples at most, so that a batch's memory does not grow
#: with the campaign (--batch may ask for up to MAX_BATCH)
DEFAULT_BATCH_MAX = 64
#: batches submitted ahead per worker: enough that none waits for the next
IN_FLIGHT_PER_WORKER = 2
#: the most samples --batch may put in one task
MAX_BATCH = 10_000
#: a LocalCluster's workers at most, per core: more only share the cores
#: (and 10^5 processes never finish starting)
WORKERS_PER_CORE = 4
#: the largest seed: a signed 64-bit integer, which every JSON reader and C
#: holds (NumPy's Philox would take a key below 2^128)
MAX_SEED = 2 ** 63 - 1
#: seconds to wait for a scheduler that does not answer
CONNECT_TIMEOUT = 10.0
#: --connect-timeout's largest value (s): an hour
MAX_CONNECT_TIMEOUT = 3600.0
#: a sample's harness run may take this long (s) before it counts as failed
SAMPLE_TIMEOUT = 600.0
#: seconds between looks for Ctrl-C while a campaign waits for its results
STOP_POLL = 0.25
#: the scheduler addresses a campaign takes: TCP. tls:// needs certificates
#: fmcc does not take; ucx:// needs ucx-py; inproc:// is this process's only
_ADDRESS = re.compile(r"(?:tcp://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]{0,252}):([0-9]{1,5})")


def max_workers() -> int:
    """The most workers a LocalCluster may have here."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


@dataclass(frozen=True)
class Job:
    """One sample: its index and the harness's ``--sample`` arguments."""
    index: int
    arguments: tuple[str, ...]


@dataclass(frozen=True)
class Program:
    """What runs a sample on a worker: ``files`` (name → bytes) written
    once per worker process into a folder of its own, and the ``command``
    to which each sample's ``--sample - ARGUMENTS`` is appended. In the
    command, ``{dir}`` is that folder and ``{python}`` the worker's Python
    (a program that is not a lone executable: the MuJoCo plant's)."""
    files: tuple[tuple[str, bytes], ...]
    command: tuple[str, ...]
    #: the files a worker may run (written with the owner's execute bit)
    executables: tuple[str, ...] = ()

    @classmethod
    def harness(cls, harness: bytes) -> "Program":
        """The generated harness alone."""
        return cls((("harness", harness),), ("{dir}/harness",), ("harness",))

    def digest(self) -> str:
        """The SHA-256 of the files and the command: a worker's folder key."""
        hashed = hashlib.sha256()
        for name, data in self.files:
            hashed.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
        hashed.update("\0".join(self.command).encode())
        return hashed.hexdigest()


_materialised: dict[str, str] = {}


def _program_folder(program: Program, digest: str) -> str:
    """The program's files, written once per worker process to a folder of its own."""
    if digest not in _materialised:
        directory = tempfile.mkdtemp(prefix="fmcc-verify-")
        for name, data in program.files:
            path = os.path.join(directory, name)
            with open(path, "wb") as handle:
                handle.write(data)
            os.chmod(path, stat.S_IRWXU if name in program.executables else stat.S_IRUSR | stat.S_IWUSR)
        _materialised[digest] = directory
    return _materialised[digest]


def run_batch(program: Program, digest: str, jobs: list[Job], parse: Callable[[str, int], dict]) -> list[dict]:
    """A worker's task: each sample of ``jobs`` through the program, its
    stdout read by ``parse(stdout, returncode)``."""
    import sys
    folder = _program_folder(program, digest)
    command = [part.replace("{dir}", folder).replace("{python}", sys.executable) for part in program.command]
    results = []
    for job in jobs:
        start = time.perf_counter()
        try:
            done = subprocess.run([*command, "--sample", "-", *job.arguments], capture_output=True, text=True,
                                  timeout=SAMPLE_TIMEOUT)
            result = parse(done.stdout, done.returncode)
        except subprocess.TimeoutExpired:
            result = {"passed": False, "checks": {}, "figures": {}, "error": "timed out"}
        result.update(index=job.index, wall_s=time.perf_counter() - start)
        results.append(result)
    return results


def default_batch(pending: int, workers: int) -> int:
    """Samples per task: :data:`BATCHES_PER_WORKER` tasks per worker, at most
    :data:`DEFAULT_BATCH_MAX` samples each."""
    return max(1, min(DEFAULT_BATCH_MAX, -(-pending // (BATCHES_PER_WORKER * max(1, workers)))))


def batches(samples: int, done, size: int, job: Callable[[int], Job]) -> Iterator[list[Job]]:
    """The batches of the samples below ``samples`` not in ``done``, each
    drawn (``job(index)``) only when it is asked for: nothing is made for
    the samples of batches not yet submitted."""
    pending = (index for index in range(samples) if index not in done)
    while True:
        indices = list(itertools.islice(pending, size))
        if not indices:
            return
        yield [job(index) for index in indices]


def check_address(address: str) -> str:
    """A ``--scheduler`` address the campaign can connect to (a Refused otherwise)."""
    match = _ADDRESS.fullmatch(address)
    if not match or not 1 <= int(match[2]) <= 65535:
        scheme = address.split("://", 1)[0] + "://" if "://" in address else None
        why = "its port is not from 1 to 65535" if match else {
            "tls://": "tls:// needs certificates, which fmcc does not take", "ucx://": "ucx:// needs ucx-py",
            "inproc://": "inproc:// reaches only this process"}.get(scheme, "not an address of that form")
        raise Refused(f"--scheduler {address[:80]!r}: fmcc verify connects to tcp://HOST:PORT or HOST:PORT "
                      f"(a port from 1 to 65535) only; {why}")
    return address


def _probe(address: str, timeout: float) -> None:
    """Whether ``address`` answers as a Dask scheduler within ``timeout``:
    distributed's own connect, under a deadline of our own. Its handshake
    reads without a timeout, so a listener that sends a frame's length and
    then nothing would hold the campaign for ever; and one that sends
    garbage raises what distributed does not catch (MemoryError for a huge
    length, struct.error, ValueError)."""
    import asyncio
    from distributed.comm import connect as comm_connect

    async def handshake():
        comm = await asyncio.wait_for(comm_connect(address, timeout=timeout), timeout)
        await comm.close()

    try:
        asyncio.run(handshake())
    except (asyncio.TimeoutError, TimeoutError):
        raise Refused(f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
                      "(no answer, or not a Dask scheduler's)") from None
    except OSError as error:   # refused, unreachable, reset: distributed retried until the timeout
        raise Refused(f"cannot reach the Dask scheduler at {address} within {timeout:g} s "
                      f"({type(error).__name__}: {_first_line(error)})") from error
    except Exception as error:   # whatever the listener sent, it is not a scheduler fmcc can use
        raise Refused(f"{address} does not answer as a Dask scheduler "
                      f"({type(error).__name__}: {_first_line(error)})") from error


def _first_line(error: BaseException) -> str:
    return str(error).splitlines()[0][:120] if str(error) else "no answer"


def connect(scheduler: str | None, workers: int | None, timeout: float = CONNECT_TIMEOUT):
    """A Dask client and its LocalCluster (None for ``scheduler``'s): of a
    new LocalCluster, or of the cluster at ``scheduler`` (a Refused, exit 2,
    if it does not answer within ``timeout`` s)."""
    import logging
    from distributed import Client, LocalCluster
    logging.getLogger("distributed").setLevel(logging.ERROR)
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, dashboard_address=None, silence_logs=logging.ERROR)
        return Client(cluster), cluster
    check_address(scheduler)
    _probe(scheduler, timeout)
    try:
        client = Client(scheduler, timeout=timeout)
    except Exception as error:   # it answered the probe a moment ago: whatever it is now, one line
        raise Refused(f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s "
                      f"({type(error).__name__}: {_first_line(error)})") from error
    # A scheduler without workers would queue the campaign for ever; and the
    # batches are cut for the workers there when it starts.
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        logging.getLogger("distributed").setLevel(logging.CRITICAL)   # the refusal is the one line
        client.close()
        raise Refused(f"the Dask scheduler at {scheduler} has no worker after {timeout:g} s "
                      f"(start one: dask worker {scheduler})") from None
    return client, None


def _worker_count(client) -> int:
    try:
        info = client.scheduler_info(n_workers=-1)   # every worker, not the first few
    except TypeError:   # a distributed without the argument
        info = client.scheduler_info()
    return len(info["workers"])


def run(samples: int, job: Callable[[int], Job], program: Program, parse, results: ResultsFile, connection,
        batch: int | None, progress) -> dict:
    """Run the samples below ``samples`` that ``results`` lacks on Dask
    (``connection``, of :func:`connect`, closed at the end), sample ``i``
    being ``job(i)``; returns how it went (wall time, workers, whether it
    was interrupted)."""
    from distributed import wait
    client, cluster = connection
    interrupted, count, finished = False, 0, 0
    results.start()
    start = time.perf_counter()
    try:
        count = _worker_count(client)
        digest = program.digest()
        shipped = client.scatter(program, broadcast=True)
        already = len(results.done)   # every index read is below samples (campaign_file.read)
        groups = batches(samples, results.done, batch or default_batch(samples - already, count), job)
        progress.update(already)
        # Ctrl-C sets a flag, checked between results: raised as KeyboardInterrupt
        # it could land inside distributed's own code and be lost there (seen: a
        # campaign that ran on to its end)
        stop = threading.Event()
        main = threading.current_thread() is threading.main_thread()   # only it may take signals
        previous = signal.signal(signal.SIGINT, lambda *_: stop.set()) if main else None
        waiting: set = set()
        try:
            while not stop.is_set():
                # a few batches ahead per worker, the workers that joined since counted
                while len(waiting) < IN_FLIGHT_PER_WORKER * max(1, count):
                    group = next(groups, None)
                    if group is None:
                        break
                    waiting.add(client.submit(run_batch, shipped, digest, group, parse, pure=False))
                if not waiting:
                    break
                try:
                    finished_now, waiting = wait(waiting, timeout=STOP_POLL, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                for future in finished_now:
                    done = future.result()
                    results.append(done)
                    finished += len(done)
                    progress.update(len(done))
                if finished_now:
                    count = _worker_count(client)
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
        if stop.is_set():
            interrupted = True
            for future in waiting:
                future.cancel()
    finally:
        wall = time.perf_counter() - start
        client.close()
        if cluster is not None:
            cluster.close()
        progress.close()
    return {"wall_s": wall, "workers": count, "ran": finished, "interrupted": interrupted}


def wilson(passed: int, total: int) -> list[float]:
    """The 95 % Wilson score interval of a pass rate."""
    from scipy.stats import binomtest
    if total == 0:
        return [0.0, 1.0]
    interval = binomtest(passed, total).proportion_ci(confidence_level=0.95, method="wilson")
    return [float(interval.low), float(interval.high)]


def statistics(results: list[dict], seed: int, worst: int = 5) -> dict:
    """Pass rates with intervals, the figures' distributions, the worst samples."""
    import numpy as np
    total = len(results)
    passed = sum(r["passed"] for r in results)
    checks: dict[str, list[bool]] = {}
    figures: dict[str, list[tuple[float, int]]] = {}
    for r in results:
        for name, ok in r["checks"].items():
            checks.setdefault(name, []).append(ok)
        for name, value in r["figures"].items():
            # a non-finite figure is null once written (fmcc.jsonout): this
            # run's and a resumed run's samples are counted alike
            if value is not None and np.isfinite(value):
                figures.setdefault(name, []).append((value, r["index"]))
    table = [{"check": name, "samples": len(oks), "passed": sum(oks), "rate": sum(oks) / len(oks),
              "ci95": wilson(sum(oks), len(oks))} for name, oks in sorted(checks.items())]
    spread = {}
    for name, pairs in sorted(figures.items()):
        values = np.array([v for v, _ in pairs])
        spread[name] = {"min": float(values.min()), "p5": float(np.percentile(values, 5)),
                        "median": float(np.median(values)), "p95": float(np.percentile(values, 95)),
                        "max": float(values.max()), "mean": float(values.mean()),
                        "worst": f"{seed}:{max(pairs)[1]}"}
    def badness(r):
        """More checks failed first, then the larger worst error of a failed one."""
        failed = [n for n, ok in r["checks"].items() if not ok]
        errors = [r["figures"].get(f"worst error: {n}") or 0.0 for n in failed]
        return (-len(failed), -max(errors, default=0.0), r["index"])
    failing = sorted((r for r in results if not r["passed"]), key=badness)
    return {"samples": total, "passed": passed, "rate": passed / total if total else 0.0,
            "ci95": wilson(passed, total), "checks": table, "figures": spread,
            "worst_samples": [{"sample": f"{seed}:{r['index']}",
                               "failed": [n for n, ok in r["checks"].items() if not ok]} for r in failing[:worst]]}


def summary_text(summary: dict) -> str:
    """What ``fmcc verify`` prints without --json."""
    low, high = summary["ci95"]
    lines = [f"{summary['spec']}: {summary['samples']} of {summary['requested']} samples (seed {summary['seed']}), "
             f"{summary['ran']} run now in {summary['wall_s']:.1f} s on {summary['workers']} workers "
             f"({summary['scheduler']})"
             + (f", {summary['samples_per_s']:.2f} samples/s" if summary["samples_per_s"] else ""),
             f"all checks passed in {summary['passed']} of {summary['samples']}: {100 * summary['rate']:.1f} % "
             f"(95 % Wilson interval {100 * low:.1f}–{100 * high:.1f} %)"]
    if summary["interrupted"]:
        lines.append(f"interrupted: the results so far are in {summary['results']}; --resume continues")
    for check in summary["checks"]:
        if check["passed"] < check["samples"]:
            lo, hi = check["ci95"]
            lines.append(f"  {check['check']}: {check['passed']}/{check['samples']} "
                         f"({100 * check['rate']:.1f} %, {100 * lo:.1f}–{100 * hi:.1f} %)")
    passing = sum(c["passed"] == c["samples"] for c in summary["checks"])
    lines.append(f"  the other {passing} checks passed in every sample")
    for name, spread in summary["figures"].items():
        lines.append(f"{name}: median {spread['median']:.4g}, 5–95 % {spread['p5']:.4g}–{spread['p95']:.4g}, "
                     f"max {spread['max']:.4g} (sample {spread['worst']})")
    for worst in summary["worst_samples"]:
        lines.append(f"worst: sample {worst['sample']} fails {', '.join(worst['failed'])} "
                     f"(fmcc verify SPEC --replay {worst['sample']})")
    lines.append(f"results: {summary['results']}")
    return "\n".join(lines)
