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

The model is emitted into the generated directory as ``NAME.xml`` (rather than
built on demand) so that it is reviewable, loadable without fmcc
(``python -m mujoco.viewer --mjcf generated/NAME/NAME.xml``) and covered by
the byte-identical golden test; every number is Python's shortest round-trip
``repr``, so the same spec gives the same bytes.
"""

from __future__ import annotations

from fmcc.schemes.virtual_arms.ir import VarmSystem

#: the links' drawn thickness (m); visual only (geoms carry no mass here)
LINK_RADIUS = 0.02


def number(value: float) -> str:
    """Shortest round-trip decimal of a float (deterministic, exact)."""
    return repr(float(value))


def vector(*values: float) -> str:
    return " ".join(number(v) for v in values)


def mjcf(system: VarmSystem, preamble: str = "") -> str:
    """The MJCF text of ``system``'s arm; ``preamble`` becomes a leading comment."""
    lines = []
    if preamble:
        lines.append(f"<!-- {preamble} -->")
    lines += [
        f'<mujoco model="{system.name}">',
        '  <compiler angle="radian" inertiafromgeom="false"/>',
        f'  <option timestep="{number(system.step)}" integrator="RK4" gravity="{vector(0.0, -system.gravity if system.gravity else 0.0, 0.0)}">',
        '    <flag contact="disable"/>',
        "  </option>",
        "  <default>",
        '    <joint type="hinge" axis="0 0 1" damping="0" armature="0" frictionloss="0" limited="false"/>',
        f'    <geom type="capsule" size="{number(LINK_RADIUS)}" contype="0" conaffinity="0" mass="0"/>',
        '    <motor gear="1" ctrllimited="false" forcelimited="false"/>',
        "  </default>",
        "  <worldbody>",
    ]
    x = 0.0
    for k, link in enumerate(system.links):
        outer, inner = " " * (4 + 2 * k), " " * (6 + 2 * k)
        lines.append(f'{outer}<body name="{link.name}" pos="{vector(x, 0.0, 0.0)}">')
        lines.append(f'{inner}<joint name="q{k + 1}"/>')
        lines.append(f'{inner}<inertial pos="{vector(link.center_of_mass, 0.0, 0.0)}" mass="{number(link.mass)}"'
                     f' diaginertia="{vector(link.inertia / 2, link.inertia / 2, link.inertia)}"/>')
        lines.append(f'{inner}<geom name="{link.name}" fromto="{vector(0.0, 0.0, 0.0, link.length, 0.0, 0.0)}"/>')
        for arm in system.arms:
            if arm.link == k:
                lines.append(f'{inner}<site name="{arm.name}" pos="{vector(arm.distance, 0.0, 0.0)}"/>')
        x = link.length
    for k in reversed(range(system.m)):
        lines.append(" " * (4 + 2 * k) + "</body>")
    lines.append("  </worldbody>")
    lines.append("  <actuator>")
    for k in range(system.m):
        lines.append(f'    <motor name="tau{k + 1}" joint="q{k + 1}"/>')
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"
