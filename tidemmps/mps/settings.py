"""The settings of the MPS stage, on the host (no Taichi): filled from the scene by ``tidemmps.scene.settings``."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

# The preconditioners of the CG (``pressure_solvers.ConjugateGradient``), and the scene's choice among them
# ("auto": the backend's, ``pressure_solvers.resolve_preconditioner``).
Preconditioner = Literal["jacobi", "ssor", "dilu"]
PreconditionerChoice = Literal[Preconditioner, "auto"]


@dataclass(frozen=True)
class MPSSettings:
    """Everything the MPS solver needs, in SI units (radii in spacings); filled from the scene's ``[mps]``,
    ``[physics]`` and ``[time]`` tables (their descriptions are the documentation)."""

    particle_spacing: float
    radius_density: float
    radius_laplacian: float
    surface_threshold: float
    density: float
    viscosity: float
    gravity: float
    compressibility: float
    source_relaxation: float
    source: str              # PPE source: "density" (KO96), "mixed" (Tanaka & Masunaga 2010), "hs_ecs" (Khayyer &
    # Gotoh) or "damped" (critically damped density relaxation, docs/physics.md §2.8)
    density_weight: float    # γ of the mixed source
    density_relaxation_time: float  # τ: γ = Δt/τ when > 0 [s]
    density_oscillation_time: float  # T: γ_r = (Δt/T)² when > 0 [s]
    source_weight: str       # the weight of the source's density error: "ko96" (re_n) or "smooth" (re_l)
    laplacian: str           # "ko96" (KO96 weight, λ) or "higher_order" (Khayyer & Gotoh 2010, normalised)
    wall_pressure: str       # "solved" (wall rows in the PPE) or "mirrored" (Neumann, extrapolated after the solve)
    gradient: str            # "ko96" or "cmps"
    gradient_correction: bool
    collision_distance: float
    collision_restitution: float
    clip_negative_pressure: bool
    pressure_solver: str
    solver_tolerance: float
    solver_max_iterations: int
    jacobi_relaxation: float
    preconditioner: str      # of the CG: "jacobi", "ssor", "dilu" or "auto" (dilu on CPU, jacobi on GPU)
    ssor_relaxation: float
    reorder_interval: int
    courant: float           # max |u| Δt / l0 [-]
    viscous_number: float    # ν Δt / l0² [-]
    bounds: tuple[float, float, float, float]  # domain x_min, x_max, z_min, z_max [m]
    grid_margin: float       # extra cell-grid extent around the domain [m] (wall layers)

    def stable_dt(self, max_speed: float) -> float:
        """Δt ≤ C l0 / max|u| (Courant) and ≤ V l0² / ν (viscous) [s]; ``inf`` when neither limits."""
        limit = math.inf
        if max_speed > 0.0:
            limit = self.courant * self.particle_spacing / max_speed
        if self.viscosity > 0.0:
            limit = min(limit, self.viscous_number * self.particle_spacing**2 / self.viscosity)
        return limit
