"""The settings of the wave stage, on the host: filled from the scene by ``tidemmps.scene.settings``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BoussinesqSettings:
    """The wave model of the scene's ``[boussinesq]`` table (its descriptions are the documentation), SI units."""

    gravity: float
    dispersion: float                # B [-]
    friction: float                  # f of τ_b/ρ = f u|u| [-]
    courant: float                   # √(g h_max) Δt / Δx
    dt_max: float                    # [s]
    sponge: np.ndarray | None        # ε at the faces [1/s]
    breaking: bool
    breaking_mixing_length: float
    breaking_onset: float
    breaking_final: float
    corrector_iterations: int
    filter_interval: int             # steps between Shapiro filters of P; 0 = never
    tridiagonal: str                 # "lapack" or "taichi"
    still_water_level: float         # z of the still-water surface [m]
