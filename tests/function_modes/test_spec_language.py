"""Arm types and instances, twin drives, virtual_order, named modes, limit
targets: the spec language that lets grasp18 be written without matrices."""

from __future__ import annotations

import pytest
import yaml

from fmcc.errors import SpecError
from fmcc.schemes.function_modes.resolve.resolve import resolve
from fmcc.schemes.function_modes.spec import Spec
from fmcc.spec.load import validate
from fmcc.spec.yamlload import read_yaml_text

BASE = """
fmcc: 1
name: two_arms
sample_time: 0.001
constants: {l: 0.5}
arm_types:
  - name: joint
    parameters: [offset]
    motors:
      - {name: R, inertia: 0.1, torque_constant: 1.0, current_limit: 5.0}
      - {name: L, inertia: 0.1, torque_constant: 1.0, current_limit: 5.0}
    twin_drives: [{name: j, motors: [R, L], sum: s, diff: q}]
    virtual_order: [q, s]
    coordinates: {x: offset + l*sin(q), s: s}
arms:
  - {name: A, type: joint, parameters: {offset: 0.0}}
  - {name: B, type: joint, parameters: {offset: 1.0}}
modes: {spread: x_B - x_A}
functions:
  - {name: keep_spread, kind: rigid_coupling, mode: spread, gains: {K_p: 1.0, K_v: 1.0}}
  - {name: centre, kind: position, mode: x_A + x_B, gains: {K_p: 1.0, K_v: 1.0}}
  - {name: sA, kind: velocity, mode: s_A, gains: {K_v: 1.0}}
  - {name: sB, kind: velocity, mode: s_B, gains: {K_v: 1.0}}
limits:
  - {name: speed, kind: motor_velocity, targets: [R_A, L_B], lower: -1, upper: 1, priority: 3, gains: {K_v: 1.0}}
roles:
  - {name: work, functions: {keep_spread: 1, centre: 2, sA: 3, sB: 4}}
observers:
  disturbance: {cutoff: 10.0}
  reaction_force: {cutoff: 10.0}
  velocity: {cutoff: 10.0}
"""


def resolved(text: str):
    return resolve(validate(read_yaml_text(text, "t.yaml"), Spec))


def test_instances_rename_and_order():
    ir = resolved(BASE)
    assert ir.r_names == ("R_A", "L_A", "R_B", "L_B")
    assert ir.v_names == ("q_A", "s_A", "q_B", "s_B")          # virtual_order per instance
    assert [row for row in ir.vTr.tolist()] == [[1, -1, 0, 0], [1, 1, 0, 0], [0, 0, 1, -1], [0, 0, 1, 1]]
    assert ir.a_names == ("x_A", "s_A", "x_B", "s_B")
    spread = ir.functions[0].mode
    assert [float(c) for c in spread] == [-1, 0, 1, 0]          # the named mode, inlined
    assert [(l.name, l.priority) for l in ir.limits] == [("speed_R_A", 3), ("speed_L_B", 4)]


#: BASE's limits, with one more limit written with the given priority
OWN_LIMIT = ("  - {name: speed, kind: motor_velocity, targets: [R_A, L_B], lower: -1, upper: 1, priority: 3, "
             "gains: {K_v: 1.0}}\n")


@pytest.mark.parametrize("priority", [1, 2, 5])
def test_a_users_priorities_around_a_targets_list_are_kept(priority):
    text = BASE.replace(OWN_LIMIT, OWN_LIMIT + "  - {name: own, kind: motor_velocity, target: R_B, lower: -2, "
                        f"upper: 2, priority: {priority}, gains: {{K_v: 1.0}}}}\n")
    ir = resolved(text)
    priorities = {l.name: l.priority for l in ir.limits}
    assert priorities == {"speed_R_A": 3, "speed_L_B": 4, "own": priority}


def test_a_priority_inside_a_targets_lists_range_is_refused_saying_why():
    text = BASE.replace(OWN_LIMIT, OWN_LIMIT + "  - {name: own, kind: motor_velocity, target: R_B, lower: -2, "
                        "upper: 2, priority: 4, gains: {K_v: 1.0}}\n")
    with pytest.raises(SpecError) as raised:
        resolved(text)
    assert raised.value.path == ("limits", 1, "priority")
    assert ("limits 'speed_L_B' and 'own' have the same priority 4 ('speed' with 2 targets takes "
            "priorities 3 to 4") in raised.value.message


@pytest.mark.parametrize("change, words", [
    (("arms", 1, "type"), "unknown arm type"),
    (("arms", 1, "parameters"), "missing parameter 'offset'"),
    (("arm_types", 0, "virtual_order"), "virtual_order must list"),
    (("arm_types", 0, "twin_drives"), "duplicate twin drive name"),
    (("modes", "spread"), "linear combination"),
])
def test_mistakes_are_located(change, words):
    data = yaml.safe_load(BASE)
    path, where = change[:-1], change[-1]
    node = data
    for part in path:
        node = node[part]
    node[where] = {"type": "nothing", "parameters": {}, "virtual_order": ["q", "q"],
                   "twin_drives": [{"name": "j", "motors": ["R", "L"], "sum": "s", "diff": "q"}] * 2,
                   "spread": "x_A*x_B"}[where]
    with pytest.raises(SpecError) as info:
        resolved(yaml.safe_dump(data))
    assert words in info.value.message
    assert info.value.path[:len(path)] == tuple(path)
