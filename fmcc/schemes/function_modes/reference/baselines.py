"""A baseline a control engineer would accept beside "DOB off" (issue 29):
computed torque with the functions' own PD laws, and no DOB.

"DOB off" (``observers.disturbance.enabled: false``) leaves each motor with
τ = J_n q̈_ref alone and so removes all model-based decoupling: the links'
coupled inertia, their velocity terms and gravity all act as disturbance.
The textbook alternative to a DOB is inverse dynamics with the model one
has (Spong, Hutchinson and Vidyasagar, *Robot Modeling and Control*, 2nd
ed., §9.3 "Inverse dynamics"; Siciliano et al., *Robotics*, §8.5):

    τ = M̂(q) q̈_ref + ĥ(q, q̇̂) + ĝ(q) + the identified friction(q̇̂)

with q̈_ref the accelerations the function controllers and eq. (8) ask for
(the same PD laws and priorities as the paper's controller), M̂, ĥ, ĝ the
nominal model's (derive/plant.py, ``model_terms``: the motors' nominal
inertias J_n and the spec's links, without the plant's ``link_mass_factor``)
and q̇̂ the controller's pseudo-derivative. The free bodies (the grasped
object) are not in the model: their forces reach the motors through the
contacts, and the force functions feed back the same reaction-force
observer's estimate as with the DOB, so that the comparison differs only in
how the motion is decoupled.

The baseline runs on the NumPy reference only (``benchmarks/baselines.py``):
the generated C has the paper's controller, not this one.
"""

from __future__ import annotations

import numpy as np

from fmcc.schemes.function_modes.derive.plant import model_terms
from fmcc.schemes.function_modes.reference.step import ReferenceController


class ComputedTorque(ReferenceController):
    """The reference controller with the DOB replaced by inverse dynamics."""

    def __init__(self, ir, tuning):
        if ir.simulation is None:
            raise ValueError("computed torque takes its links' model from the simulation section")
        super().__init__(ir, tuning)
        self.model = model_terms(ir)

    def torque_reference(self, accel, tau_dis, q_r, dq) -> np.ndarray:
        mass, bias, gravity = (np.asarray(v, dtype=float) for v in self.model(q_r, dq))
        return mass @ accel + bias.ravel() + gravity.ravel() + self.friction(dq)
