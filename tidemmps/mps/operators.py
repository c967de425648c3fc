"""The pointwise MPS operators (``@ti.func``), composed by the kernels (``kernels_*.py``); docs/physics.md §1–2.

Every operator is a sum over the neighbour list of particle ``i``, written as a *visit* of one neighbour ``j``
folded over the list by :func:`fold_neighbors` (the one neighbour loop of the package). A visit has the signature
``visit(state, f, c, i, j, acc) -> acc``: ``state`` the particle fields (``particles.state.ParticleState``), ``f``
the solver's work fields (``mps.fields.MPSFields``), ``c`` the constants struct (``f.const[None]``, by value).
Each operator is tested on its own against a host evaluation (``tests/unit/test_pointwise_operators.py``); the
kernels that compose them in ``tests/unit/test_operators.py``.

Notation (docs/notation.md): ``re`` effective radius [m]; ``w`` the Koshizuka–Oka (1996) weight ``re/r − 1``;
``d = 2`` dimensions; surface flags ``UNKNOWN = 0`` (pressure solved), ``SURFACE = 1`` (Dirichlet p = 0),
``EXCLUDED = 2`` (dummy: in the number density only), ``MIRRORED = 3`` (a wall particle under ``mps.wall_pressure =
"mirrored"``: a Neumann neighbour of the pressure equation, its pressure extrapolated from the water after the solve).
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.contract.kinds import DUMMY, FLUID

UNKNOWN, SURFACE, EXCLUDED, MIRRORED = 0, 1, 2, 3
NEAR_BOUND = 1.000001  # distance_within takes the root below re² times this: loose enough for f32 and f64

@runtime.float_types
def _types() -> None:
    global GradientSums
    GradientSums = ti.types.struct(grad=ti.types.vector(2, float), moment=ti.types.matrix(2, 2, float))


@ti.func
def weight(r, re):
    """w(r) = re/r − 1 for 0 < r < re, else 0 (Koshizuka & Oka 1996)."""
    w = 0.0
    if 0.0 < r < re:
        w = re / r - 1.0
    return w


@ti.func
def distance_within(d, re):
    """|d| where it may be below ``re``, else ``re`` itself (which every weight and test of radius re reads as
    outside): the square root is taken only for a squared distance below re² (1 + 10⁻⁶), a bound loose enough in
    f32 and f64 that the exact test r < re still decides, as if |d| had been taken for every neighbour. Most of a
    list (radius r_e,l + skin) lies beyond r_e,n, and all of it beyond the collision distance."""
    r = re
    r2 = d.dot(d)
    if r2 < re * re * NEAR_BOUND:
        r = ti.sqrt(r2)
    return r


@ti.func
def smooth_weight(r, h):
    """w_s(r) = (1 − r/h)⁴ (1 + 4 r/h) for 0 < r < h, else 0: the 2-D Wendland (1995) C2 function without its
    normalisation (it cancels in n_s/n0_s); bounded at r = 0, so a disordered arrangement reads nearly the number
    density of its area (``source_deviation``)."""
    w = 0.0
    if 0.0 < r < h:
        q = r / h
        w = (1.0 - q) ** 4 * (1.0 + 4.0 * q)
    return w


@ti.func
def laplacian_weight(r, c):
    """The Laplacian's weight of a neighbour at r (the PPE's and the viscous term's, scaled by ``c.lap_coef``):
    KO96's w(r, re_l), or with the higher-order Laplacian (``c.hl``, Khayyer & Gotoh 2010) ∂²w/∂r² + (1/r) ∂w/∂r
    = 3 re_l/r³ for 0 < r < re_l, else 0 (docs/physics.md §2.3)."""
    w = 0.0
    if c.hl:
        if 0.0 < r < c.re_l:
            w = 3.0 * c.re_l / (r * r * r)
    else:
        w = weight(r, c.re_l)
    return w


@ti.func
def fold_neighbors(nb: ti.template(), i, visit: ti.template(), state: ti.template(), f: ti.template(), c, acc):
    """acc ← visit(state, f, c, i, j, acc) for every j in the neighbour list of i, in list order."""
    for k in range(nb.neighbor_count[i]):
        acc = visit(state, f, c, i, nb.neighbors[i, k], acc)
    return acc


# --- number density and its time derivative ---------------------------------------------------------------------
@ti.func
def _visit_number_density(state: ti.template(), f: ti.template(), c, i, j, acc):
    return acc + weight(distance_within(state.x[j] - state.x[i], c.re_n), c.re_n)


@ti.func
def number_density(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """n_i = Σ_j w(r_ij, re_n) over all neighbours (wall and dummy included)."""
    return fold_neighbors(nb, i, _visit_number_density, state, f, c, 0.0)


@ti.func
def _visit_smooth_number_density(state: ti.template(), f: ti.template(), c, i, j, acc):
    return acc + smooth_weight(distance_within(state.x[j] - state.x[i], c.re_l), c.re_l)


@ti.func
def smooth_density(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """n_s,i = Σ_j w_s(r_ij, re_l) over all neighbours (wall and dummy included), the smooth weight's number density."""
    return fold_neighbors(nb, i, _visit_smooth_number_density, state, f, c, 0.0)


@ti.func
def smooth_support_cut(n_s, c):
    """Whether a smooth number density n_s reads its support cut by the free surface: n_s < β n0_s (§2.9)."""
    return n_s < c.beta * c.n0_s


@ti.func
def on_free_surface(state: ti.template(), nb: ti.template(), f: ti.template(), c, i, n):
    """Whether particle i, of KO96 number density n = n*_i, is on the free surface: n < β n0 (KO96); with the smooth
    weight (``c.source_weight`` 1) also n_s,i < β n0_s, its smooth support cut by the surface (docs/physics.md
    §2.9). The smooth source does not hold the singular n at n0 in the bulk, where it then falls below β n0 on
    ~2 particles in 10⁴ per step; flagged, such a particle is a p = 0 point inside the water and the column's
    pressure drops around it. In the still tank the bulk's n_s stays within 1 % of n0_s; 99 % of the surface
    particles' lie below 0.94 n0_s."""
    surface = n < c.beta * c.n0_n
    if surface and c.source_weight == 1:
        surface = smooth_support_cut(smooth_density(state, nb, f, c, i), c)
    return surface


@ti.func
def density_error_of(n, n_s, c):
    """(ε, full) from a particle's KO96 number density n and, with the smooth weight, its smooth one n_s: the
    density error of ``source_deviation`` and 1 where it is the smooth weight's, its support full (n_s ≥ β n0_s),
    else 0 (the KO96 weight, or a support cut by the free surface)."""
    deviation = (n - c.n0_n) / c.n0_n
    full = 0.0
    if c.source_weight == 1 and not smooth_support_cut(n_s, c):
        deviation = n_s / c.n0_s - 1.0
        full = 1.0
    return ti.Vector([deviation, full])


@ti.func
def source_deviation(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """The density error ε_i of the PPE source: (n*_i − n0)/n0 with the KO96 weight (``c.source_weight`` 0); with
    the smooth weight of radius re_l (1), (n_s,i − n0_s)/n0_s where its support is full (n_s,i ≥ β n0_s; n0_s its
    sum on the initial lattice) and the KO96 error nearer the free surface (docs/physics.md §2.9). The singular
    weight reads a disordered arrangement as compressed (a neighbour at 0.87 l0 weighs 1.41 against 1.10 at l0),
    so the PPE expands it until n* = n0; the smooth one reads its area. Cut by the surface, the smooth support
    would read the top rows as expanded (the second row of a lattice by 3.2 %, against 0.8 % for the KO96 weight of
    re_n), and the PPE would compress them."""
    n_s = 0.0
    if c.source_weight == 1:
        n_s = smooth_density(state, nb, f, c, i)
    return density_error_of(f.number_density[i], n_s, c)[0]


@ti.func
def _visit_density_rate(state: ti.template(), f: ti.template(), c, i, j, acc):
    d = state.x[j] - state.x[i]
    r = d.norm()
    if 0.0 < r < c.re_n:
        acc -= c.re_n / (r * r * r) * d.dot(state.v[j] - state.v[i])
    return acc


@ti.func
def density_rate(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """(Dn/Dt)_i = Σ_j (∂w/∂r)(r_ij) r_ij·u_ij / r_ij = −Σ_j (r_e/r_ij³) r_ij·u_ij over the neighbours within r_e of
    the number density (docs/physics.md §2.2); negative where the neighbours move apart."""
    return fold_neighbors(nb, i, _visit_density_rate, state, f, c, 0.0)


# --- divergence and Laplacian -------------------------------------------------------------------------------------
@ti.func
def divergence_term(state: ti.template(), i, j, d, r, c):
    """Neighbour j's term of the divergence sum, (u_j − u_i)·r_ij w(r_ij, re_n) / r_ij², with d = r_j − r_i and r
    its ``distance_within`` a radius ≥ re_n (the assembly's visit shares it)."""
    term = 0.0
    w = weight(r, c.re_n)
    if w > 0.0:
        term = (state.v[j] - state.v[i]).dot(d) * w / d.dot(d)
    return term


@ti.func
def _visit_divergence(state: ti.template(), f: ti.template(), c, i, j, acc):
    d = state.x[j] - state.x[i]
    return acc + divergence_term(state, i, j, d, distance_within(d, c.re_n), c)


@ti.func
def divergence_of(total, c):
    """⟨∇·u⟩_i from its neighbour sum Σ_j ``divergence_term``: (d/n0) times it, d = 2."""
    return 2.0 / c.n0_n * total


@ti.func
def divergence(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """⟨∇·u⟩_i = (d/n0) Σ_j (u_j − u_i)·r_ij w(r_ij, re_n) / r_ij² over all neighbours (docs/physics.md §1.2)."""
    return divergence_of(fold_neighbors(nb, i, _visit_divergence, state, f, c, 0.0), c)


@ti.func
def _visit_velocity_laplacian(state: ti.template(), f: ti.template(), c, i, j, acc):
    r = distance_within(state.x[j] - state.x[i], c.re_l)
    return acc + (state.v[j] - state.v[i]) * laplacian_weight(r, c)


@ti.func
def velocity_laplacian_sum(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """Σ_j (u_j − u_i) w(r_ij, re_l) over all neighbours (w the ``laplacian_weight``): the Laplacian ⟨∇²u⟩_i is
    ``c.lap_coef`` (2d/(λ n0) for KO96's weight) times this (docs/physics.md §1.2)."""
    return fold_neighbors(nb, i, _visit_velocity_laplacian, state, f, c, ti.Vector([0.0, 0.0]))


# --- pressure gradient ---------------------------------------------------------------------------------------------
@ti.func
def _visit_minimum_pressure(state: ti.template(), f: ti.template(), c, i, j, acc):
    if state.kind[j] != DUMMY and distance_within(state.x[j] - state.x[i], c.re_n) < c.re_n:
        acc = ti.min(acc, state.p[j])
    return acc


@ti.func
def minimum_pressure(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """p̂_i = min(p_i, min_j p_j) over the non-dummy neighbours within re_n (Koshizuka et al. 1998)."""
    return fold_neighbors(nb, i, _visit_minimum_pressure, state, f, c, state.p[i])


@ti.func
def _visit_gradient(state: ti.template(), f: ti.template(), c, i, j, acc):
    if state.kind[j] != DUMMY:
        d = state.x[j] - state.x[i]
        r = distance_within(d, c.re_n)
        if r < c.re_n:
            r2 = d.dot(d)
            dp = state.p[j] - f.p_min[i]
            if c.cmps:
                dp = state.p[i] + state.p[j] - f.p_min[i] - f.p_min[j]
            w = weight(r, c.re_n)
            acc.grad += dp / r2 * d * w
            acc.moment += w / r2 * d.outer_product(d)
    return acc


@ti.func
def gradient_sums(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """Over the non-dummy neighbours within re_n: ``grad`` = Σ_j Δp_ij r_ij w / r² with Δp_ij = p_j − p̂_i (KO98) or
    (p_i + p_j) − (p̂_i + p̂_j) (CMPS, Khayyer & Gotoh 2008), and ``moment`` M = Σ_j w r_ij ⊗ r_ij / r²."""
    zero = GradientSums(grad=ti.Vector([0.0, 0.0]), moment=ti.Matrix([[0.0, 0.0], [0.0, 0.0]]))
    return fold_neighbors(nb, i, _visit_gradient, state, f, c, zero)


@ti.func
def pressure_gradient(sums, c, below_surface, min_determinant):
    """⟨∇p⟩_i from its ``gradient_sums``: (d/n0) grad, or with the gradient correction (Khayyer & Gotoh 2011,
    ``c.gc``) M⁻¹ grad below the free surface where det M exceeds ``min_determinant`` × the full lattice's (n0/2)².

    M⁻¹ Σ … is exact for linear fields on any arrangement; on the lattice M = (n0/d) I, the plain normalisation.
    """
    scaled = (2.0 / c.n0_n) * sums.grad
    half = 0.5 * c.n0_n
    if c.gc and below_surface and sums.moment.determinant() > min_determinant * half * half:
        scaled = sums.moment.inverse() @ sums.grad
    return scaled


# --- collision -------------------------------------------------------------------------------------------------------
@ti.func
def _visit_collision(state: ti.template(), f: ti.template(), c, i, j, acc):
    d = state.x[j] - state.x[i]
    reach = c.coll_dist if state.kind[j] == FLUID else c.coll_dist_wall
    r = distance_within(d, reach)
    if 0.0 < r < reach:
        n = d / r
        approach = (state.v[j] - state.v[i]).dot(n)
        if approach < 0.0:
            share = 0.5 if state.kind[j] == FLUID else 1.0
            acc += share * (1.0 + c.coll_e) * approach * n
    return acc


@ti.func
def collision_impulse(state: ti.template(), nb: ti.template(), f: ti.template(), c, i):
    """Δu_i of the inelastic collision model (docs/physics.md §1.6): for every neighbour that approaches closer than
    the collision distance (``c.coll_dist`` for a fluid partner, ``c.coll_dist_wall`` for a wall or dummy one),
    (1+e)/2 (u_ij·n) n from a fluid partner, (1+e)(u_ij·n) n from a wall (infinite mass)."""
    return fold_neighbors(nb, i, _visit_collision, state, f, c, ti.Vector([0.0, 0.0]))
