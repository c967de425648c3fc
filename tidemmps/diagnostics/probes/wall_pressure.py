"""``[[probe]] kind = "wall_pressure"``: a pressure sensor in a wall, the mean pressure [Pa] of the wall particles
on its face, averaged over the steps since the last output frame."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.frames import ParticleFrame, StepParticles
from tidemmps.contract.kinds import WALL
from tidemmps.diagnostics.probes.base import PointProbe, PointTable


class WallPressureTable(PointTable):
    """``[[probe]] kind = "wall_pressure"``: a pressure transducer flush with a wall: the average pressure [Pa] of
    the wall particles (the layers that take part in the pressure equation) within ``radius`` of (x, z), a point
    on the wall's surface; ``radius`` is the half size of the sensor's face, read over at least 2 l0 (the point
    probes' default). A transducer of a few millimetres is far below a spacing at l0 = 1-2 cm, and the one or two
    wall particles nearest to it flicker between p = 0 and the water's pressure while a sheet one particle thick
    runs up the wall (each is a free-surface point whenever too few water particles are beside it); over 2 l0 the
    record is that of the water, and it tends to the transducer's own as l0 shrinks.

    ``sampling``: each frame's value is the mean of the reading over every step since the last frame
    (``"interval_mean"``, a transducer's continuous signal seen through the frame interval) or the reading of the
    frame's own step (``"instant"``). The MPS wall pressure varies from step to step by about half its mean
    during an impact; one sample per frame aliases that into the record, and the mean of a window of frames then
    moves by ±10 % with the round-off path (docs/validation/mps.md, thirteenth pass)."""

    kind: Literal["wall_pressure"] = Field("wall_pressure", description="Probe type.")
    radius: float = Field(0.0, ge=0, description="Half size of the sensor's face [m]; read over at least 2 l0.")
    sampling: Literal["interval_mean", "instant"] = Field(
        "interval_mean", description="Each frame's value: the mean over every step since the last frame "
        "(interval_mean) or the frame's own step (instant).")


class WallPressureProbe(PointProbe):
    """Mean pressure [Pa] of the wall particles within ``radius`` of (x, z), at least within 2 l0: 0 while no water
    touches them (a wall particle without water beside it is on the free surface, p = 0); NaN if none is that
    near. With ``interval_mean`` sampling, the mean of that reading over the steps since the last frame (the
    frame's own reading at the first frame, before any step)."""

    Table, kind, units = WallPressureTable, "wall_pressure", "Pa"

    def __init__(self, name, x, z, radius, sampling):
        super().__init__(name, x, z, radius)
        self.observes_steps = sampling == "interval_mean"
        self.step_sum, self.step_count = 0.0, 0  # the readings since the last frame

    @classmethod
    def from_table(cls, t, context):
        l0 = context.particle_spacing
        return cls(t.name, t.x, t.z, max(t.radius, 2.0 * l0), t.sampling)

    def reading(self, particles: ParticleFrame | StepParticles) -> float:
        """The mean pressure [Pa] of the wall particles on the face now (NaN if none)."""
        near = (particles.kind == WALL) & self.near_positions(particles.position)
        return float(particles.pressure[near].mean()) if near.any() else math.nan

    def observe_step(self, time, view):
        self.step_sum += self.reading(view["particles"]())
        self.step_count += 1

    def measure(self, snap):
        if self.step_count == 0:
            return np.array([self.reading(snap.particles)])
        value = self.step_sum / self.step_count
        self.step_sum, self.step_count = 0.0, 0
        return np.array([value])
