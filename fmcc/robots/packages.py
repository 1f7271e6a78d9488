"""Find the file a URDF reference names: ``package://NAME/REST`` the ROS way,
anything else as a path relative to the file that refers to it.

The search path for package ``NAME``, first match wins (docs/robots.md):

1. each entry ``D`` of ``ROS_PACKAGE_PATH`` (ROS 1): ``D`` itself if its last
   part is ``NAME``, else ``D/NAME``;
2. each prefix ``P`` of ``AMENT_PREFIX_PATH`` (ROS 2): ``P/share/NAME``;
3. the data packages installed beside fmcc: ``S/cmeel.prefix/share/NAME``
   for every ``S`` on ``sys.path`` (example-robot-data, the robot
   descriptions pip installs) and ``sys.prefix/share/NAME``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE_SCHEME = "package://"


class PackageEscape(ValueError):
    """A ``package://NAME/REST`` whose REST leads out of the package's
    directory (``..``, an absolute REST, or a link pointing outside)."""

    def __init__(self, name: str, root: Path, target: Path):
        super().__init__(name)
        self.name = name
        self.root = root
        self.target = target


class PackageNotFound(LookupError):
    def __init__(self, name: str, searched: list[Path]):
        super().__init__(name)
        self.name = name
        self.searched = searched


def search_path(name: str) -> list[Path]:
    """Where package ``name`` may be, in the order they are tried."""
    places: list[Path] = []
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        root = Path(entry)
        places.append(root if root.name == name else root / name)
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        places.append(Path(prefix) / "share" / name)
    for entry in sys.path:
        if entry:
            places.append(Path(entry) / "cmeel.prefix" / "share" / name)
    places.append(Path(sys.prefix) / "share" / name)
    return places


def package_directory(name: str) -> Path:
    places = search_path(name)
    for place in places:
        if place.is_dir():
            return place
    raise PackageNotFound(name, places)


def resolve_reference(reference: str, relative_to: Path) -> Path:
    """The file ``reference`` names; a plain path is relative to the
    directory ``relative_to``. Raises :class:`PackageNotFound`, and
    :class:`PackageEscape` for a package path that leaves its package."""
    if reference.startswith(PACKAGE_SCHEME):
        name, _, rest = reference[len(PACKAGE_SCHEME):].partition("/")
        root = package_directory(name)
        # a package URI names a file of that package and nothing else: the
        # path is resolved (``..`` and links followed) and must stay below
        # the package's real directory; ``Path(root) / "/etc"`` would be
        # /etc, and ``a/../../..`` climbs out
        real_root = root.resolve()
        try:
            target = (real_root / rest).resolve()
        except RuntimeError:        # a loop of links (Python < 3.13 raises, not OSError)
            raise PackageEscape(name, real_root, real_root / rest) from None
        if target != real_root and real_root not in target.parents:
            raise PackageEscape(name, real_root, target)
        return target
    if reference.startswith("file://"):
        return Path(reference[len("file://"):])
    return relative_to / reference
