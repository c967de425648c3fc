"""The pressure Poisson equation: number density and free-surface flags, the assembled system, the warm start.

PPE row i (fluid or wall, not surface), Koshizuka & Oka (1996) with artificial compressibility α_c
(docs/physics.md §1.4), multiplied by −1 so that the matrix is symmetric positive definite:

    Σ_j a w_ij (p_i − p_j) + (α_c ρ/Δt²) p_i = γ_r (ρ/Δt²) (n*_i − n0)/n0,      a = 2d/(λ n0_l)

(with ``mps.laplacian = "higher_order"`` the weight is Khayyer & Gotoh's 3 r_e/r³ and a = 2d / Σ r² w on the
lattice, ``operators.laplacian_weight``); γ_r fixed or (Δt/T)² (an oscillation time T: the density term
ρ (n* − n0)/(n0 T²) is then Δt-independent, docs/physics.md §1.4); or, with the mixed source of Tanaka & Masunaga (2010) (docs/physics.md §2.7, n* in place of nᵏ), right-hand
side (ρ/Δt) [γ (n*_i − n0)/(n0 Δt) − (1 − γ) ⟨∇·u*⟩_i], γ fixed or Δt/τ (a relaxation time τ: the density term
(ρ/(Δt τ)) (n* − n0)/n0 then moves the water by a Δt-independent velocity);
or, with the critically damped density source (``damped``, docs/physics.md §2.8), right-hand side
(ρ/Δt) [(1 − q)² (n*_i − n0)/(n0 Δt) − 2q(1 − q) ⟨∇·u*⟩_i], q = exp(−Δt/T): the density error then relaxes as a
critically damped oscillator of time constant T whatever the step; with the smooth weight, where its support is
cut by the free surface (``operators.density_error_of``), without the divergence term (a splash pair 0.5 l0 apart,
its singular divergence ~1/r³, otherwise took 30 ρ g H and threw both particles apart at 20 m/s);
or, with the higher-order source (HS, Khayyer & Gotoh 2009) and its error compensation (ECS, Khayyer & Gotoh
2011; docs/physics.md §2.2, §2.4), right-hand side (ρ/(n0 Δt)) [D*_i + |εᵏ_i| Dᵏ_i + |Dᵏ_i| εᵏ_i], where
D = Dn/Dt (``operators.density_rate``, at r*, u* or at the start of the step) and εᵏ = (nᵏ − n0)/n0.
Only the chosen source's terms run. In the density, mixed and damped sources (n* − n0)/n0 is the density error ε of
``operators.source_deviation``: the KO96 weight's, or with ``mps.source_weight = "smooth"`` (the default with the
damped source) that of the bounded Wendland weight over re_l (docs/physics.md §2.9), which reads a disordered arrangement at its area.

Surface neighbours enter with p_j = 0 (their coupling stays on the diagonal); dummy neighbours are dropped.
Rows of surface and dummy particles are the identity with zero right-hand side, so vectors span all particles.
With ``mps.wall_pressure = "mirrored"`` wall rows are the identity too, and a wall neighbour j of a fluid row enters
at p_j = p_i + ρ g·(r_j − r_i), the hydrostatic Neumann condition of a fixed wall (its term goes to the right-hand
side); after the solve ``extrapolate_wall_pressure`` gives each wall particle the pressure the water around it
implies (docs/physics.md §1.5).
The system is solved by ``krylov.py``.
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.mps.operators import (
    EXCLUDED,
    MIRRORED,
    SURFACE,
    UNKNOWN,
    density_error_of,
    density_rate,
    distance_within,
    divergence,
    divergence_of,
    divergence_term,
    fold_neighbors,
    laplacian_weight,
    number_density,
    on_free_surface,
    smooth_weight,
    source_deviation,
)

SOURCE_DENSITY, SOURCE_MIXED, SOURCE_HS_ECS, SOURCE_DAMPED = 0, 1, 2, 3
SOURCES = {"density": SOURCE_DENSITY, "mixed": SOURCE_MIXED, "hs_ecs": SOURCE_HS_ECS, "damped": SOURCE_DAMPED}


@ti.kernel
def compute_number_density(state: ti.template(), nb: ti.template(), f: ti.template()):
    """n*_i = Σ_j w(r_ij, re_n) over all neighbours; the surface flags (``operators.on_free_surface``: n*_i < β n0,
    KO96, and with the smooth source weight also n_s,i < β n0_s)."""
    c = f.const[None]
    for i in range(state.active[None]):
        n = number_density(state, nb, f, c, i)
        f.number_density[i] = n
        if state.kind[i] == DUMMY:
            f.flag[i] = EXCLUDED
        elif c.mirror and state.kind[i] == WALL:
            f.flag[i] = MIRRORED
        elif on_free_surface(state, nb, f, c, i, n):
            f.flag[i] = SURFACE
        else:
            f.flag[i] = UNKNOWN


@ti.kernel
def remember_start_density(state: ti.template(), nb: ti.template(), f: ti.template()):
    """nᵏ and (Dn/Dt)ᵏ of every particle at the start of the step (before the predictor), for the ECS terms."""
    c = f.const[None]
    for i in range(state.active[None]):
        f.number_density_start[i] = number_density(state, nb, f, c, i)
        f.density_rate_start[i] = density_rate(state, nb, f, c, i)


@ti.func
def _stored(f: ti.template(), value):
    """``value`` as the matrix stores it (its off-diagonal values are f32, ``fields.py``), back in the run's float:
    the diagonal sums the stored weights, so that every row still sums exactly to its compressibility term."""
    return ti.cast(ti.cast(value, f.system.val.dtype), float)


@runtime.float_types
def _types() -> None:
    global RowSums
    RowSums = ti.types.struct(diagonal=float, next=ti.i32, smooth=float, divergence=float, neumann=float)


@ti.func
def _entry(A: ti.template(), m, j, value):
    """Entry m of its row: column j, the off-diagonal −``value`` in the matrix's storage precision."""
    A.col[m] = j
    A.val[m] = ti.cast(-value, A.val.dtype)


@ti.func
def _visit_diagonal_and_upper(state: ti.template(), f: ti.template(), c, i, j, acc):
    """acc = (diagonal, next entry, n_s, divergence sum, Neumann term): every non-dummy neighbour within re_l adds a
    w to the diagonal; an unknown one with j > i also becomes the row's next entry while the row has room (up to the
    next row's start). A mirrored wall neighbour adds nothing to the matrix: its p_j = p_i + ρ g·r_ij (a hydrostatic
    Neumann condition) moves its term a w_ij (p_i − p_j) to the right-hand side as a w_ij ρ g·r_ij. For the damped
    source every neighbour also adds its terms of ``operators.smooth_density`` and ``operators.divergence`` (the same
    terms in the same order as theirs, in this visit instead of two more)."""
    d = state.x[j] - state.x[i]
    r = distance_within(d, ti.max(c.re_l, c.re_n))  # |d| within either radius; each weight tests its own
    if c.source == SOURCE_DAMPED:
        if c.source_weight == 1:
            acc.smooth += smooth_weight(r, c.re_l)
        acc.divergence += divergence_term(state, i, j, d, r, c)
    if state.kind[j] != DUMMY:
        w = laplacian_weight(r, c)
        if w > 0.0:
            value = c.lap_coef * w
            if f.flag[j] == MIRRORED:
                acc.neumann += value * c.rho * c.gravity.dot(d)
            else:
                acc.diagonal += _stored(f, value)
                if j > i and f.flag[j] == UNKNOWN and acc.next < f.system.row_start[i + 1]:
                    _entry(f.system, acc.next, j, value)
                    acc.next += 1
                    ti.atomic_max(f.system.bandwidth[None], j - i)
    return acc


@ti.func
def _visit_lower_entry(state: ti.template(), f: ti.template(), c, i, j, m):
    """The row's next entry m for an unknown, non-dummy neighbour j < i within re_l, while the row has room;
    returns the next."""
    if j < i and state.kind[j] != DUMMY and f.flag[j] == UNKNOWN and m < f.system.row_start[i + 1]:
        w = laplacian_weight(distance_within(state.x[j] - state.x[i], c.re_l), c)
        if w > 0.0:
            _entry(f.system, m, j, c.lap_coef * w)
            m += 1
    return m


@ti.func
def source(state: ti.template(), nb: ti.template(), f: ti.template(), c, i, dt, row):
    """The right-hand side b_i of the chosen source (module docstring); the damped source reads its n_s and
    divergence sum from the row's ``RowSums``."""
    b = 0.0
    if c.source == SOURCE_MIXED:
        gamma = c.gamma_m if c.tau_m <= 0.0 else ti.min(1.0, dt / c.tau_m)
        b = c.rho / dt * (gamma * source_deviation(state, nb, f, c, i) / dt
                          - (1.0 - gamma) * divergence(state, nb, f, c, i))
    elif c.source == SOURCE_DAMPED:
        q = ti.exp(-dt / c.t_osc)
        error = density_error_of(f.number_density[i], row.smooth, c)
        damping = 2.0 * q * (1.0 - q)
        if c.source_weight == 1 and error[1] == 0.0:
            damping = 0.0  # near the free surface: the oscillator's density term alone (docs/physics.md §2.9)
        b = c.rho / dt * ((1.0 - q) ** 2 * error[0] / dt - damping * divergence_of(row.divergence, c))
    elif c.source == SOURCE_HS_ECS:
        error = (f.number_density_start[i] - c.n0_n) / c.n0_n
        rate = f.density_rate_start[i]
        compensation = ti.abs(error) * rate + ti.abs(rate) * error
        b = c.rho / (c.n0_n * dt) * (density_rate(state, nb, f, c, i) + compensation)
    else:
        gamma_r = c.gamma_r if c.t_osc <= 0.0 else ti.min(1.0, (dt / c.t_osc) ** 2)
        b = gamma_r * c.rho / (dt * dt) * source_deviation(state, nb, f, c, i)
    return b


@ti.kernel
def assemble(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float) -> ti.i32:
    """Fill the system A = ``f.system`` (diagonal, right-hand side, off-diagonal rows); zero the pressure of
    non-unknown rows.

    Two passes: the row starts by a serial prefix sum that gives each unknown row room for every entry it can
    have (its neighbour count, at most the row capacity); then each row from two visits of its neighbour list, the
    second with the list in cache: the diagonal with the entries j > i (and the damped source's n_s and divergence
    sum), then the entries j < i, each in neighbour order (so the matrix does not depend on the thread count). A row ends at ``row_end``, its unused room after
    it. Returns the unknown count.
    """
    c = f.const[None]
    A = f.system
    A.row_start[0] = 0
    A.bandwidth[None] = 0
    ti.loop_config(serialize=True)
    for i in range(state.active[None]):
        room = 0
        if f.flag[i] == UNKNOWN:
            room = ti.min(nb.neighbor_count[i], A.row_capacity)
        A.row_start[i + 1] = A.row_start[i] + room
    unknowns = 0
    for i in range(state.active[None]):
        start = A.row_start[i]
        A.upper_end[i] = start
        A.row_end[i] = start
        if f.flag[i] != UNKNOWN:
            A.diag[i] = 1.0
            A.rhs[i] = 0.0
            state.p[i] = 0.0
            state.p_solve[i] = 0.0
        else:
            unknowns += 1
            row = fold_neighbors(nb, i, _visit_diagonal_and_upper, state, f, c,
                                 RowSums(diagonal=c.alpha_c * c.rho / (dt * dt), next=start, smooth=0.0,
                                         divergence=0.0, neumann=0.0))
            A.diag[i] = row.diagonal
            A.upper_end[i] = row.next
            A.row_end[i] = fold_neighbors(nb, i, _visit_lower_entry, state, f, c, row.next)
            A.rhs[i] = source(state, nb, f, c, i, dt, row) + row.neumann
    return unknowns


@ti.kernel
def extrapolate_start(state: ti.template()):
    """The warm start of the solve: p_solve ← 2 p_solve − p_previous (linear in time), p_previous ← p_solve."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        p = state.p_solve[i]
        state.p_solve[i] = 2.0 * p - state.p_previous[i]
        state.p_previous[i] = p


@ti.kernel
def publish_pressure(state: ti.template(), clip: ti.i32):
    """p = the solution p_solve, negative values set to 0 when ``clip``."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        p = state.p_solve[i]
        if clip:
            p = ti.max(p, 0.0)
        state.p[i] = ti.cast(p, float)


@ti.func
def _visit_wall_extrapolation(state: ti.template(), f: ti.template(), c, i, j, acc):
    """acc += w_s (p_j + ρ g·(r_i − r_j), 1) for a fluid neighbour j of wall particle i within re_n."""
    if state.kind[j] == FLUID:
        d = state.x[i] - state.x[j]
        w = smooth_weight(distance_within(d, c.re_n), c.re_n)
        if w > 0.0:
            acc += w * ti.Vector([state.p[j] + c.rho * c.gravity.dot(d), 1.0])
    return acc


@ti.kernel
def extrapolate_wall_pressure(state: ti.template(), nb: ti.template(), f: ti.template()):
    """p_w = Σ_f w_s(r_wf) (p_f + ρ g·(r_w − r_f)) / Σ_f w_s(r_wf) for every mirrored wall particle w, over its fluid
    neighbours f within re_n (the bounded weight of ``operators.smooth_weight``; surface water with its p = 0): the
    pressure the water implies at the wall under the hydrostatic Neumann condition of the solve (the extrapolation of
    Adami, Hu & Adams 2012 for a fixed wall). 0 without water near it; negative values clipped with
    ``clip_negative_pressure``. Walls read only fluid pressures and write only their own: no race."""
    c = f.const[None]
    for i in range(state.active[None]):
        if f.flag[i] == MIRRORED:
            sums = fold_neighbors(nb, i, _visit_wall_extrapolation, state, f, c, ti.Vector([0.0, 0.0]))
            p = 0.0
            if sums[1] > 0.0:
                p = sums[0] / sums[1]
            if c.clip_negative:
                p = ti.max(p, 0.0)
            state.p[i] = p
