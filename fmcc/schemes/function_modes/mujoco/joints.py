"""Which MuJoCo joint stands for each of fmcc's motors, and how many MuJoCo
steps make a control sample: what the model's builder (model.py) and the
loop (loop.py) share. Light on purpose (the IR's dataclasses only): a warm
``simulate --plant mujoco`` reads them without SymPy or CasADi."""

from __future__ import annotations

from fmcc.schemes.function_modes.ir import SystemIR

#: MuJoCo steps per control sample (the spec's sample time)
MUJOCO_SUBSTEPS = 10


def own_joints(chains) -> dict[int, str]:
    """Real motor → the chain joint that is that motor's own: the first joint
    (over ``chains``, the IR's ChainIRs, in order) whose angle is exactly the
    motor's (coupling e_k, no offset), by its plant name ``JOINT_ARM``. The
    MuJoCo plant gives such a motor its joint's armature, damping and
    friction and no coupling; a motor without one drives a rotor of its own."""
    own: dict[int, str] = {}
    for chain in chains:
        for joint in chain.joints:
            coupling = joint.coupling
            if (coupling and joint.offset == 0 and sum(1 for c in coupling if c != 0) == 1
                    and max(coupling) == 1.0):
                own.setdefault(coupling.index(1.0), f"{joint.name}_{chain.arm}")
    return own


def motor_joints(ir: SystemIR) -> list[tuple[str, bool]]:
    """Each real motor's MuJoCo joint and whether it is a chain joint of its
    own (True, :func:`own_joints`) or a rotor (False)."""
    own = own_joints(ir.chains)
    return [(own[i], True) if i in own else (f"rotor_{name}", False) for i, name in enumerate(ir.r_names)]
