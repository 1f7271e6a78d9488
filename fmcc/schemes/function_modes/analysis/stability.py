"""Per-mode discrete-time stability and margins (issue 15; docs/stability.md).

The paper's method decouples the system into function modes, one per row of
fTr; with the DOB doing its work (nominal inertia) each mode is a double
integrator x'' = a. This module builds, for one mode, the closed loop exactly
as the generated C computes it at ``sample_time``:

* the plant: x'' = a − (k/m) x under a zero-order hold of a over one sample
  (k: a contact stiffness on the mode, 0 in free space; m: the mode's
  effective inertia, the diagonal entry of fTr⁻ᵀ J_n fTr⁻¹ at the nominal
  configuration);
* the pseudo-derivative z[k+1] = z + a_v (x − z), ẋ̂ = g_v (x − z);
* the DOB, in acceleration units: d̂ = w − g_d ẋ̂, w[k+1] = w + a_d (a + g_d ẋ̂ − w),
  fed back (a = u + d̂) when enabled;
* the reaction-force observer r[k+1] = r + a_f (a + g_f ẋ̂ − r), the mode's
  environment force f̂ = m (g_f ẋ̂ − r);
* the law u = −k_x x − k_v ẋ̂ + k_f f̂ (the references and latched positions
  are constants and leave the loop unchanged): its coefficients per kind are
  those of :mod:`fmcc.schemes.function_modes.functions`.

python-control does the analysis: the closed loop's poles and damping, and
the margins of the loop broken at the function controller's output u (the
acceleration reference; the DOB and the observers stay in the loop on the
plant's side), L = −u_law/u_injected. The bandwidth is the gain crossover
of L. Force-controlled kinds are analysed twice, in
free space and against ``numerics.contact_stiffness``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

#: per kind: (k_x, k_v, k_f) from the gains (the laws of fmcc/functions)
LINEAR_LAWS = {
    "position": lambda g: (g["K_p"], g["K_v"], 0.0),
    "rigid_coupling": lambda g: (g["K_p"], g["K_v"], 0.0),
    "spring_coupling": lambda g: (g["K_p"], g["K_v"], g["K_f"]),
    "velocity": lambda g: (0.0, g["K_v"], 0.0),
    "grasping": lambda g: (0.0, g["K_v"], g["K_f"]),
    "force": lambda g: (0.0, g["K_v"], g["K_f"]),
}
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

    def open_loop(self):
        """(A, B, C, D) from the function controller's output u, injected, to
        the u the law computes; the state is (x, v, z, w, r): the plant, the
        pseudo-derivative, the DOB and the reaction-force observer. The DOB
        sits on the plant's side of the break: the loop is the function
        mode's, around the DOB-compensated motor (the paper's view)."""
        T, s = self.sample_time, self.stiffness / self.inertia
        # every signal as a row over (x, v, z, w, r, u)
        x, v, z, w, r, u = np.eye(6)
        dq = self.g_v * (x - z)
        d_hat = w - self.g_d * dq
        a = u + (d_hat if self.dob else 0.0)
        f_hat = self.inertia * (self.g_f * dq - r)
        law = -self.k_x * x - self.k_v * dq + self.k_f * f_hat
        # the plant x'' = a - s x, exact under the hold of a
        if s == 0:
            x_next = x + T * v + T * T / 2 * a
            v_next = v + T * a
        else:
            root = math.sqrt(s)
            c, sn = math.cos(root * T), math.sin(root * T)
            x_next = c * x + sn / root * v + (1 - c) / s * a
            v_next = -root * sn * x + c * v + sn / root * a
        z_next = z + self.a_v * (x - z)
        w_next = w + self.a_d * (a + self.g_d * dq - w)
        r_next = r + self.a_f * (a + self.g_f * dq - r)
        rows = np.array([x_next, v_next, z_next, w_next, r_next])
        return rows[:, :5], rows[:, 5:], law[None, :5], law[None, 5:]

    def closed_loop(self) -> np.ndarray:
        """The state matrix of the mode in closed loop (u = the law's u)."""
        A, B, C, D = self.open_loop()
        return A + B @ C / (1 - D[0, 0])


@dataclass(frozen=True)
class Stability:
    stable: bool
    poles: tuple[complex, ...]
    damping: float            # the least damping ratio of the closed loop's poles
    bandwidth_hz: float | None
    gain_margin_db: float | None
    phase_margin_deg: float | None

    def as_dict(self) -> dict:
        rounded = lambda v: None if v is None or not math.isfinite(v) else float(f"{v:.6g}")  # noqa: E731
        return {"stable": self.stable,
                "poles": [[float(f"{p.real:.9g}"), float(f"{p.imag:.9g}")] for p in self.poles],
                "damping": rounded(self.damping), "bandwidth_hz": rounded(self.bandwidth_hz),
                "gain_margin_db": rounded(self.gain_margin_db),
                "phase_margin_deg": rounded(self.phase_margin_deg)}


def _spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def upper_gain_margin(loop: ModeLoop, limit: float = 1e3) -> float | None:
    """The smallest factor g > 1 on the loop (u = g × the law's u) at which
    the closed loop loses stability, found on the eigenvalues by bisection
    (exact, unlike a frequency-response reading where a loop with
    integrators has several phase crossovers); None when even ``limit``
    keeps it stable."""
    A, B, C, D = loop.open_loop()
    free = loop.k_x == 0 and loop.stiffness == 0

    def stable(g: float) -> bool:
        poles = np.linalg.eigvals(A + g * B @ C)
        if free:
            poles = poles[np.abs(poles - 1) >= FREE_POLE] if np.sum(np.abs(poles - 1) < FREE_POLE) <= 1 else poles
        return bool(np.all(np.abs(poles) < 1))
    if not stable(1.0):
        return 1.0
    if stable(limit):
        return None
    low, high = 1.0, limit
    for _ in range(60):
        middle = math.sqrt(low * high)
        low, high = (middle, high) if stable(middle) else (low, middle)
    return high


def phase_margin(loop: ModeLoop, points: int = 600) -> tuple[float | None, float | None]:
    """(the smallest phase margin over every gain crossover of L, in
    degrees; the highest crossover frequency, Hz) from python-control's
    frequency response of L = −u_law/u_injected up to the Nyquist frequency;
    (None, None) when |L| never crosses 1."""
    import control
    T = loop.sample_time
    L = -control.ss(*loop.open_loop(), T)
    omega = np.logspace(-2, math.log10(math.pi / T * 0.999), points)
    response = control.frequency_response(L, omega)
    H = np.asarray(response.complex).ravel()
    magnitude = np.abs(H)
    crossings = np.flatnonzero((magnitude[:-1] - 1) * (magnitude[1:] - 1) < 0)
    if not crossings.size:
        return None, None
    margins = []
    for k in crossings:
        # interpolate the crossing in log-magnitude
        t = math.log(magnitude[k]) / (math.log(magnitude[k]) - math.log(magnitude[k + 1]))
        phase = np.angle(H[k]) + t * (np.angle(H[k + 1] / H[k]))
        margins.append((math.degrees(phase) + 360.0) % 360.0 - 180.0)
    return float(min(margins)), float(omega[crossings[-1]] / (2 * math.pi))


def analyse_loop(loop: ModeLoop) -> Stability:
    """Poles, damping, margins and bandwidth of one mode's loop. The mode's
    inertia enters only through force feedback and contact: without them it
    is set to 1, so that the many identical loops of a spec (every rigid
    coupling with the same gains) are analysed once."""
    if loop.k_f == 0 and loop.stiffness == 0:
        loop = dataclasses.replace(loop, inertia=1.0)
    return _analyse_loop(loop)


@functools.lru_cache(maxsize=4096)
def _analyse_loop(loop: ModeLoop) -> Stability:
    import control
    T = loop.sample_time
    A_cl = loop.closed_loop()
    poles = np.linalg.eigvals(A_cl)
    free = loop.k_x == 0 and loop.stiffness == 0
    near_one = np.abs(poles - 1) < FREE_POLE
    considered = poles[~near_one] if free and near_one.sum() <= 1 else poles
    stable = bool(np.all(np.abs(considered) < 1))
    closed = control.ss(A_cl, np.zeros((len(poles), 1)), np.zeros((1, len(poles))), np.zeros((1, 1)), T)
    _, zetas, _ = control.damp(closed, doprint=False)
    zetas = [z for p, z in zip(poles, zetas) if not (free and abs(p - 1) < FREE_POLE) and np.isfinite(z)]
    g = upper_gain_margin(loop) if stable else 1.0
    pm, crossover = phase_margin(loop)
    return Stability(stable, tuple(complex(p) for p in sorted(poles, key=lambda p: (-abs(p), p.imag))),
                     float(min(zetas)) if zetas else float("nan"), crossover,
                     None if g is None else 20 * math.log10(g), pm)


# ------------------------------------------------------------------ a spec

#: the thresholds (numerics.min_gain_margin_db, numerics.min_phase_margin_deg)
#: default to the classical robustness bounds: a loop that tolerates half or
#: twice its gain (6 dB) and 30 degrees of unmodelled lag (about a third of a
#: sample at a 10 Hz crossover at 1 kHz)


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
    situations: dict[str, Stability]
    ok: bool

    @property
    def worst(self) -> Stability:
        """The least favourable situation: unstable first, then the smallest margins."""
        def badness(s: Stability):
            return (s.stable, s.phase_margin_deg if s.phase_margin_deg is not None else 1e9,
                    s.gain_margin_db if s.gain_margin_db is not None else 1e9)
        return min(self.situations.values(), key=badness)


def mode_inertias(rows: np.ndarray, J: np.ndarray) -> np.ndarray:
    """Each mode's effective inertia: the diagonal of fTr⁻ᵀ J_n fTr⁻¹ (the
    force on a mode per unit of its acceleration, the others held)."""
    inverse = np.linalg.inv(rows)
    return np.diag(inverse.T @ np.diag(J) @ inverse).copy()


def _loop(ir, flt, T, k_x, k_v, k_f, inertia, stiffness) -> ModeLoop:
    return ModeLoop(T, k_x, k_v, k_f, inertia, stiffness, flt.velocity.a, flt.velocity.gain,
                    flt.disturbance.a, flt.disturbance.gain, flt.reaction.a, flt.reaction.gain,
                    ir.observers.dob_enabled)


def situations_of(ir, k_x, k_v, k_f, inertia, sample_time=None) -> dict[str, Stability]:
    """Free space always; against the contact stiffness too where the law
    feeds force back (k_f ≠ 0)."""
    from fmcc.schemes.function_modes.model.discrete import Filters, Stage
    T = ir.sample_time if sample_time is None else sample_time
    o = ir.observers
    flt = Filters(Stage.of(o.G_v, T), Stage.of(o.G_dis, T), Stage.of(o.G_f, T))
    result = {"free": analyse_loop(_loop(ir, flt, T, k_x, k_v, k_f, inertia, 0.0))}
    if k_f:
        result["contact"] = analyse_loop(_loop(ir, flt, T, k_x, k_v, k_f, inertia, ir.contact_stiffness))
    return result


def meets(situations: dict[str, Stability], ir) -> bool:
    return all(s.stable and (s.gain_margin_db is None or s.gain_margin_db >= ir.min_gain_margin_db)
               and (s.phase_margin_deg is None or s.phase_margin_deg >= ir.min_phase_margin_deg)
               for s in situations.values())


def mode_reports(ir, ranks, nominal) -> tuple[ModeReport, ...]:
    """Every function of every role, and every limit's hold controller, at
    the spec's sample time (docs/stability.md)."""
    J = np.array([m.inertia for m in ir.motors])
    reports = []
    for role, rank in zip(ir.roles, ranks):
        rows = np.asarray(rank.rows, dtype=float)
        try:
            inertias = mode_inertias(rows, J) if rows.shape[0] == rows.shape[1] else None
        except np.linalg.LinAlgError:
            inertias = None
        for slot, f in enumerate(role.functions):
            function = ir.functions[f]
            gains = dict(function.gains)
            k = LINEAR_LAWS[function.kind](gains)
            row = rows[slot]
            m = float(inertias[slot]) if inertias is not None else 1.0 / float(row @ (row / J))
            found = situations_of(ir, *k, m)
            reports.append(ModeReport(role.name, function.name, function.kind, function.path + ("gains",),
                                      gains, m, found, meets(found, ir)))
    T_L = nominal["T_L"].reshape(len(ir.limits), ir.M)
    for limit in ir.limits:
        row = T_L[limit.index]
        m = 1.0 / float(row @ (row / J)) if np.any(row) else 1.0
        found = situations_of(ir, limit.K_p, limit.K_v, 0.0, m)
        reports.append(ModeReport(None, limit.name, limit.kind, limit.path + ("gains",),
                                  {"K_p": limit.K_p, "K_v": limit.K_v}, m, found, meets(found, ir)))
    return tuple(reports)


def largest_passing(ir, report: ModeReport, gain: str) -> float | None:
    """The largest value of one gain (the others as given) at which the mode
    is stable with the required margins, searched below the given value;
    None when no positive value passes."""
    gains = dict(report.gains)
    law = LINEAR_LAWS.get(report.kind, lambda g: (g["K_p"], g["K_v"], 0.0))

    def passes(value: float) -> bool:
        trial = {**gains, gain: value}
        return meets(situations_of(ir, *law(trial), report.inertia), ir)
    high = gains[gain]
    low = high
    for _ in range(60):
        low /= 2
        if passes(low):
            break
    else:
        return None
    for _ in range(40):
        middle = (low + high) / 2
        low, high = (middle, high) if passes(middle) else (low, middle)
    return low


def largest_sample_time(ir, report: ModeReport) -> float | None:
    """The largest sample time at which the mode passes, below the spec's."""
    law = LINEAR_LAWS.get(report.kind, lambda g: (g["K_p"], g["K_v"], 0.0))
    k = law(report.gains)
    passes = lambda T: meets(situations_of(ir, *k, report.inertia, sample_time=T), ir)  # noqa: E731
    high, low = ir.sample_time, ir.sample_time
    for _ in range(40):
        low /= 2
        if passes(low):
            break
    else:
        return None
    for _ in range(40):
        middle = (low + high) / 2
        low, high = (middle, high) if passes(middle) else (low, middle)
    return low
