"""Wave damping: sponge layers at the ends (docs/physics.md §8.5) and breaking (Kennedy et al. 2000, §8.6).

Sponge: ε(x) = ε₀ ω (exp((d/L_s)²) − 1) / (e − 1) in the momentum equation, d the distance into a sponge of
width L_s; applied implicitly (on the diagonal of the momentum matrix), so any ε is stable.

Breaking: an eddy viscosity ν_t = B δ_b² D η_t acts as −∂/∂x(ν_t ∂P/∂x) once η_t exceeds the onset threshold
η_t^(I) = 0.65 √(gh); during an event the threshold η_t* falls linearly to η_t^(F) = 0.15 √(gh) over
T* = 5 √(h/g), and B = 1 for η_t ≥ 2η_t*, η_t/η_t* − 1 between η_t* and 2η_t*, 0 below (the event then ends).
"""

from __future__ import annotations

import math

import numpy as np

from tidemmps.boussinesq.grid import WaveGrid


def sponge_profile(x: np.ndarray, x_min: float, x_max: float, left: float, right: float, strength: float,
                   omega: float) -> np.ndarray:
    """ε [1/s] at positions ``x``: sponges of widths ``left`` and ``right`` [m] against the end walls."""
    eps = np.zeros_like(x, dtype=np.float64)
    for width, distance in ((left, left - (x - x_min)), (right, right - (x_max - x))):
        if width > 0.0:
            inside = distance > 0.0
            eps[inside] += strength * omega * (np.exp((distance[inside] / width) ** 2) - 1.0) / (math.e - 1.0)
    return eps


class BreakingModel:
    """The eddy viscosity of Kennedy et al. (2000) on the cells, with each cell's breaking age."""

    def __init__(self, grid: WaveGrid, gravity: float, mixing_length: float = 1.2, onset: float = 0.65,
                 final: float = 0.15, duration: float = 5.0):
        long_wave = np.sqrt(gravity * grid.depth)
        self.onset, self.final = onset * long_wave, final * long_wave  # η_t^(I), η_t^(F) [m/s]
        self.duration = duration * np.sqrt(grid.depth / gravity)       # T* [s]
        self.mixing_length = mixing_length                               # δ_b [-]
        self.started = np.full(grid.cells, np.nan)                      # t0 of the event, NaN = not breaking

    def viscosity(self, eta_t: np.ndarray, total_depth: np.ndarray, time: float) -> np.ndarray:
        """ν_t [m²/s] at the cells for the rates η_t [m/s] of the step that ended at ``time``."""
        starting = np.isnan(self.started) & (eta_t > self.onset)
        self.started[starting] = time
        age = np.where(np.isnan(self.started), 0.0, time - self.started)
        threshold = np.where(age < self.duration, self.onset + (self.final - self.onset) * age / self.duration,
                             self.final)
        b = np.clip(eta_t / threshold - 1.0, 0.0, 1.0)
        b[np.isnan(self.started)] = 0.0
        self.started[b <= 0.0] = np.nan  # the event ends where η_t fell below the threshold
        return b * self.mixing_length**2 * total_depth * eta_t
