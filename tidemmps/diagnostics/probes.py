"""Probes: measurements taken from one host copy of the particles at every output frame.

Each probe turns ``(position [count, 2], velocity [count, 2], pressure [count], kind [count])`` into a small
vector. Particle extents count: a level or a front is the particle centre plus half a spacing, so the initial
fluid block measures exactly its box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tidemmps.geometry.lattice import DUMMY, FLUID


@dataclass(frozen=True)
class ProbeReading:
    position: np.ndarray
    velocity: np.ndarray
    pressure: np.ndarray
    kind: np.ndarray


class Probe:
    kind = ""
    units = ""
    components: tuple[str, ...] = ("value",)

    def __init__(self, name: str):
        self.name = name

    def measure(self, r: ProbeReading) -> np.ndarray:
        raise NotImplementedError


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


def build_probes(scene) -> list[Probe]:
    """Probe objects for the scene's ``[[probe]]`` entries, with the documented automatic sizes filled in."""
    l0 = scene.mps.particle_spacing
    z_min = scene.domain.z_min
    probes: list[Probe] = []
    for p in scene.probe:
        if p.kind == "pressure":
            probes.append(PressureProbe(p.name, p.x, p.z, p.radius or 2.0 * l0))
        elif p.kind == "velocity":
            probes.append(VelocityProbe(p.name, p.x, p.z, p.radius or 2.0 * l0))
        elif p.kind == "water_level":
            probes.append(WaterLevelProbe(p.name, p.x, p.width or 1.5 * l0, l0))
        elif p.kind == "column_height":
            floor = z_min if p.z_floor is None else p.z_floor
            probes.append(ColumnHeightProbe(p.name, p.x, p.width or 1.5 * l0, l0, floor))
        elif p.kind == "front":
            floor = z_min if p.z_floor is None else p.z_floor
            probes.append(FrontProbe(p.name, p.direction, floor, p.band or 2.0 * l0, l0))
        else:
            raise ValueError(f"unknown probe kind {p.kind!r}")
    return probes
