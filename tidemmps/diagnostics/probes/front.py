"""``[[probe]] kind = "front"``: x [m] of the leading edge of the fluid along the floor (a surge front)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator

from tidemmps.contract.kinds import FLUID
from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class FrontTable(ProbeTable):
    """``[[probe]] kind = "front"``: x [m] of the leading edge of the fluid along the floor."""

    needs_water: ClassVar[bool] = True

    kind: Literal["front"] = Field("front", description="Probe type.")
    direction: int = Field(1, description="Which way the front runs: +1 (towards +x) or -1.")
    z_floor: float | None = Field(None, description="Floor elevation [m]; unset = domain z_min.")
    band: float = Field(0.0, ge=0, description="Height of the band above the floor searched for fluid [m]; 0 = 2 l0.")

    @field_validator("direction")
    @classmethod
    def _unit_direction(cls, value: int) -> int:
        if value not in (1, -1):
            raise ValueError(f"must be 1 or -1 (got {value})")
        return value


class FrontProbe(Probe):
    """x [m] of the leading edge of the fluid in a band of height ``band`` above ``z_floor``."""

    Table, kind, units = FrontTable, "front", "m"

    def __init__(self, name, direction, z_floor, band, spacing):
        super().__init__(name)
        self.direction, self.z_floor, self.band, self.half = direction, z_floor, band, 0.5 * spacing

    @classmethod
    def from_table(cls, t, context):
        l0 = context.particle_spacing
        return cls(t.name, t.direction, context.floor if t.z_floor is None else t.z_floor, t.band or 2.0 * l0, l0)

    def measure(self, snap):
        p = snap.particles
        near = (p.kind == FLUID) & (p.position[:, 1] < self.z_floor + self.band)
        if not near.any():
            return np.array([np.nan])
        x = p.position[near, 0]
        return np.array([x.max() + self.half if self.direction > 0 else x.min() - self.half])
