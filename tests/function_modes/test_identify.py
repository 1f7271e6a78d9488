"""``fmcc identify`` and the logs it reads (docs/logs.md).

Logs are simulated on a true plant whose parameters the test sets, then
given the sensors' noise (on the positions, and on the currents as the
amplifier measures them); the estimates must find the truth: the inertia
within 2 %, the friction within 10 %, and the 95 % intervals covering it.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from fmcc.logs import read_log, write_csv
from fmcc.schemes import load
from fmcc.schemes.function_modes.identify import identify
from fmcc.schemes.function_modes.pipeline import resolve_loaded
from fmcc.spec.yamledit import set_values

from conftest import ROOT, run_in_process

PAIR = ROOT / "tests" / "function_modes" / "specs" / "excite_pair.yaml"
#: the pair pushing load cells against springs, its torque constants off nominal
SENSOR_PAIR = ROOT / "tests" / "function_modes" / "specs" / "excite_pair_sensor.yaml"
TWO_ROBOT = ROOT / "specs" / "two_robot_1d.yaml"
UR5 = ROOT / "specs" / "ur5_reach.yaml"
LOCATED = re.compile(r"^\S+?(:\d+:\d+|: /\S*): \S")


def run(*argv) -> tuple[int, str, str]:
    done = run_in_process(*argv)
    return done.returncode, done.stdout, done.stderr


def simulated_log(spec: Path, path: Path, sets=()) -> Path:
    code, _, err = run("simulate", spec, *[a for s in sets for a in ("--set", s)], "--log", path)
    assert code in (0, 1), err
    return path


def noisy(log: Path, out: Path, position: float, current: float, seed: int, force: float = 0.0,
          sensors: bool = True) -> Path:
    """The log with the sensors' white noise added to q, I and F (without
    its force sensors' columns unless ``sensors``)."""
    names = log.read_text().split("\n", 1)[0].split(",")
    table = np.loadtxt(log, delimiter=",", skiprows=1)
    rng = np.random.default_rng(seed)
    for i, name in enumerate(names):
        if name.startswith("q_"):
            table[:, i] += rng.normal(0, position, len(table))
        elif name.startswith("I_"):
            table[:, i] += rng.normal(0, current, len(table))
        elif name.startswith("F_"):
            table[:, i] += rng.normal(0, force, len(table))
    motors = [n[2:] for n in names if n.startswith("q_")]
    q = table[:, [names.index("q_" + m) for m in motors]]
    current_ = table[:, [names.index("I_" + m) for m in motors]]
    force_ = (table[:, [names.index("F_" + m) for m in motors]]
              if sensors and all("F_" + m in names for m in motors) else None)
    write_csv(out, table[:, 0], table[:, 1].astype(int), q, current_, motors, force_)
    return out


def identified(spec: Path, *logs, extra=()) -> dict:
    code, out, err = run("identify", spec, *logs, "--json", *extra)
    assert code == 0, err
    return json.loads(out)


def assert_found(results: list[dict], truth: dict[str, tuple[float, float, float]],
                 coverage: float | None = 0.85) -> None:
    """Every estimate within 2 % (inertia) and 10 % (friction) of the truth;
    the 95 % intervals covering it at least ``coverage`` of the time over
    the noise's draws (a 95 % interval misses one time in twenty)."""
    covered = []
    for result in results:
        for motor in result["motors"]:
            J, b, c = truth[motor["name"]]
            assert abs(motor["inertia"] / J - 1) < 0.02, motor
            assert abs(motor["viscous"] / b - 1) < 0.10, motor
            assert abs(motor["coulomb"] / c - 1) < 0.10, motor
            for key, value in (("inertia", J), ("viscous", b), ("coulomb", c)):
                low, high = motor[f"{key}_ci"]
                covered.append(low <= value <= high)
    if coverage is not None:
        assert np.mean(covered) >= coverage, f"{sum(covered)} of {len(covered)} intervals cover the truth"


def draws(path: Path, spec: Path, count: int, position: float = 1e-5, force: float = 0.05) -> list[dict]:
    """The estimates of ``count`` draws of the sensors' noise on one log
    (in-process: the command line's own path is tested below); ``force``
    the force sensors' noise (N), where the log has them."""
    ir = resolve_loaded(load(spec, []))
    log = read_log(path, list(ir.r_names), [r.name for r in ir.roles], ir.sample_time)
    results = []
    for seed in range(count):
        rng = np.random.default_rng(seed)
        results.append(identify(ir, [dataclasses.replace(
            log, q=log.q + rng.normal(0, position, log.q.shape),
            current=log.current + rng.normal(0, 0.02, log.current.shape),
            force=None if log.force is None else log.force + rng.normal(0, force, log.force.shape))]))
    return results


@pytest.fixture(scope="module")
def pair_log(tmp_path_factory) -> Path:
    return simulated_log(PAIR, tmp_path_factory.mktemp("logs") / "pair.csv")


@pytest.mark.parametrize("position_noise", [1e-6, 1e-5])
def test_the_pairs_inertia_and_friction_are_found_through_the_sensors_noise(pair_log, tmp_path, position_noise):
    assert_found(draws(pair_log, PAIR, 20, position_noise), {"A": (0.6, 2.0, 0.5), "B": (0.4, 3.0, 0.8)})


@pytest.mark.slow
@pytest.mark.parametrize("truth", [
    {"A": (0.35, 1.0, 0.25), "B": (0.75, 6.0, 1.6)},     # inertia x0.7 and x1.5, friction x0.5 and x2
    {"A": (0.5, 4.0, 1.0), "B": (0.6, 1.5, 0.4)},
])
def test_the_pairs_truth_is_found_across_the_range(tmp_path, truth):
    sets = [f"simulation.plant.motors.{m}.{key}={value}" for m, values in truth.items()
            for key, value in zip(("inertia", "viscous", "coulomb"), values)]
    assert_found(draws(simulated_log(PAIR, tmp_path / "pair.csv", sets), PAIR, 20), truth)


def test_hdf5_and_csv_logs_give_the_same_estimates(pair_log, tmp_path):
    h5 = simulated_log(PAIR, tmp_path / "pair.h5")
    assert h5.read_bytes()[:8] == b"\x89HDF\r\n\x1a\n"
    csv_result, h5_result = identified(PAIR, pair_log), identified(PAIR, h5)
    assert csv_result == h5_result


def test_two_logs_are_identified_together(pair_log, tmp_path):
    """Each log is filtered alone (no filter runs across the join), and the
    rows add up."""
    one = identified(PAIR, pair_log)
    both = identified(PAIR, pair_log, noisy(pair_log, tmp_path / "second.csv", 1e-6, 0.0, seed=1))
    assert both["rows"] == 2 * one["rows"]
    assert_found([both], {"A": (0.6, 2.0, 0.5), "B": (0.4, 3.0, 0.8)}, coverage=None)


def test_the_written_spec_makes_the_true_force_error_smaller(pair_log, tmp_path):
    """two_robot_1d's motors are the pair's (same names, same true plant):
    identified on the pair's free motion, its grasp on the true plant
    errs less."""
    written = tmp_path / "two_robot_identified.yaml"
    code, _, err = run("identify", TWO_ROBOT, noisy(pair_log, tmp_path / "n.csv", 1e-5, 0.02, seed=7),
                       "--write", written)
    assert code == 0, err
    text = written.read_text()
    original = TWO_ROBOT.read_text()
    # comments and every other line kept: only the motors' lines changed
    changed = [(a, b) for a, b in zip(original.splitlines(), text.splitlines()[1:]) if a != b]
    assert len(text.splitlines()) == len(original.splitlines()) + 1
    assert [a.split(",")[0] for a, _ in changed] == ["  - {name: A", "  - {name: B"]

    def worst(spec):
        code, out, err = run("simulate", spec, "--json")
        return json.loads(out)["checks"][0]["plant_worst_error"]
    before, after = worst(TWO_ROBOT), worst(written)
    assert after < 0.5 * before, (before, after)


@pytest.mark.slow
def test_a_urdf_arms_rotors_friction_link_masses_and_gravity_are_found(tmp_path):
    """The UR5 (motor_defaults: inertia x1.1, viscous 0.5, coulomb 0.2)
    with its links' masses x1.2 under 9.81 m/s², moved along multisines in
    every tool coordinate. The plant's own integrator (semi-implicit Euler)
    puts half a substep between velocity and position; the delay search
    finds it (docs/logs.md)."""
    import sys
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from identify import UR5_SETS as sets    # benchmarks/identify.py's case, the same excitation
    log = noisy(simulated_log(UR5, tmp_path / "ur5.csv", sets), tmp_path / "n.csv", 1e-5, 0.02, seed=2)
    result = identified(UR5, log, extra=("--cutoff", "10"))
    links = result["links"]
    assert abs(links["link_mass_factor"] / 1.2 - 1) < 0.02
    assert links["link_mass_factor_ci"][0] <= 1.2 <= links["link_mass_factor_ci"][1]
    assert abs(links["gravity"] / (1.2 * 9.81) - 1) < 0.01
    assert_found([result], {m["name"]: (0.55, 0.5, 0.2) for m in result["motors"]}, coverage=None)
    # the delay found is the plant integrator's half substep (5 substeps of
    # 1 ms: the position leads by 0.1 ms)
    assert result["delay_s"] == pytest.approx(-1e-4, rel=0.1)


# --- force sensors and the torque constant --------------------------------------

def test_a_force_sensor_tells_the_torque_constant(tmp_path):
    """The true torque constants are 2.3 and 1.7 N/A against a nominal 2:
    without the sensors every estimate would be off by that factor. With
    them (0.05 N of noise on each) the torque constants are found within
    1 %, and the inertia and friction within their goals."""
    log = simulated_log(SENSOR_PAIR, tmp_path / "sensor.csv")
    results = draws(log, SENSOR_PAIR, 10)
    truth = {"A": 2.3, "B": 1.7}
    covered = []
    for result in results:
        assert result["warnings"] == []
        for motor in result["motors"]:
            assert abs(motor["torque_constant"] / truth[motor["name"]] - 1) < 0.01, motor
            low, high = motor["torque_constant_ci"]
            covered.append(low <= truth[motor["name"]] <= high)
            assert motor["force_sensor"] > 0.5
    assert np.mean(covered) >= 0.85
    assert_found(results, {"A": (0.6, 2.0, 0.5), "B": (0.4, 3.0, 0.8)}, coverage=0.75)
    # without its sensors the same log is read with the nominal torque
    # constant: the springs' force is unexplained, and the fit says so
    code, out, err = run("identify", SENSOR_PAIR, noisy(log, tmp_path / "blind.csv", 1e-5, 0.02, seed=1,
                                                        sensors=False), "--json")
    blind = json.loads(out)
    assert code == 0 and all(m["torque_constant"] is None and m["force_sensor"] is None for m in blind["motors"])
    assert any("unexplained" in w for w in blind["warnings"]), blind["warnings"]
    assert "warning: " in run("identify", SENSOR_PAIR, tmp_path / "blind.csv")[1]


def test_a_grasp_log_with_force_sensors_is_identified(tmp_path):
    """two_robot_1d's grasp, logged with the plant's truth as its force
    sensors: the load's force is measured, so the grasp identifies the true
    plant it is not free motion; the torque constant is the nominal one."""
    log = simulated_log(TWO_ROBOT, tmp_path / "grasp.csv")
    assert "F_A" in log.read_text().split("\n", 1)[0]
    result = identified(TWO_ROBOT, noisy(log, tmp_path / "n.csv", 1e-6, 0.02, seed=3, force=0.05))
    assert result["warnings"] == []
    for motor, (J, b, c) in zip(result["motors"], [(0.6, 2.0, 0.5), (0.4, 3.0, 0.8)]):
        assert abs(motor["torque_constant"] / 2.0 - 1) < 0.01, motor
        assert abs(motor["inertia"] / J - 1) < 0.02 and abs(motor["viscous"] / b - 1) < 0.10, motor
        assert abs(motor["coulomb"] / c - 1) < 0.10, motor


def test_a_sensor_that_reads_nothing_keeps_the_nominal_torque_constant(pair_log, tmp_path):
    """The pair moves in free space: its sensors read 0, which cannot tell
    the torque constant, and the estimates are those without them."""
    with_sensors = identified(PAIR, pair_log)
    without = identified(PAIR, noisy(pair_log, tmp_path / "blind.csv", 0.0, 0.0, seed=0, sensors=False))
    for a, b in zip(with_sensors["motors"], without["motors"]):
        assert a["force_sensor"] == 0.0 and b["force_sensor"] is None
        assert a["torque_constant"] is None
        assert a["inertia"] == pytest.approx(b["inertia"], rel=1e-9)
    text = run("identify", PAIR, pair_log)[1]
    assert "torque constant nominal: its force sensor reads 0 % of its torque" in text


def test_an_inertia_the_logs_cannot_tell_from_zero_is_warned_of():
    from fmcc.schemes.function_modes.identify import _doubts
    motors = [{"name": "A", "inertia": -0.2, "inertia_ci": [-0.5, 0.1]},
              {"name": "B", "inertia": 0.5, "inertia_ci": [0.49, 0.51]}]
    (doubt,) = _doubts(0.0, 1.0, 0.001, np.array([True, True]), motors)
    assert doubt.startswith("motor 'A': its inertia -0.2 [-0.5, 0.1] is not told from 0")
    assert _doubts(0.0, 1.0, 0.001, np.array([True, True]), motors[1:]) == []


def test_the_true_plants_torque_constant_is_the_specs():
    """Listed motors give their own (nominal unless told); the others the
    nominal times motor_defaults' factor."""
    ir = resolve_loaded(load(UR5, ["simulation.plant.motor_defaults.torque_constant_factor=1.1",
                                   "simulation.plant.motors.shoulder_pan_joint_A.inertia=0.5",
                                   "simulation.plant.motors.shoulder_pan_joint_A.torque_constant=4.0"]))
    assert [m.torque_constant for m in ir.motors] == [5.0] * 6
    assert ir.simulation.plant_torque_constant == (4.0,) + (5.5,) * 5
    listed = resolve_loaded(load(UR5, ["simulation.plant.motors.shoulder_pan_joint_A.inertia=0.5"]))
    assert listed.simulation.plant_torque_constant[0] == 5.0


def test_the_written_spec_has_the_torque_constant(tmp_path):
    log = simulated_log(SENSOR_PAIR, tmp_path / "sensor.csv")
    written = tmp_path / "identified.yaml"
    code, _, err = run("identify", SENSOR_PAIR, log, "--write", written)
    assert code == 0, err
    spec = load(written, []).spec
    assert [round(m.torque_constant, 3) for m in spec.motors] == [2.3, 1.7]
    assert [round(m.inertia, 3) for m in spec.motors] == [0.6, 0.4]


def test_force_columns_read_back_from_csv_and_hdf5(tmp_path):
    log = simulated_log(SENSOR_PAIR, tmp_path / "sensor.csv")
    h5 = simulated_log(SENSOR_PAIR, tmp_path / "sensor.h5")
    a = read_log(log, ["A", "B"], ["excite"], 1e-4)
    b = read_log(h5, ["A", "B"], ["excite"], 1e-4)
    assert a.force is not None and np.array_equal(a.force, b.force)
    assert np.abs(a.force).max() > 1.0
    # a log with one motor's sensor: the other's column is NaN, not a reading
    text = log.read_text().splitlines()
    names = text[0].split(",")
    drop = names.index("F_B")
    one = tmp_path / "one.csv"
    one.write_text("\n".join(",".join(f for i, f in enumerate(line.split(",")) if i != drop) for line in text))
    partial = read_log(one, ["A", "B"], ["excite"], 1e-4)
    assert list(partial.sensed) == [True, False] and np.isnan(partial.force[:, 1]).all()
    result = identified(SENSOR_PAIR, one)
    assert result["motors"][0]["torque_constant"] == pytest.approx(2.3, rel=0.01)
    assert result["motors"][1]["torque_constant"] is None


# --- malformed logs ------------------------------------------------------------

HEADER = "t,role,q_A,q_B,I_A,I_B"


def rows(n=5, T=1e-4):
    return [f"{k * T!r},0,0.0,0.0,1.0,1.0" for k in range(n)]


MALFORMED = {
    "no t column": ("role,q_A,q_B,I_A,I_B\n0,0,0,0,0\n", ":1:1:", "no column 't'"),
    "a motor missing": ("t,q_A,I_A\n0,0,0\n", ":1:1:", "'q_B'"),
    "an unknown motor": (HEADER + ",q_C\n", ":1:24:", "names no motor"),
    "a force sensor of an unknown motor": (HEADER + ",F_C\n", ":1:24:", "names no motor"),
    "a force that is not finite": ("\n".join([HEADER + ",F_A", *[r + ",0" for r in rows(3)], "0.0003,0,0,0,1,1,inf"]),
                                   ":5:18:", "F_A = 'inf' is not finite"),
    "a repeated column": ("t,q_A,q_A,q_B,I_A,I_B\n", ":1:7:", "appears twice"),
    "a truncated last row": ("\n".join([HEADER, *rows(), "0.0005,0,0.0"]) + "\n", ":7:", "truncated"),
    "not a number": ("\n".join([HEADER, *rows(3), "0.0003,0,abc,0.0,1.0,1.0"]), ":5:10:", "not a number"),
    "a NaN": ("\n".join([HEADER, *rows(3), "0.0003,0,0.0,0.0,nan,1.0"]), ":5:18:", "not finite"),
    "time going back": ("\n".join([HEADER, *rows(3), "0.0001,0,0.0,0.0,1.0,1.0"]), ":5:1:", "does not increase"),
    "another sample time": ("\n".join([HEADER, *rows(3, T=1e-3)]), ":3:1:", "sample time"),
    "an unknown role": ("\n".join([HEADER, *rows(2), "0.0002,idle,0,0,1,1"]), ":4:8:", "not a role"),
    "one sample": ("\n".join([HEADER, *rows(1)]), ":2:1:", "at least two"),
    "too short to filter": ("\n".join([HEADER, *rows(50)]), ":51:1:", "too few to identify from"),
    "a byte-order mark and quoted names, too short": (
        "\ufeff" + ",".join(f'"{n}"' for n in HEADER.split(",")) + "\n" + "\n".join(rows(3)), ":4:1:", "too few"),
    "not text": (b"t,q_A\n\xff\xfe\n", ":2:1:", "UTF-8"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_log_is_one_located_line_and_nothing_is_written(tmp_path, case):
    content, where, words = MALFORMED[case]
    log = tmp_path / "bad.csv"
    log.write_bytes(content if isinstance(content, bytes) else content.encode())
    written = tmp_path / "out.yaml"
    code, out, err = run("identify", PAIR, log, "--write", written)
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith(f"{log}{where}"), lines[0]
    assert words in lines[0]
    assert not written.exists()


def test_a_malformed_hdf5_log_is_located_at_its_dataset(tmp_path, pair_log):
    import h5py
    log = read_log(pair_log, ["A", "B"], ["excite"], 1e-4)
    path = tmp_path / "bad.h5"
    q = log.q.copy()
    q[17, 1] = np.nan
    with h5py.File(path, "w") as f:
        f.attrs["motors"] = ["A", "B"]
        f["t"], f["q"], f["current"] = log.t, q, log.current
    code, _, err = run("identify", PAIR, path)
    assert code == 2 and err.strip() == f"{path}: /q[17, 1]: nan is not finite"
    # the force sensors' dataset: its names and its shape
    for names, force, message in ((["A", "C"], np.zeros((len(log.t), 2)), "/.force_motors[1]: 'C' is no motor"),
                                  (["A", "A"], np.zeros((len(log.t), 2)), "/.force_motors[1]: 'A' is named twice"),
                                  (["B"], np.zeros((len(log.t), 2)), f"/force: shape ({len(log.t)}, 2), not"),
                                  (["B"], np.zeros((7, 1)), f"/force: 7 samples, /t has {len(log.t)}")):
        with h5py.File(path, "w") as f:
            f.attrs["motors"], f.attrs["force_motors"] = ["A", "B"], names
            f["t"], f["q"], f["current"], f["force"] = log.t, log.q, log.current, force
        code, _, err = run("identify", PAIR, path)
        assert code == 2 and err.startswith(f"{path}: {message}"), err
    # and the motors' names of q and current, checked as the sensors' are
    for names, message in ((["A", "C"], "/.motors[1]: 'C' is no motor"),
                           (["A", "A"], "/.motors[1]: 'A' is named twice"),
                           (["A"], "/.motors: motor 'B' is missing")):
        with h5py.File(path, "w") as f:
            f.attrs["motors"] = names
            f["t"], f["q"], f["current"] = log.t, log.q[:, :len(names)], log.current[:, :len(names)]
        code, _, err = run("identify", PAIR, path)
        assert code == 2 and err.startswith(f"{path}: {message}"), err


def test_simulate_log_reads_back_as_itself(pair_log):
    """17 digits: the log's values are the run's doubles (fmcc replay will
    need them bit for bit)."""
    log = read_log(pair_log, ["A", "B"], ["excite"], 1e-4)
    table = np.loadtxt(pair_log, delimiter=",", skiprows=1)
    assert np.array_equal(log.q, table[:, 2:4]) and np.array_equal(log.current, table[:, 4:6])
    assert log.where(0) == f"{pair_log}:2:1"


# --- keeping the spec's text ----------------------------------------------------

BLOCK = """\
# a comment
motors:
  - name: A            # the first
    inertia: 0.5
    torque_constant: 2.0
  - {name: B, inertia: 0.5}
observers:
  reaction_force:
    cutoff: 200.0      # rad/s
  velocity: {cutoff: 1.0}
"""


def test_set_values_keeps_comments_and_style_and_adds_what_is_missing():
    text = set_values(BLOCK, {("motors", 0, "inertia"): 0.61, ("motors", 0, "friction", "viscous"): 2.0,
                              ("motors", 0, "friction", "coulomb"): 0.5, ("motors", 1, "inertia"): 0.4,
                              ("observers", "reaction_force", "gravity"): 9.81})
    assert text == """\
# a comment
motors:
  - name: A            # the first
    inertia: 0.61
    torque_constant: 2.0
    friction: {viscous: 2.0, coulomb: 0.5}
  - {name: B, inertia: 0.4}
observers:
  reaction_force:
    cutoff: 200.0      # rad/s
    gravity: 9.81
  velocity: {cutoff: 1.0}
"""


def test_a_logs_force_columns_are_the_plants_truth_where_it_has_one(tmp_path):
    """write_log (simulate --log) drops the F_ columns of a plant without
    truth (NaN in every row), and keeps those of a run that blew up (its
    truth until then), as the harness's --log writes them."""
    from fmcc.logs import write_log
    columns = ["t", "role", "q_A", "I_A", "F_A"]
    table = np.array([[0.0, 0, 0.0, 1.0, 2.0], [1e-4, 0, 1e-6, 1.0, 2.5], [2e-4, 0, np.nan, np.nan, np.nan]])
    kept, dropped = tmp_path / "kept.csv", tmp_path / "dropped.csv"
    write_log(kept, columns, table)
    assert kept.read_text().splitlines()[0] == "t,role,q_A,I_A,F_A"
    assert kept.read_text().splitlines()[3].endswith(",nan,nan,nan")
    none = table.copy()
    none[:, 4] = np.nan
    write_log(dropped, columns, none)
    assert dropped.read_text().splitlines()[0] == "t,role,q_A,I_A"
