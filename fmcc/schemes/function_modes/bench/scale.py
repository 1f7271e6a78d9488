"""Synthetic specs for the scaling benchmark: K copies of grasp18's
three-arm cell (M = 18 K), and their compile and step times.

Each copy k renames its arms (A → A<k>, …), modes, functions and limits,
and its functions take priorities 18 k + 1 … 18 k + 18 in the cell's own
order. To keep the synthetic system a controller benchmark, not a grasping
scenario, a copy keeps grasp18's arms, motors, modes, functions and the
yaw position limits (so the fallback runs), and drops what couples or
scripts the cells: one role (step1), no free body, contacts, operator
forces or checks; the plant is the arms alone, started at the nominal
configuration. The fallback table's size grows with the square of the
number of limits, which is why only the yaw limits are kept (the sets that
span cells are derived from each cell's own, fmcc/schemes/function_modes/analysis/independent.py).
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml

from fmcc.schemes.function_modes.bench.cost import bench

CELL = Path(__file__).resolve().parents[4] / "specs" / "grasp18.yaml"
ARMS = ("A", "B", "C")


def _rename(text: str, names: dict[str, str]) -> str:
    """Replace whole identifiers of ``names`` in an expression."""
    if not names:
        return text
    pattern = re.compile(r"\b(" + "|".join(re.escape(n) for n in sorted(names, key=len, reverse=True)) + r")\b")
    return pattern.sub(lambda m: names[m.group(1)], text)


def scaled_spec(K: int, cell: Path = CELL) -> dict:
    """The spec of K cells, as a dict ready for YAML."""
    base = yaml.safe_load(cell.read_text())
    arm_type = base["arm_types"][0]
    coordinates = list(arm_type["coordinates"]) + list(arm_type["virtual_order"]) + \
        [m["name"] for m in arm_type["motors"]]
    role = base["roles"][0]
    spec = {"fmcc": 1, "name": f"grasp18_x{K}", "description": f"{K} copies of grasp18's cell (synthetic)",
            "sample_time": base["sample_time"], "constants": base["constants"],
            "arm_types": base["arm_types"], "arms": [], "modes": {}, "functions": [], "limits": [],
            "roles": [{"name": "step1", "functions": {}}], "observers": base["observers"],
            "configuration": {"nominal": {}},
            "simulation": {"duration": 1.0, "substeps": base["simulation"]["substeps"], "initial": {},
                           "roles": [{"at": 0.0, "role": "step1"}],
                           "plant": {k: v for k, v in base["simulation"]["plant"].items()
                                     if k in ("motor_defaults", "link_mass_factor", "gravity")}}}
    function_names = [f["name"] for f in base["functions"] if f["name"] in role["functions"]]
    for k in range(1, K + 1):
        names = {f"{c}_{a}": f"{c}_{a}{k}" for c in coordinates for a in ARMS}
        names.update({m: f"{m}_{k}" for m in base["modes"]})
        names.update({f: f"{f}_{k}" for f in function_names})
        for arm in base["arms"]:
            spec["arms"].append({**arm, "name": f"{arm['name']}{k}"})
        for mode, expression in base["modes"].items():
            spec["modes"][names[mode]] = _rename(str(expression), names)
        for f in base["functions"]:
            if f["name"] in role["functions"]:
                spec["functions"].append({**f, "name": names[f["name"]], "mode": _rename(f["mode"], names)})
        for limit in base["limits"]:
            if limit["name"] == "yaw":
                spec["limits"].append({**limit, "name": f"yaw_{k}", "priority": 3 * (k - 1) + 1,
                                       "targets": [names[t] for t in limit["targets"]]})
        for name, priority in role["functions"].items():
            spec["roles"][0]["functions"][names[name]] = 18 * (k - 1) + priority
        for q, value in base["configuration"]["nominal"].items():
            spec["configuration"]["nominal"][names[q]] = value
            spec["simulation"]["initial"][names[q]] = value
    return spec


class _NoAliases(yaml.SafeDumper):
    """The copies share Python objects; the spec loader limits YAML aliases,
    so every copy is written out in full."""
    def ignore_aliases(self, data) -> bool:
        return True


def write_scaled_spec(K: int, path: Path) -> Path:
    path.write_text(yaml.dump(scaled_spec(K), Dumper=_NoAliases, sort_keys=False))
    return path


def scale(counts: list[int], directory: Path, steps: int = 100_000):
    """``fmcc bench`` of each K-cell spec, one row (dict) at a time."""
    for K in counts:
        figures = bench(str(write_scaled_spec(K, directory / f"grasp18_x{K}.yaml")), (), steps)
        yield {"K": K, **figures}
