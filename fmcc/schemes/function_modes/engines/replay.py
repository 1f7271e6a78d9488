"""``fmcc replay``: a log's measured positions through the generated step, sample
by sample, in the log's roles (docs/logs.md, "Replay").

The cached harness (fmcc.engine) runs ``--replay IN OUT``: the controller
alone, each sample with the scenario's references at its time, and writes
what the step gave: the currents, the DOB's disturbance estimates, the
modes' forces from the RFOB, the limits' activity and the function each
limit displaced. The replayed currents are compared with the log's: a log
that fmcc's own harness wrote matches bit for bit; the first sample where
another does not is reported with its line.
"""

from __future__ import annotations

import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmcc.errors import EngineError
from fmcc.schemes.function_modes.engines.measure import displaced_functions
from fmcc.trajectory import read_trajectory


@dataclass(frozen=True)
class Replay:
    """What the step gave at each of the log's samples."""
    t: np.ndarray
    role: np.ndarray          # (n,) role index
    status: np.ndarray        # (n,) the step's status word
    current: np.ndarray       # (n, M) A
    tau_dis: np.ndarray       # (n, M) the DOB's estimates
    f_F: np.ndarray           # (n, F) the modes' forces (RFOB)
    active: np.ndarray        # (n, L) +1 upper, -1 lower, 0
    displaced_by: np.ndarray  # (n, N) per role slot: the limit's index, -1 none


def run_replay(harness: Path, log) -> Replay:
    """The harness's ``--replay`` on ``log`` (fmcc.logs.Log)."""
    with tempfile.TemporaryDirectory(prefix="fmcc-replay-") as scratch:
        given, out = Path(scratch) / "in", Path(scratch) / "out"
        np.column_stack([log.t, log.role, log.q]).astype(np.float64).tofile(given)
        done = subprocess.run([str(harness), "--replay", str(given), str(out)], capture_output=True,
                              text=True, timeout=3600)
        if done.returncode != 0 or not out.is_file():
            raise EngineError(f"the generated harness {harness} --replay ended with exit "
                              f"{done.returncode}: {done.stderr.strip()[-500:]}")
        trajectory = read_trajectory(out)
    groups = {name: trajectory.group(name) if name in trajectory.groups else np.zeros((len(trajectory.t), 0))
              for name in ("current", "tau_dis", "f", "active", "displaced")}
    return Replay(trajectory.t, np.rint(trajectory.column("role")).astype(int),
                  np.rint(trajectory.column("status")).astype(int), groups["current"], groups["tau_dis"],
                  groups["f"], np.rint(groups["active"]).astype(int), np.rint(groups["displaced"]).astype(int))


def compared(ir, log, replay: Replay, tolerance: float) -> dict:
    """``fmcc replay --json``: the samples, those whose currents differ from
    the log's by more than ``tolerance`` (0: any bit), the first of them,
    and what the step did: the roles, the limits' activity, the functions
    displaced."""
    difference = np.abs(replay.current - log.current)
    # a NaN difference is a mismatch too: "not within" rather than "beyond"
    differs = ~(difference <= tolerance)
    mismatched = np.flatnonzero(differs.any(axis=1))
    first = None
    if mismatched.size:
        k = int(mismatched[0])
        i = int(np.flatnonzero(differs[k])[0])
        first = {"sample": k, "line": int(log.lines[k]) if log.lines is not None else None,
                 "t": float(log.t[k]), "motor": ir.motors[i].name, "logged": float(log.current[k, i]),
                 "replayed": float(replay.current[k, i])}
    limits = []
    for limit in ir.limits:
        active = replay.active[:, limit.index] != 0
        displaced = displaced_functions(ir, replay.role, replay.displaced_by, limit.index)
        limits.append({"name": limit.name, "active_samples": int(active.sum()),
                       "first_active_t": float(log.t[np.argmax(active)]) if active.any() else None,
                       "displaced": sorted(displaced)})
    return {"samples": int(len(log.t)), "tolerance": tolerance, "mismatches": int(mismatched.size),
            "first_mismatch": first, "largest_difference": float(np.max(difference, initial=0.0)),
            "roles": [{"name": r.name, "samples": int(np.sum(replay.role == r.index))} for r in ir.roles],
            "saturated_samples": int(np.sum(replay.status & 8 != 0)),
            "limits": limits}


def replay_text(result: dict, log_path: str) -> str:
    lines = [f"replayed {result['samples']} samples of {log_path} through the generated step"]
    first = result["first_mismatch"]
    if first is None:
        within = "bit for bit" if result["tolerance"] == 0 else f"within {result['tolerance']:g} A"
        lines.append(f"currents: every sample matches the log {within}")
    else:
        where = f"{log_path}:{first['line']}" if first["line"] is not None else f"sample {first['sample'] + 1}"
        count = result["mismatches"]
        lines.append(f"currents: {count} sample{'s' if count != 1 else ''} differ; the first at {where} "
                     f"(t = {first['t']:.6g} s): I_{first['motor']} logged {first['logged']!r} A, "
                     f"replayed {first['replayed']!r} A")
    lines.append("roles: " + ", ".join(f"{r['name']} {r['samples']} samples" for r in result["roles"]))
    idle = [limit["name"] for limit in result["limits"] if not limit["active_samples"]]
    for limit in result["limits"]:
        if limit["active_samples"]:
            lines.append(f"limit {limit['name']}: active {limit['active_samples']} samples from "
                         f"t = {limit['first_active_t']:.6g} s, displacing {', '.join(limit['displaced']) or 'none'}")
    if idle:
        lines.append(f"limits never active ({len(idle)} of {len(result['limits'])}): {', '.join(idle)}")
    return "\n".join(lines)


def replay_table(ir, replay: Replay) -> tuple[list[str], np.ndarray]:
    """``fmcc replay --csv``: per sample the time, role, status, currents,
    DOB estimates, modes' forces, limits' activity and, per function, the
    limit displacing it (-1: none)."""
    displaced = np.full((len(replay.t), len(ir.functions)), -1)
    for k in range(len(replay.t)):
        for slot, function in enumerate(ir.roles[replay.role[k]].functions):
            displaced[k, function] = replay.displaced_by[k, slot]
    columns = (["t", "role", "status"] + [f"I_{m}" for m in ir.r_names] + [f"tau_dis_{m}" for m in ir.r_names]
               + [f"f_{f.name}" for f in ir.functions] + [f"active_{l.name}" for l in ir.limits]
               + [f"displaced_by_{f.name}" for f in ir.functions])
    return columns, np.column_stack([replay.t, replay.role, replay.status, replay.current, replay.tau_dis,
                                     replay.f_F, replay.active, displaced])
