"""Limits from the URDF (docs/robots.md, "Limits from the URDF"): a joint's
``<limit>`` becomes a virtual_position limit (and, opted in, a
motor_velocity limit) with its source line, and its effort the motor's
current limit; the spec overrides or excludes them."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import yaml

from conftest import run_in_process
from fmcc.schemes.function_modes.resolve.resolve import resolve
from fmcc.schemes.function_modes.spec import Spec
from fmcc.spec.load import validate
from fmcc.spec.yamlload import read_yaml_text

HERE = Path(__file__).resolve().parent
INVALID = HERE / "invalid"
PANDA = HERE / "specs" / "panda_reach.yaml"


def _limit_line(urdf: Path, joint: str) -> int:
    """The line of ``joint``'s <limit> element, read from the text."""
    lines = urdf.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if f'<joint name="{joint}"' in line)
    return next(i for i in range(start, len(lines)) if "<limit" in lines[i]) + 1


def _case(tmp_path: Path, edit=None) -> Path:
    """valid.yaml (two-link URDF arm) beside its URDF, ``edit`` applied to its data."""
    shutil.copy(INVALID / "two_link.urdf", tmp_path / "two_link.urdf")
    data = yaml.safe_load((INVALID / "valid.yaml").read_text())
    if edit is not None:
        edit(data)
    spec = tmp_path / "case.yaml"
    spec.write_text(yaml.safe_dump(data, sort_keys=False))
    return spec


def _urdf(data: dict) -> dict:
    return data["arm_types"][0]["urdf"]


def _report(spec: Path) -> dict:
    result = run_in_process("check", spec, "--json")
    assert result.returncode == 0, result.stderr + result.stdout
    return json.loads(result.stdout)


def _ir(spec: Path):
    return resolve(validate(read_yaml_text(spec.read_text(), str(spec)), Spec), spec.parent)


def test_urdf_position_limits_are_limits_with_their_source(tmp_path):
    spec = _case(tmp_path)
    limits = {l["name"]: l for l in _report(spec)["limits"]}
    assert sorted(limits) == ["elbow_position_A", "shoulder_position_A"]
    shoulder, elbow = limits["shoulder_position_A"], limits["elbow_position_A"]
    assert (shoulder["kind"], shoulder["target"], shoulder["lower"], shoulder["upper"]) == \
        ("virtual_position", "shoulder_A", -2.0, 2.0)
    assert (elbow["target"], elbow["lower"], elbow["upper"]) == ("elbow_A", -2.5, -0.2)
    urdf = tmp_path / "two_link.urdf"
    for limit, joint in ((shoulder, "shoulder"), (elbow, "elbow")):
        file, line = limit["source"].rsplit(":", 1)
        assert Path(file).resolve() == urdf.resolve() and int(line) == _limit_line(urdf, joint)
    # after the spec's own limits (none here), in chain order
    assert (shoulder["priority"], elbow["priority"]) == (1, 2)
    text = run_in_process("check", spec).stdout
    assert f"from two_link.urdf:{_limit_line(urdf, 'elbow')}" in text


def test_a_spec_limit_on_the_same_joint_replaces_the_urdfs(tmp_path):
    def edit(data):
        data["limits"] = [{"name": "elbow_box", "kind": "virtual_position", "target": "elbow_A",
                           "lower": -1.0, "upper": -0.3, "priority": 5,
                           "gains": {"K_p": 50.0, "K_v": 15.0}}]
    limits = {l["name"]: l for l in _report(_case(tmp_path, edit))["limits"]}
    assert sorted(limits) == ["elbow_box", "shoulder_position_A"]
    assert (limits["elbow_box"]["lower"], limits["elbow_box"]["upper"]) == (-1.0, -0.3)
    assert "source" not in limits["elbow_box"]
    assert limits["shoulder_position_A"]["priority"] == 6      # after the spec's largest


def test_an_excluded_urdf_limit_is_gone_and_a_wrong_name_is_located(tmp_path):
    spec = _case(tmp_path, lambda d: _urdf(d).update(limits={"exclude": ["shoulder_position"]}))
    assert [l["name"] for l in _report(spec)["limits"]] == ["elbow_position_A"]
    spec = _case(tmp_path, lambda d: _urdf(d).update(limits={"exclude": ["shoulder_pos"]}))
    result = run_in_process("check", spec)
    assert result.returncode == 2
    assert "no limit 'shoulder_pos' is read from the URDF (did you mean 'shoulder_position'?)" in result.stderr


def test_position_false_and_velocity_opt_in(tmp_path):
    spec = _case(tmp_path, lambda d: _urdf(d).update(limits={"position": False, "velocity": True}))
    limits = _report(spec)["limits"]
    assert [(l["name"], l["kind"], l["target"], l["lower"], l["upper"]) for l in limits] == [
        ("shoulder_velocity_A", "motor_velocity", "shoulder_A", -3.0, 3.0),
        ("elbow_velocity_A", "motor_velocity", "elbow_A", -3.0, 3.0)]
    assert limits[1]["source"].endswith(f"two_link.urdf:{_limit_line(tmp_path / 'two_link.urdf', 'elbow')}")


def test_both_limits_of_a_joint_share_the_position_limits_slot(tmp_path):
    """A joint's position and velocity limits share a row: engaged together
    they take one slot, held by the position limit (a joint held at its
    position bound has zero speed; docs/design-choices.md). Until issue 28
    no function could make room for the second, and check exited 1."""
    spec = _case(tmp_path, lambda d: _urdf(d).update(limits={"velocity": True}))
    report = _report(spec)
    limits = {l["name"]: l for l in report["limits"]}
    assert limits["shoulder_velocity_A"]["held_by"] == "shoulder_position_A"
    assert limits["elbow_velocity_A"]["held_by"] == "elbow_position_A"
    assert "held_by" not in limits["shoulder_position_A"]
    pair = next(e for e in report["fallbacks"]
                if e["exceptions"] == ["shoulder_position_A", "shoulder_velocity_A"])
    assert pair["rank_ok"] and pair["held_by"] == {"shoulder_velocity_A": "shoulder_position_A"}
    # one function displaced for the two, listed for each
    assert len(set(pair["displaced"])) == 1 and len(pair["kept"]) == len(report["layers"]["f"]) - 1
    assert all(e["rank_ok"] for e in report["fallbacks"])
    assert ("shoulder_velocity_A is held by shoulder_position_A's hold"
            in run_in_process("check", spec).stdout)


def test_effort_gives_the_current_limit_unless_the_spec_gives_one(tmp_path):
    def edit(data):
        _urdf(data)["motor"] = {"inertia": 0.1, "torque_constant": 2.0}
    spec = _case(tmp_path, edit)
    ir = _ir(spec)
    assert [(m.name, m.current_limit) for m in ir.motors] == [("shoulder_A", 5.0), ("elbow_A", 5.0)]
    # check says where each came from: the <limit> with the effort
    urdf = tmp_path / "two_link.urdf"
    motors = {m["name"]: m for m in _report(spec)["motors"]}
    for motor, joint in (("shoulder_A", "shoulder"), ("elbow_A", "elbow")):
        file, line = motors[motor]["current_source"].rsplit(":", 1)
        assert Path(file).resolve() == urdf.resolve() and int(line) == _limit_line(urdf, joint)
    assert f"elbow_A          5 A  from two_link.urdf:{_limit_line(urdf, 'elbow')}" in \
        run_in_process("check", spec).stdout
    given = _case(tmp_path)
    assert [m.current_limit for m in _ir(given).motors] == [10.0, 10.0]   # given: kept
    assert all("current_source" not in m for m in _report(given)["motors"])

    def no_effort(data):
        edit(data)
        _urdf(data)["limits"] = {"effort": False}
    result = run_in_process("check", _case(tmp_path, no_effort))
    assert result.returncode == 2 and "give motor.current_limit" in result.stderr


def test_panda_reach_limits_from_the_urdf_and_its_overrides(tmp_path):
    """panda_reach keeps joint 7's URDF limit and excludes joint 1's (out of
    the hand's reach, docs/robots.md); a copy that keeps both checks."""
    text = PANDA.read_text()
    exclude = "exclude: [panda_joint1_position], "
    assert exclude in text
    ir = _ir(PANDA)
    assert [l.name for l in ir.limits if l.source] == ["panda_joint7_position_A"] and len(ir.limits) == 6
    seven = ir.limits[-1]
    assert (seven.lower, seven.upper, seven.tolerance, seven.K_p, seven.K_v) == (-2.8973, 2.8973, 0.03, 600.0, 70.0)
    # the currents from the efforts: 87 N m and 12 N m over 5 N m/A
    assert [round(m.current_limit, 9) for m in ir.motors] == [17.4] * 4 + [2.4] * 3
    copy = tmp_path / "panda_keep.yaml"
    copy.write_text(text.replace(exclude, ""))
    report = _report(copy)
    assert [(role["rank"], role["rank_ok"]) for role in report["roles"]] == [(7, True)]
    from_urdf = {l["name"]: l for l in report["limits"] if "source" in l}
    assert sorted(from_urdf) == ["panda_joint1_position_A", "panda_joint7_position_A"]
    for name, limit in from_urdf.items():
        file, line = limit["source"].rsplit(":", 1)
        assert file.endswith("panda_description/urdf/panda.urdf")
        assert int(line) == _limit_line(Path(file), name.split("_position")[0])
        assert re.search(r'lower="-2\.8973"', Path(file).read_text().splitlines()[int(line) - 1])
    assert [from_urdf[n]["priority"] for n in sorted(from_urdf)] == [6, 7]   # after the spec's 1-5
    priorities = [l["priority"] for l in report["limits"]]
    assert len(set(priorities)) == len(priorities) == 7
    assert not [e for e in report["fallbacks"] if not e["rank_ok"]]
