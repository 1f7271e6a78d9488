"""``fmcc simulate``'s engines (issue 14): the generated C from the cache by
default, the NumPy reference on request, and ``--engine both`` agreeing on
every example spec; the cache's keys, reuse and concurrency; the trajectory
file's format."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmcc.trajectory import TrajectoryFileError, read_trajectory

from conftest import ROOT, SPEC_NAMES

TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"


def fmcc(*args, cache: Path, **kwargs) -> subprocess.CompletedProcess:
    env = {**os.environ, "FMCC_CACHE_DIR": str(cache)}
    return subprocess.run([sys.executable, "-m", "fmcc", *map(str, args)], capture_output=True, text=True,
                          env=env, **kwargs)


def _entries(cache: Path) -> list[Path]:
    return sorted(p for p in cache.iterdir() if not p.name.startswith("."))


@pytest.mark.slow   # the NumPy reference: up to minutes per spec
@pytest.mark.parametrize("name", SPEC_NAMES)
def test_both_engines_agree_on_every_figure_and_the_trajectory(name, tmp_path):
    run = fmcc("simulate", ROOT / "specs" / f"{name}.yaml", "--engine", "both", "--json", cache=tmp_path)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    result = json.loads(run.stdout)
    assert result["agree"]
    numeric = [r for r in result["figures"] + result["trajectory"] if r["difference"] is not None]
    assert numeric and all(r["difference"] <= r["tolerance"] for r in numeric)
    # the comparison is not vacuous: the runs are long and the figures many
    assert len(result["trajectory"]) >= 9 and len(result["figures"]) >= 10
    if os.environ.get("FMCC_AGREEMENT_LOG"):   # the figures of docs/engines.md
        closest = {kind: max((r for r in result[kind] if r["difference"] is not None),
                             key=lambda r: r["difference"] / r["tolerance"]) for kind in ("figures", "trajectory")}
        with open(os.environ["FMCC_AGREEMENT_LOG"], "a") as log:
            log.write(json.dumps({"spec": name, "counts": [len(result["figures"]), len(result["trajectory"])],
                                  **closest}) + "\n")


def test_a_warm_cache_reuses_the_build_and_a_set_gets_its_own_entry(tmp_path):
    first = fmcc("simulate", TWO_ROBOT, "--json", cache=tmp_path)
    assert first.returncode == 0, first.stderr
    (entry,) = _entries(tmp_path)
    built = (entry / "harness").stat().st_mtime_ns
    second = fmcc("simulate", TWO_ROBOT, "--json", cache=tmp_path)
    assert second.stdout == first.stdout
    assert _entries(tmp_path) == [entry] and (entry / "harness").stat().st_mtime_ns == built
    changed = fmcc("simulate", TWO_ROBOT, "--json", "--set", "functions[1].gains.K_p=400", cache=tmp_path)
    assert changed.returncode == 0, changed.stderr
    assert len(_entries(tmp_path)) == 2 and changed.stdout != first.stdout


def test_concurrent_runs_on_a_cold_cache_build_one_entry_and_agree(tmp_path):
    env = {**os.environ, "FMCC_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.Popen([sys.executable, "-m", "fmcc", "simulate", str(TWO_ROBOT), "--json"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
            for _ in range(3)]
    outputs = [run.communicate(timeout=600) for run in runs]
    assert all(run.returncode == 0 for run in runs), [err for _, err in outputs]
    assert len({out for out, _ in outputs}) == 1
    assert len(_entries(tmp_path)) == 1
    assert not list(tmp_path.glob(".staging-*")), "a losing run left its staging behind"


def test_the_c_engine_gives_the_reference_s_figures_for_two_robot_1d(tmp_path):
    """The figures of the C run against those the reference gave when this
    test was written (docs/engines.md): the engines agree to 1e-6, the
    values here to their printed digits."""
    run = fmcc("simulate", TWO_ROBOT, "--json", cache=tmp_path)
    figures = json.loads(run.stdout)
    (limit,) = figures["limits"]
    assert limit["engaged"] and limit["displaced"] == ["move"]
    assert limit["max_excursion"] == pytest.approx(0.00228, abs=1e-5)
    (check,) = figures["checks"]
    # 1.207 before issue 15's release rule, at the release's 3.6 A step (2.607 s);
    # the limit now releases at 2.488 s without one, and the worst is the
    # engagement's: 1.176 at the grasp's K_v 70, 1.223 at issue 29's K_v 120
    assert check["estimate_worst_error"] == pytest.approx(1.223, abs=1e-3)
    # issue 28: the plant's true grasp force is off most at B's limit: 2.277 N
    # at K_v 70, 1.974 N at K_v 120; the estimate counts the motors' friction
    # and inertia error as the load's
    assert check["plant_worst_error"] == pytest.approx(1.974, abs=1e-3)
    # within the spec's 3 N, set on the truth
    assert check["worst_error"] == check["plant_worst_error"] and check["passed"]
    assert figures["samples"] == 35000


def test_csv_and_plot_come_from_the_c_run(tmp_path):
    csv, plot = tmp_path / "run.csv", tmp_path / "run.png"
    run = fmcc("simulate", TWO_ROBOT, "--csv", csv, "--plot", plot, cache=tmp_path / "cache")
    assert run.returncode == 0, run.stderr
    table = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(table) == 35000 and "q_A" in table.dtype.names
    assert plot.stat().st_size > 10_000


def test_a_missing_compiler_is_one_line_exit_2(tmp_path):
    env = {"PATH": str(tmp_path / "empty"), "FMCC_CACHE_DIR": str(tmp_path / "cache"), "HOME": str(tmp_path)}
    run = subprocess.run([sys.executable, "-m", "fmcc", "simulate", str(TWO_ROBOT)], capture_output=True,
                         text=True, env=env)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "--engine reference" in run.stderr.splitlines()[0]


# ------------------------------------------------------------- file format

def _write(path: Path, header: str, values: np.ndarray) -> Path:
    path.write_bytes(header.encode() + values.astype("<f8").tobytes())
    return path


def test_the_trajectory_format_reads_back_and_refuses_what_it_does_not_know(tmp_path):
    values = np.arange(6.0).reshape(2, 3)
    good = _write(tmp_path / "good", "fmcc-trajectory 1\nscheme x\nbyteorder little\ncolumns 3 t a:1 a:2\n"
                  "data\n", values)
    recorded = read_trajectory(good)
    assert recorded.scheme == "x" and list(recorded.groups) == ["t", "a"]
    assert np.array_equal(recorded.t, values[:, 0]) and np.array_equal(recorded.group("a"), values[:, 1:])
    names, table = recorded.table({"t": ["time"], "a": ["a1", "a2"]})
    assert names == ["time", "a1", "a2"] and np.array_equal(table, values)
    newer = _write(tmp_path / "newer", "fmcc-trajectory 2\nscheme x\nbyteorder little\ncolumns 3 t a b\n"
                   "data\n", values)
    with pytest.raises(TrajectoryFileError, match="version 2"):
        read_trajectory(newer)
    truncated = tmp_path / "truncated"
    truncated.write_bytes(good.read_bytes()[:-4])
    with pytest.raises(TrajectoryFileError, match="truncated"):
        read_trajectory(truncated)
    big = tmp_path / "big"
    big.write_bytes(b"fmcc-trajectory 1\nscheme x\nbyteorder big\ncolumns 3 t a b\ndata\n"
                    + values.astype(">f8").tobytes())
    read_back = read_trajectory(big)
    assert np.array_equal(np.column_stack([read_back.group(name) for name in "tab"]), values)


def test_a_function_mode_file_reads_back_with_its_groups_and_integers(tmp_path):
    """A spec without limits writes no limit column: its run still has the
    group, of no columns; role, status and slots come back as integers, as
    the reference records them; a file of the other scheme is refused."""
    from types import SimpleNamespace
    from fmcc.schemes.function_modes.engines.c import GROUPS, trajectory_of
    names = "t role status plant:0 plant:1 current:A x:grip f:grip ref:grip slot:0"
    values = np.array([[0.0, 1.0, 2.0, 0.1, 0.2, 0.5, 0.3, -1.0, 1.0, -1.0],
                       [0.1, 1.0, 0.0, 0.1, 0.2, 0.4, 0.3, -1.0, 1.0, 0.0]])
    path = _write(tmp_path / "run", f"fmcc-trajectory 1\nscheme function_modes\nbyteorder little\n"
                  f"columns {len(names.split())} {names}\ndata\n", values)
    ir = SimpleNamespace(M=1, simulation=SimpleNamespace(plant_size=2))
    run = trajectory_of(ir, read_trajectory(path))
    assert tuple(run.groups) == GROUPS and run.group("limit").shape == (2, 0)
    assert run.column("role").dtype.kind == "i" and run.group("slot").tolist() == [[-1], [0]]
    with pytest.raises(TrajectoryFileError, match="do not match"):
        trajectory_of(SimpleNamespace(M=2, simulation=ir.simulation), read_trajectory(path))
    other = _write(tmp_path / "other", "fmcc-trajectory 1\nscheme virtual_arms\nbyteorder little\n"
                   "columns 1 t\ndata\n", values[:, :1])
    with pytest.raises(TrajectoryFileError, match="not a function_modes one"):
        trajectory_of(ir, read_trajectory(other))


def test_a_spec_that_is_not_a_regular_file_is_read_once_and_not_cached(tmp_path):
    """/dev/zero is the loader's one located error, not a read without end;
    a spec on a pipe simulates, built for that run only."""
    zero = fmcc("simulate", "/dev/zero", cache=tmp_path, timeout=60)
    assert zero.returncode == 2 and zero.stderr.startswith("/dev/zero:1:1:"), zero.stderr
    piped = fmcc("simulate", "/dev/stdin", "--json", cache=tmp_path, input=TWO_ROBOT.read_text(), timeout=300)
    assert piped.returncode == 0, piped.stderr
    assert json.loads(piped.stdout)["samples"] == 35000
    assert not tmp_path.exists() or _entries(tmp_path) == []
