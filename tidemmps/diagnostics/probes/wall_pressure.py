"""``[[probe]] kind = "wall_pressure"``: a pressure sensor in a wall, the mean pressure [Pa] of the wall particles
on its face."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.kinds import WALL
from tidemmps.diagnostics.probes.base import PointProbe, PointTable


class WallPressureTable(PointTable):
    """``[[probe]] kind = "wall_pressure"``: a pressure transducer flush with a wall: the average pressure [Pa] of
    the wall particles (the layer that takes part in the pressure equation) within ``radius`` of (x, z), a point
    on the wall's surface; ``radius`` is the half size of the sensor's face."""

    kind: Literal["wall_pressure"] = Field("wall_pressure", description="Probe type.")


class WallPressureProbe(PointProbe):
    """Mean pressure [Pa] of the wall particles within ``radius`` of (x, z): 0 while no water touches them (a wall
    particle without water beside it is on the free surface, p = 0); NaN if no wall particle is that near."""

    Table, kind, units = WallPressureTable, "wall_pressure", "Pa"

    def measure(self, snap):
        p = snap.particles
        near = (p.kind == WALL) & self.near(snap)
        return np.array([p.pressure[near].mean() if near.any() else np.nan])
