"""The pressure Poisson equation: number density and free-surface flags, the assembled system, the warm start.

PPE row i (fluid or wall, not surface), Koshizuka & Oka (1996) with artificial compressibility α_c
(docs/physics.md §1.4), multiplied by −1 so that the matrix is symmetric positive definite:

    Σ_j a w_ij (p_i − p_j) + (α_c ρ/Δt²) p_i = γ_r (ρ/Δt²) (n*_i − n0)/n0,      a = 2d/(λ n0_l)

γ_r fixed or (Δt/T)² (an oscillation time T: the density term ρ (n* − n0)/(n0 T²) is then Δt-independent,
docs/physics.md §1.4); or, with the mixed source of Tanaka & Masunaga (2010) (docs/physics.md §2.7, n* in place of nᵏ), right-hand
side (ρ/Δt) [γ (n*_i − n0)/(n0 Δt) − (1 − γ) ⟨∇·u*⟩_i], γ fixed or Δt/τ (a relaxation time τ: the density term
(ρ/(Δt τ)) (n* − n0)/n0 then moves the water by a Δt-independent velocity);
or, with the critically damped density source (``damped``, docs/physics.md §2.8), right-hand side
(ρ/Δt) [(1 − q)² (n*_i − n0)/(n0 Δt) − 2q(1 − q) ⟨∇·u*⟩_i], q = exp(−Δt/T): the density error then relaxes as a
critically damped oscillator of time constant T whatever the step;
or, with the higher-order source (HS, Khayyer & Gotoh 2009) and its error compensation (ECS, Khayyer & Gotoh
2011; docs/physics.md §2.2, §2.4), right-hand side (ρ/(n0 Δt)) [D*_i + |εᵏ_i| Dᵏ_i + |Dᵏ_i| εᵏ_i], where
D = Dn/Dt (``operators.density_rate``, at r*, u* or at the start of the step) and εᵏ = (nᵏ − n0)/n0.
Only the chosen source's terms run. In the density, mixed and damped sources (n* − n0)/n0 is the density error ε of
``operators.source_deviation``: the KO96 weight's by default, or with ``mps.source_weight = "smooth"`` that of the
bounded Wendland weight over re_l (docs/physics.md §2.9), which reads a disordered arrangement at its area.

Surface neighbours enter with p_j = 0 (their coupling stays on the diagonal); dummy neighbours are dropped.
Rows of surface and dummy particles are the identity with zero right-hand side, so vectors span all particles.
The system is solved by ``krylov.py``.
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.contract.kinds import DUMMY
from tidemmps.mps.operators import (
    EXCLUDED,
    SURFACE,
    UNKNOWN,
    density_rate,
    divergence,
    fold_neighbors,
    number_density,
    on_free_surface,
    source_deviation,
    weight,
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


@ti.func
def _visit_row_diagonal(state: ti.template(), f: ti.template(), c, i, j, acc):
    """acc = (diagonal, count of unknown neighbours): every non-dummy neighbour within re_l adds a w to the diagonal;
    the unknown ones (up to the row capacity) become entries."""
    if state.kind[j] != DUMMY:
        w = weight((state.x[j] - state.x[i]).norm(), c.re_l)
        if w > 0.0:
            acc[0] += _stored(f, c.lap_coef * w)
            if f.flag[j] == UNKNOWN and acc[1] < f.system.row_capacity:
                acc[1] += 1.0
    return acc


@ti.func
def _row_entry(state: ti.template(), f: ti.template(), c, i, j, m, upper: ti.template()):
    """Entry m of row i for an unknown, non-dummy neighbour j within re_l (while the row has room); returns the next."""
    A = f.system
    if state.kind[j] != DUMMY and f.flag[j] == UNKNOWN and m < A.row_start[i + 1]:
        w = weight((state.x[j] - state.x[i]).norm(), c.re_l)
        if w > 0.0:
            A.col[m] = j
            A.val[m] = ti.cast(-c.lap_coef * w, A.val.dtype)
            m += 1
            if ti.static(upper):
                ti.atomic_max(A.bandwidth[None], j - i)
    return m


@ti.func
def _visit_upper_entry(state: ti.template(), f: ti.template(), c, i, j, m):
    if j > i:
        m = _row_entry(state, f, c, i, j, m, True)
    return m


@ti.func
def _visit_lower_entry(state: ti.template(), f: ti.template(), c, i, j, m):
    if j < i:
        m = _row_entry(state, f, c, i, j, m, False)
    return m


@ti.func
def source(state: ti.template(), nb: ti.template(), f: ti.template(), c, i, dt):
    """The right-hand side b_i of the chosen source (module docstring)."""
    b = 0.0
    if c.source == SOURCE_MIXED:
        gamma = c.gamma_m if c.tau_m <= 0.0 else ti.min(1.0, dt / c.tau_m)
        b = c.rho / dt * (gamma * source_deviation(state, nb, f, c, i) / dt
                          - (1.0 - gamma) * divergence(state, nb, f, c, i))
    elif c.source == SOURCE_DAMPED:
        q = ti.exp(-dt / c.t_osc)
        b = c.rho / dt * ((1.0 - q) ** 2 * source_deviation(state, nb, f, c, i) / dt
                          - 2.0 * q * (1.0 - q) * divergence(state, nb, f, c, i))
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
    """Fill the system A = ``f.system`` (diagonal, right-hand side, compressed off-diagonal rows); zero the pressure
    of non-unknown rows.

    Three passes: count each row's entries (with diag and rhs), row starts by a serial prefix sum, fill the rows in
    neighbour order (so the matrix does not depend on the thread count). Returns the unknown count.
    """
    c = f.const[None]
    A = f.system
    unknowns = 0
    for i in range(state.active[None]):
        A.row_count[i] = 0
        if f.flag[i] != UNKNOWN:
            A.diag[i] = 1.0
            A.rhs[i] = 0.0
            state.p[i] = 0.0
            state.p_solve[i] = 0.0
        else:
            unknowns += 1
            row = fold_neighbors(nb, i, _visit_row_diagonal, state, f, c,
                                 ti.Vector([c.alpha_c * c.rho / (dt * dt), 0.0]))
            A.row_count[i] = ti.cast(row[1], ti.i32)
            A.diag[i] = row[0]
            A.rhs[i] = source(state, nb, f, c, i, dt)
    A.row_start[0] = 0
    A.bandwidth[None] = 0
    ti.loop_config(serialize=True)
    for i in range(state.active[None]):
        A.row_start[i + 1] = A.row_start[i] + A.row_count[i]
    for i in range(state.active[None]):  # the entries with j > i first, then j < i, each in neighbour order
        m = fold_neighbors(nb, i, _visit_upper_entry, state, f, c, A.row_start[i])
        A.upper_end[i] = m
        fold_neighbors(nb, i, _visit_lower_entry, state, f, c, m)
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
        state.p[i] = p
