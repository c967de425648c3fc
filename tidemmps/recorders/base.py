"""What the simulation hands to recorders, and the interface every recorder implements.

A run talks to its recorders in four calls: ``open(RunInfo)`` once before the first step, ``record_step(StepStats)``
after every solver step, ``record_frame(Snapshot)`` at every output time, and ``close(status)`` once at the end,
whether the run completed or failed. Recorders read these plain containers only; they never see a solver.

Particle arrays are ordered by particle id and use SI units; shapes use ``particle_count`` = N.
"""

from __future__ import annotations

import abc
import logging
import re
from dataclasses import dataclass

import numpy as np

__all__ = [
    "FLUID",
    "WALL",
    "DUMMY",
    "PARTICLE_KIND_LEGEND",
    "PROBE_KINDS",
    "ProbeSpec",
    "BlockSpec",
    "BlockState",
    "Event",
    "WaveGridSpec",
    "WaveFrame",
    "RunInfo",
    "StepStats",
    "Snapshot",
    "Recorder",
    "RecorderSet",
]

_log = logging.getLogger(__name__)

# Particle kind codes, as stored in RunInfo.particle_kind and /particles/kind.
FLUID, WALL, DUMMY = 0, 1, 2
PARTICLE_KIND_LEGEND = "0=fluid,1=wall,2=dummy"

PROBE_KINDS = ("pressure", "velocity", "water_level", "front", "column_height", "block_pose", "block_motion")

# Probe names become HDF5 group names and rerun entity path parts, so they stay within a safe alphabet.
_PROBE_NAME = re.compile(r"[A-Za-z0-9_.-]+")


@dataclass(frozen=True)
class ProbeSpec:
    """One declared probe.

    ``name``: unique, letters, digits, ``_ . -``. ``kind``: one of :data:`PROBE_KINDS`. ``units``: unit of every
    component ("Pa", "m/s", "m"). ``components``: ``("value",)`` for a scalar probe, ``("u", "w")`` for velocity.
    """

    name: str
    kind: str
    units: str
    components: tuple[str, ...]
    component_units: tuple[str, ...] = ()  # per component, when they differ (block_pose: m, m, rad)

    def unit_of(self, index: int) -> str:
        """Units of component ``index``."""
        return self.component_units[index] if self.component_units else self.units

    def __post_init__(self) -> None:
        if not _PROBE_NAME.fullmatch(self.name):
            raise ValueError(f"probe name {self.name!r}: use letters, digits, '_', '.', '-' only")
        if self.kind not in PROBE_KINDS:
            raise ValueError(f"probe {self.name!r}: kind {self.kind!r} is not one of {', '.join(PROBE_KINDS)}")
        if not self.units:
            raise ValueError(f"probe {self.name!r}: units must not be empty (use '1' for dimensionless)")
        if not self.components or len(set(self.components)) != len(self.components):
            raise ValueError(f"probe {self.name!r}: components must be non-empty and distinct")
        if self.component_units and len(self.component_units) != len(self.components):
            raise ValueError(f"probe {self.name!r}: component_units must match components")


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


@dataclass(frozen=True, eq=False)
class BlockState:
    """Every block's state at one frame, in ``RunInfo.blocks`` order (per unit width, SI).

    ``position`` [B, 2] m, ``angle`` [B] rad, ``velocity`` [B, 2] m/s, ``angular_velocity`` [B] rad/s,
    ``contact_force`` [B, 2] N/m and ``contact_torque`` [B] N m/m (sum over the block's contacts, last sub-step),
    ``external_force``/``external_torque`` (the held fluid load: α_b × pressure, plus the drag reaction when on),
    ``contact_points``/``contact_forces`` [c, 2] (m, N/m: every active contact, force on the block particle),
    ``particle_position`` [P, 2] m (block by block) or ``None``; with water also the fluid-load parts below.
    """

    position: np.ndarray
    angle: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    contact_force: np.ndarray
    contact_torque: np.ndarray
    external_force: np.ndarray
    external_torque: np.ndarray
    contact_points: np.ndarray
    contact_forces: np.ndarray
    particle_position: np.ndarray | None = None
    pressure_force: np.ndarray | None = None      # [B, 2] N/m band pressure force (before α_b), with water
    pressure_torque: np.ndarray | None = None     # [B] N m/m
    drag_force: np.ndarray | None = None          # [B, 2] N/m reaction of the overlap drag
    drag_torque: np.ndarray | None = None         # [B] N m/m
    buoyancy_reference: np.ndarray | None = None  # [B] N/m ρ g × outline area below the local water level


@dataclass(frozen=True)
class Event:
    """Something that happened once, at ``time`` [s]: e.g. a block starting to move (``probe`` = its probe name)."""

    time: float
    probe: str
    block: str
    displacement: float  # [m]
    rotation: float      # [rad]

    @property
    def message(self) -> str:
        return (f"block {self.block} moved: displacement {self.displacement:.4g} m, "
                f"rotation {self.rotation * 180.0 / np.pi:.3g} deg at t = {self.time:.4g} s")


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
class WaveFrame:
    """η [N] m at the cells and P [N+1] m²/s at the faces, at ``time`` [s] (P is half a step ahead)."""

    time: float
    eta: np.ndarray
    discharge: np.ndarray


@dataclass(frozen=True, eq=False)
class RunInfo:
    """Static facts about a run, known before the first step.

    ``particle_kind``: [N] int8, :data:`FLUID` / :data:`WALL` / :data:`DUMMY`.
    ``initial_position``: [N, 2] float64 [m], columns (x, z), z up.
    ``particle_spacing`` [m]; ``domain`` = (x_min, x_max, z_min, z_max) [m];
    ``pressure_color_max`` [Pa]: top of the fixed pressure colour scale (bottom is 0 Pa).
    ``store_particles``: whether per-frame particle arrays are written to HDF5.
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
    waves: WaveGridSpec | None = None      # the Boussinesq grid, with an offshore wave model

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

    @property
    def has_fluid(self) -> bool:
        return bool(np.any(np.asarray(self.particle_kind) == FLUID))

    def probe(self, name: str) -> ProbeSpec:
        for spec in self.probes:
            if spec.name == name:
                return spec
        raise KeyError(f"no probe named {name!r}; declared: {[p.name for p in self.probes]}")


@dataclass(frozen=True)
class StepStats:
    """Solver statistics after one step: ``time`` and ``dt`` [s], ``max_speed`` [m/s], the rest dimensionless."""

    step: int
    time: float
    dt: float
    ppe_iterations: int
    ppe_residual: float
    max_speed: float
    particle_count: int
    block_max_speed: float = 0.0  # [m/s] fastest block particle
    contact_count: int = 0        # active block contacts
    max_overlap: float = 0.0      # deepest contact overlap in the step, fraction of the contact reach [-]
    wave_max_elevation: float = 0.0  # [m] largest |η| on the Boussinesq grid


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One output frame, from one device-to-host copy, ordered by particle id.

    ``position`` [N, 2] [m] (x, z); ``velocity`` [N, 2] [m/s] (u, w); ``pressure`` [N] [Pa];
    ``probes``: probe name -> shape (len(components),) float64, in the probe's units.
    ``blocks``: the blocks' state (``None`` without blocks); ``events``: events since the previous frame.
    """

    step: int
    time: float
    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    probes: dict[str, np.ndarray]
    blocks: BlockState | None = None
    events: tuple[Event, ...] = ()
    mound_mask: np.ndarray | None = None  # [N] bool: fluid particles inside a mound
    band_mask: np.ndarray | None = None   # [N] bool: band particles of the highlighted block
    waves: WaveFrame | None = None         # the Boussinesq state: η [cells] m, P [faces] m²/s


class Recorder(abc.ABC):
    """A sink for one run. ``close`` must be safe to call twice and after a failure, and leaves files readable."""

    @abc.abstractmethod
    def open(self, info: RunInfo) -> None:
        """Start the run's output; called once before the first step."""

    def record_step(self, stats: StepStats) -> None:  # noqa: B027 - optional hook, no-op by default
        """Called after every solver step."""

    @abc.abstractmethod
    def record_frame(self, snap: Snapshot) -> None:
        """Called at every output time."""

    @abc.abstractmethod
    def close(self, status: str) -> None:
        """End the run; ``status`` is "completed" or the failure message (e.g. "failed: NaN in pressure")."""


class RecorderSet(Recorder):
    """Fans every call out to several recorders, in order.

    ``close`` closes every recorder even if some raise, then re-raises the first error. Used as a context manager
    it closes with "completed" on normal exit and "failed: <exception>" when the block raises.
    """

    def __init__(self, recorders: list[Recorder] | tuple[Recorder, ...] = ()):
        self.recorders: list[Recorder] = list(recorders)
        self._closed = False

    def open(self, info: RunInfo) -> None:
        opened: list[Recorder] = []
        try:
            for recorder in self.recorders:
                recorder.open(info)
                opened.append(recorder)
        except BaseException as exc:
            RecorderSet(opened).close(f"failed: {exc}")
            raise

    def record_step(self, stats: StepStats) -> None:
        for recorder in self.recorders:
            recorder.record_step(stats)

    def record_frame(self, snap: Snapshot) -> None:
        for recorder in self.recorders:
            recorder.record_frame(snap)

    def close(self, status: str) -> None:
        if self._closed:
            return
        self._closed = True
        first: BaseException | None = None
        for recorder in self.recorders:
            try:
                recorder.close(status)
            except Exception as exc:  # keep closing the others; the files they hold matter more
                _log.error("closing %s failed: %s", type(recorder).__name__, exc)
                first = first or exc
        if first is not None:
            raise first

    def __enter__(self) -> RecorderSet:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            self.close("completed")
            return
        try:
            self.close(f"failed: {exc}")
        except Exception as close_error:  # the run's own error is the one to report
            _log.error("closing recorders after a failure also failed: %s", close_error)
