"""Probes: measurements taken from one host copy of the particles and blocks at every output frame.

Each probe turns a :class:`ProbeReading` (particle ``position [count, 2]``, ``velocity [count, 2]``,
``pressure [count]``, ``kind [count]``, and the blocks' state) into a small vector. Particle extents count: a
level or a front is the particle centre plus half a spacing, so the initial fluid block measures exactly its box.
An event probe (``block_motion``) also watches every step (``observe_step``) and keeps the events it saw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidemmps.geometry.lattice import DUMMY, FLUID
from tidemmps.recorders.base import BlockState, Event, WaveFrame


@dataclass(frozen=True)
class ProbeReading:
    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray
    blocks: BlockState | None = None
    waves: WaveFrame | None = None


class Probe:
    kind = ""
    units = ""
    components: tuple[str, ...] = ("value",)
    component_units: tuple[str, ...] = ()

    def __init__(self, name: str):
        self.name = name

    def measure(self, r: ProbeReading) -> np.ndarray:
        raise NotImplementedError

    def observe_step(self, time: float, block_position: np.ndarray, block_angle: np.ndarray) -> None:
        """Called after every step with the blocks' pose; only event probes use it."""

    def take_events(self) -> list[Event]:
        """Events seen since the last call."""
        return []


class PressureProbe(Probe):
    """Mean pressure [Pa] of fluid and wall particles within ``radius`` of (x, z); NaN when none is there."""

    kind, units = "pressure", "Pa"

    def __init__(self, name, x, z, radius):
        super().__init__(name)
        self.point, self.radius = np.array([x, z]), radius

    def measure(self, r):
        near = (r.kind != DUMMY) & (np.linalg.norm(r.position - self.point, axis=1) < self.radius)
        return np.array([r.pressure[near].mean() if near.any() else np.nan])


class VelocityProbe(Probe):
    """Mean velocity (u, w) [m/s] of fluid particles within ``radius`` of (x, z); NaN when none is there."""

    kind, units, components = "velocity", "m/s", ("u", "w")

    def __init__(self, name, x, z, radius):
        super().__init__(name)
        self.point, self.radius = np.array([x, z]), radius

    def measure(self, r):
        near = (r.kind == FLUID) & (np.linalg.norm(r.position - self.point, axis=1) < self.radius)
        return r.velocity[near].mean(axis=0) if near.any() else np.full(2, np.nan)


class WaterLevelProbe(Probe):
    """Free-surface elevation z [m]: top of the highest fluid particle within ``width`` of x; NaN when dry."""

    kind, units = "water_level", "m"

    def __init__(self, name, x, width, spacing):
        super().__init__(name)
        self.x, self.width, self.half = x, width, 0.5 * spacing

    def measure(self, r):
        near = (r.kind == FLUID) & (np.abs(r.position[:, 0] - self.x) < self.width)
        return np.array([r.position[near, 1].max() + self.half if near.any() else np.nan])


class WaveGaugeProbe(Probe):
    """Surface elevation z = still_water_level + η [m] on the Boussinesq grid at x, linear between cell centres."""

    kind, units = "water_level", "m"

    def __init__(self, name, x, cell_x, still_water_level):
        super().__init__(name)
        self.x, self.cell_x, self.level = x, cell_x, still_water_level

    def measure(self, r):
        return np.array([self.level + np.interp(self.x, self.cell_x, r.waves.eta)])


class ColumnHeightProbe(WaterLevelProbe):
    """Fluid height [m] above the floor at x (a water level measured from ``z_floor``)."""

    kind = "column_height"

    def __init__(self, name, x, width, spacing, z_floor):
        super().__init__(name, x, width, spacing)
        self.z_floor = z_floor

    def measure(self, r):
        return super().measure(r) - self.z_floor


class FrontProbe(Probe):
    """x [m] of the leading edge of the fluid in a band of height ``band`` above ``z_floor``."""

    kind, units = "front", "m"

    def __init__(self, name, direction, z_floor, band, spacing):
        super().__init__(name)
        self.direction, self.z_floor, self.band, self.half = direction, z_floor, band, 0.5 * spacing

    def measure(self, r):
        near = (r.kind == FLUID) & (r.position[:, 1] < self.z_floor + self.band)
        if not near.any():
            return np.array([np.nan])
        x = r.position[near, 0]
        return np.array([x.max() + self.half if self.direction > 0 else x.min() - self.half])


class BlockPoseProbe(Probe):
    """Centroid (x, z) [m] and angle [rad] of one block."""

    kind, units, components, component_units = "block_pose", "m", ("x", "z", "angle"), ("m", "m", "rad")

    def __init__(self, name, block_index):
        super().__init__(name)
        self.index = block_index

    def measure(self, r):
        b = r.blocks
        return np.array([b.position[self.index, 0], b.position[self.index, 1], b.angle[self.index]])


class BlockMotionProbe(Probe):
    """Event log: a block's centroid first moves more than ``displacement`` [m] from its initial position, or it
    first turns more than ``rotation`` [rad]. The value per frame is the number of watched blocks that have moved."""

    kind, units = "block_motion", "1"

    def __init__(self, name, block_names, watched, initial_position, initial_angle, displacement, rotation):
        super().__init__(name)
        self.block_names, self.watched = list(block_names), np.asarray(watched, dtype=int)
        self.initial_position = np.asarray(initial_position, float)[self.watched]
        self.initial_angle = np.asarray(initial_angle, float)[self.watched]
        self.displacement, self.rotation = displacement, rotation
        self.moved = np.zeros(len(self.watched), dtype=bool)
        self._pending: list[Event] = []

    def observe_step(self, time, block_position, block_angle):
        shift = np.linalg.norm(block_position[self.watched] - self.initial_position, axis=1)
        turn = np.abs(block_angle[self.watched] - self.initial_angle)
        new = ~self.moved & ((shift > self.displacement) | (turn > self.rotation))
        for k in np.flatnonzero(new):
            name = self.block_names[self.watched[k]]
            self._pending.append(Event(float(time), self.name, name, float(shift[k]), float(turn[k])))
        self.moved |= new

    def take_events(self):
        events, self._pending = self._pending, []
        return events

    def measure(self, r):
        return np.array([float(self.moved.sum())])


def build_probes(scene, blocks=(), waves=None) -> list[Probe]:
    """Probe objects for the scene's ``[[probe]]`` entries, with the documented automatic sizes filled in.

    ``blocks``: the scene's block shapes (``geometry.blocks.BlockShape``), in solver order; ``waves``: the
    Boussinesq solver, whose grid the ``water_level`` gauges read.
    """
    l0 = scene.mps.particle_spacing
    z_min = scene.domain.z_min
    names = [b.name for b in blocks]
    probes: list[Probe] = []
    for p in scene.probe:
        if p.kind == "pressure":
            probes.append(PressureProbe(p.name, p.x, p.z, p.radius or 2.0 * l0))
        elif p.kind == "velocity":
            probes.append(VelocityProbe(p.name, p.x, p.z, p.radius or 2.0 * l0))
        elif p.kind == "water_level" and waves is not None:
            probes.append(WaveGaugeProbe(p.name, p.x, waves.grid.x, waves.settings.still_water_level))
        elif p.kind == "water_level":
            probes.append(WaterLevelProbe(p.name, p.x, p.width or 1.5 * l0, l0))
        elif p.kind == "column_height":
            floor = z_min if p.z_floor is None else p.z_floor
            probes.append(ColumnHeightProbe(p.name, p.x, p.width or 1.5 * l0, l0, floor))
        elif p.kind == "front":
            floor = z_min if p.z_floor is None else p.z_floor
            probes.append(FrontProbe(p.name, p.direction, floor, p.band or 2.0 * l0, l0))
        elif p.kind == "block_pose":
            probes.append(BlockPoseProbe(p.name, names.index(p.block)))
        elif p.kind == "block_motion":
            watched = [names.index(n) for n in p.blocks] if p.blocks else range(len(names))
            probes.append(BlockMotionProbe(p.name, names, list(watched), [b.center for b in blocks],
                                           [b.angle for b in blocks], p.displacement or 0.5 * blocks[0].spacing,
                                           np.radians(p.rotation_deg)))
        else:
            raise ValueError(f"unknown probe kind {p.kind!r}")
    return probes
