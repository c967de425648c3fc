"""Explicit parts of the MPS step: viscosity + gravity predictor, collision, pressure-gradient correction.

Every kernel gathers over the neighbour list and writes only particle i's entry of a scratch field, then
applies it in a second loop, so no thread reads a value another thread is writing (deterministic).
Physics: physics.md §1.2 (operators), §1.3 (step), §1.6 (collision), §2.1 (CMPS gradient).
"""

import taichi as ti

from tidemmps import runtime

from tidemmps.mps.operators import DUMMY, FLUID, UNKNOWN, weight

# det M against the full lattice's (n0/2)²; below it the gradient stays uncorrected. 0.25 let one particle of
# the dam break's far-wall jet escape the 5L-high domain; 0.5 and 0.8 did not, and 0.5 kept the still tank best.
GC_MIN_DETERMINANT = 0.5


@ti.kernel
def predict(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float):
    """u* = uⁿ + Δt (ν ⟨∇²u⟩ + g), r* = rⁿ + Δt u* for fluid particles (Laplacian over all neighbours)."""
    c = f.const[None]
    for i in range(state.count):
        f.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            lap = ti.Vector([0.0, 0.0])
            for k in range(nb.neighbor_count[i]):
                j = nb.neighbors[i, k]
                r = (state.x[j] - state.x[i]).norm()
                lap += (state.v[j] - state.v[i]) * weight(r, c.re_l)
            f.dv[i] = dt * (c.nu * c.lap_coef * lap + c.gravity)
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        if state.kind[i] == FLUID:
            state.v[i] += f.dv[i]
            state.x[i] += dt * state.v[i]


@ti.kernel
def collide(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float):
    """Inelastic exchange of normal momentum for fluid pairs closer than the collision distance that approach.

    Equal-mass fluid pairs: u_i += (1+e)/2 (u_ij·n) n; a wall partner acts as an infinite mass: u_i += (1+e)(u_ij·n) n,
    n = unit vector i→j, only when u_ij·n < 0. Positions follow the velocity change (r_i += Δt Δu_i).
    """
    c = f.const[None]
    for i in range(state.count):
        f.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            dv = ti.Vector([0.0, 0.0])
            for k in range(nb.neighbor_count[i]):
                j = nb.neighbors[i, k]
                d = state.x[j] - state.x[i]
                r = d.norm()
                if 0.0 < r < c.coll_dist:
                    n = d / r
                    approach = (state.v[j] - state.v[i]).dot(n)
                    if approach < 0.0:
                        share = 0.5 if state.kind[j] == FLUID else 1.0
                        dv += share * (1.0 + c.coll_e) * approach * n
            f.dv[i] = dv
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        if state.kind[i] == FLUID:
            state.v[i] += f.dv[i]
            state.x[i] += dt * f.dv[i]


@ti.kernel
def compute_minimum_pressure(state: ti.template(), nb: ti.template(), f: ti.template()):
    """p̂_i = min(p_i, min_j p_j) over non-dummy neighbours within re_n (Koshizuka et al. 1998 stabilisation)."""
    c = f.const[None]
    for i in range(state.count):
        pm = state.p[i]
        for k in range(nb.neighbor_count[i]):
            j = nb.neighbors[i, k]
            if state.kind[j] != DUMMY and (state.x[j] - state.x[i]).norm() < c.re_n:
                pm = ti.min(pm, state.p[j])
        f.p_min[i] = pm


@ti.kernel
def correct(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float):
    """u' = −(Δt/ρ)⟨∇p⟩ at r*; uⁿ⁺¹ = u* + u', rⁿ⁺¹ = r* + Δt u' (fluid only).

    ⟨∇p⟩_i = (d/n0) Σ (p_j − p̂_i) r_ij w / r² (KO98), or with (p_i + p_j − p̂_i − p̂_j) (CMPS, Khayyer & Gotoh 2008);
    with the gradient correction (Khayyer & Gotoh 2011) M⁻¹ Σ … instead of (d/n0) Σ … below the free surface.
    """
    c = f.const[None]
    for i in range(state.count):
        f.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            grad = ti.Vector([0.0, 0.0])
            moment = ti.Matrix([[0.0, 0.0], [0.0, 0.0]])
            for k in range(nb.neighbor_count[i]):
                j = nb.neighbors[i, k]
                if state.kind[j] != DUMMY:
                    d = state.x[j] - state.x[i]
                    r2 = d.dot(d)
                    r = ti.sqrt(r2)
                    if r < c.re_n:
                        dp = state.p[j] - f.p_min[i]
                        if c.cmps:
                            dp = state.p[i] + state.p[j] - f.p_min[i] - f.p_min[j]
                        w = weight(r, c.re_n)
                        grad += dp / r2 * d * w
                        moment += w / r2 * d.outer_product(d)
            # GC: M⁻¹ Σ … with M = Σ w r⊗r/r² is exact for linear fields on any arrangement; on the lattice
            # M = (n0/d) I, the plain normalisation. Kept plain on the surface and where M is near singular.
            scaled = (2.0 / c.n0_n) * grad
            half = 0.5 * c.n0_n
            if c.gc and f.flag[i] == UNKNOWN and moment.determinant() > GC_MIN_DETERMINANT * half * half:
                scaled = moment.inverse() @ grad
            f.dv[i] = -dt / c.rho * scaled
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        if state.kind[i] == FLUID:
            state.v[i] += f.dv[i]
            state.x[i] += dt * f.dv[i]


@ti.kernel
def fluid_health(state: ti.template(), lo: ti.types.vector(2, float), hi: ti.types.vector(2, float)) -> ti.types.vector(3, float):
    """(max fluid speed [m/s], count of non-finite fluid states, count of fluid particles outside [lo, hi])."""
    vmax2 = 0.0
    bad = 0.0
    out = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        if state.kind[i] == FLUID:
            x, v = state.x[i], state.v[i]
            s2 = v.dot(v)
            if not (s2 == s2 and x.dot(x) == x.dot(x)) or ti.abs(s2) > 1e30:
                bad += 1.0
            else:
                ti.atomic_max(vmax2, s2)
                if x[0] < lo[0] or x[0] > hi[0] or x[1] < lo[1] or x[1] > hi[1]:
                    out += 1.0
    return ti.Vector([ti.sqrt(vmax2), bad, out])


@ti.kernel
def max_displacement(state: ti.template(), f: ti.template()) -> float:
    """Largest fluid displacement since the last neighbour build [m]."""
    m = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        if state.kind[i] == FLUID:
            d = state.x[i] - f.x_build[i]
            ti.atomic_max(m, d.dot(d))
    return ti.sqrt(m)


@ti.kernel
def remember_build_positions(state: ti.template(), f: ti.template()):
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        f.x_build[i] = state.x[i]
