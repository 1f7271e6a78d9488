"""The record of a closed-loop run, the same for either engine (the NumPy
reference's ``reference/simulate.py`` and the generated C's ``c_engine.py``):
what ``engines/measure.py`` measures. Light on imports (NumPy only), so
that a warm ``fmcc simulate`` does not load CasADi."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Per control sample: time, real motor positions, currents, function
    positions and forces, status and displacement of each role slot."""
    t: np.ndarray
    q_r: np.ndarray
    bodies: np.ndarray         # x, y, z of each free body
    current: np.ndarray
    x_F: np.ndarray
    f_F: np.ndarray
    ref: np.ndarray
    x_L: np.ndarray
    status: np.ndarray
    role: np.ndarray
    displaced_by: np.ndarray   # per sample, per role slot: limit index or −1

    def columns(self, ir) -> tuple[list[str], np.ndarray]:
        """A flat table for CSV output."""
        names = (["t", "role", "status"] + [f"q_{n}" for n in ir.r_names]
                 + [f"I_{n}" for n in ir.r_names] + [f"x_{f.name}" for f in ir.functions]
                 + [f"f_{f.name}" for f in ir.functions] + [f"ref_{f.name}" for f in ir.functions]
                 + [f"x_{l.name}" for l in ir.limits])
        table = np.column_stack([self.t, self.role, self.status, self.q_r, self.current,
                                 self.x_F, self.f_F, self.ref, self.x_L])
        return names, table
