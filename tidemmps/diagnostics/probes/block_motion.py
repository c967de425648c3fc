"""``[[probe]] kind = "block_motion"``: an event log of the blocks that start to move (pick-up, sliding, rocking)."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.frames import Event
from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class BlockMotionTable(ProbeTable):
    """``[[probe]] kind = "block_motion"``: an event log of the blocks that start to move.

    An event is logged the first time a block's centroid has moved more than ``displacement`` from its initial
    position, or it has turned more than ``rotation_deg``; the value recorded per frame is the number of blocks
    that have moved so far.
    """

    needs_blocks: ClassVar[bool] = True
    kind: Literal["block_motion"] = Field("block_motion", description="Probe type.")
    displacement: float = Field(0.0, ge=0, description="Centroid displacement threshold [m]; 0 = d0 / 2.")
    rotation_deg: float = Field(5.0, gt=0, description="Rotation threshold [deg].")
    blocks: list[str] = Field(default_factory=list, description="Blocks watched; empty = every block.")


class BlockMotionProbe(Probe):
    """Event log: a block's centroid first moves more than ``displacement`` [m] from its initial position, or it
    first turns more than ``rotation`` [rad], seen after every step. The value per frame is the number of watched
    blocks that have moved."""

    Table, kind, units, events = BlockMotionTable, "block_motion", "1", True
    observes_steps = True

    def __init__(self, name, block_names, watched, initial_position, initial_angle, displacement, rotation):
        super().__init__(name)
        self.block_names, self.watched = list(block_names), np.asarray(watched, dtype=int)
        self.initial_position = np.asarray(initial_position, float)[self.watched]
        self.initial_angle = np.asarray(initial_angle, float)[self.watched]
        self.displacement, self.rotation = displacement, rotation
        self.moved = np.zeros(len(self.watched), dtype=bool)
        self._pending: list[Event] = []

    @classmethod
    def from_table(cls, t, context):
        names = context.block_names
        watched = [names.index(n) for n in t.blocks] if t.blocks else range(len(names))
        return cls(t.name, names, list(watched), context.block_centers, context.block_angles,
                   t.displacement or 0.5 * context.block_spacing, np.radians(t.rotation_deg))

    def observe_step(self, time, view):
        pose = view["block_pose"]
        shift = np.linalg.norm(pose.position[self.watched] - self.initial_position, axis=1)
        turn = np.abs(pose.angle[self.watched] - self.initial_angle)
        new = ~self.moved & ((shift > self.displacement) | (turn > self.rotation))
        for k in np.flatnonzero(new):
            name = self.block_names[self.watched[k]]
            self._pending.append(Event(float(time), self.name, name, float(shift[k]), float(turn[k])))
        self.moved |= new

    def take_events(self):
        events, self._pending = self._pending, []
        return events

    def measure(self, snap):
        return np.array([float(self.moved.sum())])
