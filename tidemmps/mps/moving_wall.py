"""A rigid group of wall and dummy particles moved with a prescribed velocity: the piston of the wave interface
(docs/physics.md §9). Its particles keep their kind; each step they move by Δt U before the predictor and carry
U as their velocity (the no-slip wall of the viscous term, the collision, the pressure of the water they push)."""

import numpy as np
import taichi as ti

from tidemmps import runtime


@ti.data_oriented
class MovingWall:
    """The particles ``ids`` (particle ids of the initial set, ``count`` of them in all) moved rigidly; ``velocity``
    [m/s] is set by whoever drives the wall, ``displacement`` [m] is how far it is from its start (its travel and
    any ``shift``)."""

    def __init__(self, ids: np.ndarray, count: int):
        self.member = ti.field(ti.i32, count)  # 1 for the wall's particles, indexed by particle id
        member = np.zeros(count, np.int32)
        member[np.asarray(ids, int)] = 1
        self.member.from_numpy(member)
        self.particle_count = int(member.sum())
        self.velocity = np.zeros(2)
        self.displacement = np.zeros(2)

    def set_velocity(self, velocity) -> None:
        self.velocity = np.asarray(velocity, dtype=np.float64)

    def move(self, state, dt: float) -> None:
        """r += Δt U, u = U for the wall's particles."""
        self._translate(state, dt * self.velocity)

    def shift(self, state, offset) -> None:
        """Move the wall by ``offset`` [m] at once (its velocity unchanged): to make room for re-injected water."""
        self._translate(state, np.asarray(offset, dtype=np.float64))

    def _translate(self, state, offset: np.ndarray) -> None:
        _translate(state, self.member, float(offset[0]), float(offset[1]), float(self.velocity[0]),
                   float(self.velocity[1]))
        self.displacement = self.displacement + offset


@ti.kernel
def _translate(state: ti.template(), member: ti.template(), dx: float, dz: float, u: float, w: float):
    """r += (dx, dz), u = (u, w) for the members."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        if member[state.pid[i]]:
            state.v[i] = ti.Vector([u, w])
            state.x[i] += ti.Vector([dx, dz])
