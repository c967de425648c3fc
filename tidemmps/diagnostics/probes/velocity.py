"""``[[probe]] kind = "velocity"``: mean velocity [m/s] of the fluid particles near a point."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.kinds import FLUID
from tidemmps.diagnostics.probes.base import PointProbe, PointTable


class VelocityTable(PointTable):
    """``[[probe]] kind = "velocity"``: average velocity [m/s] of the fluid particles near a point."""

    kind: Literal["velocity"] = Field("velocity", description="Probe type.")


class VelocityProbe(PointProbe):
    """Mean velocity (u, w) [m/s] of fluid particles within ``radius`` of (x, z); NaN when none is there."""

    Table, kind, units, components = VelocityTable, "velocity", "m/s", ("u", "w")

    def measure(self, snap):
        p = snap.particles
        near = (p.kind == FLUID) & self.near(snap)
        return p.velocity[near].mean(axis=0) if near.any() else np.full(2, np.nan)
