"""Static facts about a run, known before the first step: what a recorder needs to lay out its output."""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

# Probe names become HDF5 group names and rerun entity path parts, so they stay within a safe alphabet; the scene's
# probe tables use the same pattern.
PROBE_NAME_PATTERN = r"^[A-Za-z0-9_-]+$"
_PROBE_NAME = re.compile(PROBE_NAME_PATTERN)


@dataclass(frozen=True)
class ProbeSpec:
    """One declared probe.

    ``name``: unique, letters, digits, ``_ -``. ``kind``: the probe's scene kind (``pressure``, ``front``, …).
    ``units``: unit of every component ("Pa", "m/s", "m"). ``components``: ``("value",)`` for a scalar probe,
    ``("u", "w")`` for velocity. ``events``: the probe also logs events (``block_motion``).
    """

    name: str
    kind: str
    units: str
    components: tuple[str, ...]
    component_units: tuple[str, ...] = ()  # per component, when they differ (block_pose: m, m, rad)
    events: bool = False

    def unit_of(self, index: int) -> str:
        """Units of component ``index``."""
        return self.component_units[index] if self.component_units else self.units

    def __post_init__(self) -> None:
        if not _PROBE_NAME.fullmatch(self.name):
            raise ValueError(f"probe name {self.name!r}: use letters, digits, '_', '-' only")
        if not self.kind:
            raise ValueError(f"probe {self.name!r}: kind must not be empty")
        if not self.units:
            raise ValueError(f"probe {self.name!r}: units must not be empty (use '1' for dimensionless)")
        if not self.components or len(set(self.components)) != len(self.components):
            raise ValueError(f"probe {self.name!r}: components must be non-empty and distinct")
        if self.component_units and len(self.component_units) != len(self.components):
            raise ValueError(f"probe {self.name!r}: component_units must match components")


@dataclass(frozen=True)
class StatisticSpec:
    """One per-step statistic a stage reports: its name (``/solver/<name>`` in HDF5), units, whether it counts
    (integer), and whether ``run.json`` summarises it (its mean and maximum over the run)."""

    name: str
    units: str
    integer: bool = False
    summarize: bool = False


@dataclass(frozen=True, eq=False)
class BlockSpec:
    """One rigid block, as known before the first step (per unit width, SI).

    ``outline`` [k, 2] [m] and ``particle_offsets`` [n, 2] [m] are in the body frame, relative to the centroid;
    the world shape is ``position + R(angle) @ outline``.
    """

    name: str
    outline: np.ndarray
    particle_offsets: np.ndarray
    mass: float        # [kg/m]
    inertia: float     # [kg m²/m]
    density: float     # [kg/m³]
    fixed: bool
    center: tuple[float, float] = (0.0, 0.0)  # initial centroid [m]


@dataclass(frozen=True, eq=False)
class WaveGridSpec:
    """The Boussinesq grid, known before the first step: cell centres ``x`` [N] m, faces ``x_faces`` [N+1] m,
    still-water ``depth`` [N] m, ``still_water_level`` z [m], and the vertical exaggeration of the rerun drawing."""

    x: np.ndarray
    x_faces: np.ndarray
    depth: np.ndarray
    still_water_level: float
    cell_size: float     # [m]
    dt: float            # [s]
    dispersion: float    # B [-]
    exaggeration: float  # rerun draws (x, E η) and (x, −E h)
    gauges: tuple[tuple[str, float], ...] = ()  # (probe name, x [m])


@dataclass(frozen=True, eq=False)
class RunInfo:
    """Static facts about a run, known before the first step.

    ``particle_kind``: [N] int8 (:mod:`tidemmps.contract.kinds`). ``initial_position``: [N, 2] float64 [m], columns
    (x, z), z up. ``particle_spacing`` [m]; ``domain`` = (x_min, x_max, z_min, z_max) [m];
    ``pressure_color_max`` [Pa]: top of the fixed pressure colour scale (bottom is 0 Pa).
    ``store_particles``: whether per-frame particle arrays are written to HDF5.
    ``statistics``: the per-step statistics the run's stages report (besides step, time and dt).
    """

    app_id: str
    run_name: str
    scene_text: str
    package_version: str
    git_commit: str
    particle_kind: np.ndarray
    initial_position: np.ndarray
    particle_spacing: float
    domain: tuple[float, float, float, float]
    pressure_color_max: float
    probes: tuple[ProbeSpec, ...]
    store_particles: bool
    statistics: tuple[StatisticSpec, ...] = ()
    blocks: tuple[BlockSpec, ...] = ()
    block_spacing: float = 0.0              # d0 [m]
    support_position: np.ndarray | None = None  # [k, 2] fixed support discs [m]
    wall_segments: np.ndarray | None = None     # [g, 2, 2] wall surfaces the blocks touch [m]
    contact_force_scale: float = 0.0       # arrow length per force in rerun [m per N/m]
    block_particles: bool = False          # draw (rerun) and store (HDF5) the block particles per frame
    contact_arrows: int = 200              # strongest contacts drawn per frame in rerun
    mound_polygons: tuple[np.ndarray, ...] = ()  # [k, 2] outlines of the permeable mounds [m]
    coupled: bool = False                  # water and blocks: fluid-load series per block
    alpha_b: float = 1.0                   # factor on the pressure force in the block equations
    drag_reaction: bool = True             # the overlap drag's reaction acts on the blocks (coupled runs)
    water_density: float = 0.0             # ρ of the water [kg/m³]; 0 without water (sizes the rerun force arrows)
    gravity: float = 9.81                  # g [m/s²]
    waves: WaveGridSpec | None = None      # the Boussinesq grid, with an offshore wave model
    moving_particles: np.ndarray | None = None  # [m] ids of the wall and dummy particles that move (a piston)

    def __post_init__(self) -> None:
        n = len(self.particle_kind)
        if np.shape(self.particle_kind) != (n,) or np.shape(self.initial_position) != (n, 2):
            raise ValueError(
                f"particle_kind {np.shape(self.particle_kind)} and initial_position "
                f"{np.shape(self.initial_position)} must have shapes [N] and [N, 2]")
        if len(self.domain) != 4:
            raise ValueError(f"domain must be (x_min, x_max, z_min, z_max), got {self.domain!r}")
        names = [p.name for p in self.probes]
        if len(set(names)) != len(names):
            raise ValueError(f"probe names must be unique, got {names}")

    @property
    def particle_count(self) -> int:
        return len(self.particle_kind)

    def probe(self, name: str) -> ProbeSpec:
        for spec in self.probes:
            if spec.name == name:
                return spec
        raise KeyError(f"no probe named {name!r}; declared: {[p.name for p in self.probes]}")
