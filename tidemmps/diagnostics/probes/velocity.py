"""``[[probe]] kind = "velocity"``: mean velocity [m/s] of the fluid particles near a point."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.kinds import FLUID
from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class VelocityTable(ProbeTable):
    """``[[probe]] kind = "velocity"``: average velocity [m/s] of the fluid particles near a point."""

    kind: Literal["velocity"] = Field("velocity", description="Probe type.")
    x: float = Field(description="Point x [m].")
    z: float = Field(description="Point z [m].")
    radius: float = Field(0.0, ge=0, description="Averaging radius [m]; 0 = 2 l0.")


class VelocityProbe(Probe):
    """Mean velocity (u, w) [m/s] of fluid particles within ``radius`` of (x, z); NaN when none is there."""

    Table, kind, units, components = VelocityTable, "velocity", "m/s", ("u", "w")

    def __init__(self, name, x, z, radius):
        super().__init__(name)
        self.point, self.radius = np.array([x, z]), radius

    @classmethod
    def from_table(cls, t, context):
        return cls(t.name, t.x, t.z, t.radius or 2.0 * context.particle_spacing)

    def measure(self, snap):
        p = snap.particles
        near = (p.kind == FLUID) & (np.linalg.norm(p.position - self.point, axis=1) < self.radius)
        return p.velocity[near].mean(axis=0) if near.any() else np.full(2, np.nan)
