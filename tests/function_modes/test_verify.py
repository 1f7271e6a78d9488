"""``fmcc verify``: Monte Carlo campaigns of the generated C on Dask (issue 18;
docs/verify.md).

* A sample's draw depends on (seed, index) alone; naming one more parameter
  does not change the others'.
* The harness's ``--sample`` with nothing perturbed is the nominal scenario.
* An invalid ``uncertainty:`` section is exit 2 and one located line; a
  scheduler that does not answer is exit 2 within the stated timeout, with
  no results file.
* Slow tier: a campaign on a real scheduler with two worker processes equals
  the one on one local worker, sample by sample; Ctrl-C keeps what finished
  and ``--resume`` completes it to the same results; ``--replay`` gives a
  sample's figures again.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, run_in_process
from function_modes.test_invalid_specs import ERROR_LINE

from fmcc.schemes.function_modes.spec import Uncertainty
from fmcc.schemes.function_modes.verify.uncertainty import draw

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
SECTION = {"motor_inertia": {"uniform": [0.8, 1.2]}, "delay": {"choice": [0, 1, 2]},
           "position_noise": {"normal": {"mean": 1e-5, "std": 5e-6, "lower": 0.0, "upper": 3e-5}}}


def test_a_samples_draw_depends_on_its_seed_and_index_alone():
    section = Uncertainty.model_validate(SECTION)
    first = draw(section, 3, 7, 11)
    assert draw(section, 3, 7, 11) == first
    assert draw(section, 3, 7, 12).values != first.values
    assert draw(section, 3, 8, 11).values != first.values
    assert all(0.8 <= v <= 1.2 for v in first.values["motor_inertia"]) and len(first.values["motor_inertia"]) == 3
    assert first.values["delay"] in (0.0, 1.0, 2.0) and 0 <= first.values["position_noise"] <= 3e-5
    assert first.values["viscous"] == [1.0, 1.0, 1.0]   # not named: nominal
    # one more parameter named leaves the others' draws as they were
    wider = Uncertainty.model_validate({**SECTION, "jitter": {"uniform": [0.0, 0.1]}})
    again = draw(wider, 3, 7, 11)
    assert {k: v for k, v in again.values.items() if k != "jitter"} == \
        {k: v for k, v in first.values.items() if k != "jitter"}
    assert again.noise_seed == first.noise_seed


def test_the_nominal_sample_is_the_scenario(built):
    _, directory = built("two_robot_1d")
    harness = str(directory / "harness")
    scenario = subprocess.run([harness, "--scenario"], capture_output=True, text=True)
    from fmcc.schemes.function_modes.constants import theta_size
    nominal = ["1.0"] * theta_size(2) + ["0.0", "0.0", "0", "0.0", "123"]
    sample = subprocess.run([harness, "--sample", "-", *nominal], capture_output=True, text=True)
    assert sample.returncode == scenario.returncode == 0
    assert sample.stdout == scenario.stdout
    # and a perturbed one is not
    perturbed = ["1.2"] + nominal[1:-5] + ["1e-5", "0.05", "1", "0.05", "123"]
    other = subprocess.run([harness, "--sample", "-", *perturbed], capture_output=True, text=True)
    assert other.stdout != scenario.stdout
    # the contacts' damping alone (theta's last but one): the load's spring damps the push
    damped = nominal[:theta_size(2) - 2] + ["3.0"] + nominal[theta_size(2) - 1:]
    third = subprocess.run([harness, "--sample", "-", *damped], capture_output=True, text=True)
    assert third.stdout != scenario.stdout


def _variant(tmp_path, section: str) -> Path:
    text = TWO_ROBOT.read_text()
    start = text.index("\nuncertainty:")
    path = tmp_path / "variant.yaml"
    path.write_text(text[:start] + "\n" + section)
    return path


#: the line of the variant's one uncertainty entry (the section's second line)
SECTION_LINE = TWO_ROBOT.read_text()[:TWO_ROBOT.read_text().index("\nuncertainty:")].count("\n") + 3


@pytest.mark.parametrize("section, line, keyword", [
    ("uncertainty:\n  motor_inertia: {uniform: [0.0, 1.2]}\n", SECTION_LINE, "a factor must stay above 0"),
    ("uncertainty:\n  delay: {choice: [0, 1.5]}\n", SECTION_LINE, "a delay is a whole number of samples"),
    ("uncertainty:\n  delay: {choice: [0, 40]}\n", SECTION_LINE, "a delay is 0 to 10 samples"),
    ("uncertainty:\n  jitter: {uniform: [0.0, 0.8]}\n", SECTION_LINE, "jitter is a fraction of the sample time"),
    ("uncertainty:\n  viscous: {uniform: [1.5, 0.5]}\n", SECTION_LINE, "lower bound must be below the upper"),
    ("uncertainty:\n  coulomb: {gaussian: [1, 2]}\n", SECTION_LINE, "coulomb"),
    ("uncertainty:\n  friction: {uniform: [0.5, 1.5]}\n", SECTION_LINE, "friction"),
], ids=["factor_zero", "delay_fraction", "delay_long", "jitter_wide", "bounds_reversed", "unknown_distribution",
        "unknown_parameter"])
def test_an_invalid_uncertainty_section_is_located(tmp_path, section, line, keyword):
    spec = _variant(tmp_path, section)
    for args in (("check", spec), ("verify", spec, "--samples", "2", "--results", tmp_path / "r.jsonl")):
        result = run_in_process(*args)
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, result.stderr
        match = ERROR_LINE.match(lines[0])
        assert match and int(match["line"]) == line and keyword in lines[0], lines[0]
    assert not (tmp_path / "r.jsonl").exists()


def test_a_scheduler_that_does_not_answer_is_exit_2_within_the_timeout(tmp_path):
    results = tmp_path / "r.jsonl"
    start = time.monotonic()
    result = run_in_process("verify", TWO_ROBOT, "--samples", "4", "--results", results,
                            "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "2")
    elapsed = time.monotonic() - start
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 2 s" in result.stderr
    assert elapsed < 2 + 8
    assert not results.exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _results(path: Path) -> dict[int, dict]:
    """The results by index, without their wall times (nor the lines' digests, which cover them)."""
    lines = path.read_text().splitlines()[1:]
    found = {}
    for line in lines:
        result = json.loads(line)
        result.pop("wall_s")
        result.pop("digest")
        found[result["index"]] = result
    return found


def _wait_for_scheduler(address: str, workers: int = 0, timeout: float = 120) -> None:
    """Until the scheduler at ``address`` answers with ``workers`` running (a loaded machine
    takes seconds to start a Python process)."""
    from distributed import Client
    with Client(address, timeout=timeout) as client:
        if workers:
            client.wait_for_workers(workers, timeout=timeout)


def _fmcc(*args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "fmcc", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.mark.slow
def test_a_campaign_on_a_real_scheduler_is_the_local_one_sample_by_sample(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    python = sys.executable
    processes = [subprocess.Popen([python, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                   "--port", str(port), "--no-dashboard"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        _wait_for_scheduler(address)
        # No worker yet: a clear refusal within the timeout, not a campaign queued for ever.
        # (10 s: on a loaded machine a new process's client may take over 2 s to connect.)
        lonely = run_in_process("verify", TWO_ROBOT, "--samples", "2", "--results", tmp_path / "none.jsonl",
                                "--scheduler", address, "--connect-timeout", "10")
        assert lonely.returncode == 2 and "has no worker after 10 s" in lonely.stderr, lonely.stderr
        assert len(lonely.stderr.strip().splitlines()) == 1 and not (tmp_path / "none.jsonl").exists()
        processes += [subprocess.Popen([python, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                        "--no-dashboard", "--nworkers", "1"],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        _wait_for_scheduler(address, workers=2)   # so that the campaign's batches are cut for two
        remote = run_in_process("verify", TWO_ROBOT, "--samples", "24", "--seed", "5", "--json",
                                "--results", tmp_path / "remote.jsonl", "--scheduler", address,
                                "--connect-timeout", "30")
        assert remote.returncode in (0, 1), remote.stderr
        summary = json.loads(remote.stdout)
        assert summary["workers"] == 2 and summary["scheduler"] == address
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
    local = run_in_process("verify", TWO_ROBOT, "--samples", "24", "--seed", "5", "--workers", "1",
                           "--results", tmp_path / "local.jsonl")
    assert local.returncode in (0, 1), local.stderr
    assert _results(tmp_path / "remote.jsonl") == _results(tmp_path / "local.jsonl")
    assert len(_results(tmp_path / "local.jsonl")) == 24


@pytest.mark.slow
def test_ctrl_c_keeps_what_finished_and_resume_completes_it(tmp_path):
    results = tmp_path / "r.jsonl"
    # a warm cache first, so that the interrupted run is well into its samples
    warm = run_in_process("verify", TWO_ROBOT, "--samples", "2", "--workers", "1", "--results",
                          tmp_path / "warm.jsonl")
    assert warm.returncode in (0, 1), warm.stderr
    process = _fmcc("verify", TWO_ROBOT, "--samples", "200", "--workers", "1", "--batch", "2",
                    "--results", results, env={**os.environ})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if results.exists() and len(results.read_text().splitlines()) > 8:
            break
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, (out, err)
    assert "interrupted" in out and "--resume" in out
    partial = _results(results)
    assert 6 <= len(partial) < 200
    resumed = run_in_process("verify", TWO_ROBOT, "--samples", "200", "--workers", "2", "--resume",
                             "--results", results, "--json")
    assert resumed.returncode in (0, 1), resumed.stderr
    assert json.loads(resumed.stdout)["ran"] == 200 - len(partial)
    complete = _results(results)
    assert sorted(complete) == list(range(200))
    assert all(complete[i] == partial[i] for i in partial)
    # the same samples, run apart, give the same results
    apart = run_in_process("verify", TWO_ROBOT, "--samples", "12", "--workers", "1", "--results",
                           tmp_path / "apart.jsonl")
    assert apart.returncode in (0, 1)
    assert _results(tmp_path / "apart.jsonl") == {i: complete[i] for i in range(12)}
    # the file of a campaign is not taken for another's
    other = run_in_process("verify", TWO_ROBOT, "--samples", "5", "--seed", "9", "--resume", "--results", results)
    assert other.returncode == 2 and "another campaign" in other.stderr


@pytest.mark.slow
def test_replay_gives_a_samples_figures_again(tmp_path):
    results = tmp_path / "r.jsonl"
    campaign = run_in_process("verify", TWO_ROBOT, "--samples", "16", "--workers", "1", "--json",
                              "--results", results, "--report", tmp_path / "campaign.html")
    assert campaign.returncode in (0, 1), campaign.stderr
    summary = json.loads(campaign.stdout)
    worst = summary["figures"]["worst error: force of grasp tracks its reference"]["worst"]
    index = int(worst.split(":")[1])
    replayed = run_in_process("verify", TWO_ROBOT, "--replay", worst, "--json", "--plot", tmp_path / "p.png")
    figures = json.loads(replayed.stdout)
    assert figures["harness"]["figures"] == _results(results)[index]["figures"]
    assert figures["harness"]["checks"] == _results(results)[index]["checks"]
    assert (tmp_path / "p.png").stat().st_size > 1000
    page = (tmp_path / "campaign.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "Wilson" in page and page.count("<img") >= 1
