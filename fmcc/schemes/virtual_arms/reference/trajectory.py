"""A recorded virtual-arm run, whichever engine ran it (the NumPy reference,
simulate.py, or the generated C, c_engine.py): a value of its own, so that
the plot reads it without importing the simulation that draws the plot."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Trajectory:
    """Recorded samples: times, states (θ, θ̇, s), energy H, every virtual end
    point (samples × n × 2) and its desired position."""
    t: np.ndarray
    state: np.ndarray
    H: np.ndarray
    points: np.ndarray
    desired: np.ndarray

    def theta(self, m: int) -> np.ndarray:
        return self.state[:, :m]

    def dtheta(self, m: int) -> np.ndarray:
        return self.state[:, m:2 * m]
