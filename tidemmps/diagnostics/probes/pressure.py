"""``[[probe]] kind = "pressure"``: mean pressure [Pa] of the fluid and wall particles near a point."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.kinds import DUMMY
from tidemmps.diagnostics.probes.base import PointProbe, PointTable


class PressureTable(PointTable):
    """``[[probe]] kind = "pressure"``: average pressure [Pa] of the particles near a point."""

    kind: Literal["pressure"] = Field("pressure", description="Probe type.")


class PressureProbe(PointProbe):
    """Mean pressure [Pa] of fluid and wall particles within ``radius`` of (x, z); NaN when none is there."""

    Table, kind, units = PressureTable, "pressure", "Pa"

    def measure(self, snap):
        p = snap.particles
        near = (p.kind != DUMMY) & self.near(snap)
        return np.array([p.pressure[near].mean() if near.any() else np.nan])
