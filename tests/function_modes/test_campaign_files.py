"""Campaign files that belong to one campaign, and ``fmcc verify``'s bounds
(issue 27; docs/hardening.md, "Campaign files"; fmcc/campaign_file.py).

* **Identity.** The results header covers the spec's bytes, the overrides,
  every file the spec names (a URDF: its path and SHA-256), the seed, the
  uncertainty section and fmcc's version; a resume of anything else is
  refused, saying what differs.
* **One writer.** The results file is locked (``.fmcc-KEY.lock`` beside it)
  before it is read for ``--resume``: a second campaign is exit 2 at once.
* **Damage.** Every damaged results file is exit 2, one located line, the
  file unchanged; a cut last line (a kill mid-append) alone is dropped and
  rerun. A hypothesis property of random damage (200 examples of the reader
  in-process, 3 through the command line) holds this against a clean run.
* **Lazy draws.** Samples are drawn batch by batch as the batches are
  submitted, a bounded number in flight: 10^8 samples draw one batch first.
* **Bounds.** --samples, --workers, --batch, --seed, --replay,
  --connect-timeout and --scheduler out of bounds are exit 2, one line,
  before anything starts; a listener that answers garbage ends as one line.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import socket
import struct
import subprocess
import sys
import threading
import tracemalloc
from pathlib import Path
from types import SimpleNamespace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT, run_in_process

from fmcc import campaign, campaign_file
from fmcc.campaign_file import ResultsError, read
from fmcc.schemes import load
from fmcc.schemes.function_modes.verify import campaign as verify_campaign

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
SAMPLES = 6
#: the statistics' own keys (fmcc.campaign.statistics), without how the run went
STATISTICS = ("samples", "passed", "rate", "ci95", "checks", "figures", "worst_samples")


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A real campaign's results: 6 samples of two_robot_1d on one worker."""
    folder = tmp_path_factory.mktemp("clean")
    path = folder / "clean.jsonl"
    result = run_in_process("verify", TWO_ROBOT, "--samples", SAMPLES, "--workers", 1, "--json",
                            "--results", path)
    assert result.returncode in (0, 1), result.stderr
    header = verify_campaign.header(load(TWO_ROBOT), 0)
    done = read(path, header, SAMPLES)
    assert sorted(done) == list(range(SAMPLES))
    return SimpleNamespace(bytes=path.read_bytes(), summary=json.loads(result.stdout), header=header,
                           done=done, folder=folder)


def _copy(clean, tmp_path, data: bytes | None = None, name: str = "r.jsonl") -> Path:
    path = tmp_path / name
    path.write_bytes(clean.bytes if data is None else data)
    return path


def _one_line(result, *words) -> str:
    """The one stderr line of an exit 2, without a traceback, holding ``words``."""
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for word in words:
        assert str(word) in lines[0], lines[0]
    return lines[0]


def _statistics(summary: dict) -> dict:
    return {key: summary[key] for key in STATISTICS}


def _resume(path: Path, *more):
    return run_in_process("verify", TWO_ROBOT, "--samples", SAMPLES, "--resume", "--results", path, *more)


# ---------------------------------------------------------------- identity

def test_the_header_covers_every_file_the_spec_names(tmp_path):
    """Before: the header held the cache key (the spec's bytes and the
    overrides): a URDF changed under a campaign was resumed, two robots' samples
    counted as one campaign."""
    urdf = tmp_path / "robots" / "arm.urdf"
    urdf.parent.mkdir()
    urdf.write_text("<robot name='arm'/>\n")

    class Scheme:
        def sources(self, loaded):
            return [urdf]

    loaded = dataclasses.replace(load(TWO_ROBOT), scheme=Scheme())
    began = verify_campaign.header(loaded, 3)
    assert {"path": str(urdf.resolve()), "sha256": hashlib.sha256(urdf.read_bytes()).hexdigest()} \
        in began["files"]
    results = tmp_path / "r.jsonl"
    results.write_text(json.dumps(began) + "\n")
    urdf.write_text("<robot name='another arm'/>\n")
    now = verify_campaign.header(loaded, 3)
    assert now != began
    with pytest.raises(ResultsError) as refused:
        campaign.ResultsFile(results, now, resume=True)
    message = str(refused.value)
    assert message.startswith(f"{results}:1: is another campaign's") and "\n" not in message
    assert f"the URDF {urdf.resolve()} changed since the campaign began" in message


def test_the_header_is_not_the_engine_s_cache_key():
    header = verify_campaign.header(load(TWO_ROBOT), 0)
    assert "key" not in header
    assert header["spec"] == {"name": "two_robot_1d", "sha256": hashlib.sha256(TWO_ROBOT.read_bytes()).hexdigest()}
    assert header["fmcc"] == campaign_file.__version__ and header["seed"] == 0
    assert list(header)[0] == "fmcc_verify"   # the output rule knows a results file by it


def test_a_resume_of_another_campaign_says_what_differs(clean, tmp_path, monkeypatch):
    """Before: "another campaign's (its spec, overrides, seed or uncertainty differ)"."""
    path = _copy(clean, tmp_path)
    _one_line(run_in_process("verify", TWO_ROBOT, "--samples", SAMPLES, "--seed", 7, "--resume", "--results", path),
              f"{path}:1: is another campaign's", "another seed (7, the file's 0)")
    spec = tmp_path / "two_robot_1d.yaml"
    spec.write_bytes(TWO_ROBOT.read_bytes())
    changed = run_in_process("verify", spec, "--samples", SAMPLES, "--resume", "--results", path,
                             "--set", "uncertainty.position_noise.uniform[1]=3e-6")
    line = _one_line(changed, "other --set overrides", "another uncertainty section (position_noise differs)")
    assert "the spec" not in line   # a copy of the same bytes is the same spec
    spec.write_bytes(TWO_ROBOT.read_bytes() + b"# a comment\n")
    _one_line(run_in_process("verify", spec, "--samples", SAMPLES, "--resume", "--results", path),
              "the spec two_robot_1d changed since the campaign began")
    monkeypatch.setattr(campaign_file, "__version__", "9.9")
    with pytest.raises(ResultsError, match=r"fmcc \"0.1.0\" began it, this is fmcc 9.9"):
        read(path, verify_campaign.header(load(TWO_ROBOT), 0), SAMPLES)
    assert path.read_bytes() == clean.bytes


# ---------------------------------------------------------------- the lock

def _lock_of(path: Path) -> Path:
    """fmcc's lock beside a target (fmcc.codegen.write): .fmcc-KEY.lock."""
    return path.parent / f".fmcc-{hashlib.sha256(os.fsencode(path.name)).hexdigest()[:16]}.lock"


@pytest.mark.parametrize("damaged", [False, True], ids=["whole", "damaged"])
def test_a_second_campaign_on_one_results_file_is_refused_at_once(clean, tmp_path, damaged):
    """Before: two campaigns appended to one file, and a resume counted both
    seeds' samples. The lock is taken before the file is read: a damaged file
    held by another campaign is that campaign's, not an error of its own."""
    path = _copy(clean, tmp_path, clean.bytes + b"garbage\n" if damaged else None)
    with open(_lock_of(path), "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)   # as a running campaign holds it
        result = _resume(path, "--workers", 1)
    _one_line(result, f"another fmcc verify is writing {path}", _lock_of(path).name)
    assert path.read_bytes() == (clean.bytes + b"garbage\n" if damaged else clean.bytes)


# ---------------------------------------------------------------- damage

def _lines(clean) -> list[bytes]:
    return clean.bytes.splitlines(keepends=True)


def _result_line(clean, sample: int, **changes) -> bytes:
    """Sample ``sample``'s line with ``changes`` and its digest made again: only the change is wrong."""
    result = {**clean.done[sample], **changes}
    result = {key: value for key, value in result.items() if value is not _DROP}
    return (json.dumps({**result, "digest": campaign_file.digest(result)}) + "\n").encode()


_DROP = object()


def _damaged(clean, case: str) -> tuple[bytes, int]:
    """(the file's bytes, the line the error names) for each damage of the issue."""
    lines = _lines(clean)
    head, rest = lines[0], lines[1:]
    replace = lambda line: (b"".join([head, line, *rest[1:]]), 2)  # noqa: E731
    return {
        "garbage_header": (b'{"fmcc_verify": 2, oops\n' + b"".join(rest), 1),
        "header_only_garbage": (b'{"fmcc_verify": \xff\n', 1),
        "header_a_list": (b"[1, 2]\n" + b"".join(rest), 1),
        "older_format": (head.replace(b'"fmcc_verify": 2', b'"fmcc_verify": 1'), 1),
        "non_utf8": replace(lines[1][:40] + b"\xc3\x28" + lines[1][40:]),
        "number": replace(b"5\n"),
        "list": replace(b"[]\n"),
        "empty_object": replace(b"{}\n"),
        "empty_line": replace(b"\n"),
        "no_index": replace(_result_line(clean, 0, index=_DROP)),
        "index_string": replace(_result_line(clean, 0, index="0")),
        "index_negative": replace(_result_line(clean, 0, index=-1)),
        "index_bool": replace(_result_line(clean, 0, index=True)),
        "index_float": replace(_result_line(clean, 0, index=0.0)),
        "index_beyond": replace(_result_line(clean, 0, index=SAMPLES)),
        "index_huge": replace(b'{"index": 1' + b"0" * 5000 + b"}\n"),
        "duplicate_other": (b"".join([*lines, _result_line(clean, 0, wall_s=1.5)]), SAMPLES + 2),
        "deep": replace(b"[" * 100_000 + b"]" * 100_000 + b"\n"),
        "huge_line": replace(b'{"index": 0, "x": "' + b"a" * (campaign_file.MAX_LINE + 10) + b'"}\n'),
        "no_passed": replace(_result_line(clean, 0, passed=_DROP)),
        "no_checks": replace(_result_line(clean, 0, checks=_DROP)),
        "no_figures": replace(_result_line(clean, 0, figures=_DROP)),
        "passed_text": replace(_result_line(clean, 0, passed="yes")),
        "checks_list": replace(_result_line(clean, 0, checks=[True])),
        "check_number": replace(_result_line(clean, 0, checks={"a": 1})),
        "figure_text": replace(_result_line(clean, 0, figures={"a": "1.0"})),
        "unknown_field": replace(_result_line(clean, 0, extra=1)),
        "nan": replace(lines[1].replace(b'"wall_s": ', b'"wall_s": NaN, "w": ')),
        "a_digit_changed": replace(lines[1].replace(b'"index": 0', b'"index": 1')),
    }[case]


DAMAGE = ["garbage_header", "header_only_garbage", "header_a_list", "older_format", "non_utf8", "number", "list",
          "empty_object", "empty_line", "no_index", "index_string", "index_negative", "index_bool", "index_float",
          "index_beyond", "index_huge", "duplicate_other", "deep", "huge_line", "no_passed", "no_checks",
          "no_figures", "passed_text", "checks_list", "check_number", "figure_text", "unknown_field", "nan",
          "a_digit_changed"]


@pytest.mark.parametrize("case", DAMAGE)
def test_a_damaged_results_file_is_one_located_line(clean, tmp_path, case):
    """Before: tracebacks (KeyError, TypeError, RecursionError, UnicodeDecodeError),
    or the damage taken as results (a string index, a changed digit)."""
    data, line = _damaged(clean, case)
    path = _copy(clean, tmp_path, data)
    with pytest.raises(ResultsError) as refused:
        read(path, clean.header, SAMPLES)
    message = str(refused.value)
    assert message.startswith(f"{path}:{line}:") and "\n" not in message, message
    result = _resume(path, "--workers", 1)
    _one_line(result, str(path))
    assert path.read_bytes() == data


@pytest.mark.parametrize("case", ["folder", "spec", "fifo", "device", "missing_folder", "empty"])
def test_a_results_path_that_is_no_results_file_is_one_line(clean, tmp_path, case):
    path = {"folder": tmp_path, "spec": TWO_ROBOT, "fifo": tmp_path / "fifo", "device": Path("/dev/null"),
            "missing_folder": tmp_path / "missing" / "r.jsonl", "empty": tmp_path / "empty"}[case]
    if case == "fifo":
        os.mkfifo(path)
    if case == "empty":
        path.write_bytes(b"")
    for resume in ((), ("--resume",)):
        _one_line(run_in_process("verify", TWO_ROBOT, "--samples", SAMPLES, *resume, "--results", path),
                  "--results")
    with pytest.raises(ResultsError) as refused:   # the reader alone says so too
        read(path, clean.header, SAMPLES)
    assert str(refused.value).startswith(f"{path}:") and "\n" not in str(refused.value)


def test_only_a_cut_last_line_is_dropped_and_run_again(clean, tmp_path):
    lines = _lines(clean)
    path = _copy(clean, tmp_path, b"".join(lines[:-1]) + lines[-1][:30])
    result = _resume(path, "--workers", 1, "--json")
    assert result.returncode in (0, 1), result.stderr
    summary = json.loads(result.stdout)
    assert summary["ran"] == 1 and _statistics(summary) == _statistics(clean.summary)
    again = read(path, clean.header, SAMPLES)
    assert sorted(again) == list(range(SAMPLES)) and path.read_bytes().endswith(b"\n")
    strip = lambda r: {k: v for k, v in r.items() if k != "wall_s"}  # noqa: E731
    assert all(strip(again[i]) == strip(clean.done[i]) for i in range(SAMPLES))


# ---------------------------------------------------------------- random damage

json_values = st.recursive(st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=False)
                           | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=3)
                           | st.dictionaries(st.sampled_from(["index", "passed", "checks", "figures", "wall_s",
                                                               "digest", "x"]), inner, max_size=6),
                           max_leaves=12)


@st.composite
def damage(draw, data: bytes, header: bool = True) -> bytes:
    """``data`` with 1 to 3 random damages, at the bytes or at the lines: of
    any line, the header included, or (``header`` false) of the results only.
    The place is drawn as a line and a place in it, so that the results'
    lines, most of the file, are damaged as often as the header."""
    for _ in range(draw(st.integers(1, 3))):
        lines = data.splitlines(keepends=True) or [b""]
        kind = draw(st.sampled_from(["truncate", "insert", "swap", "flip", "duplicate", "non_utf8", "json",
                                     "drop"]))
        first = 0 if header or len(lines) == 1 else 1
        line = draw(st.integers(first, len(lines) - 1))
        other = draw(st.integers(first, len(lines) - 1))
        at = sum(map(len, lines[:line])) + draw(st.integers(0, max(0, len(lines[line]) - 1)))
        if kind == "truncate":
            data = data[:at]
        elif kind == "insert":
            data = data[:at] + draw(st.binary(min_size=1, max_size=12)) + data[at:]
        elif kind == "flip" and data:
            data = data[:at] + bytes([data[at] ^ draw(st.integers(1, 255))]) + data[at + 1:]
        elif kind == "non_utf8":
            data = data[:at] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80\x80"])) + data[at:]
        else:
            if kind == "swap":
                lines[line], lines[other] = lines[other], lines[line]
            elif kind == "duplicate":
                lines.insert(other, lines[line])
            elif kind == "drop":
                del lines[line]
            elif kind == "json":
                lines[line] = (json.dumps(draw(json_values)) + "\n").encode()
            data = b"".join(lines)
    return data


def _check_damaged(clean, path: Path, data: bytes) -> None:
    """The property, in-process: refused as one line naming the file and the
    file unchanged, or results that a resumed campaign completes to the clean
    run's statistics (each result read is the clean run's)."""
    path.write_bytes(data)
    try:
        done = read(path, clean.header, SAMPLES)
    except ResultsError as refused:
        message = str(refused)
        assert message.startswith(f"{path}:") and "\n" not in message, message
        assert path.read_bytes() == data
        return
    assert all(done[i] == clean.done[i] for i in done)
    completed = {**clean.done, **done}   # a rerun sample's results are the clean run's (its draw is)
    statistics = campaign.statistics([completed[i] for i in sorted(completed)], 0)
    assert _statistics(statistics) == _statistics(clean.summary)


@settings(max_examples=200, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_random_damage_is_refused_in_one_line_or_resumed_to_the_clean_statistics(clean, data):
    _check_damaged(clean, clean.folder / "damaged.jsonl", data.draw(damage(clean.bytes)))


@settings(max_examples=3, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_random_damage_through_the_command_line(clean, data):
    path = clean.folder / "command.jsonl"
    damaged = data.draw(damage(clean.bytes, header=False))
    path.write_bytes(damaged)
    result = _resume(path, "--workers", 1, "--json")
    if result.returncode == 2:
        _one_line(result, path)
        assert path.read_bytes() == damaged
        return
    assert result.returncode in (0, 1), result.stderr
    assert _statistics(json.loads(result.stdout)) == _statistics(clean.summary)
    assert sorted(read(path, clean.header, SAMPLES)) == list(range(SAMPLES))


@pytest.mark.slow
@settings(max_examples=3000, derandomize=True, deadline=None, database=None,
          suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_more_random_damage(clean, data):
    _check_damaged(clean, clean.folder / "damaged-slow.jsonl", data.draw(damage(clean.bytes)))


# ---------------------------------------------------------------- lazy draws

def test_batches_are_made_as_they_are_asked_for():
    made = []
    tracemalloc.start()
    try:
        groups = campaign.batches(10 ** 8, {1: None}, 64, lambda i: made.append(i) or i)
        first = [next(groups) for _ in range(3)]
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert first[0] == [0, *range(2, 65)] and len(made) == 3 * 64
    assert peak < 200_000   # a few batches, not 10^8 samples
    assert campaign.default_batch(10 ** 9, 2) == campaign.DEFAULT_BATCH_MAX


class _Future:
    def __init__(self, group):
        self.group = group

    def result(self):
        return [{"passed": True, "checks": {"c": True}, "figures": {"f": float(job.index)}, "index": job.index,
                 "wall_s": 0.0} for job in self.group]

    def cancel(self):
        pass


class _Client:
    """A Dask client of one worker that records what is in flight."""

    def __init__(self, stop_after=None):
        self.in_flight, self.most, self.submitted, self.stop_after = [], 0, 0, stop_after

    def scheduler_info(self, n_workers=None):
        return {"workers": {"w": {}}}

    def scatter(self, value, broadcast):
        return value

    def submit(self, function, harness, digest, group, parse, pure):
        self.submitted += 1
        if self.stop_after is not None and self.submitted > self.stop_after:
            raise _Stop
        future = _Future(group)
        self.in_flight.append(future)
        self.most = max(self.most, len(self.in_flight))
        return future

    def close(self):
        pass


class _Stop(Exception):
    pass


def _fake_campaign(monkeypatch, tmp_path, client, samples, draw_limit):
    """verify() of two_robot_1d on ``client``, its harness and draws counted."""
    import distributed
    drawn = []
    real_draw = verify_campaign.draw

    def counted(section, M, seed, index):
        drawn.append(index)
        if len(drawn) > draw_limit:
            raise AssertionError(f"{len(drawn)} samples drawn before they were submitted")
        return real_draw(section, M, seed, index)

    def wait(futures, timeout, return_when):   # the oldest batch finishes
        oldest = client.in_flight.pop(0)
        return {oldest}, set(futures) - {oldest}

    harness = tmp_path / "harness"
    harness.write_bytes(b"#!/bin/false\n")
    monkeypatch.setattr(verify_campaign, "draw", counted)
    monkeypatch.setattr(campaign, "connect", lambda *args: (client, None))
    monkeypatch.setattr(verify_campaign, "built_harness", lambda loaded, analyse: (harness, _TWO_MOTORS))
    monkeypatch.setattr(distributed, "wait", wait)
    summary = verify_campaign.verify(load(TWO_ROBOT), None, samples, 0, None, 1, None, tmp_path / "r.jsonl", False)
    return summary, drawn


#: what the campaign reads of two_robot_1d's IR (its nominal and simulated inertias)
_TWO_MOTORS = SimpleNamespace(M=2, motors=[SimpleNamespace(inertia=0.5)] * 2,
                              simulation=SimpleNamespace(plant_inertia=(0.6, 0.4)))


def test_samples_are_drawn_and_submitted_batch_by_batch(monkeypatch, tmp_path):
    """Before: every sample was drawn, and every batch submitted, before the first ran."""
    client = _Client()
    summary, drawn = _fake_campaign(monkeypatch, tmp_path, client, 200, 200)
    assert summary["samples"] == summary["passed"] == 200 and sorted(drawn) == list(range(200))
    assert client.most <= 2   # batches in flight on one worker (campaign.IN_FLIGHT_PER_WORKER)
    assert client.most == campaign.IN_FLIGHT_PER_WORKER
    assert client.submitted == -(-200 // campaign.default_batch(200, 1))


def test_a_campaign_of_10_8_samples_draws_one_batch_before_it_submits(monkeypatch, tmp_path):
    """Before: 10^8 samples were drawn first (0.5 GB, 40 s, nothing written)."""
    client = _Client(stop_after=1)
    with pytest.raises(_Stop):
        _fake_campaign(monkeypatch, tmp_path, client, 10 ** 8, 10_000)
    assert (tmp_path / "r.jsonl").read_text().startswith('{"fmcc_verify": ')   # the header, at once
    assert not _lock_of(tmp_path / "r.jsonl").exists()   # the lock went with the campaign


# ---------------------------------------------------------------- bounds

BOUNDS = [
    (("--samples", "0"), "--samples takes a whole number from 1 to 10^9"),
    (("--samples", "1000000001"), "--samples takes a whole number from 1 to 10^9"),
    (("--samples", "abc"), "--samples takes a whole number"),
    (("--samples", "1_000"), "--samples takes a whole number"),
    (("--workers", "100000"), "--workers takes a whole number from 1 to"),
    (("--workers", "0"), "--workers takes a whole number from 1 to"),
    (("--batch", "10001"), "--batch takes a whole number from 1 to 10000"),
    (("--seed", "-1"), "--seed takes a whole number from 0 to 2^63-1"),
    (("--seed", str(2 ** 128)), "--seed takes a whole number from 0 to 2^63-1"),
    (("--seed", str(2 ** 63)), "--seed takes a whole number from 0 to 2^63-1"),
    (("--replay", f"0:{2 ** 64}"), "--replay takes SEED:INDEX"),
    (("--replay", f"{2 ** 128}:0"), "--replay takes SEED:INDEX"),
    (("--replay", "0:1000000000"), "--replay takes SEED:INDEX"),
    (("--connect-timeout", "inf", "--scheduler", "tcp://127.0.0.1:9"), "--connect-timeout takes seconds, a finite number > 0"),
    (("--connect-timeout", "nan"), "--connect-timeout takes seconds, a finite number > 0"),
    (("--connect-timeout=-1", "--scheduler", "tcp://127.0.0.1:9"), "--connect-timeout takes seconds, a finite number > 0"),
    (("--connect-timeout", "0"), "--connect-timeout takes seconds, a finite number > 0"),
    (("--connect-timeout", "1e400"), "--connect-timeout takes seconds, a finite number > 0"),
    (("--scheduler", "tls://127.0.0.1:8786"), "tls:// needs certificates"),
    (("--scheduler", "ucx://127.0.0.1:8786"), "ucx:// needs ucx-py"),
    (("--scheduler", "inproc://127.0.0.1/1/2"), "connects to tcp://HOST:PORT or HOST:PORT"),
    (("--scheduler", "tcp://127.0.0.1:99999"), "its port is not from 1 to 65535"),
    (("--scheduler", "127.0.0.1:9", "--workers", "2"), "--workers is for the LocalCluster"),
]


@pytest.mark.parametrize("arguments, says", BOUNDS, ids=[" ".join(a)[:40] for a, _ in BOUNDS])
def test_an_argument_out_of_bounds_is_one_line_before_anything_starts(tmp_path, monkeypatch, arguments, says):
    """Before: --samples 10^8 drew for 40 s, --workers 100000 never ended, a
    seed of 2^128 or --replay 0:2^64 was a traceback after the build, tls://
    and ucx:// were tracebacks, --connect-timeout -1 "could not convert string
    to float: '1-1.0'", and --samples abc printed argparse's usage."""
    def started(*_):
        raise AssertionError("the campaign started")
    monkeypatch.setattr(campaign, "connect", started)
    monkeypatch.setattr(verify_campaign, "built_harness", started)
    samples = () if any(a.startswith(("--samples", "--replay")) for a in arguments) else ("--samples", "2")
    result = run_in_process("verify", TWO_ROBOT, *samples, *arguments, "--results", tmp_path / "r.jsonl")
    _one_line(result, says)
    assert not (tmp_path / "r.jsonl").exists()


@contextlib.contextmanager
def _listener(payload: bytes):
    """The address of a local port that answers every connection with
    ``payload`` and then keeps it open, saying nothing more."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    held = []

    def serve():
        while True:
            try:
                connection, _ = server.accept()
                connection.sendall(payload)
                held.append(connection)
            except OSError:
                return
    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for connection in held:
            connection.close()


def test_a_listener_that_answers_a_huge_frame_is_one_line(tmp_path):
    """Before: a MemoryError traceback (distributed allocated the frame's length)."""
    with _listener(struct.pack("<Q", 2 ** 62) * 3) as address:
        result = run_in_process("verify", TWO_ROBOT, "--samples", 2, "--results", tmp_path / "r.jsonl",
                                "--scheduler", address, "--connect-timeout", 5)
    _one_line(result, f"{address} does not answer as a Dask scheduler")
    assert not (tmp_path / "r.jsonl").exists()


def test_a_listener_that_sends_a_frame_s_length_and_nothing_more_ends_as_one_line(tmp_path):
    """Before: it never ended (distributed's handshake reads without a
    timeout). A subprocess, so that the test ends even where the command
    would not."""
    with _listener(struct.pack("<Q", 2 ** 20)) as address:
        done = subprocess.run([sys.executable, "-m", "fmcc", "verify", str(TWO_ROBOT), "--samples", "2",
                               "--results", str(tmp_path / "r.jsonl"), "--scheduler", address,
                               "--connect-timeout", "2"], capture_output=True, text=True, timeout=120)
    _one_line(done, f"cannot reach the Dask scheduler at {address} within 2 s")
    assert not (tmp_path / "r.jsonl").exists()


@pytest.mark.slow
def test_two_campaigns_at_once_on_one_results_file(tmp_path):
    """The lock held by a real campaign, for the whole of it."""
    import time
    path = tmp_path / "r.jsonl"
    first = subprocess.Popen([sys.executable, "-m", "fmcc", "verify", str(TWO_ROBOT), "--samples", "400",
                              "--workers", "1", "--batch", "2", "--results", str(path)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while not (path.exists() and len(path.read_text().splitlines()) > 3):
            assert first.poll() is None, first.communicate()
            time.sleep(0.2)
        second = run_in_process("verify", TWO_ROBOT, "--samples", "400", "--seed", "1", "--resume", "--results", path)
        _one_line(second, f"another fmcc verify is writing {path}")
    finally:
        first.terminate()
        first.communicate(timeout=120)
