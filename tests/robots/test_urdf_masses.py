"""The plant's links from a URDF's <inertial> elements (issue 16;
docs/robots.md, "Masses from the URDF"): each link the chain moves becomes a
point mass at its centre of mass, which Pinocchio places where fmcc does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytestmark = pytest.mark.slow   # two analyses of a 7-joint URDF arm: 25 s

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "tests" / "robots" / "specs" / "panda_reach.yaml"


def test_every_moved_link_with_a_mass_is_a_point_mass_where_pinocchio_puts_its_centre():
    from fmcc.dual import value_and_jacobian
    from fmcc.robots.packages import resolve_reference
    from fmcc.schemes.function_modes.scheme import analyse
    ir = analyse(SPEC).ir
    urdf = resolve_reference("package://example-robot-data/robots/panda_description/urdf/panda.urdf",
                             SPEC.parent)
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    # the chain panda_link0 → panda_hand: joints 1–7 move links 1–7; the hand
    # is fixed to link 7 (Pinocchio merges it into joint 7's body)
    links = {l.name: l for l in ir.links}
    assert sorted(links) == sorted([f"panda_link{k}_A" for k in range(1, 8)] + ["panda_hand_A"])
    # Pinocchio keeps each joint's body inertia (the links fixed below it
    # merged in: joint 7 carries link 7, link 8 and the hand)
    bodies = {k: [f"panda_link{k}_A"] for k in range(1, 7)}
    bodies[7] = ["panda_link7_A", "panda_hand_A"]
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(-2.5, 2.5, 7)
        full = np.zeros(model.nq)
        full[:7] = q
        pin.forwardKinematics(model, data, full)
        for joint, names in bodies.items():
            masses = np.array([links[n].mass for n in names])
            centres = np.array([value_and_jacobian(list(links[n].position), ir.v_names, q)[0]
                                for n in names])
            inertia = model.inertias[model.getJointId(f"panda_joint{joint}")]
            assert masses.sum() == pytest.approx(inertia.mass, abs=1e-9)
            theirs = data.oMi[model.getJointId(f"panda_joint{joint}")].act(inertia.lever)
            ours = masses @ centres / masses.sum()
            worst = max(worst, float(np.max(np.abs(ours - theirs))))
    assert worst < 1e-12


def test_masses_false_leaves_the_links_out():
    from fmcc.schemes.function_modes.scheme import analyse
    ir = analyse(SPEC, ["arm_types[0].urdf.masses=false"]).ir
    assert ir.links == ()


def _without_fingers(urdf: Path) -> str:
    """The URDF's text without the finger links and joints: fmcc's chain
    leaves the links off it out, and Pinocchio's CRBA would carry them on
    the hand."""
    import xml.etree.ElementTree as ET
    tree = ET.parse(urdf)
    robot = tree.getroot()
    for element in list(robot):
        name = element.get("name", "")
        if element.tag in ("link", "joint") and "finger" in name:
            robot.remove(element)
    return ET.tostring(robot, encoding="unicode")


def test_the_plants_link_dynamics_are_pinocchios_crba_and_rnea_with_the_inertia_tensors():
    """M(q) of the plant less the rotors' diag(J) is the links' joint-space
    inertia, point masses and tensors, as Pinocchio's CRBA computes it from
    the same URDF, and the velocity terms h(q, q̇) are its RNEA's at zero
    acceleration and gravity: at 50 random states, each to 1e-12 of its
    largest entry. With point masses alone (the tensors left out) they are not."""
    import dataclasses
    from fmcc.robots.packages import resolve_reference
    from fmcc.schemes.function_modes.derive.plant import link_terms
    from fmcc.schemes.function_modes.scheme import analyse
    ir = analyse(SPEC).ir
    urdf = resolve_reference("package://example-robot-data/robots/panda_description/urdf/panda.urdf",
                             SPEC.parent)
    model = pin.buildModelFromXML(_without_fingers(urdf))
    assert model.nq == 7
    model.gravity.linear = np.zeros(3)
    data = model.createData()
    ours = link_terms(ir)
    point_masses = link_terms(dataclasses.replace(
        ir, links=tuple(dataclasses.replace(l, rotation=None, inertia=None) for l in ir.links)))
    rotors = np.diag(ir.simulation.plant_inertia)
    rng = np.random.default_rng(11)
    worst = {"M": 0.0, "h": 0.0}
    without = {"M": 0.0, "h": 0.0}
    for _ in range(50):
        q, v = rng.uniform(-2.5, 2.5, 7), rng.uniform(-2.0, 2.0, 7)
        theirs = pin.crba(model, data, q)
        theirs = {"M": np.triu(theirs) + np.triu(theirs, 1).T,   # CRBA fills the upper triangle
                  "h": pin.rnea(model, data, q, v, np.zeros(7))}
        for found, terms in ((worst, ours(q, v)), (without, point_masses(q, v))):
            for key, value in zip(("M", "h"), terms):
                value = np.array(value).reshape(theirs[key].shape) - (rotors if key == "M" else 0)
                error = np.max(np.abs(value - theirs[key])) / np.max(np.abs(theirs[key]))
                found[key] = max(found[key], float(error))
    assert worst["M"] < 1e-12 and worst["h"] < 1e-12, worst
    assert without["M"] > 1e-3 and without["h"] > 1e-3, without   # the test sees the tensors
