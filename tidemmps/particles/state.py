"""Particle fields on the device: dynamic state apart from static properties, allocated once.

Notation (units): ``x`` position [m], ``v`` velocity [m/s], ``p`` pressure [Pa], ``kind`` 0 fluid / 1 wall /
2 dummy, ``pid`` the particle's id in the initial set (particles are reordered by cell for locality; output
is always given in id order).
"""


import numpy as np
import taichi as ti

from tidemmps.contract.particles import ParticleSet
from tidemmps.runtime import real_dtype


@ti.data_oriented
class ParticleState:
    """Fields ``x, v [count, 2]``, ``p [count]``, ``kind, pid [count]`` for a fixed particle count.

    ``p_solve`` is the pressure equation's own solution, before negative pressures are clipped into ``p``: the
    warm start of the next solve (an unclipped start saves ~13 % of the CG iterations of the dam break at L/80).
    """

    def __init__(self, particles: ParticleSet):
        n = particles.count
        self.count = n
        self.x = ti.Vector.field(2, float, n)
        self.v = ti.Vector.field(2, float, n)
        self.p = ti.field(float, n)
        self.p_solve = ti.field(float, n)
        self.p_previous = ti.field(float, n)
        self.kind = ti.field(ti.i32, n)
        self.pid = ti.field(ti.i32, n)
        dtype = real_dtype()
        self.x.from_numpy(particles.position.astype(dtype))
        self.v.from_numpy(particles.velocity.astype(dtype))
        self.p.fill(0.0)
        self.p_solve.fill(0.0)
        self.p_previous.fill(0.0)
        self.kind.from_numpy(particles.kind.astype(np.int32))
        self.pid.from_numpy(np.arange(n, dtype=np.int32))

    def by_id(self, values_by_slot: np.ndarray) -> np.ndarray:
        """A per-particle host array reordered from storage slots to particle-id order."""
        out = np.empty_like(values_by_slot)
        out[self.pid.to_numpy()] = values_by_slot
        return out

    def to_host(self) -> dict[str, np.ndarray]:
        """One device→host copy, returned in particle-id order (float64)."""
        pid = self.pid.to_numpy()
        order = np.argsort(pid)
        return {
            "position": self.x.to_numpy().astype(np.float64)[order],
            "velocity": self.v.to_numpy().astype(np.float64)[order],
            "pressure": self.p.to_numpy().astype(np.float64)[order],
            "kind": self.kind.to_numpy()[order],
        }


@ti.data_oriented
class ParticleReorder:
    """Permutes every particle field into cell order (gather into scratch, copy back) for memory locality."""

    def __init__(self, state: ParticleState):
        n = state.count
        self.x = ti.Vector.field(2, float, n)
        self.v = ti.Vector.field(2, float, n)
        self.p = ti.field(float, n)
        self.p_solve = ti.field(float, n)
        self.p_previous = ti.field(float, n)
        self.kind = ti.field(ti.i32, n)
        self.pid = ti.field(ti.i32, n)

    @ti.kernel
    def apply(self, state: ti.template(), order: ti.template()):
        for s in range(state.count):
            i = order[s]
            self.x[s], self.v[s], self.p[s], self.p_solve[s] = state.x[i], state.v[i], state.p[i], state.p_solve[i]
            self.kind[s], self.pid[s] = state.kind[i], state.pid[i]
            self.p_previous[s] = state.p_previous[i]
        for s in range(state.count):
            state.p_previous[s] = self.p_previous[s]
            state.x[s], state.v[s], state.p[s], state.p_solve[s] = self.x[s], self.v[s], self.p[s], self.p_solve[s]
            state.kind[s], state.pid[s] = self.kind[s], self.pid[s]
