"""``[[probe]] kind = "column_height"``: the height [m] of the fluid above the floor at x (a water level measured
from ``z_floor``), e.g. the residual column of a dam break at the wall behind it."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from tidemmps.diagnostics.probes.base import ProbeTable
from tidemmps.diagnostics.probes.water_level import WaterLevelProbe


class ColumnHeightTable(ProbeTable):
    """``[[probe]] kind = "column_height"``: height [m] of the fluid above the floor at x."""

    needs_water: ClassVar[bool] = True

    kind: Literal["column_height"] = Field("column_height", description="Probe type.")
    x: float = Field(description="Where the column is measured, e.g. next to a wall [m].")
    width: float = Field(0.0, ge=0, description="Half-width of the sampling strip around x [m]; 0 = 1.5 l0.")
    z_floor: float | None = Field(None, description="Floor elevation [m]; unset = domain z_min.")


class ColumnHeightProbe(WaterLevelProbe):
    """Fluid height [m] above the floor at x (a water level measured from ``z_floor``)."""

    Table, kind = ColumnHeightTable, "column_height"

    def __init__(self, name, x, width, spacing, z_floor):
        super().__init__(name, x, width, spacing)
        self.z_floor = z_floor

    @classmethod
    def from_table(cls, t, context):
        l0 = context.particle_spacing
        return cls(t.name, t.x, t.width or 1.5 * l0, l0, context.floor if t.z_floor is None else t.z_floor)

    def measure(self, snap):
        return super().measure(snap) - self.z_floor
