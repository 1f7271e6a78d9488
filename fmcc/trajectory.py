"""The one record of a closed-loop run, :class:`Trajectory`, whichever scheme
and whichever engine made it (the generated C, the NumPy reference, the
harness on MuJoCo), and the reader of the harness's trajectory file
(``--trajectory FILE``: the format of ``fmcc/runtime/fmcc_trajectory.h`` and
docs/trajectory-format.md), which returns one.

A reader of version 1 refuses another version, a header it does not know
and a truncated row, so that figures are never measured on a partial run.
Light on imports (NumPy only), so that a warm ``fmcc simulate`` loads
neither CasADi nor SymPy.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

MAGIC = "fmcc-trajectory"
VERSION = 1


class TrajectoryFileError(ValueError):
    pass


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A run, one row per recorded sample: named groups of columns
    (samples × k each), the groups of the trajectory file. A file column
    ``GROUP:KEY`` is one column of group ``GROUP``; a plain name (``t``,
    ``role``, ``H``) is a group of one column. Which groups a run has, and
    what they hold, is its scheme's (docs/trajectory-format.md, "Columns");
    a scheme's derived views of them are functions of that scheme, not
    another record."""
    scheme: str
    #: group name → samples × k, in the order of the file
    groups: Mapping[str, np.ndarray]

    def __post_init__(self):
        rows = {name: np.shape(values) for name, values in self.groups.items()}
        if "t" not in rows:
            raise ValueError(f"a {self.scheme} trajectory without its times 't'")
        if any(len(shape) != 2 or shape[0] != rows["t"][0] for shape in rows.values()):
            raise ValueError(f"the groups of a {self.scheme} trajectory are not all samples × k: {rows}")

    @property
    def t(self) -> np.ndarray:
        return self.column("t")

    def group(self, name: str) -> np.ndarray:
        """The columns of group ``name`` (samples × k)."""
        try:
            return self.groups[name]
        except KeyError:
            raise KeyError(f"no group {name!r} in this {self.scheme} trajectory "
                           f"(it has {', '.join(self.groups)})") from None

    def column(self, name: str) -> np.ndarray:
        """The one column of group ``name`` (samples)."""
        values = self.group(name)
        if values.shape[1] != 1:
            raise KeyError(f"the group {name!r} of this {self.scheme} trajectory has "
                           f"{values.shape[1]} columns, not one")
        return values[:, 0]

    def with_groups(self, **groups: np.ndarray) -> Trajectory:
        """The same run with ``groups`` replaced or added."""
        return Trajectory(self.scheme, {**self.groups, **groups})

    def table(self, names: Mapping[str, Sequence[str]]) -> tuple[list[str], np.ndarray]:
        """A flat table (the CSV of ``fmcc simulate --csv``): the groups
        ``names`` lists, in its order, their columns named by it. A group
        named with fewer names than it has columns gives its first ones (the
        function modes' CSV leaves the free bodies out of ``plant``)."""
        header, blocks = [], []
        for group, labels in names.items():
            values = self.group(group)
            if len(labels) > values.shape[1]:
                raise ValueError(f"{len(labels)} names for the {values.shape[1]} columns of {group!r}")
            header += list(labels)
            blocks.append(values[:, :len(labels)])
        return header, np.column_stack(blocks)


def read_trajectory(path: str | Path) -> Trajectory:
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
    members: dict[str, list[int]] = {}
    for index, name in enumerate(names):
        members.setdefault(name.partition(":")[0], []).append(index)
    if "t" not in members:
        raise TrajectoryFileError(f"{path}: no column 't'")
    return Trajectory(" ".join(header["scheme"]), {group: data[:, index] for group, index in members.items()})
