"""Closed loop: the generated harness, with MuJoCo as its plant (issues 17
and 30; docs/mujoco.md).

The harness is built as a shared library (``make harness-lib``,
``-DFMCC_EXTERNAL_PLANT``) and loaded through ctypes; its plant is the C of
``fmcc/runtime/fmcc_mujoco_plant.c`` (:mod:`~fmcc.schemes.function_modes.mujoco.native`),
which steps the generated model ``NAME.xml``
(:mod:`fmcc.schemes.function_modes.mujoco.model`). So the scenario, the
checks, the limit drives and the trajectory's figures are the harness's own,
as in ``make test``; only the physics is MuJoCo's. Each control sample:

1. the harness runs the controller on the motors' angles and computes the
   scenario's forces (motors, free bodies) for time t;
2. the C plant sets ``ctrl`` to the currents, ``qfrc_applied`` and
   ``xfrc_applied`` to the forces, and steps MuJoCo ``substeps`` times (the
   currents held: a zero-order hold, as a current amplifier holds them);
3. it returns the motors' angles and speeds and each free body's position
   and rotation vector (and their rates) in fmcc's plant coordinates.

The C plant also measures what only MuJoCo has: the contacts' normal
forces, the pads' slip on the object, the object's height, and a snapshot at
each role switch for the rendered frames. Python builds the model, hands
the C every address, and reads the measurements at the end; no Python runs
per sample.

The loop runs in a child process (``python -m
fmcc.schemes.function_modes.mujoco.loop PLAN``; a campaign's sample adds
``--sample FILE ARGUMENTS``, its model perturbed by the draw): the harness
prints to its own stdout, and a crash in C cannot take fmcc with it.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

#: how far a pad may slip on the object, from the grasp to the end (m)
MAX_SLIP = 0.01
#: rendered frames (pixels)
FRAME_SIZE = (480, 640)
#: the renderer: EGL (Mesa's, software on a machine without a GPU)
GL = "egl"


def plant_plan(ir, directory: Path, trajectory: Path | None, figures: Path | None, frames: Path | None,
               drives: bool) -> dict:
    """What the child needs, from the IR (the child does not analyse the
    spec); where it writes the trajectory, MuJoCo's figures and the frames
    (None: not written)."""
    from fmcc.codegen.render import prefix_of
    from fmcc.schemes.function_modes.constants import theta_size
    from fmcc.schemes.function_modes.contacts import surface_bodies, surface_pairs
    from fmcc.schemes.function_modes.mujoco.joints import MUJOCO_SUBSTEPS, motor_joints, own_joints
    sim = ir.simulation
    coupled = [{"joint": f"{j.name}_{c.arm}", "coupling": list(j.coupling), "offset": j.offset}
               for c in ir.chains for j in c.joints if j.type != "fixed"]
    own = set(own_joints(ir.chains).values())
    grasp = [c.start for c in sim.checks if c.kind == "force"]
    return {
        "library": str(directory / f"lib{prefix_of(ir.name)}_harness.so"),
        "model": str(directory / f"{ir.name}.xml"), "name": ir.name,
        "M": ir.M, "plant_size": sim.plant_size, "substeps": MUJOCO_SUBSTEPS, "theta_size": theta_size(ir.M),
        "sample_time": ir.sample_time,
        "motors": [name for name, _ in motor_joints(ir)],
        "coupled": [c for c in coupled if c["joint"] not in own],
        "bodies": [{"name": b.name, "rotates": b.inertia is not None} for b in sim.bodies],
        "pads": [{"pad": f"pad_{c.point_name}", "body": sim.bodies[c.body].name} for c in sim.contacts],
        "surfaces": [{"name": f"{surface.name}/{point}", "pad": f"pad_{point}", "geom": f"surface_{surface.name}"}
                     for surface, point, _ in surface_pairs(sim)]
        + [{"name": f"{surface.name}/{sim.bodies[b].name}", "pad": sim.bodies[b].name,
            "geom": f"surface_{surface.name}"} for surface, b, _ in surface_bodies(sim)],
        "springs": [{"tendon": f"spring_{spring.name}", "one_sided": spring.one_sided,
                     "tissue": spring.law == "hunt_crossley"} for spring in sim.springs],
        "grasp_from": min(grasp) if grasp else None,
        "switches": [[t, ir.roles[r].name] for t, r in sim.role_schedule],
        "duration": sim.duration,
        "trajectory": str(trajectory) if trajectory else None, "figures": str(figures) if figures else None,
        "frames": str(frames) if frames else None, "drives": drives,
    }


def _rotation_vector(quat: np.ndarray) -> np.ndarray:
    w, v = quat[0], quat[1:]
    norm = float(np.linalg.norm(v))
    if norm < 1e-15:
        return 2 * v
    angle = 2 * math.atan2(norm, w)
    return v / norm * angle


class MujocoPlant:
    """MuJoCo's model and data, and the C plant that steps them
    (:mod:`~fmcc.schemes.function_modes.mujoco.native`): Python looks up
    every address by name; the C does each sample and its measurements."""

    def __init__(self, plan: dict, library: Path):
        import mujoco
        from fmcc.schemes.function_modes.mujoco.native import NativePlant
        self.plan = plan
        self.model = mujoco.MjModel.from_xml_path(plan["model"])
        self.data = mujoco.MjData(self.model)
        model = self.model
        joint = model.joint
        self.bodies = []
        for b in plan["bodies"]:
            body_id = model.body(b["name"]).id
            first = model.body_jntadr[body_id]
            self.bodies.append((body_id, model.jnt_qposadr[first], model.jnt_dofadr[first], b["rotates"]))
        M = plan["M"]
        addresses = {
            "motor_qpos": [joint(n).qposadr[0] for n in plan["motors"]],
            "motor_dof": [joint(n).dofadr[0] for n in plan["motors"]],
            "coupled_qpos": [joint(c["joint"]).qposadr[0] for c in plan["coupled"]],
            "coupled_dof": [joint(c["joint"]).dofadr[0] for c in plan["coupled"]],
            "coupling": np.array([c["coupling"] for c in plan["coupled"]]).reshape(-1, M),
            "coupled_offset": [c["offset"] for c in plan["coupled"]],
            "body_id": [b[0] for b in self.bodies], "body_qpos": [b[1] for b in self.bodies],
            "body_dof": [b[2] for b in self.bodies], "body_rotates": [int(b[3]) for b in self.bodies],
            "pad_geom": [model.geom(p["pad"]).id for p in plan["pads"]],
            "pad_object_geom": [model.geom(p["body"]).id for p in plan["pads"]],
            "pad_object_body": [model.body(p["body"]).id for p in plan["pads"]],
            "surface_geom": [model.geom(p["pad"]).id for p in plan["surfaces"]],
            "surface_other": [model.geom(p["geom"]).id for p in plan["surfaces"]],
            "spring_tendon": [model.tendon(sp["tendon"]).id for sp in plan["springs"]],
            "spring_one_sided": [int(sp["one_sided"]) for sp in plan["springs"]],
            "spring_tissue": [int(sp["tissue"]) for sp in plan["springs"]],
            "switch_time": [t for t, _ in plan["switches"]],
        }
        sizes = {"motors": M, "plant_size": plan["plant_size"], "substeps": plan["substeps"],
                 "steps": int(round(plan["duration"] / plan["sample_time"])), "scenario_done": 0,
                 "sample_time": plan["sample_time"], "duration": plan["duration"],
                 "grasp_from": math.nan if plan["grasp_from"] is None else plan["grasp_from"]}
        self.native = NativePlant(library, self.model, self.data, sizes, addresses)

    @property
    def snapshots(self) -> list[tuple[str, float, np.ndarray]]:
        """(role, time, qpos) at each role switch the scenario reached."""
        arrays, nq = self.native.arrays, self.model.nq
        return [(role, float(arrays["snapshot_time"][k]), arrays["snapshots"][k * nq:(k + 1) * nq].copy())
                for k, (_, role) in enumerate(self.plan["switches"][:self.native.plan.snapshots_taken])]

    def figures(self) -> dict:
        import mujoco
        final = {}
        for (_, qadr, _, rotates), b in zip(self.bodies, self.plan["bodies"]):
            final[b["name"]] = {"position": self.data.qpos[qadr:qadr + 3].tolist()}
            if rotates:
                final[b["name"]]["rotation_vector"] = _rotation_vector(self.data.qpos[qadr + 3:qadr + 7]).tolist()
        plan, arrays = self.native.plan, self.native.arrays
        pads = [p["pad"] for p in self.plan["pads"]]
        slip = arrays["slip"].tolist()
        forces = zip(arrays["pad_force_sum"], arrays["pad_force_samples"])
        surfaces = arrays["surface_force"].reshape(-1, 3)
        return {
            "mujoco_version": mujoco.__version__, "timestep": float(self.model.opt.timestep),
            "substeps": self.plan["substeps"], "integrator": "implicitfast",
            "grasp_from": self.plan["grasp_from"],
            "largest_slip": max(slip) if slip else None,
            "slip_per_pad": dict(zip(pads, slip)),
            "mean_normal_force": {pad: (float(total / count) if count else None)
                                  for pad, (total, count) in zip(pads, forces)},
            "samples_with_a_pad_off": plan.untouched, "samples_dropped": plan.dropped,
            "samples_held": plan.held, "lowest_body_height": plan.lowest if self.bodies else None,
            "final_pose": final, "state_resets": plan.resets,
            "surface_normal_force": {p["name"]: {"mean_last_quarter": float(f[0] / f[1]) if f[1] else None,
                                                 "largest": float(f[2])}
                                     for p, f in zip(self.plan["surfaces"], surfaces)},
        }


def render_frames(plant: MujocoPlant, directory: Path) -> list[str]:
    """One PNG per role switch (the state as the role begins, and at the
    end), from MuJoCo's offscreen renderer."""
    import mujoco
    from PIL import Image
    from fmcc.outputs import frames_folder, writing
    # a new folder fmcc makes (or one it made, by its marker), never the user's
    directory = frames_folder("--frames", directory)
    height, width = FRAME_SIZE
    renderer = mujoco.Renderer(plant.model, height, width)
    camera = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(plant.model, camera)
    # looking at the held objects (else the arms' bases) from far enough
    # to see every arm's first joint
    shots = plant.snapshots + [("end", plant.plan["duration"], plant.data.qpos.copy())]
    data = mujoco.MjData(plant.model)
    data.qpos[:] = shots[0][2]
    mujoco.mj_forward(plant.model, data)
    bases = np.array([data.xpos[b] for b in range(1, plant.model.nbody)
                      if plant.model.body_parentid[b] == 0 and plant.model.body_jntnum[b] > 0
                      and not plant.model.body(b).name.startswith("rotor_")])
    objects = np.array([data.xpos[body_id] for body_id, _, _, _ in plant.bodies])
    centre = objects.mean(axis=0) if len(objects) else bases.mean(axis=0)
    camera.lookat[:] = centre
    camera.distance = 3.0 * max(np.linalg.norm(bases - centre, axis=1).max(), 0.1)
    camera.elevation = -30
    camera.azimuth = 120
    names = []
    for k, (role, t, qpos) in enumerate(shots):
        data.qpos[:] = qpos
        mujoco.mj_forward(plant.model, data)
        renderer.update_scene(data, camera)
        name = f"{plant.plan['name']}_mujoco_{k}_{role}.png"
        with writing("--frames", directory / name, "plot") as temporary:
            Image.fromarray(renderer.render()).save(temporary, format="PNG", optimize=True)
        names.append(name)
    renderer.close()
    return names


def perturb_model(model, plan: dict, theta: list[float]) -> None:
    """A sample's factors (``theta``, fmcc verify's: derive/plant.py,
    theta_size) on MuJoCo's model, as fmcc's plant takes them
    (docs/mujoco.md, "Campaigns on MuJoCo"): per motor its inertia (the
    joint's armature, or its rotor's inertia), viscous and Coulomb friction
    (the joint's damping and frictionloss) and torque constant (its
    actuator's gear); the links' masses and
    inertias; the free bodies' (their contacts' solref kept in N/m and
    N·s/m, since MuJoCo's is per unit of the object's mass); and every
    contact's and spring's stiffness and damping. The operator factor,
    theta's last, is the harness's (it scales the forces it hands the
    plant). Where every factor is 1 the model is left as compiled."""
    import mujoco
    M = plan["M"]
    inertia, viscous, coulomb = theta[:M], theta[M:2 * M], theta[2 * M:3 * M]
    torque_constant = theta[3 * M:4 * M]
    link_f, body_f, stiffness_f, damping_f = theta[4 * M:4 * M + 4]
    if all(v == 1.0 for v in theta[:4 * M + 4]):
        return
    for r, name in enumerate(plan["motors"]):
        dof = model.joint(name).dofadr[0]
        model.actuator_gear[r, 0] *= torque_constant[r]    # actuator r is motor r (model.py)
        model.dof_armature[dof] *= inertia[r]
        model.dof_damping[dof] *= viscous[r]
        model.dof_frictionloss[dof] *= coulomb[r]
        if name.startswith("rotor_"):   # a rotor body of its own carries the motor's inertia
            model.body_inertia[model.joint(name).bodyid[0]] *= inertia[r]
    free = {model.body(b["name"]).id for b in plan["bodies"]}
    rotors = {model.joint(name).bodyid[0] for name in plan["motors"] if name.startswith("rotor_")}
    for body in range(1, model.nbody):
        factor = body_f if body in free else 1.0 if body in rotors else link_f
        model.body_mass[body] *= factor
        model.body_inertia[body] *= factor
    for k in range(model.npair):
        bodies = {model.geom_bodyid[model.pair_geom1[k]], model.geom_bodyid[model.pair_geom2[k]]}
        model.pair_solref[k, 0] *= stiffness_f / (body_f if bodies & free else 1.0)
        model.pair_solref[k, 1] *= damping_f / (body_f if bodies & free else 1.0)
    for spring in plan["springs"]:
        tendon = model.tendon(spring["tendon"]).id
        if spring["tissue"]:       # its law in the tendon's user data (model.py, TISSUE_USER)
            model.tendon_user[tendon, 0] *= stiffness_f
            model.tendon_user[tendon, 1] *= damping_f
        elif spring["one_sided"]:
            model.tendon_solref_lim[tendon, 0] *= stiffness_f
            model.tendon_solref_lim[tendon, 1] *= damping_f
        else:
            model.tendon_stiffness[tendon] *= stiffness_f
            model.tendon_damping[tendon] *= damping_f
    data = mujoco.MjData(model)
    mujoco.mj_setConst(model, data)   # the constants MuJoCo derives from masses (invweight0, ...)


def held_line(held: dict) -> str:
    """MuJoCo's own verdict on the object as a harness check line (so that
    a campaign's sample counts it: verify/campaign.py, parse_output)."""
    return f"{'PASS' if held['passed'] else 'FAIL'} object held on MuJoCo: {held['detail']}"


def child(arguments: list[str]) -> int:
    """Run the harness with MuJoCo as its plant (the child process):
    ``PLAN`` runs the scenario (and the drives where the plan asks);
    ``PLAN --sample FILE ARGUMENTS…`` runs one sample of fmcc verify, the
    model perturbed by its factors (:func:`perturb_model`), and prints
    MuJoCo's verdict on the object after the harness's lines. The plan's
    relative paths are its folder's (a campaign's worker's copy)."""
    plan_file = Path(arguments[0])
    plan = json.loads(plan_file.read_text())
    for key in ("library", "model", "plant_library", "trajectory", "figures", "frames"):
        if plan.get(key):
            plan[key] = str(plan_file.parent / plan[key])
    sample = arguments[1:] if arguments[1:2] == ["--sample"] else None
    plant = MujocoPlant(plan, Path(plan["plant_library"]))
    if sample:
        perturb_model(plant.model, plan, [float(v) for v in sample[2:2 + plan["theta_size"]]])
    library = ctypes.CDLL(plan["library"])
    library.fmcc_set_plant(plant.native.step)
    library.fmcc_set_plant_truth(plant.native.truth)
    library.fmcc_harness_main.restype = ctypes.c_int

    def harness(*words: str) -> int:
        args = [b"harness", *(w.encode() for w in words)]
        return library.fmcc_harness_main(len(args), (ctypes.c_char_p * len(args))(*args))

    status = harness(*sample) if sample else harness("--trajectory", plan["trajectory"])
    if plan["drives"] and not sample:
        plant.native.plan.scenario_done = 1
        status = harness("--drives") or status
    ctypes.CDLL(None).fflush(None)
    figures = plant.figures()
    if sample and plan["pads"]:
        held = _held(figures)
        print(held_line(held), flush=True)
        status = status or (0 if held["passed"] else 1)
    if plan.get("frames"):
        figures["frames"] = render_frames(plant, Path(plan["frames"]))
    if plan.get("figures"):
        Path(plan["figures"]).write_text(json.dumps(figures))
    return status


def harness_library(entry: Path, name: str) -> Path:
    """``make harness-lib`` of a cache entry (fmcc.engine), built once: in a
    scratch copy, then renamed into the entry, so that two runs at once
    never load a half-written library."""
    import shutil
    import tempfile
    from fmcc.codegen.render import prefix_of
    from fmcc.build import make, strict_flags
    from fmcc.engine import CC, OPTIMISATION
    library = entry / f"lib{prefix_of(name)}_harness.so"
    if library.exists():
        return library
    with tempfile.TemporaryDirectory(prefix="fmcc-lib-", dir=entry.parent) as scratch:
        for source in entry.iterdir():
            if source.is_file() and source.suffix in (".c", ".h", ".mk", ".xml") or source.name == "Makefile":
                shutil.copy(source, scratch)
        make(scratch, "harness-lib", {"CC": CC, "CFLAGS": strict_flags(OPTIMISATION)})
        os.replace(Path(scratch) / library.name, library)
    return library


def prepared_entry(loaded, analyse) -> tuple:
    """The spec's cache entry made ready for MuJoCo: ``(ir, entry, harness
    library, C plant)``. ``analyse()`` gives the analysed spec, called only
    where the cache has no entry (or to locate why the spec has no model):
    a warm run reads the IR from the entry's figure plan."""
    from fmcc.engine import cached_harness
    from fmcc.errors import EngineError
    from fmcc.schemes.function_modes.engines.c import entry_of
    from fmcc.schemes.function_modes.mujoco.native import plant_library

    def compile_entry():
        analysed = analyse()
        require_located_model(loaded, analysed.ir)
        return entry_of(analysed)

    harness, figure_plan = cached_harness(loaded.path, loaded.overrides, compile_entry)
    ir, entry = figure_plan.plan, harness.parent
    if not (entry / f"{ir.name}.xml").is_file():
        # compile left the model out (NAME.mujoco-unavailable.txt): the
        # analysis says why, at the spec's node
        require_located_model(loaded, analyse().ir, build=True)
        raise EngineError(f"{entry}: the cache entry has no {ir.name}.xml")
    return ir, entry, harness_library(entry, ir.name), plant_library(entry)


def sample_program(loaded, analyse):
    """``fmcc verify --plant mujoco``'s program for the workers
    (:class:`fmcc.campaign.Program`): the harness library, the C plant, the
    model and the plan, run by the child of :func:`child`; and the IR."""
    from fmcc.campaign import Program
    ir, entry, library, native = prepared_entry(loaded, analyse)
    model = entry / f"{ir.name}.xml"
    plan = plant_plan(ir, entry, None, None, None, False)
    plan.update(library=library.name, model=model.name, plant_library=native.name)
    files = tuple((path.name, path.read_bytes()) for path in (library, native, model))
    files += (("plan.json", json.dumps(plan).encode()),)
    return Program(files, ("{python}", "-m", __name__, "{dir}/plan.json")), ir


def run_sample(loaded, analyse, arguments: list[str], trajectory: Path) -> tuple:
    """One sample of a MuJoCo campaign here (``--replay``): the child's
    completed process (its harness's lines and MuJoCo's verdict), MuJoCo's
    figures, and the IR; the trajectory is written to ``trajectory``."""
    import tempfile
    ir, entry, library, native = prepared_entry(loaded, analyse)
    with tempfile.TemporaryDirectory(prefix="fmcc-mujoco-") as scratch:
        scratch = Path(scratch)
        plan = plant_plan(ir, entry, None, scratch / "figures.json", None, False)
        plan["plant_library"] = str(native)
        done = run_child(plan, scratch / "plan.json", ["--sample", str(trajectory), *arguments])
        figures = json.loads((scratch / "figures.json").read_text()) if (scratch / "figures.json").exists() else {}
    return done, figures, ir


def simulate_on_mujoco(loaded, analyse, frames: Path | None = None, drives: bool = False):
    """``fmcc simulate SPEC --plant mujoco``: the scenario (and with
    ``drives`` the limit drives) of the generated harness with MuJoCo as
    its plant; the figures are those of fmcc's own plant, measured on the
    harness's trajectory, with MuJoCo's under ``mujoco``. ``analyse()``
    as :func:`prepared_entry` takes it."""
    import tempfile
    from fmcc.errors import EngineError
    from fmcc.scheme import SimulationRun
    from fmcc.schemes.function_modes.engines.c import trajectory_of
    from fmcc.schemes.function_modes.engines.measure import simulation_run
    from fmcc.trajectory import read_trajectory
    ir, entry, _, native = prepared_entry(loaded, analyse)
    if frames:   # made (or recognised) before the run, by its absolute path for the child
        from fmcc.outputs import frames_folder
        frames = frames_folder("--frames", frames)
    with tempfile.TemporaryDirectory(prefix="fmcc-mujoco-") as scratch:
        scratch = Path(scratch)
        plan = plant_plan(ir, entry, scratch / "trajectory", scratch / "figures.json",
                          Path(frames) if frames else None, drives)
        plan["plant_library"] = str(native)
        done = run_child(plan, scratch / "plan.json")
        if done.returncode not in (0, 1) or not (scratch / "figures.json").exists():
            last = ([l for l in done.stderr.splitlines() if l.strip()] or ["no output"])[-1]
            raise EngineError(f"{entry}: the MuJoCo loop failed (exit {done.returncode}): {last}")
        run = simulation_run(ir, trajectory_of(ir, read_trajectory(scratch / "trajectory")),
                             "generated C on MuJoCo")
        measured = json.loads((scratch / "figures.json").read_text())
    lines = done.stdout.splitlines()
    # the scenario's "N passed, N failed", then the drives' (--drives)
    summaries = [l for l in lines if re.fullmatch(r"\d+ passed, \d+ failed", l)] + ["", ""]
    held = _held(measured)
    harness = {"summary": summaries[0], "failed": [l[5:] for l in lines if l.startswith("FAIL ")]}
    if drives:
        harness["drives"] = summaries[1]
    figures = {**run.figures, "plant": "mujoco", "mujoco": measured, "harness": harness,
               "object_held": held}
    passed = run.passed and held["passed"] and done.returncode == 0
    text = "\n".join([run.text, f"harness on MuJoCo: {summaries[0]}"
                      + (f"; limit drives: {summaries[1]}" if drives else ""),
                      *[l for l in lines if l.startswith("FAIL")], _mujoco_text(measured, held)])
    return SimulationRun(figures, passed, text)


def require_located_model(loaded, ir, build: bool = False) -> None:
    """A located error where the spec has no MuJoCo model (model.py's
    require_model), at the spec's node; with ``build``, also where MuJoCo's
    compiler refuses the model (model.py's mjcf)."""
    from fmcc.errors import SpecError
    from fmcc.schemes.function_modes.mujoco.model import mjcf, require_model
    try:
        require_model(ir)
        if build:
            mjcf(ir)
    except SpecError as error:
        raise loaded.locate(error) from None


def _held(measured: dict) -> dict:
    """The MuJoCo run's own verdict on the object: from the grasp to the
    end, never without a pad on it, and no pad slipping beyond MAX_SLIP."""
    if not measured["slip_per_pad"]:
        return {"passed": True, "detail": "no object held by pads"}
    slip = measured["largest_slip"] or 0.0
    ok = measured["samples_dropped"] == 0 and slip <= MAX_SLIP
    return {"passed": ok, "largest_slip": slip, "max_slip": MAX_SLIP,
            "samples_dropped": measured["samples_dropped"],
            "detail": f"largest slip {slip * 1000:.2f} mm (bound {MAX_SLIP * 1000:g} mm), "
                      f"{measured['samples_dropped']} samples with no pad on it"}


def _mujoco_text(measured: dict, held: dict) -> str:
    lines = [f"MuJoCo {measured['mujoco_version']}: {measured['substeps']} steps of "
             f"{measured['timestep']:g} s per sample, {measured['integrator']}"]
    if measured["slip_per_pad"]:
        forces = ", ".join(f"{k[4:]} {v:.3g} N" for k, v in measured["mean_normal_force"].items() if v is not None)
        lines.append(f"{'PASS' if held['passed'] else 'FAIL'} object held from {measured['grasp_from']:g} s: "
                     f"{held['detail']}")
        lines.append(f"mean normal force per pad: {forces}")
        for name, pose in measured["final_pose"].items():
            lines.append(f"final pose of {name}: position {', '.join(f'{v:.4f}' for v in pose['position'])} m"
                         + (f", rotation {np.linalg.norm(pose['rotation_vector']):.4f} rad"
                            if "rotation_vector" in pose else ""))
    for name, force in measured.get("surface_normal_force", {}).items():
        mean = force["mean_last_quarter"]
        lines.append(f"MuJoCo's normal force on {name}: {mean:.4g} N (mean over the last quarter), "
                     f"largest {force['largest']:.4g} N" if mean is not None else
                     f"MuJoCo's normal force on {name}: not measured")
    if measured.get("frames"):
        lines.append(f"frames: {', '.join(measured['frames'])}")
    return "\n".join(lines)


def run_child(plan: dict, plan_file: Path, arguments: list[str] = ()) -> subprocess.CompletedProcess:
    """The child process of :func:`child`, its output captured."""
    plan_file.write_text(json.dumps(plan))
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", GL),
               PYOPENGL_PLATFORM=os.environ.get("PYOPENGL_PLATFORM", GL))
    return subprocess.run([sys.executable, "-m", __name__, str(plan_file), *arguments], capture_output=True,
                          text=True, env=env)


#: the child's exit code where it fails (a model or library that does not
#: load): not 1, which is the harness's "a check failed", so that a
#: campaign's sample reports an error (verify/campaign.py, parse_output)
CHILD_FAILED = 3

if __name__ == "__main__":
    try:
        status = child(sys.argv[1:])
    except Exception as error:   # one line on stderr; the parent names the exit
        print(f"{type(error).__name__}: {error}", file=sys.stderr)
        status = CHILD_FAILED
    sys.exit(status)
