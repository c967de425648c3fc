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

PROBE_KINDS = ("pressure", "velocity", "water_level", "front", "column_height")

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

    def __post_init__(self) -> None:
        if not _PROBE_NAME.fullmatch(self.name):
            raise ValueError(f"probe name {self.name!r}: use letters, digits, '_', '.', '-' only")
        if self.kind not in PROBE_KINDS:
            raise ValueError(f"probe {self.name!r}: kind {self.kind!r} is not one of {', '.join(PROBE_KINDS)}")
        if not self.units:
            raise ValueError(f"probe {self.name!r}: units must not be empty (use '1' for dimensionless)")
        if not self.components or len(set(self.components)) != len(self.components):
            raise ValueError(f"probe {self.name!r}: components must be non-empty and distinct")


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


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One output frame, from one device-to-host copy, ordered by particle id.

    ``position`` [N, 2] [m] (x, z); ``velocity`` [N, 2] [m/s] (u, w); ``pressure`` [N] [Pa];
    ``probes``: probe name -> shape (len(components),) float64, in the probe's units.
    """

    step: int
    time: float
    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    probes: dict[str, np.ndarray]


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
