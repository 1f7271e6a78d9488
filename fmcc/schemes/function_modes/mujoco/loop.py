"""Closed loop: the generated harness, with MuJoCo as its plant (issue 17;
docs/mujoco.md).

The harness is built as a shared library (``make harness-lib``,
``-DFMCC_EXTERNAL_PLANT``) and loaded through ctypes; its plant is a Python
callback that steps the generated model ``NAME.xml``
(:mod:`fmcc.schemes.function_modes.mujoco.model`). So the scenario, the
checks, the limit drives and the trajectory's figures are the harness's own,
as in ``make test``; only the physics is MuJoCo's. Each control sample:

1. the harness runs the controller on the motors' angles and computes the
   scenario's forces (motors, free bodies) for time t;
2. the callback sets ``ctrl`` to the currents, ``qfrc_applied`` and
   ``xfrc_applied`` to the forces, and steps MuJoCo ``substeps`` times (the
   currents held: a zero-order hold, as a current amplifier holds them);
3. it returns the motors' angles and speeds and each free body's position
   and rotation vector (and their rates) in fmcc's plant coordinates.

The callback also measures what only MuJoCo has: the contacts' normal
forces, the pads' slip on the object, the object's height, and a snapshot at
each role switch for the rendered frames.

The loop runs in a child process (``python -m
fmcc.schemes.function_modes.mujoco.loop PLAN``): the harness prints to its
own stdout, and a crash in C cannot take fmcc with it.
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


def plant_plan(ir, directory: Path, trajectory: Path, figures: Path, frames: Path | None,
               drives: bool) -> dict:
    """What the child needs, from the IR (the child does not analyse the spec)."""
    from fmcc.codegen.render import prefix_of
    from fmcc.schemes.function_modes.resolve.chain import own_joints
    from fmcc.schemes.function_modes.contacts import surface_bodies, surface_pairs
    from fmcc.schemes.function_modes.mujoco.model import MUJOCO_SUBSTEPS, motor_joints
    sim = ir.simulation
    coupled = [{"joint": f"{j.name}_{c.arm}", "coupling": list(j.coupling), "offset": j.offset}
               for c in ir.chains for j in c.joints if j.type != "fixed"]
    own = set(own_joints(ir.chains).values())
    grasp = [c.start for c in sim.checks if c.kind == "force"]
    return {
        "library": str(directory / f"lib{prefix_of(ir.name)}_harness.so"),
        "model": str(directory / f"{ir.name}.xml"), "name": ir.name,
        "M": ir.M, "plant_size": sim.plant_size, "substeps": MUJOCO_SUBSTEPS,
        "sample_time": ir.sample_time,
        "motors": [name for name, _ in motor_joints(ir)],
        "coupled": [c for c in coupled if c["joint"] not in own],
        "bodies": [{"name": b.name, "rotates": b.inertia is not None} for b in sim.bodies],
        "pads": [{"pad": f"pad_{c.point_name}", "body": sim.bodies[c.body].name} for c in sim.contacts],
        "surfaces": [{"name": f"{surface.name}/{point}", "pad": f"pad_{point}", "geom": f"surface_{surface.name}"}
                     for surface, point, _ in surface_pairs(sim)]
        + [{"name": f"{surface.name}/{sim.bodies[b].name}", "pad": sim.bodies[b].name,
            "geom": f"surface_{surface.name}"} for surface, b, _ in surface_bodies(sim)],
        "springs": [{"tendon": f"spring_{spring.name}", "one_sided": spring.one_sided} for spring in sim.springs],
        "grasp_from": min(grasp) if grasp else None,
        "switches": [[t, ir.roles[r].name] for t, r in sim.role_schedule],
        "duration": sim.duration,
        "trajectory": str(trajectory), "figures": str(figures),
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
    """The callback's state: MuJoCo's model and data and the measurements."""

    def __init__(self, plan: dict):
        import mujoco
        self.mj = mujoco
        self.plan = plan
        self.model = mujoco.MjModel.from_xml_path(plan["model"])
        self.data = mujoco.MjData(self.model)
        joint = lambda name: self.model.joint(name)  # noqa: E731
        self.motor_q = np.array([joint(n).qposadr[0] for n in plan["motors"]])
        self.motor_v = np.array([joint(n).dofadr[0] for n in plan["motors"]])
        self.coupled = [(joint(c["joint"]).qposadr[0], joint(c["joint"]).dofadr[0],
                         np.array(c["coupling"]), c["offset"]) for c in plan["coupled"]]
        self.bodies = []
        for b in plan["bodies"]:
            body_id = self.model.body(b["name"]).id
            first = self.model.body_jntadr[body_id]
            self.bodies.append((body_id, self.model.jnt_qposadr[first], self.model.jnt_dofadr[first],
                                b["rotates"]))
        self.M, self.n = plan["M"], plan["plant_size"]
        self.last: tuple[bytes, bytes] | None = None
        self.pads = [(self.model.geom(p["pad"]).id, self.model.geom(p["body"]).id,
                      self.model.body(p["body"]).id) for p in plan["pads"]]
        self.grasp_from = plan["grasp_from"]
        self.surfaces = [(self.model.geom(p["pad"]).id, self.model.geom(p["geom"]).id)
                         for p in plan["surfaces"]]
        #: the truth's spring tendons (id, one-sided) and the contact rows' types
        self.springs = [(self.model.tendon(sp["tendon"]).id, sp["one_sided"]) for sp in plan["springs"]]
        self.contact_rows = (mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS,
                             mujoco.mjtConstraint.mjCNSTR_CONTACT_PYRAMIDAL,
                             mujoco.mjtConstraint.mjCNSTR_CONTACT_ELLIPTIC)
        #: per surface contact: MuJoCo's normal force, summed (and counted)
        #: over the scenario's last quarter, and its largest
        self.surface_force = [[0.0, 0, 0.0] for _ in self.surfaces]
        self.reference: list | None = None
        self.slip = [0.0] * len(self.pads)
        self.normal = [np.zeros(3) for _ in self.pads]   # the last contact normal, world frame
        self.force = [[0.0, 0.0] for _ in self.pads]   # sum and count of normal forces after the grasp
        self.untouched = 0            # samples after the grasp with a pad off the object
        self.dropped = 0              # samples after the grasp with no pad on it
        self.lowest = math.inf
        self.samples = 0
        self.scenario_done = False
        self.switches = list(plan["switches"])
        self.snapshots: list[tuple[str, float, np.ndarray]] = []
        self.steps = int(round(plan["duration"] / plan["sample_time"]))
        self.calls = 0
        self.resets = 0

    # the state -------------------------------------------------------------
    def reset(self, q: np.ndarray, dq: np.ndarray) -> None:
        """MuJoCo's state from fmcc's plant coordinates (module docstring)."""
        d = self.data
        d.qpos[:] = self.model.qpos0
        d.qvel[:] = 0
        d.qpos[self.motor_q] = q[:self.M]
        d.qvel[self.motor_v] = dq[:self.M]
        for qadr, vadr, coupling, offset in self.coupled:
            d.qpos[qadr] = coupling @ q[:self.M] + offset
            d.qvel[vadr] = coupling @ dq[:self.M]
        k = self.M
        for _, qadr, vadr, rotates in self.bodies:
            d.qpos[qadr:qadr + 3] = q[k:k + 3]
            d.qvel[vadr:vadr + 3] = dq[k:k + 3]
            if rotates:
                quat = np.zeros(4)
                self.mj.mju_axisAngle2Quat(quat, q[k + 3:k + 6] / max(np.linalg.norm(q[k + 3:k + 6]), 1e-300),
                                           float(np.linalg.norm(q[k + 3:k + 6])))
                d.qpos[qadr + 3:qadr + 7] = quat
                R = np.zeros(9)
                self.mj.mju_quat2Mat(R, quat)
                d.qvel[vadr + 3:vadr + 6] = R.reshape(3, 3).T @ dq[k + 3:k + 6]
                k += 6
            else:
                k += 3
        d.act[:] = 0
        d.qacc_warmstart[:] = 0
        self.mj.mj_forward(self.model, d)
        self.resets += 1

    def read(self, q_next: np.ndarray, dq_next: np.ndarray) -> None:
        d = self.data
        q_next[:self.M] = d.qpos[self.motor_q]
        dq_next[:self.M] = d.qvel[self.motor_v]
        k = self.M
        for body_id, qadr, vadr, rotates in self.bodies:
            q_next[k:k + 3] = d.qpos[qadr:qadr + 3]
            dq_next[k:k + 3] = d.qvel[vadr:vadr + 3]
            if rotates:
                q_next[k + 3:k + 6] = _rotation_vector(d.qpos[qadr + 3:qadr + 7])
                dq_next[k + 3:k + 6] = d.xmat[body_id].reshape(3, 3) @ d.qvel[vadr + 3:vadr + 6]
                k += 6
            else:
                k += 3

    # one sample --------------------------------------------------------------
    def __call__(self, q_p, dq_p, current_p, t, motor_p, body_p, q_next_p, dq_next_p) -> None:
        M, n = self.M, self.n
        q = np.ctypeslib.as_array(q_p, shape=(n,))
        dq = np.ctypeslib.as_array(dq_p, shape=(n,))
        if self.last is None or self.last != (q.tobytes(), dq.tobytes()):
            self.reset(q, dq)
        d = self.data
        d.ctrl[:] = np.ctypeslib.as_array(current_p, shape=(M,))
        d.qfrc_applied[:] = 0
        d.qfrc_applied[self.motor_v] = np.ctypeslib.as_array(motor_p, shape=(M,))
        body_force = np.ctypeslib.as_array(body_p, shape=(max(3 * len(self.bodies), 1),))
        for b, (body_id, _, _, _) in enumerate(self.bodies):
            d.xfrc_applied[body_id, :3] = body_force[3 * b:3 * b + 3]
        for _ in range(self.plan["substeps"]):
            self.mj.mj_step(self.model, d)
        q_next = np.ctypeslib.as_array(q_next_p, shape=(n,))
        dq_next = np.ctypeslib.as_array(dq_next_p, shape=(n,))
        self.read(q_next, dq_next)
        self.last = (q_next.tobytes(), dq_next.tobytes())
        self.calls += 1
        if not self.scenario_done:
            self.measure(t + self.plan["sample_time"])
            if self.calls >= self.steps:
                self.scenario_done = True

    def truth(self, q_p, dq_p, t, tau_p, force_p, touching_p) -> None:
        """MuJoCo's truth at (q, dq) for the harness's checks (issue 28,
        fmcc_set_plant_truth): the generalized force of its contacts and of
        the springs' tendons on the motors (the coupled joints' share through
        their couplings: the virtual work of the motors' speeds), and per
        contact of contacts.py's ``contact_names`` its force and whether it
        touches. The harness adds the scenario's forces, which it applies.
        ``mj_forward`` at the state makes the constraint forces the state's
        own; it reads the state only, so the run stays the same."""
        M, n, mj = self.M, self.n, self.mj
        q = np.ctypeslib.as_array(q_p, shape=(n,))
        dq = np.ctypeslib.as_array(dq_p, shape=(n,))
        m, d = self.model, self.data
        if self.last is None or self.last != (q.tobytes(), dq.tobytes()):
            self.reset(q, dq)
            self.last = (q.tobytes(), dq.tobytes())
        else:
            mj.mj_forward(m, d)
        rows = np.isin(d.efc_type, self.contact_rows)
        spring_ids = {tendon for tendon, one_sided in self.springs if one_sided}
        rows |= (d.efc_type == mj.mjtConstraint.mjCNSTR_LIMIT_TENDON) & np.isin(d.efc_id, list(spring_ids))
        qfrc = np.zeros(m.nv)
        if d.nefc:
            mj.mj_mulJacTVec(m, d, qfrc, np.where(rows, d.efc_force, 0.0))
        forces, touching = [], []
        for tendon, one_sided in self.springs:
            if one_sided:
                on = (d.efc_type == mj.mjtConstraint.mjCNSTR_LIMIT_TENDON) & (d.efc_id == tendon)
                push = float(d.efc_force[on].sum())
                touching.append(1.0 if d.ten_length[tendon] < m.tendon_range[tendon, 0] else 0.0)
            else:
                push = float(m.tendon_stiffness[tendon] * (m.tendon_lengthspring[tendon, 0] - d.ten_length[tendon])
                             - m.tendon_damping[tendon] * d.ten_velocity[tendon])
                qfrc += push * self._tendon_jacobian(tendon)
                touching.append(1.0)
            forces.append(push)
        pairs = ([(pad, body) for pad, body, _ in self.pads] + self.surfaces)
        world = [np.zeros(3) for _ in pairs]
        normal = [0.0] * len(pairs)
        touches = [False] * len(pairs)
        wrench = np.zeros(6)
        for i in range(d.ncon):
            contact = d.contact[i]
            for k, pair in enumerate(pairs):
                if {contact.geom1, contact.geom2} == set(pair):
                    mj.mj_contactForce(m, d, i, wrench)
                    world[k] += contact.frame.reshape(3, 3).T @ wrench[:3]
                    normal[k] += wrench[0]
                    touches[k] = touches[k] or contact.dist < 0 or wrench[0] > 0
        forces += [float(np.linalg.norm(f)) for f in world[:len(self.pads)]] + normal[len(self.pads):]
        touching += [1.0 if on else 0.0 for on in touches]
        tau = qfrc[self.motor_v].copy()
        for _, vadr, coupling, _ in self.coupled:
            tau += coupling * qfrc[vadr]
        np.ctypeslib.as_array(tau_p, shape=(M,))[:] = tau
        if forces:
            np.ctypeslib.as_array(force_p, shape=(len(forces),))[:] = forces
            np.ctypeslib.as_array(touching_p, shape=(len(forces),))[:] = touching

    def _tendon_jacobian(self, tendon: int) -> np.ndarray:
        """The tendon's row of ∂L/∂q over the dofs (MuJoCo keeps ``ten_J``
        sparse: the model's rownnz, rowadr and colind place its entries)."""
        m, row = self.model, np.zeros(self.model.nv)
        start, count = m.ten_J_rowadr[tendon], m.ten_J_rownnz[tendon]
        row[m.ten_J_colind[start:start + count]] = self.data.ten_J[start:start + count]
        return row

    def measure(self, t: float) -> None:
        """The scenario's MuJoCo figures (the drives that follow are not measured)."""
        d = self.data
        while self.switches and t >= self.switches[0][0]:
            self.snapshots.append((self.switches[0][1], t, d.qpos.copy()))
            self.switches.pop(0)
        for body_id, qadr, _, _ in self.bodies:
            self.lowest = min(self.lowest, float(d.qpos[qadr + 2]))
        if self.surfaces:
            self._measure_surfaces(t)
        if not self.pads or self.grasp_from is None or t < self.grasp_from:
            return
        touching = [0.0] * len(self.pads)
        wrench = np.zeros(6)
        for i in range(d.ncon):
            contact = d.contact[i]
            for k, (pad, obj, _) in enumerate(self.pads):
                if {contact.geom1, contact.geom2} == {pad, obj}:
                    self.mj.mj_contactForce(self.model, d, i, wrench)
                    touching[k] += wrench[0]
                    self.normal[k] = contact.frame[:3].copy()
        local, normals = [], []
        for k, (pad, _, body) in enumerate(self.pads):
            R, p = d.xmat[body].reshape(3, 3), d.xpos[body]
            local.append(R.T @ (d.geom_xpos[pad] - p))
            normals.append(R.T @ self.normal[k])
        if self.reference is None:
            self.reference = local
        for k in range(len(self.pads)):
            # slip is along the surface: a pad pressed deeper is not slipping
            moved = local[k] - self.reference[k]
            moved -= (moved @ normals[k]) * normals[k]
            self.slip[k] = max(self.slip[k], float(np.linalg.norm(moved)))
            self.force[k][0] += touching[k]
            self.force[k][1] += 1
        self.untouched += any(f <= 0 for f in touching)
        self.dropped += all(f <= 0 for f in touching)
        self.samples += 1

    def _measure_surfaces(self, t: float) -> None:
        """MuJoCo's own normal force on each surface contact (the harness's
        truth is fmcc's model of it at MuJoCo's state: docs/mujoco.md)."""
        d = self.data
        wrench = np.zeros(6)
        pushed = [0.0] * len(self.surfaces)
        for i in range(d.ncon):
            contact = d.contact[i]
            for k, (pad, geom) in enumerate(self.surfaces):
                if {contact.geom1, contact.geom2} == {pad, geom}:
                    self.mj.mj_contactForce(self.model, d, i, wrench)
                    pushed[k] += wrench[0]
        for k, force in enumerate(pushed):
            record = self.surface_force[k]
            record[2] = max(record[2], force)
            if t >= 0.75 * self.plan["duration"]:
                record[0] += force
                record[1] += 1

    def figures(self) -> dict:
        import mujoco
        final = {}
        for (_, qadr, _, rotates), b in zip(self.bodies, self.plan["bodies"]):
            final[b["name"]] = {"position": self.data.qpos[qadr:qadr + 3].tolist()}
            if rotates:
                final[b["name"]]["rotation_vector"] = _rotation_vector(self.data.qpos[qadr + 3:qadr + 7]).tolist()
        return {
            "mujoco_version": mujoco.__version__, "timestep": float(self.model.opt.timestep),
            "substeps": self.plan["substeps"], "integrator": "implicitfast",
            "grasp_from": self.grasp_from,
            "largest_slip": max(self.slip) if self.slip else None,
            "slip_per_pad": dict(zip([p["pad"] for p in self.plan["pads"]], self.slip)),
            "mean_normal_force": {p["pad"]: (f[0] / f[1] if f[1] else None)
                                  for p, f in zip(self.plan["pads"], self.force)},
            "samples_with_a_pad_off": self.untouched, "samples_dropped": self.dropped,
            "samples_held": self.samples, "lowest_body_height": self.lowest if self.bodies else None,
            "final_pose": final, "state_resets": self.resets,
            "surface_normal_force": {p["name"]: {"mean_last_quarter": f[0] / f[1] if f[1] else None,
                                                 "largest": f[2]}
                                     for p, f in zip(self.plan["surfaces"], self.surface_force)},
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


def child(plan_file: str) -> int:
    """Run the harness with MuJoCo as its plant (the child process)."""
    plan = json.loads(Path(plan_file).read_text())
    plant = MujocoPlant(plan)
    library = ctypes.CDLL(plan["library"])
    double_p = ctypes.POINTER(ctypes.c_double)
    callback_type = ctypes.CFUNCTYPE(None, double_p, double_p, double_p, ctypes.c_double, double_p,
                                     double_p, double_p, double_p)
    callback = callback_type(plant)
    library.fmcc_set_plant(callback)
    truth_type = ctypes.CFUNCTYPE(None, double_p, double_p, ctypes.c_double, double_p, double_p, double_p)
    truth = truth_type(plant.truth)
    library.fmcc_set_plant_truth(truth)
    args = [b"harness", b"--trajectory", plan["trajectory"].encode()]
    argv = (ctypes.c_char_p * len(args))(*args)
    library.fmcc_harness_main.restype = ctypes.c_int
    status = library.fmcc_harness_main(len(args), argv)
    if plan["drives"]:
        args = [b"harness", b"--drives"]
        argv = (ctypes.c_char_p * len(args))(*args)
        plant.scenario_done = True
        status = library.fmcc_harness_main(len(args), argv) or status
    ctypes.CDLL(None).fflush(None)
    figures = plant.figures()
    if plan["frames"]:
        figures["frames"] = render_frames(plant, Path(plan["frames"]))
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


def simulate_on_mujoco(analysed, frames: Path | None = None, drives: bool = False):
    """``fmcc simulate SPEC --plant mujoco``: the scenario (and with
    ``drives`` the limit drives) of the generated harness with MuJoCo as
    its plant; the figures are those of fmcc's own plant, measured on the
    harness's trajectory, with MuJoCo's under ``mujoco``."""
    import tempfile
    from fmcc.engine import cached_harness
    from fmcc.scheme import SimulationRun
    from fmcc.schemes.function_modes.engines.c import entry_of, trajectory_of
    from fmcc.schemes.function_modes.engines.measure import simulation_run
    from fmcc.trajectory import read_trajectory
    loaded, ir = analysed.loaded, analysed.ir
    harness, _ = cached_harness(loaded.path, loaded.overrides, lambda: entry_of(analysed))
    entry = harness.parent
    harness_library(entry, ir.name)
    if frames:   # made (or recognised) before the run, by its absolute path for the child
        from fmcc.outputs import frames_folder
        frames = frames_folder("--frames", frames)
    with tempfile.TemporaryDirectory(prefix="fmcc-mujoco-") as scratch:
        scratch = Path(scratch)
        plan = plant_plan(ir, entry, scratch / "trajectory", scratch / "figures.json",
                          Path(frames) if frames else None, drives)
        done = run_child(plan, scratch / "plan.json")
        if done.returncode not in (0, 1) or not (scratch / "figures.json").exists():
            from fmcc.errors import EngineError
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


def run_child(plan: dict, plan_file: Path) -> subprocess.CompletedProcess:
    """The child process of :func:`child`, its output captured."""
    plan_file.write_text(json.dumps(plan))
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", GL),
               PYOPENGL_PLATFORM=os.environ.get("PYOPENGL_PLATFORM", GL))
    return subprocess.run([sys.executable, "-m", __name__, str(plan_file)], capture_output=True,
                          text=True, env=env)


if __name__ == "__main__":
    sys.exit(child(sys.argv[1]))
