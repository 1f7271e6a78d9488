"""The trajectory file of a generated harness (``--trajectory FILE``), read
back for ``fmcc simulate``'s C engine: the format of
``fmcc/runtime/fmcc_trajectory.h`` and docs/trajectory-format.md.

A reader of version 1 refuses another version, a header it does not know
and a truncated row, so that figures are never measured on a partial run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAGIC = "fmcc-trajectory"
VERSION = 1


class TrajectoryFileError(ValueError):
    pass


@dataclass(frozen=True)
class TrajectoryFile:
    scheme: str
    columns: tuple[str, ...]
    #: samples × columns
    data: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def group(self, prefix: str) -> np.ndarray:
        """The columns named ``prefix`` + anything, in file order (samples × k)."""
        index = [i for i, name in enumerate(self.columns) if name.startswith(prefix)]
        return self.data[:, index]


def read_trajectory(path: str | Path) -> TrajectoryFile:
    raw = Path(path).read_bytes()
    header, fields, offset = {}, ("magic", "scheme", "byteorder", "columns", "data"), 0
    for expected in fields:
        end = raw.find(b"\n", offset)
        if end < 0:
            raise TrajectoryFileError(f"{path}: the header ends before '{expected}'")
        line = raw[offset:end].decode("ascii", errors="replace").split()
        offset = end + 1
        key = MAGIC if expected == "magic" else expected
        if not line or line[0] != key:
            raise TrajectoryFileError(f"{path}: expected '{key}' in the header, found {line[:1]}")
        header[expected] = line[1:]
    if header["magic"] != [str(VERSION)]:
        raise TrajectoryFileError(f"{path}: trajectory format version {' '.join(header['magic'])}, "
                                  f"this fmcc reads version {VERSION}")
    order = {"little": "<", "big": ">"}.get(" ".join(header["byteorder"]))
    if order is None:
        raise TrajectoryFileError(f"{path}: unknown byte order {header['byteorder']}")
    count, names = int(header["columns"][0]), tuple(header["columns"][1:])
    if len(names) != count or count == 0:
        raise TrajectoryFileError(f"{path}: {count} columns announced, {len(names)} named")
    body = raw[offset:]
    if len(body) % (8 * count):
        raise TrajectoryFileError(f"{path}: truncated ({len(body)} bytes is not whole rows of "
                                  f"{count} values)")
    data = np.frombuffer(body, dtype=order + "f8").reshape(-1, count).astype(float)
    return TrajectoryFile(" ".join(header["scheme"]), names, data)
