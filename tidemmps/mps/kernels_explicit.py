"""Explicit parts of the MPS step: viscosity + gravity predictor, collision, pressure-gradient correction; the
health and displacement reductions.

Every kernel gathers over the neighbour list (the operators of ``operators.py``) and writes only particle i's
entry of a scratch field, then applies it in a second loop, so no thread reads a value another thread is writing
(deterministic). Physics: docs/physics.md §1.3 (step), §1.6 (collision), §2.1 (CMPS), §2.5 (gradient correction).
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.contract.kinds import FLUID
from tidemmps.mps.operators import (
    UNKNOWN,
    collision_impulse,
    gradient_sums,
    minimum_pressure,
    pressure_gradient,
    velocity_laplacian_sum,
)

# det M against the full lattice's (n0/2)²; below it the gradient stays uncorrected. 0.25 let one particle of
# the dam break's far-wall jet escape the 5L-high domain; 0.5 and 0.8 did not, and 0.5 kept the still tank best.
GC_MIN_DETERMINANT = 0.5


@ti.func
def _move_fluid(state: ti.template(), f: ti.template(), dt, with_velocity: ti.template()):
    """Second loop of a kernel: u_i += Δu_i from ``f.dv``; r_i += Δt u_i (``with_velocity``) or Δt Δu_i."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        if state.kind[i] == FLUID:
            state.v[i] += f.dv[i]
            if ti.static(with_velocity):
                state.x[i] += dt * state.v[i]
            else:
                state.x[i] += dt * f.dv[i]


@ti.kernel
def predict(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float):
    """u* = uⁿ + Δt (ν ⟨∇²u⟩ + g), r* = rⁿ + Δt u* for fluid particles (Laplacian over all neighbours)."""
    c = f.const[None]
    for i in range(state.active[None]):
        f.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            lap = velocity_laplacian_sum(state, nb, f, c, i)
            f.dv[i] = dt * (c.nu * c.lap_coef * lap + c.gravity)
    _move_fluid(state, f, dt, True)


@ti.kernel
def collide(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float):
    """Inelastic exchange of normal momentum for fluid pairs closer than the collision distance that approach
    (``operators.collision_impulse``); positions follow the velocity change (r_i += Δt Δu_i)."""
    c = f.const[None]
    for i in range(state.active[None]):
        f.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            f.dv[i] = collision_impulse(state, nb, f, c, i)
    _move_fluid(state, f, dt, False)


@ti.kernel
def compute_minimum_pressure(state: ti.template(), nb: ti.template(), f: ti.template()):
    """p̂_i for every particle (``operators.minimum_pressure``), the stabilisation of the pressure gradient; CMPS
    needs it before ``correct`` (its Δp_ij holds p̂_j), the KO98 gradient has ``correct`` find its own p̂_i."""
    c = f.const[None]
    for i in range(state.active[None]):
        f.p_min[i] = minimum_pressure(state, nb, f, c, i)


@ti.kernel
def correct(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float):
    """u' = −(Δt/ρ)⟨∇p⟩ at r*; uⁿ⁺¹ = u* + u', rⁿ⁺¹ = r* + Δt u' (fluid only); ⟨∇p⟩ by
    ``operators.pressure_gradient`` (KO98 or CMPS, with the gradient correction below the surface). KO98 reads
    only its own p̂_i, found here in the same visit of the neighbours (they are in cache for the gradient's
    sums: one pass over the list fewer than a kernel of its own); CMPS reads the p̂ of ``compute_minimum_pressure``."""
    c = f.const[None]
    for i in range(state.active[None]):
        f.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            if not c.cmps:
                f.p_min[i] = minimum_pressure(state, nb, f, c, i)
            sums = gradient_sums(state, nb, f, c, i)
            f.dv[i] = -dt / c.rho * pressure_gradient(sums, c, f.flag[i] == UNKNOWN, GC_MIN_DETERMINANT)
    _move_fluid(state, f, dt, False)


@ti.kernel
def fluid_health(state: ti.template()) -> ti.types.vector(2, ti.f64):
    """(max fluid speed [m/s], count of non-finite fluid states)."""
    vmax2 = 0.0
    bad = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        if state.kind[i] == FLUID:
            x, v = state.x[i], state.v[i]
            s2 = v.dot(v)
            if not (s2 == s2 and x.dot(x) == x.dot(x)) or ti.abs(s2) > 1e30:
                bad += 1.0
            else:
                ti.atomic_max(vmax2, s2)
    return ti.Vector([ti.sqrt(vmax2), bad])


@ti.kernel
def max_displacement(state: ti.template(), f: ti.template()) -> float:
    """Largest displacement since the last neighbour build [m]: of the fluid, and of moving walls (static walls have
    none)."""
    m = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        d = state.x[i] - f.x_build[i]
        ti.atomic_max(m, d.dot(d))
    return ti.sqrt(m)


@ti.kernel
def remember_build_positions(state: ti.template(), f: ti.template()):
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        f.x_build[i] = state.x[i]
