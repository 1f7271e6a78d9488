"""fmcc's URDF kinematics against an independent oracle, Pinocchio.

For every serial chain of example-robot-data (a robot-description package
this project did not write): from each URDF's root link to each link with
no children. Pinocchio reads the same file with its own parser (urdfdom);
fmcc's forward kinematics (:mod:`fmcc.robots.kinematics`, through the same
ASTs the IR holds, turned into CasADi) must agree at random configurations
within the joint limits, with a random placement in the world and a random
frame fixed in the tip link, to 1e-12 absolute (metre-scale values):

* the tip's position and the nine entries of its rotation matrix;
* the ZYX Euler angles against ``pinocchio.rpy.matrixToRpy`` (away from
  their singularity, |cos pitch| > 1e-3, where they are defined well enough
  to compare);
* the Jacobian of the position against Pinocchio's frame Jacobian (linear
  part, world-aligned), and the Jacobian of the Euler angles through the
  angular velocity: E(rpy)·∂rpy/∂q = Rrefᵀ·J_ω, which holds everywhere and
  does not amplify rounding near the singularity as E⁻¹ would; relative to
  max(1, |∂rpy/∂q|), which grows as 1/cos(pitch) there and carries a
  rounding error of its own size.

A chain fmcc refuses (a mimic joint, a floating or planar joint) is skipped
with its reason counted; a chain with no movable joint has nothing to
compare. The test fails if a chain is refused for another reason, or if too
few chains were compared. ``python tests/robots/test_pinocchio_oracle.py``
prints the figures.
"""

from __future__ import annotations

import collections
import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from fmcc.robots import kinematics  # noqa: E402
from fmcc.robots.packages import package_directory  # noqa: E402
from fmcc.robots.urdf import ChainError, chain, read_robot  # noqa: E402
from fmcc.spec import expr  # noqa: E402

TOLERANCE = 1e-12
ROBOTS = package_directory("example-robot-data") / "robots"
#: fmcc's reasons to refuse a chain that the oracle counts as a skip
EXPECTED_REFUSALS = ("mimics joint", "is floating", "is planar")


def _fmcc_function(joints, placement, offset, reference) -> ca.Function:
    """q → (p, R row-major, rpy, ∂p/∂q, ∂rpy/∂q) from fmcc's ASTs."""
    movable = [j for j in joints if j.type != "fixed"]
    index = {j.name: k for k, j in enumerate(movable)}
    pose = kinematics.chain_pose(joints, lambda j: f"q{index[j.name]}", placement, offset)
    R_rel = kinematics.relative_rotation(reference, pose.R)
    q = ca.SX.sym("q", len(movable))
    env = {f"q{k}": q[k] for k in range(len(movable))}
    memo: dict = {}
    convert = lambda values: ca.vertcat(*[expr.to_casadi(n, env, memo) for n in kinematics.nodes(values)])
    p = convert(pose.p)
    R = convert([v for row in pose.R for v in row])
    rpy = ca.vertcat(*[expr.to_casadi(n, env, memo) for n in kinematics.euler_zyx(R_rel)])
    return ca.Function("fk", [q], [p, R, rpy, ca.jacobian(p, q), ca.jacobian(rpy, q)])


def _random_pose(rng) -> tuple[list[float], list[float]]:
    return list(rng.uniform(-1, 1, 3)), list(rng.uniform(-math.pi, math.pi, 3))


def _se3(xyz, rpy):
    return pin.SE3(np.array(kinematics.rpy_matrix(*rpy)), np.array(xyz))


def _sample(joint, rng, count):
    """Joint values within the URDF limits (continuous and unlimited: ±π)."""
    limit = joint.limit
    lower, upper = -math.pi, math.pi
    if joint.type != "continuous" and limit is not None and limit.lower is not None \
            and limit.upper is not None and limit.lower < limit.upper:
        lower, upper = max(limit.lower, -math.pi), min(limit.upper, math.pi)
    return rng.uniform(lower, upper, count)


def compare_chain(path: Path, model, robot, tip: str, rng, count: int) -> dict:
    joints = chain(robot, robot.roots()[0], tip)
    movable = [j for j in joints if j.type != "fixed"]
    if not movable:
        return {"joints": 0}
    placement_xyz, placement_rpy = _random_pose(rng)
    offset_xyz, offset_rpy = _random_pose(rng)
    reference_rpy = list(rng.uniform(-math.pi, math.pi, 3))
    placement = kinematics.fixed(placement_xyz, placement_rpy)
    offset = kinematics.fixed(offset_xyz, offset_rpy)
    reference = np.array(kinematics.rpy_matrix(*reference_rpy))
    f = _fmcc_function(joints, placement, offset, kinematics.rpy_matrix(*reference_rpy))
    thetas = np.array([_sample(j, rng, count) for j in movable])       # n × count
    p_f, R_f, rpy_f, Jp_f, Jrpy_f = (np.array(out) for out in f.map(count)(thetas))
    n = len(movable)       # the mapped Jacobians are 3 × (n·count), sample k at k·n
    # the oracle: a frame at the tip offset, placed in the world by hand
    link_frame = model.frames[model.getFrameId(tip, pin.BODY)]
    frame = pin.Frame("fmcc_oracle_tip", link_frame.parentJoint, model.getFrameId(tip, pin.BODY),
                      link_frame.placement * _se3(offset_xyz, offset_rpy), pin.OP_FRAME)
    model = model.copy()
    fid = model.addFrame(frame)
    data = model.createData()
    world = _se3(placement_xyz, placement_rpy)
    worst = {"fk": 0.0, "jacobian": 0.0, "rpy": 0.0, "rpy_jacobian": 0.0, "largest_rpy_jacobian": 0.0}
    near_singular = 0
    ids = [model.getJointId(j.name) for j in movable]
    for k in range(count):
        q = pin.neutral(model)
        for jid, value in zip(ids, thetas[:, k]):
            joint = model.joints[jid]
            if joint.nq == 2:                     # continuous: (cos, sin)
                q[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
            else:
                q[joint.idx_q] = value
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        oMf = world * data.oMf[fid]
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        cols = [model.joints[jid].idx_v for jid in ids]
        J_lin = world.rotation @ J[:3, cols]
        J_ang = world.rotation @ J[3:, cols]
        Jp = Jp_f[:, k * n:(k + 1) * n]
        Jr = Jrpy_f[:, k * n:(k + 1) * n]
        worst["fk"] = max(worst["fk"], np.abs(p_f[:, k] - oMf.translation).max(),
                          np.abs(R_f[:, k] - oMf.rotation.reshape(9)).max())
        worst["jacobian"] = max(worst["jacobian"], np.abs(Jp - J_lin).max())
        roll, pitch, yaw = rpy_f[:, k]
        E = np.array([[math.cos(yaw) * math.cos(pitch), -math.sin(yaw), 0.0],
                      [math.sin(yaw) * math.cos(pitch), math.cos(yaw), 0.0],
                      [-math.sin(pitch), 0.0, 1.0]])
        # ∂rpy/∂q grows as 1/cos(pitch) near the singularity and carries a
        # rounding error of its own size: the check is relative to it there
        scale = max(1.0, np.abs(Jr).max())
        worst["rpy_jacobian"] = max(worst["rpy_jacobian"],
                                    np.abs(E @ Jr - reference.T @ J_ang).max() / scale)
        worst["largest_rpy_jacobian"] = max(worst["largest_rpy_jacobian"], scale)
        if abs(math.cos(pitch)) > 1e-3:
            expected = pin.rpy.matrixToRpy(reference.T @ oMf.rotation)
            wrapped = (rpy_f[:, k] - expected + math.pi) % (2 * math.pi) - math.pi
            worst["rpy"] = max(worst["rpy"], np.abs(wrapped).max())
        else:
            near_singular += 1
    return {"joints": n, "near_singular": near_singular, **worst}


def oracle(files, count: int, seed: int = 20250816) -> dict:
    """Compare every root → leaf chain of ``files``; the figures."""
    rng = np.random.default_rng(seed)
    skipped: collections.Counter = collections.Counter()
    results = []
    for path in files:
        robot = read_robot(path)
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as error:
            skipped[f"Pinocchio cannot read it: {str(error)[:60]}"] += 1
            continue
        roots = robot.roots()
        if len(roots) != 1:
            skipped["not one root link"] += 1
            continue
        for tip in robot.leaves():
            try:
                result = compare_chain(path, model, robot, tip, rng, count)
            except ChainError as error:
                reason = next((r for r in EXPECTED_REFUSALS if r in error.message), None)
                assert reason is not None, f"{path.name} → {tip}: {error.message}"
                skipped[f"refused: {reason}"] += 1
                continue
            if result["joints"] == 0:
                skipped["no movable joint"] += 1
                continue
            results.append((f"{path.relative_to(ROBOTS)} → {tip}", result))
    worst = {key: max((r[key] for _, r in results), default=0.0)
             for key in ("fk", "jacobian", "rpy", "rpy_jacobian", "largest_rpy_jacobian")}
    return {"chains": len(results), "skipped": dict(skipped), "worst": worst, "results": results,
            "joints": max((r["joints"] for _, r in results), default=0),
            "near_singular": sum(r["near_singular"] for _, r in results)}


def _assert_agrees(figures: dict) -> None:
    bad = [(name, r) for name, r in figures["results"]
           if max(r["fk"], r["jacobian"], r["rpy"], r["rpy_jacobian"]) > TOLERANCE]
    assert not bad, f"{len(bad)} chains disagree with Pinocchio, e.g. {bad[:3]}"


def test_arms_agree_with_pinocchio():
    """A few arms, 100 configurations each (the default tier)."""
    files = [ROBOTS / "panda_description/urdf/panda.urdf", ROBOTS / "ur_description/urdf/ur5_robot.urdf",
             ROBOTS / "kinova_description/robots/kinova.urdf"]
    figures = oracle(files, 100)
    assert figures["chains"] >= 3
    _assert_agrees(figures)


@pytest.mark.slow
def test_every_serial_chain_of_example_robot_data_agrees_with_pinocchio():
    """Every URDF of the package, every root → leaf chain, 1,000 configurations."""
    figures = oracle(sorted(ROBOTS.rglob("*.urdf")), 1000)
    assert figures["chains"] >= 100, figures["skipped"]
    _assert_agrees(figures)


if __name__ == "__main__":
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    figures = oracle(sorted(ROBOTS.rglob("*.urdf")), count)
    print(f"chains compared: {figures['chains']} (up to {figures['joints']} movable joints), "
          f"{count} configurations each; skipped: {figures['skipped']}")
    print(f"samples near the Euler singularity (angles not compared): {figures['near_singular']}")
    print("worst |error|: " + ", ".join(f"{k} {v:.3g}" for k, v in figures["worst"].items()))
