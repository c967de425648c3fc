"""``[[probe]] kind = "water_level"``: the free-surface elevation z [m] at x, from the MPS particles, or on the
Boussinesq grid in a scene with a wave model (a wave gauge)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.kinds import FLUID
from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class WaterLevelTable(ProbeTable):
    """``[[probe]] kind = "water_level"``: free-surface elevation z [m] at x (a gauge on the Boussinesq grid in a
    scene with a wave model, which needs no MPS water)."""

    needs_water: ClassVar[bool] = True

    kind: Literal["water_level"] = Field("water_level", description="Probe type.")
    x: float = Field(description="Gauge position x [m].")
    width: float = Field(0.0, ge=0, description="Half-width of the sampling strip around x [m]; 0 = 1.5 l0.")


class WaterLevelProbe(Probe):
    """Free-surface elevation z [m]: top of the highest fluid particle within ``width`` of x; NaN when dry."""

    Table, kind, units = WaterLevelTable, "water_level", "m"

    def __init__(self, name, x, width, spacing):
        super().__init__(name)
        self.x, self.width, self.half = x, width, 0.5 * spacing

    @classmethod
    def from_table(cls, t, context):
        if context.wave_x is not None:
            return WaveGaugeProbe(t.name, t.x, context.wave_x, context.still_water_level)
        l0 = context.particle_spacing
        return cls(t.name, t.x, t.width or 1.5 * l0, l0)

    def measure(self, snap):
        p = snap.particles
        near = (p.kind == FLUID) & (np.abs(p.position[:, 0] - self.x) < self.width)
        return np.array([p.position[near, 1].max() + self.half if near.any() else np.nan])


class WaveGaugeProbe(Probe):
    """Surface elevation z = still_water_level + η [m] on the Boussinesq grid at x, linear between cell centres."""

    Table, kind, units = WaterLevelTable, "water_level", "m"

    def __init__(self, name, x, cell_x, still_water_level):
        super().__init__(name)
        self.x, self.cell_x, self.level = x, cell_x, still_water_level

    def measure(self, snap):
        return np.array([self.level + np.interp(self.x, self.cell_x, snap.waves.eta)])
