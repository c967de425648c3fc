"""``[[probe]] kind = "water_level"``: the free-surface elevation z [m] at x, from the MPS particles, or on the
Boussinesq grid in a scene with a wave model (a wave gauge; with an interface, seaward of it)."""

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
    width: float = Field(0.0, ge=0, description="Half-width of the sampling strip around x [m]; 0 = 1.5 l0 (top) "
                         "or 3 l0 (depth).")
    method: Literal["top", "depth"] = Field("top", description="MPS water: top = the top of the highest water "
                                            "particle in the strip (jumps by up to l0/2 between particles); depth = "
                                            "the level at the start plus the change of the water's depth there, "
                                            "its particles weighted by a hat over the strip (smooth; counts "
                                            "splash as water). The wave grid is read the same either way.")


def reads_wave_grid(x: float, has_waves: bool, interface_x: float | None) -> bool:
    """Whether a water-level gauge at ``x`` [m] reads the Boussinesq grid: in a scene with a wave model, seaward of
    the interface x_I (when the model is joined to MPS water), or anywhere (when it runs alone)."""
    return has_waves and (interface_x is None or x <= interface_x)


class WaterLevelProbe(Probe):
    """Free-surface elevation z [m]: top of the highest fluid particle within ``width`` of x; NaN when dry."""

    Table, kind, units = WaterLevelTable, "water_level", "m"

    def __init__(self, name, x, width, spacing):
        super().__init__(name)
        self.x, self.width, self.half = x, width, 0.5 * spacing

    @classmethod
    def from_table(cls, t, context):
        if reads_wave_grid(t.x, context.wave_x is not None, context.interface_x):
            return WaveGaugeProbe(t.name, t.x, context.wave_x, context.still_water_level)
        l0 = context.particle_spacing
        if t.method == "depth":
            return DepthLevelProbe(t.name, t.x, t.width or 3.0 * l0, l0)
        return cls(t.name, t.x, t.width or 1.5 * l0, l0)

    def measure(self, snap):
        p = snap.particles
        near = (p.kind == FLUID) & (np.abs(p.position[:, 0] - self.x) < self.width)
        return np.array([p.position[near, 1].max() + self.half if near.any() else np.nan])


class DepthLevelProbe(Probe):
    """Free-surface elevation z [m] from the water's depth at x: z₀ + D − D₀, D = Σ_fluid l0² W(x_i − x) with W a
    hat of half-width ``width`` and unit integral, z₀ and D₀ the top and D of the first frame (the still water)."""

    Table, kind, units = WaterLevelTable, "water_level", "m"

    def __init__(self, name, x, width, spacing):
        super().__init__(name)
        self.x, self.width, self.spacing = x, width, spacing
        self.start = None  # (z₀, D₀)

    def measure(self, snap):
        p = snap.particles
        fluid = p.kind == FLUID
        r = np.abs(p.position[fluid, 0] - self.x) / self.width
        depth = float(np.sum(np.clip(1.0 - r, 0.0, None))) * self.spacing**2 / self.width
        if self.start is None:
            near = fluid & (np.abs(p.position[:, 0] - self.x) < self.width)
            top = p.position[near, 1].max() + 0.5 * self.spacing if near.any() else np.nan
            self.start = (top, depth)
        return np.array([self.start[0] + depth - self.start[1]])


class WaveGaugeProbe(Probe):
    """Surface elevation z = still_water_level + η [m] on the Boussinesq grid at x, linear between cell centres."""

    Table, kind, units = WaterLevelTable, "water_level", "m"

    def __init__(self, name, x, cell_x, still_water_level):
        super().__init__(name)
        self.x, self.cell_x, self.level = x, cell_x, still_water_level

    def measure(self, snap):
        return np.array([self.level + np.interp(self.x, self.cell_x, snap.waves.eta)])
