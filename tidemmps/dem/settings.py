"""The settings of the DEM stage, on the host (no Taichi): filled from the scene by ``tidemmps.scene.settings``."""

from __future__ import annotations

import math
from dataclasses import dataclass

from tidemmps.dem.contact_law import ContactLaw


@dataclass(frozen=True)
class DEMSettings:
    """Everything the DEM solver needs (SI), filled from the scene's ``[dem]``, ``[physics]`` and ``[time]``."""

    particle_spacing: float          # d0 [m]
    substeps: int
    law: ContactLaw
    gravity: float                   # [m/s²], towards −z
    max_speed: float                 # [m/s]
    max_overlap: float               # [fraction of the contact reach]
    courant: float                   # max |u| Δt / d0 [-]
    bounds: tuple[float, float, float, float]  # domain [m]
    design: tuple[float, float, float, float]  # the block law's design_speed, design_overlap, damping_ratio, shear_ratio

    def stable_dt(self, max_speed: float) -> float:
        """Δt ≤ C d0 / max|u| over the block particles (Courant on the block lattice) [s]."""
        return self.courant * self.particle_spacing / max_speed if max_speed > 0.0 else math.inf
