"""The modal interference matrix of a role's whole loop (issue 31;
docs/stability.md, "Modal interference").

The method's promise is that the DOB decouples the modes: a function's
reference moves its own mode and no other. The per-mode analysis takes the
promise for granted. Here it is measured on the whole closed loop linearised
at the role's rest point (closed_loop.py): the plant's exact Jacobians, and the
reference controller (the oracle of the generated C) differentiated by central
differences, now also in an acceleration added to each function's command.

**Inputs and outputs.** Input j is an acceleration added to function j's
command u_j, the mode's acceleration reference (eq. 8): the signal the DOB is
to make the mode's acceleration, and no other's. Output i is mode i's position
x_F,i (the row of fTr times δq), whatever its kind controls. G(e^{jωT}) is the
sampled loop's response from the inputs to the outputs, every function's law
closed, and the interference of mode j on mode i is ``|G_ij / G_ii|``: the
response of mode i to mode j's acceleration reference, against its response to
its own. It is dimensionless between modes of one unit (a bilateral pair's
differential and common modes, both in m), and in mode i's unit per mode j's
otherwise; the role's peak (``check --json``'s ``interference_peak``) is taken
over the pairs of one unit. A reference of a function's law enters u_j through a constant
(K_p for a position law, K_f for a force law), so a run that moves a reference
on a sine measures a column of G, scaled by that constant: that is how the
tests hold G to the generated C.

**The band.** Up to half the Nyquist frequency, the band in which the
linearised responses are checked against the generated C run on swept sines
(tests/function_modes/test_interference.py): above it the zero-order hold's
phase and the measurement's window leave little to compare.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from fmcc.schemes.function_modes.analysis.closed_loop import (Linearisation, RestPoint, central_differences, hold,
                                                              link_parts, loop_parts, sampled_loop)
from fmcc.schemes.function_modes.analysis.frequency import modal_frequency_response
from fmcc.schemes.function_modes.reference.step import ReferenceController
from fmcc.spec.numeric import require_finite

#: frequencies on the grid (log-spaced, 0.01 rad/s to half the Nyquist frequency)
POINTS = 400


@dataclass(frozen=True)
class Interference:
    """A role's responses from its inputs to its outputs at its rest point
    (the module docstring)."""
    role: int
    #: the role's functions, in its priority order (G's rows and columns)
    functions: tuple[int, ...]
    #: whether the controller linearised had its DOB on
    dob: bool
    #: rad/s
    omega: np.ndarray
    #: (len(omega), N, N): G[k, i, j] is output i's response to input j
    G: np.ndarray
    #: each function's unit (its ``unit:``), for :meth:`peak`
    units: tuple[str, ...] = ()

    def ratios(self) -> np.ndarray:
        """|G_ij / G_ii| at every frequency, (len(omega), N, N); the
        diagonal is 1 (0 where G_ii is 0)."""
        diagonal = np.abs(np.diagonal(self.G, axis1=1, axis2=2))[:, :, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            R = np.where(diagonal > 0, np.abs(self.G) / diagonal, 0.0)
        return R

    def off_diagonal(self) -> np.ndarray:
        """:meth:`ratios` with the diagonal NaN: the interference of each
        mode on each other mode."""
        R = self.ratios()
        N = len(self.functions)
        R[:, np.arange(N), np.arange(N)] = np.nan
        return R

    def peak(self) -> tuple[float, float, int, int] | None:
        """(the largest off-diagonal ratio between modes of one unit, its
        frequency in Hz, i, j); None where no two modes share a unit. A
        ratio of a mode in rad to one in m is in rad/m, and a largest of
        such would depend on the units chosen (as plan/steps.py's figures,
        it compares modes of one unit only)."""
        N = len(self.functions)
        units = self.units or ("",) * N
        same = np.array([[units[i] == units[j] and i != j for j in range(N)] for i in range(N)])
        if not same.any():
            return None
        R = np.where(same[None], self.off_diagonal(), -np.inf)
        k, i, j = np.unravel_index(int(np.argmax(R)), R.shape)
        return float(R[k, i, j]), float(self.omega[k] / (2 * math.pi)), int(i), int(j)


def band(T: float, points: int = POINTS) -> np.ndarray:
    """The grid (rad/s) of :class:`Interference`: up to half the Nyquist frequency."""
    return np.logspace(-2, math.log10(math.pi / (2 * T)), points)


class _Injected(ReferenceController):
    """The reference controller with ``injected[f]`` added to the command of
    each function f (the module docstring's inputs)."""

    def __init__(self, ir, tuning):
        super().__init__(ir, tuning)
        self.coulomb = np.zeros(ir.M)
        self.injected = np.zeros(len(ir.functions))

    def function_command(self, f: int, x, dx, force, ref, latched) -> float:
        return super().function_command(f, x, dx, force, ref, latched) + self.injected[f]


def injected_controller(linear: Linearisation, dob: bool) -> _Injected:
    """The linearisation's controller (no limits, no Coulomb friction) with
    its inputs, and its DOB on or off."""
    ir = linear.controller.ir
    return _Injected(dataclasses.replace(ir, observers=dataclasses.replace(ir.observers, dob_enabled=dob)),
                     linear.tuning)


def interference(linear: Linearisation, point: RestPoint, dob: bool | None = None,
                 omega: np.ndarray | None = None) -> Interference:
    """The interference responses of a role at its rest point (see the
    module docstring), with the DOB as the spec has it (``dob`` None) or
    on or off (where the spec's is off, "on" is the controller the spec
    would be with it: the same filters' cutoff)."""
    ir = linear.ir
    dob = bool(ir.observers.dob_enabled) if dob is None else dob
    controller = injected_controller(linear, dob)
    parts = loop_parts(linear, point)
    M, T = ir.M, parts.T
    functions = tuple(ir.roles[point.role].functions)
    N = len(functions)
    state = linear.at_rest(point.P, linear.K_t * point.current, point.role, point.latched)
    s0 = np.concatenate([state.z_v, state.w_dis, state.w_reac])
    q0 = point.P[:M]

    def step(s, q, d):
        trial = state.copy()
        trial.z_v, trial.w_dis, trial.w_reac = s[:M].copy(), s[M:2 * M].copy(), s[2 * M:].copy()
        controller.injected[list(functions)] = d
        out = controller._step(trial, q, point.ref, -np.ones(N, int))
        return np.concatenate([out.current, trial.z_v, trial.w_dis, trial.w_reac])

    filters = 3 * M
    # the inputs' columns; the filters' and angles' are loop_parts' where
    # the DOB is the spec's (0.35 s a role on grasp18), else computed here
    D_d = central_differences(lambda d: step(s0, q0, d), np.zeros(N), linear=N)    # added to the commands
    require_finite(parts.what, "the controller's linearisation in its inputs", D_d)
    if dob != bool(ir.observers.dob_enabled):
        D = central_differences(lambda x: step(x[:filters], x[filters:], np.zeros(N)), np.concatenate([s0, q0]),
                                linear=filters)
        require_finite(parts.what, "the controller's linearisation", D)
        whole = parts if parts.unlinked is None else parts.unlinked
        parts = link_parts(ir, dataclasses.replace(whole, G_s=D[:M, :filters],
                                                   G_q=D[:M, filters:], H_s=D[M:, :filters], H_q=D[M:, filters:]))
    A = sampled_loop(parts)
    Bd = hold(*parts.continuous(), T, parts.what)[1]
    # the inputs enter the currents and filters of this sample; a delayed
    # link's history of filters (closed_loop.linked) takes them a sample on
    history = np.zeros((parts.H_s.shape[0] - filters, N))
    B = np.vstack([Bd @ D_d[:M], D_d[M:], history])
    # the outputs: the modes' positions, fTa x_a(q), whose Jacobian is T_F (eq. 7)
    Y = np.zeros((N, A.shape[0]))
    Y[:, :M] = controller.kinematics(q0)[1][list(functions)]
    omega = band(T) if omega is None else omega
    G = modal_frequency_response(A, B, Y, np.zeros((N, N)), T, omega)
    return Interference(point.role, functions, dob, omega, G, tuple(ir.functions[k].unit for k in functions))
