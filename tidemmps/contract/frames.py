"""What a run hands out while it goes on: one output frame (:class:`Snapshot`) and its parts, one step's statistics
(:class:`StepStats`), events.

A :class:`Snapshot` is assembled from the frames of the simulation's stages (each contributes its part) and the
probes' readings. Particle arrays are ordered by particle id and use SI units; ``N`` is the particle count,
``B`` the block count.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class ParticleFrame:
    """The MPS particles at one frame, in particle-id order: ``position`` [N, 2] m (x, z), ``velocity`` [N, 2] m/s
    (u, w), ``pressure`` [N] Pa, ``kind`` [N] (:mod:`tidemmps.contract.kinds`); ``mound_mask`` [N] bool (water
    inside a permeable mound) with mounds, else ``None``."""

    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray
    mound_mask: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class StepParticles:
    """The MPS particles after a step, in storage order (not id order; removed ones have their own kind): what an
    observer of every step reads near a point. ``position`` [N, 2] m, ``pressure`` [N] Pa, ``kind`` [N]."""

    position: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray


@dataclass(frozen=True, eq=False)
class BlockState:
    """Every block's state at one frame, in ``RunInfo.blocks`` order (per unit width, SI).

    ``position`` [B, 2] m, ``angle`` [B] rad, ``velocity`` [B, 2] m/s, ``angular_velocity`` [B] rad/s,
    ``contact_force`` [B, 2] N/m and ``contact_torque`` [B] N m/m (sum over the block's contacts, last sub-step),
    ``external_force``/``external_torque`` (the held fluid load: α_b × pressure, plus the drag reaction when on),
    ``contact_points``/``contact_forces`` [c, 2] (m, N/m: every active contact, force on the block particle),
    ``particle_position`` [P, 2] m (block by block).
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


@dataclass(frozen=True, eq=False)
class BlockLoads:
    """The water's load on every block at one frame (blocks in water), in ``RunInfo.blocks`` order.

    ``pressure_force`` [B, 2] N/m and ``pressure_torque`` [B] N m/m: the band pressure force of the coupling mode,
    before α_b; ``drag_force``/``drag_torque``: the reaction of the overlap drag; ``buoyancy_reference`` [B] N/m:
    ρ g × the outline area below the local water level; ``band_mask`` [N] bool: the band particles of the
    highlighted block, or ``None``.
    """

    pressure_force: np.ndarray
    pressure_torque: np.ndarray
    drag_force: np.ndarray
    drag_torque: np.ndarray
    buoyancy_reference: np.ndarray
    band_mask: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class WaveFrame:
    """η [cells] m at the cells and P [cells + 1] m²/s at the faces, at ``time`` [s] (P is half a step ahead)."""

    time: float
    eta: np.ndarray
    discharge: np.ndarray


@dataclass(frozen=True)
class BlockPose:
    """The blocks' centroids ``position`` [B, 2] m and ``angle`` [B] rad after a step (for per-step observers)."""

    position: np.ndarray
    angle: np.ndarray


@dataclass(frozen=True)
class Event:
    """Something that happened once, at ``time`` [s]: e.g. a block starting to move (``probe`` = its probe name)."""

    time: float
    probe: str
    block: str
    displacement: float  # [m]
    rotation: float      # [rad]
    what: str = "moved"  # what happened to the block: "moved", "left its place"

    @property
    def message(self) -> str:
        return (f"block {self.block} {self.what}: displacement {self.displacement:.4g} m, "
                f"rotation {self.rotation * 180.0 / np.pi:.3g} deg at t = {self.time:.4g} s")


@dataclass(frozen=True, eq=False)
class Snapshot:
    """One output frame at ``time`` [s] after solver step ``step``: the parts the stages contribute (``None`` where
    the run has no such physics), the probes' readings (probe name -> shape (len(components),) float64, in the
    probe's units) and the events since the previous frame."""

    step: int
    time: float
    particles: ParticleFrame | None = None
    blocks: BlockState | None = None
    loads: BlockLoads | None = None
    waves: WaveFrame | None = None
    probes: dict[str, np.ndarray] = field(default_factory=dict)
    events: tuple[Event, ...] = ()


@dataclass(frozen=True)
class StepStats:
    """One solver step: ``step`` (count so far), ``time`` after it and ``dt`` [s], and ``values``, the statistics the
    stages report (name -> number, units in ``RunInfo.statistics``): e.g. ``ppe_iterations``, ``max_speed``."""

    step: int
    time: float
    dt: float
    values: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, name: str) -> float:
        if name in ("step", "time", "dt"):
            return getattr(self, name)
        return self.values[name]
