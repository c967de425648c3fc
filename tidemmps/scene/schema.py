"""Scene schema: the validated, typed form of a scene TOML file.

Each TOML table is one pydantic model; arrays of tables (``[[fluid]]``, ``[[wall]]``, ``[[probe]]``) pick their
variant with ``kind`` (a discriminated union). Every model forbids unknown keys and is strict: no string-to-number
or bool-to-number coercion, and ``nan``/``inf`` are rejected. Values are SI: lengths [m], times [s], pressures [Pa].
Checks on one table live on its model; checks across tables (regions inside the domain, unique probe names) live
on :class:`Scene`. Region variants live in ``regions.py``, probe tables beside their probes (``tidemmps.diagnostics.probes``); nothing here reads
files (see ``loader.py``).
"""

from __future__ import annotations

import math
from typing import Literal, get_args, get_origin

from pydantic import Field, PrivateAttr, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticUndefined

from tidemmps.contract.tables import Point, SceneModel, SceneValueError, require_above_min
from tidemmps.geometry.blocks import BlockShape
from tidemmps.mps.settings import PreconditionerChoice
from tidemmps.scene import limits
from tidemmps.scene.base import inline_toml, table_model
from tidemmps.scene.blocks import Block, BlockPolygon, BlockRectangle, BlockRow, DEMConfig, Support
from tidemmps.scene.coupling import CouplingConfig, Mound
from tidemmps.scene.geometry import (
    block_spacing,
    entry_shapes,
    entry_size,
    has_fluid,
    is_wave_gauge,
    piston_thickness,
    support_disc_count,
)
from tidemmps.scene.overlaps import check_placement
from tidemmps.scene.probes import ProbeEntry
from tidemmps.scene.regions import FluidBox, FluidPolygon, FluidRegion, WallBox, WallPolygon, WallPolyline, WallRegion
from tidemmps.scene.waves import BoussinesqConfig, InterfaceConfig, WaveMaker

__all__ = [
    "SCHEMA_VERSION", "LIST_VARIANTS", "Scene", "DomainConfig", "TimeConfig", "PhysicsConfig", "MPSConfig",
    "OutputConfig", "FluidBox", "FluidPolygon", "FluidRegion", "WallBox", "WallPolygon", "WallPolyline",
    "WallRegion", "ProbeEntry", "DEMConfig", "Block", "BlockRectangle", "BlockPolygon", "BlockRow", "Support",
    "CouplingConfig", "Mound", "BoussinesqConfig", "WaveMaker", "Point", "SceneModel", "SceneValueError",
    "schema_reference_markdown",
]

SCHEMA_VERSION = 1
# Relative slack on "inside the domain" so that a region drawn exactly on the boundary passes despite rounding.
DOMAIN_TOLERANCE_REL = 1e-9
# T [s] of the damped source when the scene leaves it unset: the one time constant that met issue 15's three
# still-tank criteria at l0 = 5 and 2.5 mm and every Δt of the grid (docs/validation/mps.md, eighth pass).
DAMPED_OSCILLATION_TIME = 0.003


class DomainConfig(SceneModel):
    """``[domain]``: the computational box [m]. A water particle that leaves it (spray over an open top, a jet out
    of an open end) is removed and its volume counted as lost; more than ``max_lost_fraction`` lost stops the run."""

    x_min: float = Field(0.0, description="Left edge of the computational box [m].")
    x_max: float = Field(1.0, description="Right edge [m]; must be > x_min.")
    z_min: float = Field(0.0, description="Bottom edge [m] (z points up).")
    z_max: float = Field(1.0, description="Top edge [m]; must be > z_min.")
    max_lost_fraction: float = Field(0.001, ge=0, le=1, description="Largest share of the water at the start that "
                                     "may leave through the domain's sides before the run stops as a leak [-]; 0 = "
                                     "the first particle out stops it.")
    _check_max = field_validator("x_max", "z_max")(require_above_min)

    def within(self, value: float, low: float, high: float) -> bool:
        """Whether low <= value <= high [m], with a slack of DOMAIN_TOLERANCE_REL times the domain size."""
        slack = DOMAIN_TOLERANCE_REL * max(self.x_max - self.x_min, self.z_max - self.z_min)
        return low - slack <= value <= high + slack

    def contains(self, x: float, z: float) -> bool:
        """Whether the point (x, z) [m] lies in the box, boundary included."""
        return self.within(x, self.x_min, self.x_max) and self.within(z, self.z_min, self.z_max)

    def describe(self) -> str:
        """The box as text, e.g. ``[0, 0.584] x [0, 0.6]``."""
        return f"[{self.x_min:g}, {self.x_max:g}] x [{self.z_min:g}, {self.z_max:g}]"


class Drain(SceneModel):
    """``[[drain]]``: a box that removes the water entering it, counted as overtopping (the drainage channel behind a
    caisson's crown). The drain must not overlap the water at the start."""

    name: str = Field("", description="Name in the statistics; default drain<index>.")
    x_min: float = Field(description="Left edge [m].")
    x_max: float = Field(description="Right edge [m]; must be > x_min.")
    z_min: float = Field(description="Bottom edge [m].")
    z_max: float = Field(description="Top edge [m]; must be > z_min.")
    _check_max = field_validator("x_max", "z_max")(require_above_min)

    def box(self) -> tuple[float, float, float, float]:
        return (self.x_min, self.x_max, self.z_min, self.z_max)


class TimeConfig(SceneModel):
    """``[time]``: end time and time-step limits [s]."""

    stop: float = Field(1.0, gt=0, description="Simulated end time [s].")
    dt: float = Field(1e-3, gt=0, description="Maximum time step [s]; must be <= stop. The step adapts down.")
    courant: float = Field(0.2, gt=0, le=1, description="Maximum Courant number max|u| dt / l0 [-].")
    viscous_number: float = Field(0.2, gt=0, le=0.5, description="Maximum viscous number nu dt / l0^2 [-].")
    wall_time_limit: float = Field(0.0, ge=0, description="End the run cleanly (status 'stopped') after this much "
                                   "wall-clock time [s]; 0 = no limit.")

    @field_validator("dt")
    @classmethod
    def _dt_within_stop(cls, value: float, info: ValidationInfo) -> float:
        stop = info.data.get("stop")
        if stop is not None and value > stop:
            raise ValueError(f"must be <= time.stop = {stop:g} (got {value:g})")
        if stop is not None and stop / value > limits.MAX_STEPS:
            raise ValueError(f"time.stop / time.dt = {stop / value:.3g} steps, more than {limits.MAX_STEPS:.3g} (the "
                             f"clock cannot advance by so small a step): raise it (got {value:g})")
        return value


class PhysicsConfig(SceneModel):
    """``[physics]``: fluid properties and gravity."""

    gravity: float = Field(9.81, ge=0, description="Gravitational acceleration, pointing to -z [m/s^2].")
    density: float = Field(1000.0, gt=0, description="Fluid density rho [kg/m^3].")
    viscosity: float = Field(1.0e-6, ge=0, description="Kinematic viscosity nu [m^2/s].")


class MPSConfig(SceneModel):
    """``[mps]``: particle resolution and the MPS scheme."""

    particle_spacing: float = Field(
        0.01, gt=0, description="Initial particle spacing l0 [m]; 2 l0 must fit across the domain."
    )
    radius_density: float = Field(
        2.1, gt=1, le=5, description="Influence radius for number density and gradient, r_e / l0 [-]."
    )
    radius_laplacian: float = Field(
        3.1, gt=1, le=5, description="Influence radius for Laplacian, viscosity and PPE, r_e / l0 [-]."
    )
    surface_threshold: float = Field(
        0.97, gt=0, lt=1, description="beta [-]: a particle is on the free surface if n* < beta n0 (with the "
        "smooth source weight, also n_s < beta n0_s)."
    )
    pressure_solver: Literal["cg", "jacobi"] = Field("cg", description="Pressure Poisson solver.")
    solver_tolerance: float = Field(
        1e-6, gt=0, lt=1, description="Stop when the relative residual ||r|| / ||b|| falls below this [-]."
    )
    solver_max_iterations: int = Field(5000, ge=1, description="Iteration limit of the pressure solver [-].")
    jacobi_relaxation: float = Field(1.0, gt=0, le=1, description="Damping factor omega of the Jacobi update [-].")
    preconditioner: PreconditionerChoice = Field(
        "auto", description="Preconditioner of the CG: 'jacobi' (diagonal), 'ssor' (symmetric SOR, serial: "
        "~3.4x fewer iterations than jacobi at L/80), 'dilu' (modified diagonal incomplete factorisation, serial: "
        "~1.6x fewer than ssor at L/80, ~1.3x faster steps), 'auto' = dilu on the CPU backend, jacobi on a GPU "
        "(docs/validation/mps.md).")
    ssor_relaxation: float = Field(1.6, gt=0, lt=2, description="Relaxation omega of the SSOR preconditioner [-] "
                                   "(1.5-1.7 took the fewest iterations at L/80).")
    compressibility: float = Field(
        0.45e-9, ge=0, description="Artificial compressibility alpha_c on the PPE diagonal [1/Pa]."
    )
    source_relaxation: float = Field(
        0.2, gt=0, le=1, description="gamma_r multiplying the number-density source term [-] (0.2: Koshizuka-group teaching code; 1: KO96, noisier)."
    )
    source: Literal["density", "mixed", "hs_ecs", "damped"] = Field(
        "damped", description="PPE source: 'damped' (the density error relaxes as a critically damped oscillator of "
        "time constant density_oscillation_time, whatever the step; docs/physics.md §2.8), 'density' (KO96 "
        "number-density deviation times source_relaxation), 'mixed' (Tanaka & Masunaga 2010: velocity divergence "
        "plus density_weight times the deviation) or 'hs_ecs' (Khayyer & Gotoh: the analytic Dn/Dt of 2009 plus the "
        "error-compensating terms of 2011).")
    density_weight: float = Field(
        0.01, gt=0, le=1, description="gamma [-] of the mixed source: weight of the number-density deviation "
        "against the velocity divergence (Tanaka & Masunaga 2010 use 0.01-0.05).")
    density_relaxation_time: float = Field(
        0.0, ge=0, description="tau [s] of the mixed source: above 0 its density weight is gamma = dt/tau at "
        "every step (at most 1), so that a density error relaxes over tau of simulated time whatever the step; "
        "0: the fixed density_weight (docs/physics.md §2.7).")
    density_oscillation_time: float | None = Field(
        None, ge=0, description="T [s]. With source = 'damped' (> 0): the time constant of the critically damped "
        "density relaxation (§2.8); unset = 0.003 (the one T that met issue 15's still-tank criteria over l0 and dt, "
        "docs/validation/mps.md). With source = 'density' and T > 0 the relaxation is gamma_r = (dt/T)^2 at every "
        "step (at most 1), so that the density error rings at the angular frequency 1/T whatever the step; unset or "
        "0: the fixed source_relaxation (docs/physics.md §1.4).")
    source_weight: Literal["ko96", "smooth"] | None = Field(
        None, description="Weight of the number density in the density error of the 'density', 'mixed' and "
        "'damped' sources: 'ko96' (r_e/r - 1 of radius_density, KO96) or 'smooth' (the Wendland C2 function of "
        "radius_laplacian, which reads a disordered arrangement at nearly its true area, where the free surface does "
        "not cut its support; a particle is then on the surface only when both densities read below "
        "surface_threshold; docs/physics.md §2.9); unset = 'smooth' with source = 'damped', 'ko96' with the others.")
    laplacian: Literal["ko96", "higher_order"] = Field(
        "ko96", description="Laplacian of the PPE and the viscous term: 'ko96' (2d/(lambda n0) sum w phi_ij, KO96) or "
        "'higher_order' (Khayyer & Gotoh 2010: the weight 3 r_e/r^3 in 2-D, normalised on the initial lattice so "
        "that it is exact for quadratics; docs/physics.md §2.3).")
    wall_pressure: Literal["solved", "mirrored"] = Field(
        "solved", description="Pressure of the wall particles: 'solved' (each a row of the PPE, KO96) or "
        "'mirrored' (no rows: a fluid particle's PPE reads each wall neighbour at its own pressure plus the "
        "hydrostatic difference, a Neumann condition, and the walls' pressures are extrapolated from the water "
        "after the solve; fixed walls only; docs/physics.md §1.5).")
    gradient: Literal["ko96", "cmps"] = Field(
        "ko96", description="Pressure gradient: 'ko96' (KO98 p-hat form) or 'cmps' (Khayyer & Gotoh 2008; see docs/validation/mps.md)."
    )
    gradient_correction: bool = Field(
        True, description="Multiply the pressure gradient by the correction matrix of Khayyer & Gotoh (2011), "
        "exact for linear pressure on disordered particles (below the free surface only).")
    collision_distance: float = Field(
        0.5, ge=0, lt=1, description="Collision model distance of two water particles as a fraction of l0 [-]; "
        "a water and a wall particle collide within the larger of it and 1/sqrt(2) (docs/physics.md §1.6); 0 "
        "disables both."
    )
    collision_restitution: float = Field(
        0.2, ge=0, le=1, description="Coefficient of restitution of the collision model [-]."
    )
    clip_negative_pressure: bool = Field(True, description="Set negative pressures to zero after each solve.")
    reorder_interval: int = Field(20, ge=1, description="Steps between reordering particles by cell [-].")

    @model_validator(mode="after")
    def _damped_source_has_a_time(self) -> MPSConfig:
        if self.source == "damped" and self.density_oscillation_time is not None and self.density_oscillation_time <= 0:
            raise SceneValueError("mps.density_oscillation_time", "source = 'damped' needs its time constant T > 0 [s]")
        return self

    @property
    def effective_density_oscillation_time(self) -> float:
        if self.density_oscillation_time is not None:
            return self.density_oscillation_time
        return DAMPED_OSCILLATION_TIME if self.source == "damped" else 0.0

    @property
    def effective_source_weight(self) -> str:
        if self.source_weight is not None:
            return self.source_weight
        return "smooth" if self.source == "damped" else "ko96"


class OutputConfig(SceneModel):
    """``[output]``: what a run writes and how often."""

    interval: float = Field(0.01, gt=0, description="Simulated time between output frames [s].")
    rerun: bool = Field(True, description="Write a rerun recording (run.rrd).")
    hdf5: bool = Field(True, description="Write an HDF5 file (run.h5).")
    pressure_color_max: float = Field(
        0.0, ge=0, description="Pressure at the top of the colour scale [Pa]; 0 = rho g H of the initial fluid."
    )
    particles: bool = Field(True, description="Store per-frame particle state (positions, velocities, pressures).")
    block_particles: bool = Field(False, description="Also draw (rerun) and store (HDF5) every block particle per frame.")
    contact_force_scale: float = Field(
        0.0, ge=0, description="Contact-force arrow length per force [m per N/m]; 0 = the heaviest block's weight "
        "draws as long as its longest side.")
    contact_arrows: int = Field(200, ge=0, description="The strongest contacts drawn as arrows per frame [-].")
    wave_exaggeration: float = Field(
        0.0, ge=0, description="Vertical exaggeration of the Boussinesq drawing in rerun (eta and the bed) [-]; "
        "0 = the deepest water drawn 1/5 of the grid length deep.")
    checkpoint_interval: float = Field(
        0.0, ge=0, allow_inf_nan=False, description="Simulated time between checkpoints [s] (checkpoint.pkl beside "
        "the run, the full state; tidemmps run --resume RUN continues from the last one); 0 = only when the run is "
        "interrupted (Ctrl-C, SIGTERM).")
    checkpoint_wall_interval: float = Field(
        600.0, ge=0, allow_inf_nan=False, description="Also a checkpoint after every this many seconds of wall time "
        "[s], so that a long run keeps a recent one however it ends (a killed process, a failed step); 0 = off. "
        "The steps are the same with or without checkpoints.")



def _variants(union: object) -> dict[str, type[SceneModel]]:
    members = get_args(get_args(union)[0])
    return {member.model_fields["kind"].default: member for member in members}


# Array-of-tables keys of Scene -> {kind: model}; used by the loader (override paths, error keys) and the reference.
LIST_VARIANTS: dict[str, dict[str, type[SceneModel]]] = {
    "fluid": _variants(FluidRegion),
    "wall": _variants(WallRegion),
    "probe": _variants(ProbeEntry),
    "block": _variants(Block),
    "wave_maker": _variants(WaveMaker),
}
# Arrays of tables with one form (no ``kind`` choice).
PLAIN_LISTS: dict[str, type[SceneModel]] = {"block_row": BlockRow, "support": Support, "mound": Mound}


class Scene(SceneModel):
    """A complete, validated scene. ``source_path`` is the file it came from (not a TOML key)."""

    schema_version: int = Field(SCHEMA_VERSION, description="Scene format version; must be 1.")
    name: str = Field("", description="Scene name; default: the file stem.")
    description: str = Field("", description="Free text describing the scene.")
    domain: DomainConfig = Field(default_factory=DomainConfig, description="Computational box.")
    time: TimeConfig = Field(default_factory=TimeConfig, description="End time and time-step limits.")
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig, description="Fluid properties and gravity.")
    mps: MPSConfig = Field(default_factory=MPSConfig, description="Resolution and MPS scheme.")
    output: OutputConfig = Field(default_factory=OutputConfig, description="Output files and frequency.")
    dem: DEMConfig = Field(default_factory=DEMConfig, description="Block contact model and sub-stepping.")
    coupling: CouplingConfig = Field(default_factory=CouplingConfig, description="Water-block coupling.")
    fluid: list[FluidRegion] = Field(default_factory=list, description="Regions filled with fluid.")
    wall: list[WallRegion] = Field(default_factory=list, description="Solid walls.")
    probe: list[ProbeEntry] = Field(default_factory=list, description="Measurements recorded at every output frame.")
    block: list[Block] = Field(default_factory=list, description="Rigid blocks, one per entry.")
    block_row: list[BlockRow] = Field(default_factory=list, description="Rows and layers of equal blocks along a line.")
    support: list[Support] = Field(default_factory=list, description="Fixed rows of support discs for blocks.")
    mound: list[Mound] = Field(default_factory=list, description="Permeable rubble mounds (porous drag on water).")
    drain: list[Drain] = Field(default_factory=list, description="Boxes that remove the water entering them "
                               "(overtopping drains).")
    boussinesq: BoussinesqConfig | None = Field(None, description="Offshore wave model; unset = none.")
    wave_maker: list[WaveMaker] = Field(default_factory=list, description="Wave makers of the Boussinesq model.")
    interface: InterfaceConfig | None = Field(None, description="Piston interface joining the wave model to the MPS "
                                              "water; unset = none (the wave model then runs alone).")
    _source_path: str = PrivateAttr("<dict>")

    @property
    def source_path(self) -> str:
        """The scene file this scene was loaded from, or ``"<dict>"``."""
        return self._source_path

    def probe_names(self) -> list[str]:
        """Names of all probes, in file order."""
        return [probe.name for probe in self.probe]

    @field_validator("schema_version")
    @classmethod
    def _known_version(cls, value: int) -> int:
        if value != SCHEMA_VERSION:
            raise ValueError(f"unsupported schema version {value} (this tidemmps reads {SCHEMA_VERSION})")
        return value

    @model_validator(mode="after")
    def _check_across_tables(self) -> Scene:
        _check_magnitudes(self, "")
        domain, spacing = self.domain, self.mps.particle_spacing
        width, height = domain.x_max - domain.x_min, domain.z_max - domain.z_min
        if 2 * spacing > min(width, height):
            raise SceneValueError(
                "mps.particle_spacing",
                f"must allow 2 spacings across the domain {domain.describe()} (got {spacing:g})",
            )
        self._check_lattice_size()
        for key, regions in (("fluid", self.fluid), ("mound", self.mound)):
            for index, region in enumerate(regions):
                if not all(domain.contains(x, z) for x, z in region.corners()):
                    raise SceneValueError(f"{key}[{index}]", f"region lies outside the domain {domain.describe()}")
        self._check_drains()
        placed = self._check_blocks()
        blocks = {shape.name for _, shape in placed}
        self._check_waves(placed)
        if self.coupling.highlight_block and self.coupling.highlight_block not in blocks:
            raise SceneValueError("coupling.highlight_block", f"no block named '{self.coupling.highlight_block}'")
        if placed:
            self._check_support_count()
        seen: set[str] = set()
        for index, probe in enumerate(self.probe):
            if probe.name in seen:
                raise SceneValueError(f"probe[{index}].name", f"duplicate probe name '{probe.name}'")
            seen.add(probe.name)
            gauge = is_wave_gauge(self, probe)
            if gauge:
                self._check_gauge_position(index, probe)
            else:
                self._check_probe_position(index, probe)
            if probe.needs_water and not gauge and not has_fluid(self):
                raise SceneValueError(f"probe[{index}].kind", f"'{probe.kind}' reads the MPS water; the scene has none "
                                      "([[fluid]] or a filled [[mound]])")
            if probe.needs_blocks and not blocks:
                raise SceneValueError(f"probe[{index}].kind", f"'{probe.kind}' needs blocks; the scene has none")
            for name in getattr(probe, "blocks", None) or ([probe.block] if hasattr(probe, "block") else []):
                if name not in blocks:
                    key = "blocks" if hasattr(probe, "blocks") else "block"
                    raise SceneValueError(f"probe[{index}].{key}", f"no block named '{name}'")
        check_placement(self, placed)
        return self

    def _check_lattice_size(self) -> None:
        """The lattice the domain box holds at l0 (the MPS particles) and at d0 (the blocks' contact grid) stays
        within ``limits.MAX_LATTICE_SITES``: refused before anything is allocated."""
        domain = self.domain
        width, height = domain.x_max - domain.x_min, domain.z_max - domain.z_min
        grids = [("mps.particle_spacing", self.mps.particle_spacing, "particle")] if has_fluid(self) else []
        if self.block or self.block_row:
            key = "dem.particle_spacing" if self.dem.particle_spacing else "mps.particle_spacing"
            grids.append((key, block_spacing(self), "block contact"))
        for key, spacing, what in grids:
            sites = (width / spacing) * (height / spacing)
            if not sites <= limits.MAX_LATTICE_SITES:
                raise SceneValueError(key, f"the domain {domain.describe()} holds {_count(sites)} {what} lattice sites "
                                      f"at a spacing of {spacing:g} m, more than the {limits.MAX_LATTICE_SITES:.3g} "
                                      "one run may build: raise the spacing or shrink the domain")

    def _check_drains(self) -> None:
        """Each drain touches the domain, needs MPS water, and overlaps no fluid region at the start."""
        domain = self.domain
        for index, drain in enumerate(self.drain):
            if not has_fluid(self):
                raise SceneValueError(f"drain[{index}]", "a drain removes MPS water; the scene has none")
            if drain.x_max <= domain.x_min or drain.x_min >= domain.x_max or drain.z_max <= domain.z_min \
                    or drain.z_min >= domain.z_max:
                raise SceneValueError(f"drain[{index}]", f"lies outside the domain {domain.describe()}")
            for f, region in enumerate(self.fluid):
                xs, zs = zip(*region.corners())
                if min(xs) < drain.x_max and max(xs) > drain.x_min and min(zs) < drain.z_max and max(zs) > drain.z_min:
                    raise SceneValueError(f"drain[{index}]", f"overlaps the water of fluid[{f}] at the start: a drain "
                                          "takes the water that overtops, not the water at rest")

    def _check_blocks(self) -> list[tuple[str, BlockShape]]:
        """Blocks buildable on the d0 lattice, uniquely named, inside the domain; returns every block with the key
        of its table."""
        spacing = block_spacing(self)
        sources = [(f"block[{i}]", block) for i, block in enumerate(self.block)]
        sources += [(f"block_row[{i}]", row) for i, row in enumerate(self.block_row)]
        seen: set[str] = set()
        placed = []
        blocks = particles = 0.0
        for key, entry in sources:
            if entry.solid and not entry.fixed:
                raise SceneValueError(f"{key}.solid", "a solid block must be fixed (set fixed = true): the water's "
                                      "walls do not move")
            count, per_block = entry_size(entry, spacing)
            blocks, particles = blocks + count, particles + count * per_block
            if not blocks <= limits.MAX_BLOCKS:
                raise SceneValueError(key, f"the blocks come to {_count(blocks)}, more than the "
                                      f"{limits.MAX_BLOCKS:.3g} one run may build")
            if not particles <= limits.MAX_BLOCK_PARTICLES:
                raise SceneValueError(key, f"the blocks come to {_count(particles)} particles at d0 = {spacing:g} m, "
                                      f"more than the {limits.MAX_BLOCK_PARTICLES:.3g} one run may build: raise "
                                      "dem.particle_spacing or make the blocks fewer or smaller")
            try:
                shapes = entry_shapes(entry, spacing)
            except ValueError as exc:
                raise SceneValueError(key, str(exc)) from None
            if not shapes:
                raise SceneValueError(key, "no block fits between start and end")
            for shape in shapes:
                if shape.name in seen:
                    raise SceneValueError(f"{key}.name", f"duplicate block name '{shape.name}'")
                seen.add(shape.name)
                if not all(self.domain.contains(x, z) for x, z in shape.world_outline()):
                    raise SceneValueError(key, f"block '{shape.name}' lies outside the domain {self.domain.describe()}")
                placed.append((key, shape))
        return placed

    def _check_support_count(self) -> None:
        """The support discs stay within ``limits.MAX_SUPPORT_DISCS`` (counted before they are placed)."""
        spacing, total = block_spacing(self), 0.0
        sources = [(f"support[{i}].spacing", s.points, s.spacing or spacing) for i, s in enumerate(self.support)]
        sources += [(f"mound[{i}].supports", m.points + m.points[:1], spacing) for i, m in enumerate(self.mound)
                    if m.supports]
        for key, points, pitch in sources:
            total += support_disc_count(points, pitch)
            if not total <= limits.MAX_SUPPORT_DISCS:
                raise SceneValueError(key, f"the support discs come to {_count(total)} at a spacing of {pitch:g} m, "
                                      f"more than the {limits.MAX_SUPPORT_DISCS:.3g} one run may build")

    def _check_waves(self, blocks: list[tuple[str, BlockShape]]) -> None:
        """Wave makers need the wave model and lie on its grid, outside the sponges; the wave model runs alone
        (``blocks``: every block with the key of its table)."""
        waves = self.boussinesq
        if waves is None:
            if self.wave_maker:
                raise SceneValueError("wave_maker[0]", "wave makers need a [boussinesq] table")
            if self.interface is not None:
                raise SceneValueError("interface", "an interface needs a [boussinesq] wave model")
            return
        if self.physics.gravity <= 0.0:
            raise SceneValueError("physics.gravity", f"must be > 0 with a [boussinesq] wave model (got "
                                  f"{self.physics.gravity:g}): the waves' speed is sqrt(g h)")
        if (has_fluid(self) or blocks) and self.interface is None:
            raise SceneValueError("boussinesq", "a wave model with MPS water or blocks needs an [interface] joining "
                                  "them (or remove [boussinesq])")
        if self.interface is not None:
            self._check_interface(blocks)
        for index, maker in enumerate(self.wave_maker):
            if not waves.x_min + waves.sponge_left < maker.x < waves.x_max - waves.sponge_right:
                raise SceneValueError(f"wave_maker[{index}].x", f"{maker.x:g} must lie on the wave grid "
                                      f"[{waves.x_min:g}, {waves.x_max:g}] outside the sponges")

    def _check_interface(self, blocks: list[tuple[str, BlockShape]]) -> None:
        """The MPS water lies landward of x_I = boussinesq.x_max, the piston can travel its stroke inside the domain,
        the interface end of the wave grid has no sponge, the walls' pressure is solved (the piston is a moving wall),
        and the blocks lie landward of the piston's reach (seaward
        of it there is no MPS water to move them, and the piston would run into them)."""
        waves, interface, domain = self.boussinesq, self.interface, self.domain
        x_i = waves.x_max
        if not has_fluid(self):
            raise SceneValueError("interface", "the interface needs MPS water ([[fluid]]) landward of it")
        if waves.sponge_right > 0.0:
            raise SceneValueError("boussinesq.sponge_right", "must be 0 with an [interface]: the right end of the "
                                  "wave grid is open to the MPS domain")
        if self.mps.wall_pressure == "mirrored":
            raise SceneValueError("mps.wall_pressure", "'mirrored' needs fixed walls, and the interface's piston "
                                  "moves (the Neumann condition has no wall acceleration): use 'solved'")
        for index, region in enumerate(self.fluid):
            if min(x for x, _ in region.corners()) < x_i - 1e-9:
                raise SceneValueError(f"fluid[{index}]", f"the MPS water must lie landward of the interface x_I = "
                                      f"boussinesq.x_max = {x_i:g} m")
        reach = x_i - piston_thickness(self) - interface.max_stroke
        if domain.x_min > reach + 1e-9:
            raise SceneValueError("interface.max_stroke", f"the piston may travel to x = {reach:g} m, outside the "
                                  f"domain (x_min = {domain.x_min:g}): lower it or set domain.x_min <= {reach:g}")
        if not domain.x_min < x_i < domain.x_max:
            raise SceneValueError("boussinesq.x_max", f"the interface x_I = {x_i:g} m must lie inside the domain "
                                  f"{domain.describe()}")
        landward = x_i + interface.max_stroke
        for key, shape in blocks:
            seaward = float(shape.world_outline()[:, 0].min())
            if seaward < landward - 1e-9:
                raise SceneValueError(key, f"block '{shape.name}' reaches x = {seaward:.4g} m, seaward of the "
                                      f"piston's reach x_I + interface.max_stroke = {landward:g} m (no MPS water "
                                      "moves it there, and the piston would run into it): move it landward")

    def _check_gauge_position(self, index: int, probe) -> None:
        waves = self.boussinesq
        if not waves.x_min <= probe.x <= waves.x_max:
            raise SceneValueError(f"probe[{index}].x", f"{probe.x:g} lies outside the wave grid "
                                  f"[{waves.x_min:g}, {waves.x_max:g}]")

    def _check_probe_position(self, index: int, probe) -> None:
        domain = self.domain
        for key, low, high in (
            ("x", domain.x_min, domain.x_max),
            ("z", domain.z_min, domain.z_max),
            ("z_floor", domain.z_min, domain.z_max),
        ):
            value = getattr(probe, key, None)
            if value is not None and not domain.within(value, low, high):
                raise SceneValueError(f"probe[{index}].{key}", f"{value:g} lies outside the domain {domain.describe()}")


# Tables whose numbers _check_magnitudes leaves alone: [output] holds drawing scales and intervals, not the model.
_UNBOUNDED_TABLES = ("output",)


def _check_magnitudes(node: object, key: str) -> None:
    """Every real number of the scene (not the integers: counts, seeds) is 0 or of a magnitude between
    ``limits.MIN_MAGNITUDE`` and ``limits.MAX_MAGNITUDE``; a SceneValueError on the first that is not."""
    if isinstance(node, float):
        if abs(node) > limits.MAX_MAGNITUDE:
            raise SceneValueError(key, f"{node:g} is beyond +-{limits.MAX_MAGNITUDE:g}: no SI value of a scene "
                                  "is that large (coordinates, sizes, times, densities)")
        if 0.0 < abs(node) < limits.MIN_MAGNITUDE:
            raise SceneValueError(key, f"{node:g} is closer to 0 than {limits.MIN_MAGNITUDE:g} (and not 0): no SI "
                                  "value of a scene is that small")
    elif isinstance(node, list):
        for index, item in enumerate(node):
            _check_magnitudes(item, f"{key}[{index}]")
    elif isinstance(node, SceneModel):
        for name in type(node).model_fields:
            if not (key == "" and name in _UNBOUNDED_TABLES):
                _check_magnitudes(getattr(node, name), f"{key}.{name}" if key else name)


def _count(amount: float) -> str:
    """A large count for a message: ``4.26e+09``, or ``more than 1e308`` where it overflowed."""
    return f"{amount:.3g}" if math.isfinite(amount) else "more than 1e308"


def _type_name(annotation: object) -> str:
    if get_origin(annotation) is Literal:
        return " \\| ".join(f'"{value}"' if isinstance(value, str) else str(value) for value in get_args(annotation))
    if get_origin(annotation) is list:
        return "array"
    arguments = [arg for arg in get_args(annotation) if arg is not type(None)]
    if arguments:
        return f"{_type_name(arguments[0])} or unset"
    return {float: "float", int: "int", bool: "bool", str: "string"}.get(annotation, "table")


def _default_text(key: str, field) -> str:
    if key == "kind" or (field.default is PydanticUndefined and field.default_factory is None):
        return "required"
    value = field.default_factory() if field.default_factory is not None else field.default
    return "unset" if value is None else f"`{inline_toml(value)}`"


def _constraint_text(field) -> str:
    bounds = {}
    for item in field.metadata:
        for attribute in ("gt", "ge", "lt", "le", "min_length", "max_length", "pattern"):
            if getattr(item, attribute, None) is not None:
                bounds[attribute] = getattr(item, attribute)
    if "pattern" in bounds:
        return "only A-Z a-z 0-9 _ -"
    if bounds.get("min_length") is not None and bounds.get("min_length") == bounds.get("max_length"):
        return f"length {bounds['min_length']}"
    symbols = {"gt": ">", "ge": ">=", "lt": "<", "le": "<=", "min_length": "length >=", "max_length": "length <="}
    return ", ".join(f"{symbols[name]} {value:g}" for name, value in bounds.items())


def _rows(table: str, model: type[SceneModel]) -> list[str]:
    rows = []
    for key, field in model.model_fields.items():
        scene_list = model is Scene and (key in LIST_VARIANTS or key in PLAIN_LISTS)  # listed as tables of their own
        if table_model(field.annotation) is not None or scene_list:
            continue
        cells = [table, f"`{key}`", _type_name(field.annotation), _default_text(key, field), _constraint_text(field)]
        cells.append((field.description or "").replace("|", "\\|"))
        rows.append("| " + " | ".join(cells) + " |")
    return rows


def schema_reference_markdown() -> str:
    """The scene-file reference (docs/scene_reference.md) built from the field descriptions of :class:`Scene`."""
    lines = [
        "# Scene file reference",
        "",
        "Generated by `tidemmps.scene.schema.schema_reference_markdown()`; do not edit by hand.",
        "Every scene file starts with `schema_version = 1`. Values are SI. Unknown keys are errors.",
        'Arrays of tables (`[[fluid]]`, `[[wall]]`, `[[probe]]`, `[[block]]`) choose their variant with `kind = "..."`.',
        "Override any key on the command line with `--set table.key=value` (arrays: `probe[0].x=0.1`).",
        "Across tables: fluid regions, blocks and probe positions must lie inside `[domain]` (walls may extend",
        "outside), probe and block names must be unique, block sides must be whole multiples of d0, and two",
        "particle spacings must fit across the domain. `[[block_row]]` names its blocks `<name>_<layer>_<index>`.",
        "Placement (`tidemmps/scene/overlaps.py`): no block particle closer than d0/2 to a wall surface or inside a",
        "wall, closer than d0 to another block's particle or a support disc (exact touching passes), or more than",
        "d0/2 inside a mound (the blocks do not see its stones); no point probe inside a wall or a solid block;",
        "every fluid region keeps water; a wall polyline whose solid side (right of travel) covers the water and",
        "whose other side holds little of it is refused as drawn the wrong way round. With an `[interface]`, no",
        "block seaward of x_I + `max_stroke` (the piston's reach), and the MPS water beside the interface must stand",
        "at the wave model's still-water level over its depth there (checked when the particles are built, before",
        "any file is written).",
        "",
        "| table | key | type | default | constraint | description |",
        "|---|---|---|---|---|---|",
    ]
    lines += _rows("(top level)", Scene)
    for key, field in Scene.model_fields.items():
        if table_model(field.annotation) is not None:
            lines += _rows(f"[{key}]", table_model(field.annotation))
    for key, variants in LIST_VARIANTS.items():
        for kind, model in variants.items():
            lines += _rows(f'[[{key}]] kind="{kind}"', model)
    for key, model in PLAIN_LISTS.items():
        lines += _rows(f"[[{key}]]", model)
    lines.append("")
    return "\n".join(lines)
