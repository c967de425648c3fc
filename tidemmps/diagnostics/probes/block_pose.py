"""``[[probe]] kind = "block_pose"``: one block's centroid x, z [m] and angle [rad]."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class BlockPoseTable(ProbeTable):
    """``[[probe]] kind = "block_pose"``: a block's centroid x, z [m] and angle [rad]."""

    needs_blocks: ClassVar[bool] = True
    kind: Literal["block_pose"] = Field("block_pose", description="Probe type.")
    block: str = Field(description="Name of the block.")


class BlockPoseProbe(Probe):
    """Centroid (x, z) [m] and angle [rad] of one block."""

    Table, kind, units = BlockPoseTable, "block_pose", "m"
    components, component_units = ("x", "z", "angle"), ("m", "m", "rad")

    def __init__(self, name, block_index):
        super().__init__(name)
        self.index = block_index

    @classmethod
    def from_table(cls, t, context):
        return cls(t.name, context.block_names.index(t.block))

    def measure(self, snap):
        b = snap.blocks
        return np.array([b.position[self.index, 0], b.position[self.index, 1], b.angle[self.index]])
