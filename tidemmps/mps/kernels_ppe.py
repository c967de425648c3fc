"""Number density, free-surface flags and the pressure Poisson equation (assembly and Krylov kernels).

PPE row i (fluid or wall, not surface), Koshizuka & Oka (1996) with artificial compressibility α_c
(physics.md §1.4), multiplied by −1 so that the matrix is symmetric positive definite:

    Σ_j a w_ij (p_i − p_j) + (α_c ρ/Δt²) p_i = γ_r (ρ/Δt²) (n*_i − n0)/n0,      a = 2d/(λ n0_l)

Surface neighbours enter with p_j = 0 (their coupling stays on the diagonal); dummy neighbours are dropped.
Rows of surface and dummy particles are the identity with zero right-hand side, so vectors span all particles.
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.mps.operators import DUMMY, EXCLUDED, SURFACE, UNKNOWN, weight


@ti.kernel
def compute_number_density(state: ti.template(), nb: ti.template(), f: ti.template()):
    """n*_i = Σ_j w(r_ij, re_n) over all neighbours; flag surface if n*_i < β n0 (KO96)."""
    c = f.const[None]
    for i in range(state.count):
        n = 0.0
        for k in range(nb.neighbor_count[i]):
            j = nb.neighbors[i, k]
            n += weight((state.x[j] - state.x[i]).norm(), c.re_n)
        f.number_density[i] = n
        if state.kind[i] == DUMMY:
            f.flag[i] = EXCLUDED
        elif n < c.beta * c.n0_n:
            f.flag[i] = SURFACE
        else:
            f.flag[i] = UNKNOWN


@ti.kernel
def assemble(state: ti.template(), nb: ti.template(), f: ti.template(), dt: float) -> ti.i32:
    """Fill diag, rhs and the compressed off-diagonal rows; zero the pressure of non-unknown rows.

    Three passes: count each row's entries (with diag and rhs), row starts by a serial prefix sum, fill the rows in
    neighbour order (so the matrix does not depend on the thread count). Returns the unknown count.
    """
    c = f.const[None]
    unknowns = 0
    for i in range(state.count):
        f.row_count[i] = 0
        if f.flag[i] != UNKNOWN:
            f.diag[i] = 1.0
            f.rhs[i] = 0.0
            state.p[i] = 0.0
        else:
            unknowns += 1
            diag = c.alpha_c * c.rho / (dt * dt)
            m = 0
            for k in range(nb.neighbor_count[i]):
                j = nb.neighbors[i, k]
                if state.kind[j] != DUMMY:
                    w = weight((state.x[j] - state.x[i]).norm(), c.re_l)
                    if w > 0.0:
                        diag += c.lap_coef * w
                        if f.flag[j] == UNKNOWN and m < f.row_capacity:
                            m += 1
            f.row_count[i] = m
            f.diag[i] = diag
            f.rhs[i] = c.gamma_r * c.rho / (dt * dt) * (f.number_density[i] - c.n0_n) / c.n0_n
    f.row_start[0] = 0
    ti.loop_config(serialize=True)
    for i in range(state.count):
        f.row_start[i + 1] = f.row_start[i] + f.row_count[i]
    for i in range(state.count):
        if f.flag[i] == UNKNOWN:
            m = f.row_start[i]
            end = f.row_start[i + 1]
            for k in range(nb.neighbor_count[i]):
                j = nb.neighbors[i, k]
                if state.kind[j] != DUMMY and f.flag[j] == UNKNOWN and m < end:
                    w = weight((state.x[j] - state.x[i]).norm(), c.re_l)
                    if w > 0.0:
                        f.csr_col[m] = j
                        f.csr_val[m] = -c.lap_coef * w
                        m += 1
    return unknowns


@ti.func
def row_product(f: ti.template(), vec: ti.template(), i):
    s = f.diag[i] * vec[i]
    for k in range(f.row_start[i], f.row_start[i + 1]):
        s += f.csr_val[k] * vec[f.csr_col[k]]
    return s


@ti.kernel
def cg_start(f: ti.template(), x: ti.template()) -> ti.types.vector(3, float):
    """r = b − A x, z = r/diag, d = z. Returns (r·z, b·b, r·r)."""
    rz = 0.0
    bb = 0.0
    rr = 0.0
    for i in range(f.count):
        r = f.rhs[i] - row_product(f, x, i)
        f.res[i] = r
        z = r / f.diag[i]
        f.zvec[i] = z
        f.dir[i] = z
        rz += r * z
        bb += f.rhs[i] * f.rhs[i]
        rr += r * r
    return ti.Vector([rz, bb, rr])


@ti.kernel
def cg_iterate(f: ti.template(), x: ti.template(), rz: float) -> ti.types.vector(2, float):
    """One preconditioned CG iteration in one launch: A d; x += α d; r −= α A d; z = r/diag; d = z + β d.

    Takes r·z of the previous iteration, returns (new r·z, r·r).
    """
    dad = 0.0
    for i in range(f.count):
        ad = row_product(f, f.dir, i)
        f.adir[i] = ad
        dad += f.dir[i] * ad
    alpha = 0.0
    if dad > 0.0:
        alpha = rz / dad
    rz_new = 0.0
    rr = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(f.count):
        x[i] += alpha * f.dir[i]
        r = f.res[i] - alpha * f.adir[i]
        f.res[i] = r
        z = r / f.diag[i]
        f.zvec[i] = z
        rz_new += r * z
        rr += r * r
    beta = 0.0
    if rz > 0.0:
        beta = rz_new / rz
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(f.count):
        f.dir[i] = f.zvec[i] + beta * f.dir[i]
    return ti.Vector([rz_new, rr])


@ti.kernel
def cg_solve_serial(f: ti.template(), x: ti.template(), tolerance_sq: float,
                    max_iterations: ti.i32) -> ti.types.vector(3, float):
    """The whole Jacobi-preconditioned CG in one launch, on one thread (the CPU path).

    On CPU the matrix-vector product is memory-bound: at 17k rows a serial product takes 0.32 ms and a 2-thread
    one 0.41 ms (thread dispatch), and a launch per iteration costs another ~30 µs. Each iteration is two passes:
    (1) x += α d, r −= α A d, z = r/diag with r·z and r·r; (2) A z row by row, fused with d = z + β d and
    A d = A z + β A d (the same recurrence as the matrix product, without a third pass) and d·A d.
    Stops when ‖r‖² ≤ tolerance² ‖b‖². Returns (iterations, ‖r‖², ‖b‖²).
    """
    rz = 0.0
    bb = 0.0
    rr = 0.0
    ti.loop_config(serialize=True)
    for i in range(f.count):
        r = f.rhs[i] - row_product(f, x, i)
        f.res[i] = r
        z = r / f.diag[i]
        f.zvec[i] = z
        f.dir[i] = z
        rz += r * z
        bb += f.rhs[i] * f.rhs[i]
        rr += r * r
    dad = 0.0
    ti.loop_config(serialize=True)
    for i in range(f.count):
        ad = row_product(f, f.dir, i)
        f.adir[i] = ad
        dad += f.dir[i] * ad
    iterations = 0
    while bb > 0.0 and rr > tolerance_sq * bb and iterations < max_iterations and rr == rr:
        alpha = 0.0
        if dad > 0.0:
            alpha = rz / dad
        rz_new = 0.0
        rr = 0.0
        for i in range(f.count):
            x[i] += alpha * f.dir[i]
            r = f.res[i] - alpha * f.adir[i]
            f.res[i] = r
            z = r / f.diag[i]
            f.zvec[i] = z
            rz_new += r * z
            rr += r * r
        iterations += 1
        if rr > tolerance_sq * bb:
            beta = 0.0
            if rz > 0.0:
                beta = rz_new / rz
            dad = 0.0
            for i in range(f.count):
                d = f.zvec[i] + beta * f.dir[i]
                ad = row_product(f, f.zvec, i) + beta * f.adir[i]
                f.dir[i] = d
                f.adir[i] = ad
                dad += d * ad
        rz = rz_new
    return ti.Vector([iterations, rr, bb])


@ti.kernel
def jacobi_sweep(f: ti.template(), x: ti.template(), omega: float):
    """x ← (1−ω) x + ω D⁻¹ (b − (A − D) x), through the scratch vector."""
    for i in range(f.count):
        off = 0.0
        for k in range(f.row_start[i], f.row_start[i + 1]):
            off += f.csr_val[k] * x[f.csr_col[k]]
        f.tmp[i] = (1.0 - omega) * x[i] + omega * (f.rhs[i] - off) / f.diag[i]
    for i in range(f.count):
        x[i] = f.tmp[i]


@ti.kernel
def residual_norms(f: ti.template(), x: ti.template()) -> ti.types.vector(2, float):
    """(‖b − A x‖², ‖b‖²)."""
    rr = 0.0
    bb = 0.0
    for i in range(f.count):
        r = f.rhs[i] - row_product(f, x, i)
        rr += r * r
        bb += f.rhs[i] * f.rhs[i]
    return ti.Vector([rr, bb])


@ti.kernel
def clip_negative(state: ti.template()):
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.count):
        state.p[i] = ti.max(state.p[i], 0.0)
