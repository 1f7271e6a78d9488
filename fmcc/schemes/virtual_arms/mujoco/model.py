"""The MuJoCo model (MJCF) of a virtual-arm system's planar arm, from its spec.

An independent plant for the generated controller (issue 7, item 3): MuJoCo
derives the arm's dynamics from this rigid-body description with its own
algorithms (composite rigid body M, recursive Newton–Euler bias), so a closed
loop through it checks the controller against physics fmcc did not write.

The arm lies in the x–y plane; link k is a body whose frame sits at joint k
(at the distal end of link k − 1) with a hinge about z, so MuJoCo's qpos are
the paper's relative angles θ_k (φ_j = θ_1 + … + θ_j). Tables 1 and 2 give each
link's length L, mass, centre of mass (distance along the link) and moment of
inertia about the centre of mass; the body's ``inertial`` element carries them.
MuJoCo needs a full 3 × 3 inertia: the link is modelled as a lamina in the x–y
plane, I_xx = I_yy = I/2, I_zz = I (the perpendicular-axis theorem). Rotation
is only about z, a principal axis, so I_xx and I_yy never enter the dynamics.

Gravity is the spec's, along −y. Contacts are disabled (the links overlap when
joint 3 passes ±π in Fig. 3(a), as in the paper), joints have no damping,
armature or friction: all damping is the controller's Bⁱ. The integrator is
MuJoCo's RK4 at the spec's step; the joint torques enter as ``motor`` actuators
(gear 1, unlimited), one per joint, so ``ctrl`` = τ.

The model is built with MuJoCo's own ``mujoco.MjSpec`` and emitted into the
generated directory as ``NAME.xml`` (``MjSpec.to_xml``), rather than built on
demand, so that it is reviewable, loadable without fmcc (``python -m
mujoco.viewer --mjcf generated/NAME/NAME.xml``) and covered by the
byte-identical golden test. The loop loads that file: the plant simulated is
the one a user opens. MuJoCo's writer keeps 6 significant digits
(docs/mujoco.md, "The model file").
"""

from __future__ import annotations

from fmcc.schemes.virtual_arms.ir import VarmSystem

#: the links' drawn thickness (m); visual only (geoms carry no mass here)
LINK_RADIUS = 0.02


def model_spec(system: VarmSystem, comment: str = ""):
    """``system``'s arm as a ``mujoco.MjSpec``; ``comment`` is the file's first comment."""
    import mujoco
    spec = mujoco.MjSpec()
    spec.modelname = system.name
    spec.comment = comment.replace("--", "- -")   # XML comments may not hold "--"
    spec.compiler.degree = False
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.compiler.saveinertial = True   # the writer drops an inertial it did not compute
    spec.option.timestep = system.step
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0.0, -system.gravity if system.gravity else 0.0, 0.0]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.default.joint.type = mujoco.mjtJoint.mjJNT_HINGE
    spec.default.joint.axis = [0.0, 0.0, 1.0]
    spec.default.joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    spec.default.geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    spec.default.geom.size = [LINK_RADIUS, 0.0, 0.0]
    spec.default.geom.contype = spec.default.geom.conaffinity = 0
    spec.default.geom.mass = 0.0
    parent, x = spec.worldbody, 0.0
    for k, link in enumerate(system.links):
        body = parent.add_body(name=link.name, pos=[x, 0.0, 0.0])
        body.add_joint(name=f"q{k + 1}")
        body.explicitinertial = True
        body.ipos = [link.center_of_mass, 0.0, 0.0]
        body.mass = link.mass
        body.inertia = [link.inertia / 2, link.inertia / 2, link.inertia]
        body.add_geom(name=link.name, fromto=[0.0, 0.0, 0.0, link.length, 0.0, 0.0])
        for arm in system.arms:
            if arm.link == k:
                body.add_site(name=arm.name, pos=[arm.distance, 0.0, 0.0])
        parent, x = body, link.length
    for k in range(system.m):
        actuator = spec.add_actuator(name=f"tau{k + 1}", target=f"q{k + 1}",
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_motor()
        actuator.ctrllimited = actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    return spec


def mjcf(system: VarmSystem, preamble: str = "") -> str:
    """The MJCF text of ``system``'s arm (:func:`model_spec`, MuJoCo's writer);
    ``preamble`` becomes its first comment."""
    return model_spec(system, preamble).to_xml()
