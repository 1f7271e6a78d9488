"""fmcc's C that links MuJoCo, built against the installed wheel (issue 30;
docs/mujoco.md): the function-mode harness's plant
(``fmcc/runtime/fmcc_mujoco_plant.c``) and the virtual-arm loop
(``fmcc/runtime/fmcc_varm_mujoco.c``). The wheel ships ``include/mujoco``
and ``libmujoco.so.*`` beside its Python package; both are found from
``mujoco.__file__``, so no machine path is written anywhere. The library
is linked by its file, whose soname is the one the bindings loaded, so a
process that imported mujoco has one MuJoCo in it.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from importlib.resources import files
from pathlib import Path


def mujoco_paths() -> tuple[Path, Path]:
    """The installed wheel's header folder and libmujoco (a refusal, one
    line, where the wheel ships neither: a build of mujoco from source)."""
    import mujoco
    from fmcc.errors import Refused
    package = Path(mujoco.__file__).parent
    include = package / "include"
    libraries = sorted(package.glob("libmujoco.so*"))
    if not (include / "mujoco" / "mujoco.h").is_file() or not libraries:
        raise Refused(f"--plant mujoco builds its plant against the mujoco wheel's include/ and libmujoco, "
                      f"and {package} has not both: pip install --force-reinstall mujoco")
    return include, libraries[0]


def native_library(entry: Path, source_name: str) -> Path:
    """The shared library of ``source_name`` (a C file of fmcc/runtime),
    built into the folder ``entry`` once per MuJoCo and source (its name
    holds their digest): in a scratch folder, then renamed in, so that two runs at
    once never load a half-written library."""
    import mujoco
    from fmcc.build import run_tool, strict_flags
    from fmcc.engine import CC, OPTIMISATION
    include, library = mujoco_paths()
    source = (files("fmcc") / "runtime" / source_name).read_bytes()
    digest = hashlib.sha256(b"\0".join([source, str(library).encode(), mujoco.__version__.encode(),
                                        strict_flags(OPTIMISATION).encode()])).hexdigest()[:16]
    target = entry / f"lib{Path(source_name).stem}_{digest}.so"
    if target.exists():
        return target
    with tempfile.TemporaryDirectory(prefix="fmcc-plant-", dir=entry.parent) as scratch:
        (Path(scratch) / source_name).write_bytes(source)
        run_tool([CC, *strict_flags(OPTIMISATION).split(), "-fPIC", "-shared", "-isystem", str(include),
                  "-o", target.name, source_name, str(library), f"-Wl,-rpath,{library.parent}", "-lm"],
                 scratch, what=f"cc of {source_name}")
        os.replace(Path(scratch) / target.name, target)
    return target
