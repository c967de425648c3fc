"""``[[probe]] kind = "pressure"``: mean pressure [Pa] of the fluid and wall particles near a point."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.kinds import DUMMY
from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class PressureTable(ProbeTable):
    """``[[probe]] kind = "pressure"``: average pressure [Pa] of the particles near a point."""

    kind: Literal["pressure"] = Field("pressure", description="Probe type.")
    x: float = Field(description="Point x [m].")
    z: float = Field(description="Point z [m].")
    radius: float = Field(0.0, ge=0, description="Averaging radius [m]; 0 = 2 l0.")


class PressureProbe(Probe):
    """Mean pressure [Pa] of fluid and wall particles within ``radius`` of (x, z); NaN when none is there."""

    Table, kind, units = PressureTable, "pressure", "Pa"

    def __init__(self, name, x, z, radius):
        super().__init__(name)
        self.point, self.radius = np.array([x, z]), radius

    @classmethod
    def from_table(cls, t, context):
        return cls(t.name, t.x, t.z, t.radius or 2.0 * context.particle_spacing)

    def measure(self, snap):
        p = snap.particles
        near = (p.kind != DUMMY) & (np.linalg.norm(p.position - self.point, axis=1) < self.radius)
        return np.array([p.pressure[near].mean() if near.any() else np.nan])
