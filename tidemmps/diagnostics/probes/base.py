"""What every probe is: a scene table (``[[probe]] kind = "..."``), a measurement taken from each output frame,
and optionally an observer of every step that logs events.

A probe kind is one module of this package: a :class:`ProbeTable` subclass (its keys, defaults, units and
checks, which the scene schema picks up) and a :class:`Probe` subclass that builds itself from that table and a
:class:`ProbeContext` and measures a :class:`~tidemmps.contract.frames.Snapshot`. ``__init__.py`` registers it.
Particle extents count: a level or a front is the particle centre plus half a spacing, so the initial fluid block
measures exactly its box.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from pydantic import Field

from tidemmps.contract.frames import Event, Snapshot
from tidemmps.contract.run_info import PROBE_NAME_PATTERN, ProbeSpec
from tidemmps.contract.tables import SceneModel


class ProbeTable(SceneModel):
    """Keys every probe has: its kind and a name that becomes an HDF5 group and a rerun entity path.

    ``needs_blocks``: the probe reads blocks (the scene must have some; its ``block``/``blocks`` keys name them);
    ``needs_water``: it reads the MPS particles (the scene must have water).
    """

    needs_blocks: ClassVar[bool] = False
    needs_water: ClassVar[bool] = False
    kind: str
    name: str = Field(pattern=PROBE_NAME_PATTERN, description="Unique probe name: letters, digits, '_' and '-' only.")


@dataclass(frozen=True)
class ProbeContext:
    """What a probe may need from the rest of the scene when it is built (SI units).

    ``particle_spacing`` l0 [m]; ``floor`` the domain's z_min [m]; the blocks in solver order (names, initial
    centroids [B, 2] m and angles [B] rad, their lattice spacing d0 [m]); ``wave_x`` the Boussinesq cell centres
    [m] and ``still_water_level`` [m] when the scene has a wave model, ``interface_x`` x_I [m] when that model is
    joined to MPS water.
    """

    particle_spacing: float
    floor: float
    block_names: tuple[str, ...] = ()
    block_centers: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    block_angles: np.ndarray = field(default_factory=lambda: np.zeros(0))
    block_spacing: float = 0.0
    block_thickness: np.ndarray = field(default_factory=lambda: np.zeros(0))  # smaller side of each block [m]
    block_reach: np.ndarray = field(default_factory=lambda: np.zeros(0))      # centroid to farthest corner [m]
    block_density: np.ndarray = field(default_factory=lambda: np.zeros(0))    # [kg/m³]
    wave_x: np.ndarray | None = None
    still_water_level: float = 0.0
    interface_x: float | None = None
    gravity: float = 9.81          # [m/s²], the scene's physics.gravity
    water_density: float = 1000.0  # [kg/m³], the scene's physics.density


class Probe:
    """A measurement of every output frame (``measure``); event probes and probes that average over the steps
    between frames also ``observe_step``."""

    Table: ClassVar[type[ProbeTable]]
    kind: ClassVar[str] = ""
    units: ClassVar[str] = ""
    components: ClassVar[tuple[str, ...]] = ("value",)
    component_units: ClassVar[tuple[str, ...]] = ()
    events: ClassVar[bool] = False  # it logs events (``take_events``)
    observes_steps: ClassVar[bool] = False  # ``observe_step`` runs after every step (event probes, step means)

    def __init__(self, name: str):
        self.name = name

    @classmethod
    def from_table(cls, table: ProbeTable, context: ProbeContext) -> Probe:
        """The probe of one ``[[probe]]`` entry, with the documented automatic sizes filled in."""
        raise NotImplementedError

    def measure(self, snap: Snapshot) -> np.ndarray:
        """The probe's value at this frame, shape (len(components),), in its units."""
        raise NotImplementedError

    def observe_step(self, time: float, view: dict[str, object]) -> None:
        """Called after every step with the stages' step views (``Stage.step_view``) when ``observes_steps``."""

    def take_events(self) -> list[Event]:
        """Events seen since the last call."""
        return []

    def spec(self) -> ProbeSpec:
        return ProbeSpec(self.name, self.kind, self.units, self.components, self.component_units, self.events)


class PointTable(ProbeTable):
    """Keys of a probe that averages over the particles near a point."""

    needs_water: ClassVar[bool] = True
    x: float = Field(description="Point x [m].")
    z: float = Field(description="Point z [m].")
    radius: float = Field(0.0, ge=0, description="Averaging radius [m]; 0 = 2 l0.")


class PointProbe(Probe):
    """A probe over the particles within ``radius`` of (x, z); ``near`` selects them."""

    def __init__(self, name, x, z, radius):
        super().__init__(name)
        self.point, self.radius = np.array([x, z]), radius

    @classmethod
    def from_table(cls, t, context):
        return cls(t.name, t.x, t.z, t.radius or 2.0 * context.particle_spacing)

    def near(self, snap: Snapshot) -> np.ndarray:
        """[N] bool: the particles within the radius."""
        return self.near_positions(snap.particles.position)

    def near_positions(self, position: np.ndarray) -> np.ndarray:
        """[N] bool: which of the positions [N, 2] lie within the radius."""
        return np.linalg.norm(position - self.point, axis=1) < self.radius
