"""``fmcc identify``: the motors' inertia and friction, and the links' mass
and gravity, estimated from logs (docs/logs.md, "Identification").

The model is the plant's (derive/plant.py) with the unknowns it is linear in::

    K_tn I = J q̈ + b q̇ + c sign(q̇) + λ (M_L(q) q̈ + h_L(q, q̇)) + γ ∂V₁/∂q

per real motor: J its inertia (the rotor's, as the motor sees it), b and c
its viscous and Coulomb friction; λ a factor on the links' masses as the
spec gives them (M_L, h_L: the links' rigid-body terms) and γ = λ g their
gravity (V₁: their potential at 1 m/s²), both only for a spec with links.
The currents are taken as the torque K_tn I of the spec's nominal torque
constant: without a force sensor, a torque constant off nominal scales every
estimate alike and cannot be told from them. A motor whose force sensor
(the log's ``F_NAME``) reads enough of its torque has its torque constant
estimated too, K_t = K_tn (1 + κ), with the sensor's reading F on the
left::

    K_tn I + F = J q̈ + b q̇ + c sign(q̇) + ... − κ K_tn I

and the logs without its sensor taken as free space (F = 0), as for every
motor without one.

The method is least squares on a filtered inverse-dynamics regressor
(Gautier and Khalil; Swevers, Verdonck and De Schutter, "Dynamic model
identification for industrial robots", IEEE Control Systems 27(5), 2007):

1. each log's positions are low-passed by a zero-phase Butterworth filter
   (order 4, ``cutoff``), and differentiated twice by central differences;
   its currents pass the same filter, so that both sides of the equation are
   filtered alike (parallel filtering);
2. both are decimated to 4× the cutoff, and the filter's edges dropped;
3. a motor's rows slower than ``SLOW`` of its fastest speed are dropped: there
   the friction is static, not ``c sign(q̇)``;
4. the rows of every motor and log are solved together by least squares.

Residuals that the filter correlates from one sample to the next make the
ordinary covariance too small; the confidence intervals use Newey and West's
heteroscedasticity- and autocorrelation-consistent covariance ("A simple,
positive semi-definite, heteroskedasticity and autocorrelation consistent
covariance matrix", Econometrica 55(3), 1987), with a sample's rows (one per
motor) as one observation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcc.errors import LogError, Refused

#: the positions' and currents' low-pass filter (Hz) unless told
DEFAULT_CUTOFF_HZ = 20.0
#: the first filter's cutoff, for the velocities, against the parallel filter's
FAST = 5.0
#: a motor's samples slower than this fraction of its fastest are not used
SLOW = 0.05
#: how many samples either way the delay between currents and motion is sought
DELAY_RANGE = 3.0
#: the two-sided normal quantile of the 95 % intervals
Z95 = 1.959963984540054
#: a force sensor that reads less than this fraction of its motor's torque
#: (RMS over the rows used) does not make its torque constant observable
SENSED = 0.02


def _butterworth(cutoff_hz: float, sample_time: float):
    from scipy.signal import butter
    return butter(4, cutoff_hz * 2 * sample_time, output="sos")


def _regressor(regressor, q, dq, ddq) -> np.ndarray:
    """The samples × M × unknowns regressor of the module's model."""
    n, M = q.shape
    X = np.zeros((n, M, 3 * M + (2 if regressor is not None else 0)))
    idx = np.arange(M)
    X[:, idx, idx] = ddq
    X[:, idx, M + idx] = dq
    X[:, idx, 2 * M + idx] = np.sign(dq)
    if regressor is not None:
        inertial, gravity = regressor.map(n)(q.T, dq.T, ddq.T)
        X[:, :, 3 * M] = np.asarray(inertial).T
        X[:, :, 3 * M + 1] = np.asarray(gravity).T
    return X


@dataclass(frozen=True)
class _Prepared:
    """One log's regressor, filtered in parallel and decimated, and what
    its torques need to follow for a given delay."""
    X: np.ndarray           # (kept samples, M, unknowns)
    moving: np.ndarray      # (kept samples, M): rows that are used
    torque: np.ndarray      # (n, M): K_tn I through the first filter, at full rate
    t: np.ndarray           # (n,)
    second: np.ndarray      # the parallel filter
    keep: slice
    #: (kept samples, M) the force sensors' readings filtered as X, 0 for a
    #: motor without one in this log; and which motors have one
    force: np.ndarray
    sensed: np.ndarray

    def torques(self, delay: float) -> np.ndarray:
        """The torques the motion saw, had the currents acted ``delay``
        seconds late: K_tn I(t − delay), filtered and decimated as X."""
        from scipy.signal import sosfiltfilt
        shifted = self.torque if delay == 0 else np.column_stack(
            [np.interp(self.t - delay, self.t, column) for column in self.torque.T])
        return sosfiltfilt(self.second, shifted, axis=0)[self.keep]


def _prepared(ir, regressor, log, cutoff_hz: float) -> _Prepared:
    from scipy.ndimage import maximum_filter1d
    from scipy.signal import sosfiltfilt
    T = ir.sample_time
    nyquist = 0.5 / T
    fast = min(FAST * cutoff_hz, 0.4 * nyquist)
    if cutoff_hz > fast:
        raise Refused(f"--cutoff {cutoff_hz:g} Hz: at most {fast:g} Hz for this sample time")
    # the filters' edges (a period of the cutoff at each end) are dropped,
    # and as much again must be left
    shortest = int(np.ceil(4.0 / cutoff_hz / T))
    if len(log.t) < shortest:
        raise LogError(log.where(len(log.t) - 1), f"{len(log.t)} samples ({(len(log.t) - 1) * T:.4g} s) "
                                                         f"are too few to identify from at --cutoff {cutoff_hz:g} Hz, "
                                                         f"which takes at least {shortest} ({4.0 / cutoff_hz:g} s)")
    # q̇ and q̈ of positions low-passed well above the cutoff (a first
    # filter that keeps the motion as it is) and the same filter on the
    # currents keep the equation
    first = _butterworth(fast, T)
    q = sosfiltfilt(first, log.q, axis=0)
    dq = np.gradient(q, T, axis=0)
    ddq = np.gradient(dq, T, axis=0)
    X = _regressor(regressor, q, dq, ddq)
    # q̇ and q̈ carry the first filter; the columns that are nonlinear in
    # them (sign(q̇) switches sharply where the motor turns) get it too, as
    # the torque the currents made does
    M = ir.M
    X[:, :, 2 * M:] = sosfiltfilt(first, X[:, :, 2 * M:], axis=0)
    # the current of sample k is held until k + 1, so the acceleration at
    # sample k (a central difference) is the mean of the currents of k − 1
    # and k: the log's currents, half a sample later
    held = np.vstack([log.current[:1], 0.5 * (log.current[1:] + log.current[:-1])])
    torque = sosfiltfilt(first, held, axis=0) * np.array([m.torque_constant for m in ir.motors])
    # the parallel filter: one low-pass on both sides, then decimation to
    # 4x its cutoff
    second = _butterworth(cutoff_hz, T)
    step = max(1, int(nyquist / (2 * cutoff_hz)))
    edge = int(np.ceil(1.0 / cutoff_hz / T))
    keep = slice(edge, len(q) - edge, step)
    # where a motor turns or rests its friction is static, not c·sign(q̇):
    # its rows are left out wherever the parallel filter's window (a period
    # of the cutoff each side) reaches a sample that slow
    slow = np.abs(dq) < SLOW * np.max(np.abs(dq), axis=0, keepdims=True)
    near_slow = maximum_filter1d(slow.astype(np.uint8), size=2 * edge + 1, axis=0) > 0
    # the sensors' readings are the environment's force at the sample's
    # instant, as q is: both filters, no half-sample shift
    sensed = log.sensed
    force = np.zeros_like(q) if log.force is None else np.where(sensed, log.force, 0.0)
    force = sosfiltfilt(second, sosfiltfilt(first, force, axis=0), axis=0)[keep]
    return _Prepared(sosfiltfilt(second, X, axis=0)[keep], ~near_slow[keep], torque, log.t, second, keep,
                     force, sensed)


def _newey_west(X: np.ndarray, residual: np.ndarray, groups: np.ndarray, lags: int) -> np.ndarray:
    """(XᵀX)⁻¹ S (XᵀX)⁻¹ with S the Bartlett-weighted sum of the scores'
    autocovariances; a score is the sum of x·e over one sample's rows
    (``groups``: the sample of each row, in time order within a log)."""
    scores = np.zeros((groups.max() + 1, X.shape[1]))
    np.add.at(scores, groups, X * residual[:, None])
    S = scores.T @ scores
    for lag in range(1, lags + 1):
        weight = 1.0 - lag / (lags + 1)
        G = scores[lag:].T @ scores[:-lag]
        S += weight * (G + G.T)
    inverse = np.linalg.pinv(X.T @ X)
    return inverse @ S @ inverse


def identify(ir, logs, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> dict:
    """The estimates of the logs (fmcc.logs.Log, read for this spec), as
    ``fmcc identify --json`` gives them (docs/logs.md)."""
    M = ir.M
    links = bool(ir.links)
    regressor = None
    if links:
        from fmcc.schemes.function_modes.derive.plant import link_regressor
        regressor = link_regressor(ir)
    columns = 3 * M + (2 if links else 0)
    prepared = [_prepared(ir, regressor, log, cutoff_hz) for log in logs]
    rows, groups, offset = [], [], 0
    for log, p in zip(logs, prepared):
        n = len(p.X)
        if n < columns:
            raise Refused(f"{log.path}: {len(log.t)} samples leave {n} after filtering at {cutoff_hz:g} Hz, "
                          f"fewer than the {columns} unknowns: a longer log, or a higher --cutoff")
        rows.append(p.X[p.moving])
        groups.append(np.broadcast_to(np.arange(n)[:, None] + offset, (n, M))[p.moving])
        offset += n
    X, group = np.concatenate(rows), np.concatenate(groups)
    present = np.abs(X).max(axis=0) > 0
    for i in np.flatnonzero(~present[:M]):
        raise Refused(f"motor '{ir.motors[i].name}' does not move in the logs: its inertia and friction "
                      "cannot be identified (run fmcc excite's plan, docs/logs.md)")
    sensed, reading = _sensor_readings(prepared, M)
    free = np.flatnonzero(sensed & (reading >= SENSED))   # the motors whose K_t is estimated
    present = np.concatenate([present, np.ones(len(free), dtype=bool)])

    def design(delay: float):
        """The left side K_tn I + F, and the regressor with a column −K_tn I
        for each motor whose torque constant is estimated."""
        ys, columns_kt = [], []
        for p in prepared:
            torque = p.torques(delay)
            ys.append((torque + p.force)[p.moving])
            K = np.zeros(torque.shape + (len(free),))
            K[:, free, np.arange(len(free))] = -torque[:, free]
            columns_kt.append(K[p.moving])
        return np.concatenate(ys), np.concatenate([X, np.concatenate(columns_kt)], axis=1)

    def fit(delay: float):
        y, Xd = design(delay)
        theta = np.zeros(Xd.shape[1])
        theta[present], *_ = np.linalg.lstsq(Xd[:, present], y, rcond=None)
        return theta, y, y - Xd @ theta, Xd
    # the delay between the currents and the motion they make (the
    # amplifier's, the sensors'; in fmcc's plant, half a substep of its
    # integrator): the one that leaves the least residual, within DELAY_RANGE
    # samples either way
    from scipy.optimize import minimize_scalar
    bound = DELAY_RANGE * ir.sample_time
    found = minimize_scalar(lambda d: float(np.sum(fit(d)[2] ** 2)), bounds=(-bound, bound), method="bounded",
                            options={"xatol": 1e-3 * ir.sample_time})
    delay = float(found.x)
    theta, y, residual, Xd = fit(delay)
    lags = max(8, int(np.ceil(4 * (offset / 100) ** (2 / 9))))
    covariance = np.zeros((len(theta), len(theta)))
    covariance[np.ix_(present, present)] = _newey_west(Xd[:, present], residual, group, lags)
    half = Z95 * np.sqrt(np.maximum(np.diag(covariance), 0))

    def estimated(key: str, k: int) -> dict:
        """An estimate and its 95 % interval, as ``KEY`` and ``KEY_ci``."""
        return {key: float(theta[k]), f"{key}_ci": [float(theta[k] - half[k]), float(theta[k] + half[k])]}
    motors = []
    for i, motor in enumerate(ir.motors):
        entry = {"name": motor.name}
        for key, k in (("inertia", i), ("viscous", M + i), ("coulomb", 2 * M + i)):
            entry.update(estimated(key, k))
        # K_t = K_tn (1 + κ), and its interval with κ's
        entry["torque_constant"], entry["torque_constant_ci"] = None, None
        if i in free:
            k = columns + list(free).index(i)
            entry["torque_constant"] = motor.torque_constant * (1 + float(theta[k]))
            entry["torque_constant_ci"] = [motor.torque_constant * (1 + float(theta[k] + s * half[k]))
                                           for s in (-1, 1)]
        entry["force_sensor"] = None if not sensed[i] else float(reading[i])
        entry["nominal"] = {"inertia": motor.inertia, "viscous": motor.viscous, "coulomb": motor.coulomb,
                            "torque_constant": motor.torque_constant}
        motors.append(entry)
    link_entry = {**estimated("link_mass_factor", 3 * M), **estimated("gravity", 3 * M + 1)} if links else None
    rms = float(np.sqrt(np.mean(residual ** 2)))
    relative = rms / float(np.sqrt(np.mean(y ** 2)))
    return {"motors": motors, "links": link_entry, "delay_s": delay, "residual": rms,
            "residual_relative": relative, "rows": int(len(y)), "cutoff_hz": cutoff_hz,
            "warnings": _doubts(delay, bound, relative, sensed, motors)}


def _sensor_readings(prepared, M: int) -> tuple[np.ndarray, np.ndarray]:
    """Which motors have a force sensor in some log, and what each reads:
    the RMS of its filtered reading over the RMS of its motor's filtered
    torque K_tn I, over the rows used (0 without a sensor)."""
    sensed = np.zeros(M, dtype=bool)
    force, torque = np.zeros(M), np.zeros(M)
    for p in prepared:
        sensed |= p.sensed
        used = p.moving
        force += np.sum(np.where(used, p.force, 0.0) ** 2, axis=0)
        torque += np.sum(np.where(used, p.torques(0.0), 0.0) ** 2, axis=0)
    return sensed, np.sqrt(force / np.maximum(torque, np.finfo(float).tiny))


#: a fit that leaves more of the torque than this unexplained is doubted
DOUBTFUL_RESIDUAL = 0.05


def _doubts(delay: float, bound: float, relative: float, sensed: np.ndarray, motors: list[dict]) -> list[str]:
    """What makes the estimates doubtful, in words for the user: a delay
    the search found at its bound, a residual that explains too little, an
    inertia the logs cannot tell from zero (a motor they do not excite)."""
    doubts = [f"motor '{m['name']}': its inertia {m['inertia']:.3g} [{m['inertia_ci'][0]:.3g}, "
              f"{m['inertia_ci'][1]:.3g}] is not told from 0 by these logs: they do not excite it "
              "(fmcc excite's plan does)" for m in motors if m["inertia_ci"][0] <= 0]
    if abs(delay) > 0.99 * bound:
        doubts.append(f"the delay from the currents to the motion is at the search's bound ({DELAY_RANGE:g} "
                      "samples): the model does not fit these logs")
    if relative > DOUBTFUL_RESIDUAL:
        doubts.append(f"the fit leaves {100 * relative:.3g} % of the torque unexplained"
                      + (": a log with contact forces needs a force sensor in every drive (F_NAME)"
                         if not sensed.all() else ""))
    return doubts


def identification_text(result: dict) -> str:
    def ci(entry, key, unit):
        lo, hi = entry[f"{key}_ci"]
        return f"{key.replace('_', ' ')} {entry[key]:.5g} [{lo:.5g}, {hi:.5g}]{unit}"
    lines = [f"identified from {result['rows']} rows (filtered at {result['cutoff_hz']:g} Hz); "
             "95 % intervals in brackets"]
    for m in result["motors"]:
        lines.append(f"  {m['name']}: {ci(m, 'inertia', '')}, {ci(m, 'viscous', '')}, {ci(m, 'coulomb', '')}"
                     f" (nominal {m['nominal']['inertia']:.5g}, {m['nominal']['viscous']:.5g}, "
                     f"{m['nominal']['coulomb']:.5g})")
        if m["torque_constant"] is not None:
            lines.append(f"    {ci(m, 'torque_constant', '')} (nominal {m['nominal']['torque_constant']:.5g}), "
                         f"its force sensor reading {100 * m['force_sensor']:.3g} % of its torque's RMS")
        elif m["force_sensor"] is not None:
            lines.append(f"    torque constant nominal: its force sensor reads {100 * m['force_sensor']:.3g} % of "
                         f"its torque's RMS, below the {100 * SENSED:g} % that tells it")
    if result["links"]:
        lines.append(f"  links: {ci(result['links'], 'link_mass_factor', '')}, "
                     f"{ci(result['links'], 'gravity', ' m/s²')}")
    lines.append(f"delay from the currents to the motion {1e6 * result['delay_s']:.3g} µs (the least residual's; "
                 "below 0, the motion leads)")
    lines.append(f"residual {result['residual']:.4g} (RMS torque), {100 * result['residual_relative']:.3g} % of "
                 "the filtered torque's RMS")
    lines += [f"warning: {w}" for w in result["warnings"]]
    return "\n".join(lines)


# --- --write ------------------------------------------------------------------

#: the first line of a spec that ``--write`` wrote (fmcc.outputs knows it by it)
WRITE_HEADER = "# fmcc identify --write: motors and observers.reaction_force.gravity identified (docs/logs.md)\n"

def motor_entries(spec, r_names) -> dict[str, tuple]:
    """The spec path of the entry that gives each real motor its data: a
    ``motors[i]`` of the spec or of an arm type (a twin drive's motors, a
    URDF joint's motor named in the type), or a URDF block's ``motor``,
    which every joint of that arm (and of every instance of its type)
    shares."""
    entries: dict[str, tuple] = {}
    for i, motor in enumerate(spec.motors):
        entries[motor.name] = ("motors", i)
    types = {t.name: (k, t) for k, t in enumerate(spec.arm_types)}
    plain_urdf = [i for i, arm in enumerate(spec.arms) if getattr(arm, "urdf", None) is not None]
    for name in r_names:
        if name in entries:
            continue
        for arm in spec.arms:
            if getattr(arm, "type", None) in types and name.endswith("_" + arm.name):
                k, arm_type = types[arm.type]
                local = name[:-len(arm.name) - 1]
                listed = [j for j, m in enumerate(arm_type.motors) if m.name == local]
                if listed:
                    entries[name] = ("arm_types", k, "motors", listed[0])
                elif arm_type.urdf is not None:
                    entries[name] = ("arm_types", k, "urdf", "motor")
                break
        else:
            if len(plain_urdf) == 1:
                entries[name] = ("arms", plain_urdf[0], "urdf", "motor")
    return entries


def identified_edits(spec, result: dict) -> tuple[dict, list[str]]:
    """The values ``--write`` sets (spec path → number) and a note for each
    entry that several motors share (it gets their mean) or an estimate
    below zero (written as 0)."""
    entries = motor_entries(spec, [m["name"] for m in result["motors"]])
    shared: dict[tuple, list[dict]] = {}
    for motor in result["motors"]:
        if motor["name"] not in entries:
            raise Refused(f"--write: cannot tell which entry of the spec gives motor '{motor['name']}' its data")
        shared.setdefault(entries[motor["name"]], []).append(motor)
    edits, notes = {}, []
    for path, motors in shared.items():
        for key, target in (("inertia", ("inertia",)), ("viscous", ("friction", "viscous")),
                            ("coulomb", ("friction", "coulomb"))):
            values = [m[key] for m in motors]
            value = float(np.mean(values))
            if value <= 0 and key == "inertia":
                raise Refused(f"--write: the identified inertia of {', '.join(m['name'] for m in motors)} is "
                              f"{value:.3g}, not positive: the logs do not excite it")
            if value < 0:
                notes.append(f"{'.'.join(map(str, path + target))}: {value:.3g} identified, written as 0")
                value = 0.0
            edits[path + target] = value
        # a torque constant where every motor of the entry had it estimated
        constants = [m["torque_constant"] for m in motors]
        if all(k is not None for k in constants):
            edits[path + ("torque_constant",)] = float(np.mean(constants))
        elif any(k is not None for k in constants):
            notes.append(f"{'.'.join(map(str, path))}.torque_constant: estimated for some of the motors that "
                         "share it, not all; kept")
        if len(motors) > 1:
            notes.append(f"{'.'.join(map(str, path))}: shared by {len(motors)} motors, written with their mean")
    if result["links"] is not None:
        edits[("observers", "reaction_force", "gravity")] = max(result["links"]["gravity"], 0.0)
    return edits, notes
