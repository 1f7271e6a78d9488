"""Per-mode discrete-time stability and margins (issue 15; docs/stability.md).

The paper's method decouples the system into function modes, one per row of
fTr; with the DOB doing its work (nominal inertia) each mode is a double
integrator x'' = a. This module builds, for one mode, the closed loop exactly
as the generated C computes it at ``sample_time``:

* the plant: x'' = a − (k x + b ẋ)/m under a zero-order hold of a over one
  sample (k, b: a contact's stiffness and damping on the mode, 0 in free
  space; m: the mode's effective inertia, the diagonal entry of
  fTr⁻ᵀ J_n fTr⁻¹ at the nominal configuration);
* the pseudo-derivative z[k+1] = z + a_v (x − z), ẋ̂ = g_v (x − z);
* the DOB, in acceleration units: d̂ = w − g_d ẋ̂, w[k+1] = w + a_d (a + g_d ẋ̂ − w),
  fed back (a = u + d̂) when enabled;
* the reaction-force observer r[k+1] = r + a_f (a + g_f ẋ̂ − r), the mode's
  environment force f̂ = c m (g_f ẋ̂ − r): m (g_f ẋ̂ − r) is the force
  work-conjugate to the mode, and c = (fTa·fTaᵀ)ᵢᵢ is what the controller
  makes of it. The C feeds back eq. (4)'s f_F = fTa·f_a, with f_a = aTr⁻ᵀ τ̂
  (reference/step.py), and a conjugate force F on the role's modes is the
  torque τ = fTrᵀ F = aTrᵀ fTaᵀ F, so f_F = fTa·fTaᵀ F: c is 3 on grasp18's
  grasp and 2 on two_robot_1d's (issue 29);
* the law u = −k_x x − k_v ẋ̂ + k_f f̂ (the references and latched positions
  are constants and leave the loop unchanged): its coefficients per kind are
  the slopes of the kind's law (:mod:`fmcc.schemes.function_modes.kinds`,
  ``FunctionKind.linear``).

The analysis (NumPy, analysis/frequency.py; python-control is its test
oracle): the closed loop's poles and damping, the frequency responses of
the loop broken at the function controller's output u
(the acceleration reference; the DOB and the observers stay in the loop on
the plant's side), L = −u_law/u_injected, for the phase margin, and of the
closed loop from the reference, for the −3 dB bandwidth. The upper gain
margin is found on the closed loop's eigenvalues. Force-controlled kinds are
analysed twice, in free space and against the mode's contact stiffness (the
plant's springs and contacts, derive/plant.py, or
``numerics.contact_stiffness``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from fmcc.schemes.function_modes.analysis.expm import expm
from fmcc.schemes.function_modes.analysis.frequency import damping_ratios, siso_response
from fmcc.schemes.function_modes.kinds import KINDS

#: a pole this close to z = 1 is the free position of a mode whose law does
#: not control it (velocity, force in free space): marginal by design
FREE_POLE = 1e-7


@dataclass(frozen=True)
class ModeLoop:
    """What the closed loop of one mode depends on."""
    sample_time: float
    k_x: float
    k_v: float
    k_f: float
    inertia: float        # m, the mode's effective inertia
    stiffness: float      # k, 0 in free space
    a_v: float
    g_v: float
    a_d: float
    g_d: float
    a_f: float
    g_f: float
    dob: bool
    #: what the mode's reference sets (the bandwidth's output): "position"
    #: x, "velocity" ẋ̂, or "force" the contact force k x
    output: str = "position"
    #: c, the force the law sees per unit of the mode's conjugate force
    #: (fTa·fTaᵀ)ᵢᵢ (see the module docstring)
    force_gain: float = 1.0
    #: b, the contact's damping on the mode (with ``stiffness``)
    contact_damping: float = 0.0

    def open_loop(self):
        """(A, B, C, D) from the function controller's output u, injected, to
        the u the law computes; the state is (x, v, z, w, r): the plant, the
        pseudo-derivative, the DOB and the reaction-force observer. The DOB
        sits on the plant's side of the break: the loop is the function
        mode's, around the DOB-compensated motor (the paper's view)."""
        # every signal as a row over (x, v, z, w, r, u)
        x, v, z, w, r, u = np.eye(6)
        dq, d_hat, law = self._controller(x, z, w, r)
        a = u + (d_hat if self.dob else 0.0)
        rows = self._next(x, v, z, w, r, a, a)
        return rows[:, :5], rows[:, 5:], law[None, :5], law[None, 5:]

    def input_loop(self):
        """(A, B, C, D) from an acceleration injected at the plant's input
        (the current, in the mode's acceleration units) to the acceleration
        the controller commands there: the loop an engineer breaks at a
        drive's current, with the DOB and the observers inside the
        controller, fed its own command (margins.py does the same on the
        whole loop, per motor). A factor g on this loop is a true/nominal
        inertia ratio of 1/g on the mode."""
        x, v, z, w, r, e = np.eye(6)
        _, d_hat, law = self._controller(x, z, w, r)
        command = law + (d_hat if self.dob else 0.0)
        rows = self._next(x, v, z, w, r, e, command)
        return rows[:, :5], rows[:, 5:], command[None, :5], command[None, 5:]

    def _controller(self, x, z, w, r):
        """(ẋ̂, d̂, the law's u) as rows over the state."""
        dq = self.g_v * (x - z)
        d_hat = w - self.g_d * dq
        f_hat = self.force_gain * self.inertia * (self.g_f * dq - r)
        return dq, d_hat, -self.k_x * x - self.k_v * dq + self.k_f * f_hat

    def _next(self, x, v, z, w, r, a, command):
        """The next state's rows: the plant driven by ``a``, the observers
        fed ``command`` (the same signal unless the loop is broken between)."""
        T, s, beta = self.sample_time, self.stiffness / self.inertia, self.contact_damping / self.inertia
        dq = self.g_v * (x - z)
        # the plant x'' = a - s x - beta x', exact under the hold of a
        if s == 0 and beta == 0:
            x_next = x + T * v + T * T / 2 * a
            v_next = v + T * a
        else:
            block = np.zeros((3, 3))
            block[0, 1], block[1, 0], block[1, 1], block[1, 2] = 1.0, -s, -beta, 1.0
            E = expm(block * T)
            x_next = E[0, 0] * x + E[0, 1] * v + E[0, 2] * a
            v_next = E[1, 0] * x + E[1, 1] * v + E[1, 2] * a
        z_next = z + self.a_v * (x - z)
        w_next = w + self.a_d * (command + self.g_d * dq - w)
        r_next = r + self.a_f * (command + self.g_f * dq - r)
        return np.array([x_next, v_next, z_next, w_next, r_next])

    def closed_loop(self) -> np.ndarray:
        """The state matrix of the mode in closed loop (u = the law's u)."""
        A, B, C, D = self.open_loop()
        return A + B @ C / (1 - D[0, 0])

    def output_row(self) -> np.ndarray:
        """The row over the state (x, v, z, w, r) of what the reference sets.
        A reference enters the law as a constant times it, added to u, so
        the reference's closed loop is the injected u's, to this output."""
        if self.output == "velocity":
            return self.g_v * np.array([1.0, 0, -1.0, 0, 0])
        if self.output == "force":
            return np.array([self.force_gain * self.stiffness, 0, 0, 0, 0])
        return np.array([1.0, 0, 0, 0, 0])


@dataclass(frozen=True)
class Stability:
    stable: bool
    poles: tuple[complex, ...]
    damping: float            # the least damping ratio of the closed loop's poles
    bandwidth_hz: float | None
    gain_margin_db: float | None
    phase_margin_deg: float | None
    #: the gain crossover of the broken loop (the highest, Hz)
    crossover_hz: float | None = None
    #: the loop broken at the plant's input (ModeLoop.input_loop): the peaks
    #: of its sensitivity Ms and complementary sensitivity Mt; None when unstable
    sensitivity_peak: float | None = None
    complementary_peak: float | None = None

    def as_dict(self) -> dict:
        rounded = lambda v: None if v is None or not math.isfinite(v) else float(f"{v:.6g}")  # noqa: E731
        return {"stable": self.stable,
                "poles": [[float(f"{p.real:.9g}"), float(f"{p.imag:.9g}")] for p in self.poles],
                "damping": rounded(self.damping), "bandwidth_hz": rounded(self.bandwidth_hz),
                "gain_margin_db": rounded(self.gain_margin_db),
                "phase_margin_deg": rounded(self.phase_margin_deg),
                "crossover_hz": rounded(self.crossover_hz),
                "sensitivity_peak": rounded(self.sensitivity_peak),
                "complementary_peak": rounded(self.complementary_peak)}


def upper_gain_margin(loop: ModeLoop, limit: float = 1e3) -> float | None:
    """The smallest factor g > 1 on the loop (u = g × the law's u) at which
    the closed loop loses stability, found on the eigenvalues by bisection
    (exact, unlike a frequency-response reading where a loop with
    integrators has several phase crossovers); None when even ``limit``
    keeps it stable."""
    A, B, C, D = loop.open_loop()

    def stable(g: float) -> bool:
        return _stable_poles(loop, np.linalg.eigvals(A + g * B @ C))
    if not stable(1.0):
        return 1.0
    if stable(limit):
        return None
    low, high = 1.0, limit
    # 36 halvings of log g over [1, 1e3]: within 1e-10 of the margin, which
    # is given to 6 digits (60 were 40 % of the modes' analysis along a path)
    for _ in range(36):
        middle = math.sqrt(low * high)
        low, high = (middle, high) if stable(middle) else (low, middle)
    return high


def _grid(T: float, points: int = 600) -> np.ndarray:
    """Log-spaced frequencies (rad/s) from 0.01 rad/s to just below Nyquist."""
    return np.logspace(-2, math.log10(math.pi / T * 0.999), points)


def phase_margin(loop: ModeLoop, points: int = 600) -> tuple[float | None, float | None]:
    """(the smallest phase margin over every gain crossover of L, in
    degrees; the highest crossover frequency, Hz) from the frequency
    response of L = −u_law/u_injected up to the Nyquist frequency;
    (None, None) when |L| never crosses 1."""
    T = loop.sample_time
    omega = _grid(T, points)
    H = -siso_response(*loop.open_loop(), T, omega)
    found = gain_crossings(H, omega)
    if not found:
        return None, None
    highest = np.flatnonzero((np.abs(H)[:-1] - 1) * (np.abs(H)[1:] - 1) < 0)[-1]
    return float(min(margin for margin, _ in found)), float(omega[highest] / (2 * math.pi))


def gain_crossings(L: np.ndarray, omega: np.ndarray) -> list[tuple[float, float]]:
    """(phase margin in degrees, frequency in rad/s) at every crossing of
    |L| = 1 on the grid ``omega``, each interpolated in log-magnitude
    (margins.py reads the loops broken at the motors' currents with it)."""
    magnitude = np.abs(L)
    found = []
    for k in np.flatnonzero((magnitude[:-1] - 1) * (magnitude[1:] - 1) < 0):
        t = math.log(magnitude[k]) / (math.log(magnitude[k]) - math.log(magnitude[k + 1]))
        phase = np.angle(L[k]) + t * np.angle(L[k + 1] / L[k])
        found.append(((math.degrees(phase) + 360.0) % 360.0 - 180.0,
                      math.exp(math.log(omega[k]) + t * math.log(omega[k + 1] / omega[k]))))
    return found


def input_peaks(loop: ModeLoop, points: int = 600) -> tuple[float, float]:
    """(Ms, Mt): the peaks of |S| and |T| of the loop broken at the plant's
    input, S = 1/(1 − G) with G the command per unit injected
    (:meth:`ModeLoop.input_loop`), T = 1 − S, up to the Nyquist frequency."""
    T = loop.sample_time
    H = siso_response(*loop.input_loop(), T, _grid(T, points))
    S = 1.0 / (1.0 - H)
    return float(np.max(np.abs(S))), float(np.max(np.abs(1.0 - S)))


def bandwidth(loop: ModeLoop, points: int = 600) -> float | None:
    """The closed loop's −3 dB bandwidth from the mode's reference to what
    it sets (:meth:`ModeLoop.output_row`), Hz: the first frequency where
    |H| falls below 1/√2 of its low-frequency value; None where the
    reference sets nothing (a force in free space) or |H| stays up to
    Nyquist."""
    if loop.output == "force" and loop.stiffness == 0:
        return None
    T = loop.sample_time
    A, B, _, D = loop.open_loop()
    omega = _grid(T, points)
    magnitude = np.abs(siso_response(loop.closed_loop(), B / (1 - D[0, 0]), loop.output_row()[None, :],
                                     np.zeros((1, 1)), T, omega))
    if not magnitude[0] > 0:
        return None
    below = np.flatnonzero(magnitude < magnitude[0] / math.sqrt(2))
    if not below.size:
        return None
    k = int(below[0])
    if k == 0:
        return float(omega[0] / (2 * math.pi))
    # interpolate in log-log between the grid points around the crossing
    level = math.log(magnitude[0] / math.sqrt(2))
    t = (math.log(magnitude[k - 1]) - level) / (math.log(magnitude[k - 1]) - math.log(magnitude[k]))
    return float(math.exp(math.log(omega[k - 1]) + t * math.log(omega[k] / omega[k - 1])) / (2 * math.pi))


def analyse_loop(loop: ModeLoop) -> Stability:
    """Poles, damping, margins and bandwidth of one mode's loop. The mode's
    inertia enters only through force feedback and contact: without them it
    is set to 1 (and c with it), so that the many identical loops of a spec
    (every rigid coupling with the same gains) are analysed once."""
    if loop.k_f == 0 and loop.stiffness == 0:
        loop = dataclasses.replace(loop, inertia=1.0, force_gain=1.0, contact_damping=0.0)
    return _analyse_loop(loop)


def _stable_poles(loop: ModeLoop, poles: np.ndarray) -> bool:
    """All poles inside the unit circle, but for the one free position at
    z = 1 of a mode whose law does not control its position."""
    free = loop.k_x == 0 and loop.stiffness == 0
    near_one = np.abs(poles - 1) < FREE_POLE
    considered = poles[~near_one] if free and near_one.sum() <= 1 else poles
    return bool(np.all(np.abs(considered) < 1))


def is_stable(loop: ModeLoop) -> bool:
    """The closed loop's stability alone (no margins): its eigenvalues."""
    return _stable_poles(loop, np.linalg.eigvals(loop.closed_loop()))


@functools.lru_cache(maxsize=4096)
def _analyse_loop(loop: ModeLoop) -> Stability:
    T = loop.sample_time
    poles = np.linalg.eigvals(loop.closed_loop())
    free = loop.k_x == 0 and loop.stiffness == 0
    stable = _stable_poles(loop, poles)
    zetas = damping_ratios(poles, T)     # NaN for a pole at z = 0, which has no damping ratio
    zetas = [z for p, z in zip(poles, zetas) if not (free and abs(p - 1) < FREE_POLE) and np.isfinite(z)]
    g = upper_gain_margin(loop) if stable else 1.0
    pm, crossover = phase_margin(loop)
    Ms, Mt = input_peaks(loop) if stable else (None, None)
    return Stability(stable, tuple(complex(p) for p in sorted(poles, key=lambda p: (-abs(p), p.imag))),
                     float(min(zetas)) if zetas else float("nan"),
                     bandwidth(loop) if stable else None,
                     None if g is None else 20 * math.log10(g), pm, crossover, Ms, Mt)


# ------------------------------------------------------------------ a spec

#: what a limit's hold controller's reference sets (the bandwidth's output);
#: a function's is its kind's (kinds/)
LIMIT_OUTPUTS = {"virtual_position": "position", "arm_position": "position", "motor_velocity": "velocity"}


def _output(kind: str) -> str:
    return KINDS[kind].output if kind in KINDS else LIMIT_OUTPUTS[kind]


def _law(kind: str, gains: dict) -> tuple[float, float, float]:
    """(k_x, k_v, k_f) of a function's law (its kind's coefficients), or of a
    limit's hold controller (u = K_p (bound − x) − K_v ẋ, K_p = 0 for a
    velocity limit)."""
    if kind in KINDS:
        return KINDS[kind].linear(gains)
    return gains.get("K_p", 0.0), gains["K_v"], 0.0


@dataclass(frozen=True)
class ModeReport:
    """The stability of one function of one role, or of one limit's hold
    controller (role None), in each situation it is analysed in."""
    role: str | None
    name: str
    kind: str
    #: spec path of the gains (for located messages)
    gains_path: tuple
    gains: dict
    inertia: float
    #: the contact stiffness the mode is analysed against (N/m or N m/rad
    #: of the mode), None where the law feeds no force back or none is known
    stiffness: float | None
    situations: dict[str, Stability]
    #: the situations short of stability or of the margins
    failing: tuple[str, ...]
    #: c = (fTa·fTaᵀ)ᵢᵢ, the force fed back per unit of the mode's own (1 for a limit)
    force_gain: float = 1.0
    #: the contact's damping on the mode, with ``stiffness`` (N s/m or N m s/rad)
    contact_damping: float = 0.0
    #: what holds the mode in free space, no contact touching: the plant's
    #: two-sided springs (an operator's hand) projected on it, (k, b)
    held: tuple[float, float] = (0.0, 0.0)

    def situations_with(self, ir, gains: dict | None = None, sample_time: float | None = None):
        """The mode's situations (:func:`situations_of`) with other gains or
        another sample time."""
        return situations_of(ir, self.kind, self.gains if gains is None else gains, self.inertia,
                             self.stiffness, sample_time, self.force_gain, self.contact_damping, self.held)

    @property
    def ok(self) -> bool:
        return not self.failing

    @property
    def worst(self) -> tuple[str, Stability]:
        """The situation to show: the least favourable failing one (unstable
        first, then the smallest phase and gain margins); when all pass, the
        contact where the mode is force controlled (its force bandwidth),
        else free space."""
        def badness(name):
            s = self.situations[name]
            return (s.stable, s.phase_margin_deg if s.phase_margin_deg is not None else 1e9,
                    s.gain_margin_db if s.gain_margin_db is not None else 1e9,
                    -(s.sensitivity_peak or 0.0))
        if self.failing:
            name = min(self.failing, key=badness)
        else:
            name = "contact" if "contact" in self.situations else "free"
        return name, self.situations[name]


def mode_diagonal(rows: np.ndarray, X: np.ndarray) -> np.ndarray:
    """The diagonal of fTr⁻ᵀ X fTr⁻¹: with X = diag(J_n) each mode's
    effective inertia (the force on a mode per unit of its acceleration, the
    others held), with X the plant's environment stiffness in motor space
    (derive/plant.py) each mode's contact stiffness."""
    inverse = np.linalg.inv(rows)
    return np.diag(inverse.T @ X @ inverse).copy()


def mode_inertias(rows: np.ndarray, J: np.ndarray) -> np.ndarray:
    return mode_diagonal(rows, np.diag(J))


def _loop(ir, T, kind, law, inertia, stiffness, force_gain=1.0, contact_damping=0.0) -> ModeLoop:
    from fmcc.schemes.function_modes.derive.discrete import Stage
    o = ir.observers
    v, d, f = Stage.of(o.G_v, T), Stage.of(o.G_dis, T), Stage.of(o.G_f, T)
    return ModeLoop(T, *law, inertia, stiffness, v.a, v.gain, d.a, d.gain, f.a, f.gain,
                    o.dob_enabled, _output(kind), force_gain, contact_damping if stiffness else 0.0)


def situations_of(ir, kind, gains, inertia, stiffness, sample_time=None,
                  force_gain: float = 1.0, contact_damping: float = 0.0,
                  held: tuple[float, float] = (0.0, 0.0)) -> dict[str, Stability]:
    """Free space always, held by the two-sided springs' ``held`` (k, b)
    (an operator's hand on a master: a force loop without velocity feedback
    leaves the mode free, and the hand holds it); in contact too where the
    law feeds force back (k_f ≠ 0) and a contact stiffness is known (with
    its ``contact_damping``). ``force_gain``: c of the module docstring."""
    T = ir.sample_time if sample_time is None else sample_time
    law = _law(kind, gains)
    result = {"free": analyse_loop(_loop(ir, T, kind, law, inertia, held[0], force_gain, held[1]))}
    if law[2] and stiffness:
        result["contact"] = analyse_loop(_loop(ir, T, kind, law, inertia, stiffness, force_gain, contact_damping))
    return result


@dataclass(frozen=True)
class ModeResponse:
    """A mode's loop in one situation on the frequency grid the margins are
    read on (:func:`phase_margin`, :func:`input_peaks`): the loop L broken at
    the law's input and the sensitivity S at the plant's input."""
    situation: str
    #: rad/s, from 0.01 rad/s to just below the Nyquist frequency
    omega: np.ndarray
    L: np.ndarray
    S: np.ndarray


def mode_responses(ir, report: ModeReport, points: int = 600) -> list[ModeResponse]:
    """The frequency responses of a mode's loop in each situation it is
    analysed in (``fmcc report``'s "Frequency responses"): the same loops,
    grid and formulas its margins come from."""
    law = _law(report.kind, report.gains)
    T = ir.sample_time
    omega = _grid(T, points)
    found = []
    for situation in report.situations:
        stiffness, damping = ((report.stiffness or 0.0, report.contact_damping) if situation == "contact"
                              else report.held)
        loop = _loop(ir, T, report.kind, law, report.inertia, stiffness, report.force_gain, damping)
        L = -siso_response(*loop.open_loop(), T, omega)
        S = 1.0 / (1.0 - siso_response(*loop.input_loop(), T, omega))
        found.append(ModeResponse(situation, omega, L, S))
    return found


def achieved_bandwidth(ir, kind, gains, inertia, stiffness, force_gain, contact_damping) -> float | None:
    """The bandwidth (Hz) of a mode's loop where its reference sets what it
    does: in contact where the law feeds force back and a stiffness is
    known, else in free space; None where the loop is unstable or sets
    nothing (tune.py corrects gains from a bandwidth by it)."""
    law = _law(kind, gains)
    loop = _loop(ir, ir.sample_time, kind, law, inertia, stiffness if law[2] and stiffness else 0.0,
                 force_gain, contact_damping)
    return bandwidth(loop) if is_stable(loop) else None


def force_gains(ir, role) -> np.ndarray:
    """c = (fTa·fTaᵀ)ᵢᵢ of each of a role's functions: the force its law is
    fed back per unit of its mode's conjugate force (module docstring)."""
    # from the modes' fractions: the exact SymPy matrix (ir.fTa_all) took 2.4 ms
    # to build, 0.4 s of grasp18's modes along its path
    rows = np.array([[float(c) for c in ir.functions[f].mode] for f in role.functions],
                    dtype=float).reshape(len(role.functions), ir.M)
    return np.array([float(row @ row) for row in rows])


def failing(situations: dict[str, Stability], ir) -> tuple[str, ...]:
    """The situations whose loop is unstable or short of the required margins
    (the gain and phase margins at u, the sensitivity peak at the plant's input)."""
    return tuple(name for name, s in situations.items() if not (
        s.stable and (s.gain_margin_db is None or s.gain_margin_db >= ir.min_gain_margin_db)
        and (s.phase_margin_deg is None or s.phase_margin_deg >= ir.min_phase_margin_deg)
        and (s.sensitivity_peak is None or s.sensitivity_peak <= ir.max_sensitivity)))


def meets(situations: dict[str, Stability], ir) -> bool:
    return not failing(situations, ir)


def mode_reports(ir, tuning, ranks, nominal, environment) -> tuple[ModeReport, ...]:
    """Every function of every role, with its gains from ``tuning``
    (tune.py), and every limit's hold controller, at the spec's sample time
    (docs/stability.md). ``environment``: the plant's stiffness and damping
    in motor space (derive/plant.py), or None; ``numerics.contact_stiffness``
    overrides its stiffness's projection on every force-controlled mode."""
    J = np.array([m.inertia for m in ir.motors])
    reports = []
    for role, rank in zip(ir.roles, ranks):
        reports += role_mode_reports(ir, tuning, role, np.asarray(rank.rows, dtype=float), environment)
    T_L = nominal["T_L"].reshape(len(ir.limits), ir.M)
    for limit in ir.limits:
        row = T_L[limit.index]
        m = 1.0 / float(row @ (row / J)) if np.any(row) else 1.0
        gains = {"K_p": limit.K_p, "K_v": limit.K_v} if limit.K_p else {"K_v": limit.K_v}
        found = situations_of(ir, limit.kind, gains, m, None)
        reports.append(ModeReport(None, limit.name, limit.kind, limit.path + ("gains",),
                                  gains, m, None, found, failing(found, ir)))
    return tuple(reports)


def role_mode_reports(ir, tuning, role, rows: np.ndarray, environment, memo: dict | None = None) -> list[ModeReport]:
    """The report of each of a role's functions with the role's ``rows`` of
    fTr and the plant's ``environment`` at one configuration. ``memo``
    keeps the situations of modes already analysed by (function, m, k, b)
    to 6 digits: along a path most samples repeat them."""
    J = np.array([m.inertia for m in ir.motors])
    try:
        inertias = mode_inertias(rows, J)
        contacts = mode_contacts(ir, rows, environment)
        holds = mode_holds(ir, rows, environment)
    except np.linalg.LinAlgError:    # a singular role fails eq. 9 before this
        inertias, contacts, holds = None, [(None, 0.0)] * len(rows), [(0.0, 0.0)] * len(rows)
    fed_back = force_gains(ir, role)
    reports = []
    for slot, f in enumerate(role.functions):
        function = ir.functions[f]
        gains = tuning.of(f)
        row = rows[slot]
        m = float(inertias[slot]) if inertias is not None else 1.0 / float(row @ (row / J))
        # contact and hand are the environment a force loop feeds back; a
        # position loop's DOB takes them for a disturbance (as before)
        fed = bool(_law(function.kind, gains)[2])
        k, b = contacts[slot] if fed else (None, 0.0)
        held = holds[slot] if fed else (0.0, 0.0)
        c = float(fed_back[slot])
        key = (f, *(None if v is None else float(f"{v:.6g}") for v in (m, k, b, *held)))
        if memo is not None and key in memo:
            found = memo[key]
        else:
            found = situations_of(ir, function.kind, gains, m, k, force_gain=c, contact_damping=b, held=held)
            if memo is not None:
                memo[key] = found
        reports.append(ModeReport(role.name, function.name, function.kind, function.path + ("gains",),
                                  gains, m, k, found, failing(found, ir), c, b, held))
    return reports


@dataclass(frozen=True)
class PathModes:
    """A role's modes along its scenario path (issue 29, "the whole
    workspace the task uses"): each function's report at its least
    favourable solved sample, and that sample's time."""
    role: str
    samples: int
    worst: tuple[tuple[ModeReport, float], ...]

    def as_json(self) -> dict:
        def short(v):
            return None if v is None else round(float(v), 12)

        def entry(report: ModeReport, time: float) -> dict:
            situation, s = report.worst
            return {"function": report.name, "t": short(time), "ok": report.ok, "situation": situation,
                    "inertia": short(report.inertia), "contact_stiffness": short(report.stiffness),
                    "gain_margin_db": short(s.gain_margin_db), "phase_margin_deg": short(s.phase_margin_deg),
                    "sensitivity_peak": short(s.sensitivity_peak), "stable": s.stable}
        return {"role": self.role, "samples": self.samples,
                "modes": [entry(report, time) for report, time in self.worst]}


def _badness(report: ModeReport) -> tuple:
    """The order of least favourable first: failing, unstable, the smallest
    phase and gain margins, the largest sensitivity peak."""
    _, s = report.worst
    return (report.ok, s.stable, s.phase_margin_deg if s.phase_margin_deg is not None else 1e9,
            s.gain_margin_db if s.gain_margin_db is not None else 1e9,
            -(s.sensitivity_peak if s.sensitivity_peak is not None else 0.0))


def path_mode_reports(ir, tuning, path, rows_at, environment_at) -> tuple[PathModes, ...]:
    """Every role's modes at each solved sample of its scenario path
    (analysis/path.py), the configurations where σ_min and the fallbacks
    are judged: fTr's rows there (``rows_at(q_v)``, all functions × M) and
    the plant's environment there (``environment_at(q_r)``, or None)."""
    memo: dict = {}
    found = []
    for role in ir.roles:
        samples = [s for s in path if s.role == role.index and s.solved]
        if not samples:
            continue
        worst: list[tuple[ModeReport, float] | None] = [None] * len(role.functions)
        for sample in samples:
            rows = rows_at(sample.q_v)[list(role.functions), :]
            environment = None if environment_at is None else environment_at(sample.q_r)
            for slot, report in enumerate(role_mode_reports(ir, tuning, role, rows, environment, memo)):
                if worst[slot] is None or _badness(report) < _badness(worst[slot][0]):
                    worst[slot] = (report, sample.time)
        found.append(PathModes(role.name, len(samples), tuple(worst)))
    return tuple(found)


def path_mode_errors(ir, path_modes: tuple[PathModes, ...], nominal: tuple[ModeReport, ...]) -> list:
    """One located error per function that passes at the nominal
    configuration but fails somewhere on its role's path (where it fails at
    the nominal one, :func:`stability_errors` says so already)."""
    failing_nominal = {(r.role, r.name) for r in nominal if not r.ok}
    reports, times = [], {}
    for modes in path_modes:
        for report, time in modes.worst:
            if not report.ok and (report.role, report.name) not in failing_nominal:
                reports.append(report)
                times[(report.role, report.name)] = time
    return stability_errors(ir, tuple(reports), along=times)


def mode_contacts(ir, rows: np.ndarray, environment) -> list[tuple[float | None, float]]:
    """(k, b) of each of a role's modes (``rows``): the contact stiffness it
    is analysed against (:func:`mode_stiffness`, None where none is known)
    and the plant's damping projected on it (0 where the stiffness is
    ``numerics.contact_stiffness``'s, which states no damping)."""
    stiffnesses = None if environment is None else mode_diagonal(rows, environment.stiffness)
    dampings = None if environment is None else mode_diagonal(rows, environment.damping)
    found = []
    for slot in range(len(rows)):
        k = mode_stiffness(ir, stiffnesses, slot)
        plant = k is not None and ir.contact_stiffness is None
        found.append((k, max(float(dampings[slot]), 0.0) if plant else 0.0))
    return found


def mode_holds(ir, rows: np.ndarray, environment) -> list[tuple[float, float]]:
    """(k, b) of the plant's two-sided springs (an operator's hand) projected
    on each of a role's modes: what holds the mode in free space. (0, 0)
    without a plant, under ``numerics.contact_stiffness``, or where the
    projection is rounding (:data:`STIFFNESS_ROUNDING` of the largest)."""
    if environment is None or ir.contact_stiffness is not None:
        return [(0.0, 0.0)] * len(rows)
    stiffnesses = mode_diagonal(rows, environment.held_stiffness)
    dampings = mode_diagonal(rows, environment.held_damping)
    scale = float(np.max(np.abs(mode_diagonal(rows, environment.stiffness)))) if len(rows) else 0.0
    return [(float(k), max(float(b), 0.0)) if k > STIFFNESS_ROUNDING * scale else (0.0, 0.0)
            for k, b in zip(stiffnesses, dampings)]


#: a mode's projected stiffness at most this fraction of the largest any
#: mode of the role sees is rounding, not a contact: a mode the environment
#: does not touch gets 1e-13..1e-30 of a 1e3 N/m wall from the projection's
#: arithmetic, and was analysed in contact (tests/function_modes/specs/contact_rounding.yaml)
STIFFNESS_ROUNDING = 1e-9


def mode_stiffness(ir, stiffnesses, slot) -> float | None:
    """``numerics.contact_stiffness``, else the plant's projection on the
    mode in ``slot``; None when neither is known (or it is 0, or rounding:
    :data:`STIFFNESS_ROUNDING`)."""
    if ir.contact_stiffness is not None:
        return ir.contact_stiffness
    if stiffnesses is None:
        return None
    scale = float(np.max(np.abs(stiffnesses))) if len(stiffnesses) else 0.0
    if not stiffnesses[slot] > STIFFNESS_ROUNDING * scale:
        return None
    return float(stiffnesses[slot])


def bisect_largest(passes, high: float, steps: int = 30, halvings: int = 40) -> float | None:
    """The largest value in (0, high] at which ``passes`` holds, assuming it
    holds below some value and fails above (halving first, the bracket
    narrowing to the last value that failed, then bisection in log scale);
    None when no value down to high·2^-halvings passes."""
    low = high
    for _ in range(halvings):
        low /= 2
        if passes(low):
            break
        high = low
    else:
        return None
    for _ in range(steps):
        middle = math.sqrt(low * high)
        low, high = (middle, high) if passes(middle) else (low, middle)
    return low


def largest_passing(ir, report: ModeReport, gain: str) -> float | None:
    """The largest value of one gain (the others as given), below the given
    one, at which the mode is stable with the required margins."""
    return bisect_largest(lambda value: meets(report.situations_with(ir, {**report.gains, gain: value}), ir),
                          report.gains[gain])


def largest_sample_time(ir, report: ModeReport) -> float | None:
    """The largest sample time, below the spec's, at which the mode passes."""
    return bisect_largest(lambda T: meets(report.situations_with(ir, sample_time=T), ir), ir.sample_time)


def _shortfall(ir, situation: str, s: Stability, report: ModeReport) -> str:
    if situation == "contact":
        where = f"in contact (stiffness {report.stiffness:.4g} on the mode)"
    elif report.held[0]:
        where = f"in free space (held by the two-sided springs' stiffness {report.held[0]:.4g} on the mode)"
    else:
        where = "in free space"
    if not s.stable:
        return f"is unstable {where} (|z| = {abs(s.poles[0]):.6g})"
    if s.gain_margin_db is not None and s.gain_margin_db < ir.min_gain_margin_db:
        return (f"has a gain margin of {s.gain_margin_db:.3g} dB {where}, below "
                f"numerics.min_gain_margin_db = {ir.min_gain_margin_db:g}")
    if s.phase_margin_deg is not None and s.phase_margin_deg < ir.min_phase_margin_deg:
        return (f"has a phase margin of {s.phase_margin_deg:.3g} deg {where}, below "
                f"numerics.min_phase_margin_deg = {ir.min_phase_margin_deg:g}")
    # |1 + L| ≥ 1/Ms keeps any loop gain in (Ms/(Ms+1), Ms/(Ms−1)), so any
    # true/nominal inertia in (1 − 1/Ms, 1 + 1/Ms)
    return (f"has a sensitivity peak Ms of {s.sensitivity_peak:.3g} at the plant's input {where}, above "
            f"numerics.max_sensitivity = {ir.max_sensitivity:g}: stability is guaranteed only for a "
            f"true/nominal inertia within {1 - 1 / s.sensitivity_peak:.3g}..{1 + 1 / s.sensitivity_peak:.3g}")


def stability_errors(ir, reports: tuple[ModeReport, ...], along: dict | None = None) -> list:
    """One located error per function or limit whose loop fails (its worst
    role), at the gain whose lowering restores the margins with the least
    change, saying the largest value that passes and the largest sample
    time that would keep the given gains. The limits one spec entry expands
    to (``targets:`` lists) that fail alike share one line. ``along``: the
    time of the scenario path's sample each (role, function) was analysed
    at (:func:`path_mode_errors`), said in its line."""
    from fmcc.errors import SpecError
    found: dict[tuple, list[str]] = {}   # (path, what, the rest) → the names
    seen = set()
    failing = sorted((r for r in reports if not r.ok), key=lambda r: (r.worst[1].stable,
                     r.worst[1].phase_margin_deg or 0.0))
    for report in failing:
        if (report.role is None, report.name) in seen:
            continue
        seen.add((report.role is None, report.name))
        situation, worst = report.worst
        what = ("limit" if report.role is None else
                f"the mode of '{report.name}' ({report.kind}) in role '{report.role}'")
        if along and (report.role, report.name) in along:
            what += (f", at t = {along[(report.role, report.name)]:.4g} s of the scenario's path "
                     f"(inertia {report.inertia:.4g} on the mode there),")
        rest = f"{_shortfall(ir, situation, worst, report)} at sample_time {ir.sample_time:g} s"
        candidates = [(value / report.gains[gain], gain, value) for gain in sorted(report.gains)
                      if report.gains[gain] > 0
                      for value in [largest_passing(ir, report, gain)] if value is not None]
        T_max = largest_sample_time(ir, report)
        faster = f"sample_time ≤ {T_max:.3g} s" if T_max else None
        if candidates:
            _, gain, value = max(candidates)
            path = report.gains_path + (gain,)
            rest += (f"; the largest {gain} that keeps the margins is {value:.4g} "
                     f"(given {report.gains[gain]:g})" + (f", or {faster}" if faster else ""))
        else:
            path = report.gains_path
            rest += ("; no smaller gain passes: " + (faster if faster else
                     "raise the observers' cutoffs or the sample rate"))
        found.setdefault((path, what, rest), []).append(report.name)
    errors = []
    for (path, what, rest), names in found.items():
        if what == "limit":
            quoted = ", ".join(f"'{n}'" for n in names)
            if len(names) == 1:
                what = f"the hold controller of limit {quoted}"
            else:
                what = f"the hold controllers of limits {quoted}"
                verb, _, tail = rest.partition(" ")
                rest = {"is": "are", "has": "have"}.get(verb, verb) + " " + tail
        errors.append(SpecError(path, f"{what} {rest}"))
    return errors


def stability_boundary(ir, reports: tuple[ModeReport, ...], margins: bool = False,
                       limit: float = 1.0) -> float | None:
    """The sample time at which the first mode loses stability (or, with
    ``margins``, falls short of the required margins): doubling from the
    spec's until one does, then bisection; None when none does up to
    ``limit`` seconds, or the spec's already does. The sweep test
    (tests/function_modes/test_stability_sweep.py) simulates either side."""
    loops = {(r.kind, tuple(sorted(r.gains.items())), r.inertia, r.stiffness, r.force_gain, r.contact_damping,
              r.held) for r in reports}

    def holds(T: float) -> bool:
        for kind, gains, m, k, c, b, held in loops:
            if margins:
                if not meets(situations_of(ir, kind, dict(gains), m, k, T, c, b, held), ir):
                    return False
                continue
            law = _law(kind, dict(gains))
            situations = (held, (k, b)) if law[2] and k else (held,)
            if not all(is_stable(_loop(ir, T, kind, law, m, s, c, d)) for s, d in situations):
                return False
        return True
    return first_failing(holds, ir.sample_time, limit, 40 if not margins else 20)


def first_failing(holds, start: float, limit: float, steps: int) -> float | None:
    """The value above ``start`` from which ``holds`` fails, assuming it
    holds below some value and fails above: doubling from ``start`` until it
    fails, then bisection in log scale; None when it fails at ``start``
    already, or holds up to ``limit``."""
    low = start
    if not holds(low):
        return None
    high = 2 * low
    while holds(high):
        low, high = high, 2 * high
        if high > limit:
            return None
    for _ in range(steps):
        middle = math.sqrt(low * high)
        low, high = (middle, high) if holds(middle) else (low, middle)
    return high
