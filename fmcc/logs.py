"""Logs of a robot's runs: what ``fmcc identify`` reads and ``fmcc simulate
--log`` writes (docs/logs.md).

A log is one record per control sample: the time, the role running, and per
real motor its encoder position ``q``, its commanded current ``I`` and, for a
motor with a force or torque sensor in its drive, what the sensor reads
``F`` (the environment's force on the motor's coordinate, N or N·m). Two
encodings hold the same record:

* **CSV** with a header line: ``t``, optionally ``role``, then ``q_NAME`` and
  ``I_NAME`` for every real motor of the spec and ``F_NAME`` for those that
  have a sensor (any order). Other columns are allowed and ignored, so the
  table of ``fmcc simulate --csv`` is a log too. Lines that begin with ``#``
  before the header are comments.
* **HDF5** (``.h5``, ``.hdf5``; read with h5py): datasets ``t`` (n),
  ``q`` and ``current`` (n × M) and optionally ``role`` (n), and the root's
  attribute ``motors``, the names of the columns of ``q`` and ``current``;
  optionally ``force`` (n × K) with the attribute ``force_motors``, the
  names of its K columns.

Reading checks the log against the spec it is for, and every mistake is a
:class:`LogError` located in the file (``LOG:LINE:COL`` for CSV, the dataset
and the element for HDF5): a missing or repeated column, a row with too few
fields, a value that is not a finite number, time that does not increase or
whose step is not the spec's sample time, a role the spec does not have.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmcc.errors import LogError, did_you_mean

#: how far one step of the log's time may be from the spec's sample time,
#: as a fraction of it (a real controller's timestamps jitter)
SAMPLE_TIME_TOLERANCE = 0.01

HDF5_SUFFIXES = (".h5", ".hdf5")


@dataclass(frozen=True)
class Log:
    """A log read and checked against its spec: n samples of M motors, in
    the spec's order of motors."""
    path: str
    t: np.ndarray          # (n,) s
    q: np.ndarray          # (n, M) rad or m
    current: np.ndarray    # (n, M) A
    role: np.ndarray       # (n,) the role's index in the spec
    #: where sample k is in the file, for messages: CSV line numbers (1-based)
    lines: np.ndarray | None = None
    #: (n, M) the force sensors' readings (N or N·m), NaN in the columns of
    #: motors without one; None when no motor has one
    force: np.ndarray | None = None

    @property
    def sensed(self) -> np.ndarray:
        """(M,) whether each motor has a force sensor in the log."""
        if self.force is None:
            return np.zeros(self.q.shape[1], dtype=bool)
        return ~np.isnan(self.force[0])

    def where(self, sample: int) -> str:
        """Where sample k is, for a located message: ``LOG:LINE:1`` of a CSV
        log, ``LOG: /t[k]`` of an HDF5 one."""
        if self.lines is not None:
            return f"{self.path}:{int(self.lines[sample])}:1"
        return f"{self.path}: /t[{sample}]"


def read_log(path: str | Path, motors: list[str], roles: list[str], sample_time: float) -> Log:
    """The log at ``path``, checked for a spec of these motors, roles and
    sample time."""
    path = str(path)
    if path.lower().endswith(HDF5_SUFFIXES):
        t, q, current, role, lines, force = _read_hdf5(path, motors, roles)
        locate = lambda k: f"{path}: /t[{k}]"
        end = f"{path}: /t"
    else:
        t, q, current, role, lines, locate, force = _read_csv(path, motors, roles)
        end = f"{path}:{int(lines[-1]) if len(lines) else 1}:1"
    if len(t) < 2:
        raise LogError(end, f"{len(t)} sample{'s' if len(t) != 1 else ''}: a log needs at least two")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise LogError(locate(k), f"t = {float(t[k])!r} s does not increase (the sample before is at "
                                  f"{float(t[k - 1])!r} s)")
    bad = np.flatnonzero(np.abs(steps - sample_time) > SAMPLE_TIME_TOLERANCE * sample_time)
    if bad.size:
        k = int(bad[0]) + 1
        raise LogError(locate(k), f"a step of {steps[k - 1]:.6g} s from the sample before; the spec's "
                                  f"sample time is {sample_time:.6g} s (within {SAMPLE_TIME_TOLERANCE:.0%})")
    return Log(path, t, q, current, role, lines, force)


def _role_indices(values, roles: list[str], locate) -> np.ndarray:
    """A role column's entries, names or 0-based indices, as indices."""
    out = np.empty(len(values), dtype=int)
    for k, value in enumerate(values):
        text = value.decode() if isinstance(value, bytes) else str(value)
        if text in roles:
            out[k] = roles.index(text)
            continue
        try:
            number = float(text)
        except ValueError:
            number = None
        if number is None or number != int(number) or not 0 <= number < len(roles):
            raise LogError(locate(k), f"role {text[:40]!r} is not a role of the spec "
                                      f"({', '.join(roles)}; or their index, 0 to {len(roles) - 1})"
                                      + did_you_mean(text, roles))
        out[k] = int(number)
    return out


# --- CSV --------------------------------------------------------------------

def _csv_columns(path: str, header: str, line: int, motors: list[str]) -> dict[str, int]:
    """The header's columns by name, every motor's there once."""
    names = header.split(",")
    columns: dict[str, int] = {}
    offsets = np.cumsum([0] + [len(n) + 1 for n in names])
    for i, name in enumerate(names):
        name = name.strip().strip('"')    # a spreadsheet may quote the names
        if name in columns:
            raise LogError(f"{path}:{line}:{offsets[i] + 1}", f"column {name!r} appears twice")
        columns[name] = i
    motor_columns = [p + m for m in motors for p in ("q_", "I_")]
    known = motor_columns + ["F_" + m for m in motors]
    for name, i in columns.items():
        if name.startswith(("q_", "I_", "F_")) and name not in known:
            raise LogError(f"{path}:{line}:{offsets[i] + 1}",
                           f"column {name!r} names no motor of the spec ({', '.join(motors)})"
                           + did_you_mean(name, known))
    for name in ["t", *motor_columns]:
        if name not in columns:
            raise LogError(f"{path}:{line}:1", f"the header has no column {name!r} (a log has t, "
                                               "q_NAME and I_NAME for every motor: docs/logs.md)")
    return columns


def _read_csv(path: str, motors: list[str], roles: list[str]):
    try:
        # a spreadsheet's byte-order mark is not part of the first name
        text = Path(path).read_bytes().decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = Path(path).read_bytes()[:exc.start].count(b"\n") + 1
        raise LogError(f"{path}:{line}:1", "not UTF-8 text (a CSV log, or .h5 for HDF5)") from None
    except OSError as exc:
        raise LogError(path, f"cannot be read: {exc.strerror or exc}") from None
    all_lines = text.split("\n")
    first = 0
    while first < len(all_lines) and all_lines[first].startswith("#"):
        first += 1
    if first >= len(all_lines) or not all_lines[first].strip():
        raise LogError(f"{path}:{first + 1}:1", "no header line (t,role,q_NAME...,I_NAME...)")
    header_line = first + 1
    columns = _csv_columns(path, all_lines[first].rstrip("\r"), header_line, motors)
    width = len(all_lines[first].split(","))
    rows, lines = [], []
    for number, raw in enumerate(all_lines[first + 1:], start=header_line + 1):
        raw = raw.rstrip("\r")
        if not raw:
            continue
        fields = raw.split(",")
        if len(fields) != width:
            raise LogError(f"{path}:{number}:{len(raw) + 1}",
                           f"{len(fields)} field{'s' if len(fields) != 1 else ''}, the header has {width}"
                           + (" (the log is truncated)" if number >= len(all_lines) - 1 else ""))
        rows.append(fields)
        lines.append(number)
    lines = np.array(lines, dtype=int)

    def field_at(k: int, column: int) -> str:
        raw = all_lines[lines[k] - 1].rstrip("\r")
        start = sum(len(f) + 1 for f in raw.split(",")[:column])
        return f"{path}:{lines[k]}:{start + 1}"

    table = np.array(rows, dtype=object).reshape(len(rows), width)

    def numbers(name: str) -> np.ndarray:
        column = columns[name]
        try:
            values = table[:, column].astype(float)
        except ValueError:
            for k, value in enumerate(table[:, column]):
                try:
                    float(value)
                except ValueError:
                    raise LogError(field_at(k, column), f"{name} = {value.strip()[:40]!r} is not a number") from None
            raise
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise LogError(field_at(k, column), f"{name} = {table[k, column].strip()!r} is not finite")
        return values

    t = numbers("t")
    q = np.column_stack([numbers("q_" + m) for m in motors]) if rows else np.zeros((0, len(motors)))
    current = np.column_stack([numbers("I_" + m) for m in motors]) if rows else np.zeros((0, len(motors)))
    force = None
    if any("F_" + m in columns for m in motors):
        force = np.full((len(rows), len(motors)), np.nan)
        for i, m in enumerate(motors):
            if "F_" + m in columns:
                force[:, i] = numbers("F_" + m)
    if "role" in columns:
        role = _role_indices([v.strip() for v in table[:, columns["role"]]], roles,
                             lambda k: field_at(k, columns["role"]))
    else:
        role = np.zeros(len(rows), dtype=int)
    t_column = columns["t"]
    return t, q, current, role, lines, (lambda k: field_at(k, t_column)), force


def write_csv(path, t, role, q, current, motors: list[str], force=None) -> None:
    """A CSV log, every value at 17 significant digits (it reads back as
    itself); ``force`` (n × M), every motor's sensor, or None for none."""
    names = [f"q_{m}" for m in motors] + [f"I_{m}" for m in motors]
    blocks = [t, role, q, current]
    if force is not None:
        names += [f"F_{m}" for m in motors]
        blocks.append(force)
    table = np.column_stack(blocks)
    formats = ["%.17g", "%d"] + ["%.17g"] * len(names)
    np.savetxt(path, table, delimiter=",", header=",".join(["t", "role"] + names), comments="", fmt=formats)


# --- HDF5 -------------------------------------------------------------------

def _read_hdf5(path: str, motors: list[str], roles: list[str]):
    import h5py
    try:
        file = h5py.File(path, "r")
    except OSError as exc:
        raise LogError(path, f"not an HDF5 file fmcc can read ({str(exc)[:80]})") from None
    with file:
        names = _hdf5_names(file, "motors", "q's and current's", motors, path)
        for name in motors:
            if name not in names:
                raise LogError(f"{path}: /.motors", f"motor {name!r} is missing")
        order = [names.index(m) for m in motors]
        sensors = _hdf5_names(file, "force_motors", "force's", motors, path) if "force" in file else []
        data = {}
        for key, dims, width in (("t", 1, 0), ("q", 2, len(names)), ("current", 2, len(names)),
                                 ("force", 2, len(sensors))):
            if key == "force" and key not in file:
                continue
            if key not in file or not isinstance(file[key], h5py.Dataset):
                raise LogError(f"{path}: /{key}", "missing (a log has datasets t, q and current)")
            values = np.asarray(file[key][()], dtype=float)
            if values.ndim != dims or (dims == 2 and values.shape[1] != width):
                wanted = "(n,)" if dims == 1 else f"(n, {width})"
                raise LogError(f"{path}: /{key}", f"shape {values.shape}, not {wanted}")
            data[key] = values
        n = len(data["t"])
        for key in [k for k in ("q", "current", "force") if k in data]:
            if len(data[key]) != n:
                raise LogError(f"{path}: /{key}", f"{len(data[key])} samples, /t has {n} (the log is truncated)")
        for key, values in data.items():
            bad = np.argwhere(~np.isfinite(values))
            if bad.size:
                index = ", ".join(str(int(i)) for i in bad[0])
                raise LogError(f"{path}: /{key}[{index}]", f"{float(values[tuple(bad[0])])!r} is not finite")
        if "role" in file:
            raw = np.atleast_1d(file["role"][()])
            if len(raw) != n:
                raise LogError(f"{path}: /role", f"{len(raw)} samples, /t has {n}")
            role = _role_indices(raw, roles, lambda k: f"{path}: /role[{k}]")
        else:
            role = np.zeros(n, dtype=int)
    force = None
    if "force" in data:
        force = np.full((n, len(motors)), np.nan)
        for k, name in enumerate(sensors):
            force[:, motors.index(name)] = data["force"][:, k]
    return data["t"], data["q"][:, order], data["current"][:, order], role, None, force


def _hdf5_names(file, attribute: str, columns: str, motors: list[str], path: str) -> list[str]:
    """The motors an attribute names (those of the ``columns`` datasets'
    columns), each a motor of the spec, once."""
    names = file.attrs.get(attribute)
    if names is None:
        raise LogError(f"{path}: /", f"no attribute {attribute!r} (the names of {columns} columns)")
    names = [n.decode() if isinstance(n, bytes) else str(n) for n in np.atleast_1d(names)]
    for i, name in enumerate(names):
        if name not in motors or name in names[:i]:
            raise LogError(f"{path}: /.{attribute}[{i}]", f"{name!r} is " + (
                "named twice" if name in motors else
                f"no motor of the spec ({', '.join(motors)})" + did_you_mean(name, motors)))
    return names


def write_hdf5(path, t, role, q, current, motors: list[str], force=None) -> None:
    """An HDF5 log: the same record as the CSV, in binary64."""
    import h5py
    with h5py.File(path, "w") as file:
        file.attrs["format"] = "fmcc-log"
        file.attrs["version"] = 1
        file.attrs["motors"] = np.array(motors, dtype=h5py.string_dtype())
        file.create_dataset("t", data=np.asarray(t, dtype=float))
        file.create_dataset("role", data=np.asarray(role, dtype=np.int32))
        file.create_dataset("q", data=np.asarray(q, dtype=float))
        file.create_dataset("current", data=np.asarray(current, dtype=float))
        if force is not None:
            file.attrs["force_motors"] = np.array(motors, dtype=h5py.string_dtype())
            file.create_dataset("force", data=np.asarray(force, dtype=float))


def write_log(path, columns: list[str], table: np.ndarray) -> None:
    """The log of a run's table (``fmcc simulate``'s): its time, role and
    every ``q_``/``I_`` column, and the ``F_`` columns where the run has
    the plant's truth (an ideal sensor in every drive), as CSV or (by the
    suffix) HDF5."""
    motors = [c[2:] for c in columns if c.startswith("q_")]
    index = {c: i for i, c in enumerate(columns)}
    t, role = table[:, index["t"]], np.rint(table[:, index["role"]]).astype(int)
    q = table[:, [index["q_" + m] for m in motors]]
    current = table[:, [index["I_" + m] for m in motors]]
    force = None
    if all("F_" + m in index for m in motors):
        force = table[:, [index["F_" + m] for m in motors]]
        # a plant that gives no truth has NaN in every row; one whose run blew
        # up has its truth until then, and keeps the columns as the harness's
        # --log does (the same bytes)
        if np.isnan(force).all():
            force = None
    writer = write_hdf5 if str(path).lower().endswith(HDF5_SUFFIXES) else write_csv
    writer(path, t, role, q, current, motors, force)
