"""Closed loop: MuJoCo's arm driven by the generated C controller (issue 7, item 3).

The plant is the generated ``NAME.xml`` (:mod:`fmcc.schemes.virtual_arms.mujoco.model`)
stepped by MuJoCo; the controller is the generated C, called through the
generated ctypes binding ``fmcc_NAME.py`` and ``libfmcc_NAME.so`` (``make
lib``). Each control sample (the spec's step h):

1. read θ, θ̇ from MuJoCo (``qpos``, ``qvel``) and X*(t) from the C;
2. τ, ṡ = controller; s += ṡ·h (the embedded caller's integration of eq. 19);
3. ``ctrl`` = τ (motors, gear 1), held for the sample (zero-order hold);
4. ``substeps`` MuJoCo steps of h / substeps with its RK4 integrator.

The loop is C (``fmcc/runtime/fmcc_varm_mujoco.c``, built against the
installed wheel: :mod:`fmcc.mujoco_native`); Python builds the model and
reads the end.

fmcc's own simulator (``fmcc simulate``; the generated harness integrates the
same way, equal to it within 1e-9) evaluates τ at every RK4 stage, i.e. a
continuous-time controller; the loop here is sampled. That, and MuJoCo's own
dynamics algorithms, are what the comparison measures.

``python -m fmcc.schemes.virtual_arms.mujoco_compare SPEC [--substeps K]`` prints the JSON of
:func:`compare` (the same as ``fmcc simulate SPEC --plant mujoco --json``); that
entry point loads a spec file, so it sits above the scheme's façade
(scheme.py), which imports this module.
"""

from __future__ import annotations

import importlib.util
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmcc.codegen.render import prefix_of
from fmcc.codegen.write import write_directory
from fmcc.schemes.virtual_arms.ir import VarmSystem
from fmcc.schemes.virtual_arms.reference.simulate import end_points
from fmcc.build import build, make, strict_flags


def build_library(directory: str | Path) -> None:
    """``make lib``: libfmcc_NAME.so with the strict flags, -fPIC -shared."""
    make(directory, "lib", {"CFLAGS": strict_flags()})


def load_binding(directory: str | Path, name: str):
    """The generated ``fmcc_NAME.py`` of ``directory``, imported as a module
    of its own (not put on sys.path: two directories may hold the same name)."""
    path = Path(directory) / f"{prefix_of(name)}.py"
    spec = importlib.util.spec_from_file_location(f"{prefix_of(name)}_binding_{id(path)}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@dataclass(frozen=True)
class MujocoRun:
    """The end of a MuJoCo closed-loop run."""
    final_q: np.ndarray
    final_dq: np.ndarray
    final_s: float
    #: every virtual end point at the end (MuJoCo's sites), n × 2
    final_points: np.ndarray
    desired: np.ndarray
    wall_s: float


def run(system: VarmSystem, directory: str | Path, substeps: int = 1) -> MujocoRun:
    """The closed loop of the module docstring, for the spec's duration: in
    C (``fmcc/runtime/fmcc_varm_mujoco.c``), which calls the generated
    controller's functions from its shared library."""
    import ctypes
    import mujoco  # imported here: mujoco is in the test extra, not a dependency of fmcc
    from fmcc.mujoco_native import native_library
    directory = Path(directory)
    model = mujoco.MjModel.from_xml_path(str(directory / f"{system.name}.xml"))
    model.opt.timestep = system.step / substeps
    data = mujoco.MjData(model)
    data.qpos[:] = system.q0
    data.qvel[:] = system.dq0
    controller = load_binding(directory, system.name).Controller(directory / f"lib{prefix_of(system.name)}.so")
    loop = ctypes.CDLL(str(native_library(directory, "fmcc_varm_mujoco.c")))
    loop.fmcc_varm_mj_run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_long,
                                      ctypes.c_int, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p,
                                      ctypes.POINTER(ctypes.c_double)]
    prefix = prefix_of(system.name)
    control = ctypes.cast(getattr(controller.lib, f"{prefix}_control"), ctypes.c_void_p)
    desired = ctypes.cast(getattr(controller.lib, f"{prefix}_desired"), ctypes.c_void_p)
    steps = int(round(system.duration / system.step))
    s = ctypes.c_double(controller.s)
    start = time.perf_counter()
    status = loop.fmcc_varm_mj_run(model._address, data._address, system.m, 2 * system.n, steps, substeps,
                                   system.step, control, desired, ctypes.byref(s))
    wall = time.perf_counter() - start
    if status != 0:
        raise RuntimeError(f"{directory}: the MuJoCo loop stopped ({'too large' if status == -1 else 'X*(t) failed'})")
    controller.state.s = s.value
    mujoco.mj_kinematics(model, data)
    points = np.array([data.site(a.name).xpos[:2] for a in system.arms])
    desired_end = np.array(controller.desired(steps * system.step)).reshape(system.n, 2)
    return MujocoRun(data.qpos.copy(), data.qvel.copy(), controller.s, points, desired_end, wall)


def harness_final_state(directory: str | Path, system: VarmSystem) -> np.ndarray:
    """(θ, θ̇, s) at the end of the generated harness' run: fmcc's simulator
    (RK4 of M θ̈ = τ − h − g with fmcc's derived dynamics), in C."""
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "trajectory.csv"
        subprocess.run([str(Path(directory) / "harness"), "--csv", str(csv)], capture_output=True,
                       text=True, check=False)
        table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    last = table[-1]
    if not np.isclose(last[0], system.duration):
        raise RuntimeError(f"harness trajectory ends at t = {last[0]}, not {system.duration}")
    return last[1:2 * system.m + 2]


def compare(system: VarmSystem, directory: str | Path, substeps: int = 1) -> dict:
    """MuJoCo's closed loop against fmcc's simulator: final postures, end
    points and their differences (``directory`` holds a built harness and
    library)."""
    import mujoco
    result = run(system, directory, substeps)
    fmcc_state = harness_final_state(directory, system)
    m = system.m
    fmcc_q = fmcc_state[:m]
    tip = system.tip_arm if system.tip_arm is not None else system.n - 1
    errors = np.linalg.norm(result.final_points - result.desired, axis=1)
    fmcc_points = end_points(system, fmcc_q)
    return {
        "spec": system.name, "plant": "mujoco", "mujoco_version": mujoco.__version__,
        "integrator": "RK4", "control_step": system.step, "timestep": system.step / substeps,
        "substeps": substeps, "duration": system.duration,
        "final_q": result.final_q.tolist(), "final_x": result.final_points[tip].tolist(),
        "final_points": {a.name: result.final_points[i].tolist() for i, a in enumerate(system.arms)},
        "end_point_errors": {a.name: float(errors[i]) for i, a in enumerate(system.arms)},
        "final_speed": float(np.max(np.abs(result.final_dq))),
        "final_s": result.final_s,
        "fmcc_final_q": fmcc_q.tolist(), "fmcc_final_x": fmcc_points[tip].tolist(),
        "q_difference": float(np.max(np.abs(result.final_q - fmcc_q))),
        "x_difference": float(np.max(np.linalg.norm(result.final_points - fmcc_points, axis=1))),
        "loop_wall_s": result.wall_s,
    }


def compare_analysed(analysed, substeps: int = 1) -> dict:
    """Compile an analysed spec into a temporary directory, build the harness
    and the library, and :func:`compare`."""
    from fmcc.schemes.virtual_arms.pipeline import generate_files
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp) / "generated"
        write_directory(generate_files(analysed), directory)
        build(directory)
        build_library(directory)
        return compare(analysed.system, directory, substeps)
