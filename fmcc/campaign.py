"""``fmcc verify``'s engine (docs/verify.md): a campaign of closed-loop
samples of a built harness on Dask, its results file, and its statistics.

* **Dask.** Without a scheduler address, a ``LocalCluster`` of one
  single-threaded worker process per core; with one, that cluster. The
  harness's bytes are scattered to the workers once; each task runs a batch
  of samples (:data:`BATCHES_PER_WORKER` batches per worker, so that the
  scheduler's overhead per task is shared by many samples and the last
  batches still balance the load).
* **Nothing finished is lost.** Each batch's results are appended to the
  results file (JSON lines, a header first) as it arrives. On Ctrl-C the
  campaign stops, cancels what is pending and keeps the file; ``--resume``
  reads it and runs only the samples it lacks.
* **Statistics.** The pass rate of every check with its 95 % Wilson interval
  (scipy's ``binomtest``); percentiles of every figure; the worst samples.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import stat
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from fmcc import jsonout
from fmcc.errors import Refused
from fmcc.outputs import write_text

#: batches per worker (module docstring)
BATCHES_PER_WORKER = 32
#: seconds to wait for a scheduler that does not answer
CONNECT_TIMEOUT = 10.0
#: a sample's harness run may take this long (s) before it counts as failed
SAMPLE_TIMEOUT = 600.0
#: seconds between looks for Ctrl-C while a campaign waits for its results
STOP_POLL = 0.25
#: the results file's format
FORMAT = 1


@dataclass(frozen=True)
class Job:
    """One sample: its index and the harness's ``--sample`` arguments."""
    index: int
    arguments: tuple[str, ...]


_materialised: dict[str, str] = {}


def _harness_path(harness: bytes, digest: str) -> str:
    """The harness, written once per worker process to a file of its own."""
    if digest not in _materialised:
        directory = tempfile.mkdtemp(prefix="fmcc-verify-")
        path = os.path.join(directory, "harness")
        with open(path, "wb") as handle:
            handle.write(harness)
        os.chmod(path, stat.S_IRWXU)
        _materialised[digest] = path
    return _materialised[digest]


def run_batch(harness: bytes, digest: str, jobs: list[Job], parse: Callable[[str, int], dict]) -> list[dict]:
    """A worker's task: each sample of ``jobs`` through the harness, its
    stdout read by ``parse(stdout, returncode)``."""
    path = _harness_path(harness, digest)
    results = []
    for job in jobs:
        start = time.perf_counter()
        try:
            done = subprocess.run([path, "--sample", "-", *job.arguments], capture_output=True, text=True,
                                  timeout=SAMPLE_TIMEOUT)
            result = parse(done.stdout, done.returncode)
        except subprocess.TimeoutExpired:
            result = {"passed": False, "checks": {}, "figures": {}, "error": "timed out"}
        result.update(index=job.index, wall_s=time.perf_counter() - start)
        results.append(result)
    return results


def batches(jobs: list[Job], workers: int, size: int | None = None) -> list[list[Job]]:
    size = size or max(1, -(-len(jobs) // (BATCHES_PER_WORKER * max(1, workers))))
    return [jobs[k:k + size] for k in range(0, len(jobs), size)]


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
    try:
        client = Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as error:
        raise Refused(f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s "
                      f"({type(error).__name__}: {str(error).splitlines()[0] if str(error) else 'no answer'})") from None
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


class ResultsFile:
    """The campaign's results, one JSON line per sample after a header."""

    def __init__(self, path: Path, header: dict, resume: bool):
        """Reads and checks the file; nothing is written before :meth:`start`."""
        self.path = Path(path)
        self.header = header
        self.done: dict[int, dict] = {}
        if self.path.exists():
            if not resume:
                raise Refused(f"{self.path} holds a campaign already: --resume to continue it, "
                              "or another --results path")
            lines = self.path.read_text(encoding="utf-8").splitlines()
            found = json.loads(lines[0]) if lines else {}
            if found != header:
                raise Refused(f"{self.path} is another campaign's (its spec, overrides, seed or "
                              "uncertainty differ): another --results path")
            for line in lines[1:]:
                try:
                    result = json.loads(line)
                except json.JSONDecodeError:
                    break   # a line cut by a kill: that sample runs again
                self.done[result["index"]] = result

    def start(self) -> None:
        """The header and the whole lines read (a cut last line dropped)."""
        self._rewrite(self.header)

    def _rewrite(self, header: dict) -> None:
        """The header and the whole lines read (a cut last line dropped),
        atomically by the output rule (fmcc.outputs: an exclusive scratch
        file of a random name, never a fixed one a link could be planted at)."""
        lines = [jsonout.dumps(header)] + [jsonout.dumps(self.done[index]) for index in sorted(self.done)]
        write_text("--results", self.path, "results", "\n".join(lines) + "\n")

    def append(self, results: Iterable[dict]) -> None:
        # never through a link planted since the rewrite
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC)
        with open(fd, "a", encoding="utf-8") as handle:
            for result in results:
                self.done[result["index"]] = result
                handle.write(jsonout.dumps(result) + "\n")
            handle.flush()
            os.fsync(handle.fileno())


def run(jobs: list[Job], harness: bytes, parse, results: ResultsFile, connection, batch: int | None,
        progress) -> dict:
    """Run the jobs ``results`` lacks on Dask (``connection``, of
    :func:`connect`, closed at the end); returns how it went (wall time,
    workers, whether it was interrupted)."""
    from distributed import wait
    pending = [job for job in jobs if job.index not in results.done]
    client, cluster = connection
    interrupted, count, finished = False, 0, 0
    results.start()
    start = time.perf_counter()
    try:
        try:
            info = client.scheduler_info(n_workers=-1)   # every worker, not the first few
        except TypeError:   # a distributed without the argument
            info = client.scheduler_info()
        count = len(info["workers"])
        digest = hashlib.sha256(harness).hexdigest()
        shipped = client.scatter(harness, broadcast=True)
        futures = [client.submit(run_batch, shipped, digest, group, parse, pure=False)
                   for group in batches(pending, count, batch)]
        progress.update(len(jobs) - len(pending))
        # Ctrl-C sets a flag, checked between results: raised as KeyboardInterrupt
        # it could land inside distributed's own code and be lost there (seen: a
        # campaign that ran on to its end)
        stop = threading.Event()
        main = threading.current_thread() is threading.main_thread()   # only it may take signals
        previous = signal.signal(signal.SIGINT, lambda *_: stop.set()) if main else None
        try:
            waiting = set(futures)
            while waiting and not stop.is_set():
                try:
                    finished_now, waiting = wait(waiting, timeout=STOP_POLL, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    continue
                for future in finished_now:
                    done = future.result()
                    results.append(done)
                    finished += len(done)
                    progress.update(len(done))
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
        if stop.is_set():
            interrupted = True
            for future in futures:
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
