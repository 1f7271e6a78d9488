"""The virtual-arm scheme (Tsuji, Nakayama and Ito) behind the interface
of :mod:`fmcc.scheme`."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from fmcc.scheme import Options, Refused, Scheme, SimulationRun
from fmcc.schemes.virtual_arms.spec import VarmSpec
from fmcc.spec.load import load


def _round(values, digits: int = 6) -> list:
    return np.round(values, digits).tolist()


def _mujoco_text(result: dict) -> str:
    lines = [f"MuJoCo {result['mujoco_version']} ({result['integrator']}, step {result['timestep']} s):"
             f" final q = {_round(result['final_q'])}, end-effector {_round(result['final_x'])}"]
    lines += [f"  {name}: end-point error {e:.4g} m" for name, e in result["end_point_errors"].items()]
    lines.append(f"fmcc's simulator: final q = {_round(result['fmcc_final_q'])};"
                 f" largest |q difference| {result['q_difference']:.3g} rad,"
                 f" end points {result['x_difference']:.3g} m")
    return "\n".join(lines)


class VirtualArms(Scheme):
    name = "virtual_arms"
    spec_model = VarmSpec
    plants = ("fmcc", "mujoco")

    def analyse(self, loaded, options: Options = Options()):
        from fmcc.schemes.virtual_arms.pipeline import analyse_loaded
        return analyse_loaded(loaded)

    def check_report(self, analysed) -> dict:
        from fmcc.schemes.virtual_arms.analysis.cases import report_dict
        return report_dict(analysed.system, analysed.cases)

    def check_text(self, report: dict) -> str:
        from fmcc.schemes.virtual_arms.analysis.cases import report_text
        return report_text(report)

    def check_passed(self, report: dict) -> bool:
        # every case of Section 3.3 is a valid design: the over-constrained
        # and singular ones are reported, not refused
        return True

    def generate(self, analysed, verify: bool = True) -> dict[str, str]:
        from fmcc.schemes.virtual_arms.emit.generate import generate
        from fmcc.schemes.virtual_arms.pipeline import plan_harness
        return generate(analysed.derived, plan_harness(analysed))

    def simulate(self, loaded, plant: str = "fmcc", engine: str = "c", frames=None,
                 drives: bool = False) -> SimulationRun:
        if frames or drives:
            raise Refused("--frames and --drives are for function-scheme specs on --plant mujoco")
        if plant == "fmcc" and engine == "c":
            from fmcc.engine import run_cached
            from fmcc.schemes.virtual_arms.engines.c import entry_of
            return run_cached(loaded.path, loaded.overrides, lambda: entry_of(self.analyse(loaded)))
        analysed = self.analyse(loaded)
        if plant == "mujoco":
            return self._simulate_on_mujoco(analysed)
        from fmcc.schemes.virtual_arms.engines.run import simulation_run
        from fmcc.schemes.virtual_arms.reference.simulate import simulate
        return simulation_run(analysed.system, analysed.cases, simulate(analysed.system, progress=True))

    def _simulate_on_mujoco(self, analysed) -> SimulationRun:
        """``simulate --plant mujoco``: the generated C against MuJoCo (mujoco_loop.py)."""
        from fmcc.scheme import require_mujoco
        require_mujoco(minimum=(3, 1))
        from fmcc.schemes.virtual_arms.mujoco.loop import compare_analysed
        result = compare_analysed(analysed)
        return SimulationRun(result, True, _mujoco_text(result))

    def bench(self, analysed, files: dict[str, str], steps: int) -> dict:
        from fmcc.bench import run_bench
        from fmcc.codegen.render import prefix_of
        from fmcc.schemes.virtual_arms.reference import step as ref
        system = analysed.system
        P = prefix_of(system.name)
        stdout, controller, build_s = run_bench(files, P, f"{P}_control", steps)
        fields = stdout.split()
        measured = dict(zip(fields[0::2], fields[1::2]))
        theta, dtheta = np.array(system.q0), np.array(system.dq0)
        xdes = ref.desired(system, 0.0)
        samples = []
        for _ in range(500):
            t0 = time.perf_counter_ns()
            ref.control(system, theta, dtheta, system.s0, xdes)
            samples.append(time.perf_counter_ns() - t0)
        step_ns = float(measured["median_ns"])
        numpy_ns = float(np.median(samples))
        return {"spec": system.name, "step_ns_median": step_ns, "step_ns_p999": float(measured["p999_ns"]),
                "noise_ns_median": float(measured["noise_median_ns"]),
                "noise_ns_p999": float(measured["noise_p999_ns"]),
                "step_pl_ns_median": None, "dense_lu_ns_median": None,
                "numpy_ns_median": numpy_ns, "numpy_over_step": numpy_ns / step_ns,
                "build_s": build_s, "steps": int(measured["steps"]), **controller}

    def bench_target(self, analysed, files: dict[str, str], target) -> dict:
        from fmcc.codegen.render import prefix_of
        from fmcc.targets import control_driver, target_figures
        system = analysed.system
        P = prefix_of(system.name)
        xdes = [float(v) for v in analysed.derived.desired(0.0).full().ravel()]
        driver = control_driver(P, system.q0, system.dq0, xdes, system.s0)
        return {"spec": system.name, **target_figures(files, P, f"{P}_control", target, board_driver=driver)}

    def report_sections(self, analysed, check: dict, plant: str = "fmcc") -> list[str]:
        if plant != "fmcc":
            raise Refused("report --plant mujoco is for function-scheme specs; a virtual-arm "
                          "spec's MuJoCo run is fmcc simulate SPEC --plant mujoco")
        from fmcc.schemes.virtual_arms.report.html import sections
        return sections(analysed, check)


SCHEME = VirtualArms()


def analyse(path: str | Path, overrides=()):
    """Load, resolve, derive and analyse one spec file of this scheme: its
    own entry point, which needs neither the registry nor the command line."""
    return SCHEME.analyse(load(path, overrides, lambda document: SCHEME))
