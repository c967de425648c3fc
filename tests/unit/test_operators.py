"""MPS operators on the initial lattice of real scenes: n0 and λ against docs/physics.md §1.1, number density, the
PPE Laplacian (exact for quadratic fields in the interior), the pressure gradient (KO96 exact for linear fields)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import build_scene, load_named_scene
from scipy.spatial import cKDTree
from tolerances import (
    HOST_KERNEL_REL,
    LATTICE_EXACT_REL,
    PHYSICS_TABLE_ABS,
    SMOOTH_LATTICE_INTEGRAL_REL,
    STORED_WEIGHT_REL,
)

from tidemmps.contract.kinds import DUMMY, FLUID
from tidemmps.mps import kernels_explicit as E
from tidemmps.mps import kernels_ppe as P
from tidemmps.mps.lattice_constants import lattice_constants
from tidemmps.mps.operators import EXCLUDED, SURFACE, UNKNOWN
from tidemmps.scene.build import build_simulation

SPACING = 0.01  # [m]
BOX = 0.4  # [m] side of the enclosed water square: 40 × 40 particles
DT = 1.0e-3  # [s]
DENSITY = 1000.0  # [kg/m³], the scene default
SEED = 7


# --- n0 and λ ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "radius, neighbours, n0, lam_over_l0_sq, lap_coef_l0_sq",
    [(2.1, 12, 6.5397, 1.3884, 0.4406), (3.1, 28, 18.9764, 2.4485, 0.0861), (4.0, 44, 35.6092, 3.7071, 0.0303)],
)
@pytest.mark.parametrize("l0", [1.0, 0.00365])
def test_lattice_constants_match_the_physics_table(radius, neighbours, n0, lam_over_l0_sq, lap_coef_l0_sq, l0):
    c = lattice_constants(radius, l0)
    assert c.neighbours == neighbours
    assert c.re == pytest.approx(radius * l0, rel=LATTICE_EXACT_REL)
    assert c.n0 == pytest.approx(n0, abs=PHYSICS_TABLE_ABS)
    assert c.lam / l0**2 == pytest.approx(lam_over_l0_sq, abs=PHYSICS_TABLE_ABS)
    assert 2 * 2 / (c.lam * c.n0) * l0**2 == pytest.approx(lap_coef_l0_sq, abs=PHYSICS_TABLE_ABS)


@pytest.mark.parametrize("radius, unnormalised", [(2.1, 8.505), (3.1, 7.427), (4.0, 6.707)])
def test_the_higher_order_laplacian_needs_its_lattice_normalisation(radius, unnormalised):
    """Khayyer & Gotoh's (2010) Laplacian as published, (1/n0) Σ 3 r_e/r³ φ_ij, reads ∇²|r|² = 4 on the lattice as
    8.505, 7.427 and 6.707 at r_e = 2.1, 3.1 and 4.0 l0 (docs/physics.md §2.3, which rounds them to 8.51, 7.43 and
    6.71; summed over the lattice's 12, 28 and 44 neighbours by a loop of its own, not this code); the normalised coefficient 2d / Σ r² w_L makes it 4, and KO96's rule gives its 2d/(λ n0)."""
    l0 = 0.01
    c = lattice_constants(radius, l0)
    assert c.higher_order_moment / c.n0 == pytest.approx(unnormalised, abs=0.0005)
    assert c.laplacian_coefficient("higher_order") * c.higher_order_moment == pytest.approx(4.0, rel=LATTICE_EXACT_REL)
    assert c.laplacian_coefficient("ko96") == pytest.approx(4.0 / (c.lam * c.n0), rel=LATTICE_EXACT_REL)


@pytest.mark.parametrize("radius", [3.1, 4.0])
def test_the_smooth_lattice_sum_is_the_area_integral_of_its_weight(radius):
    """The lattice sum n0_s of the smooth source weight (mps.source_weight = "smooth"), with the particle's own
    w_s(0) = 1, is the plane integral ∫ (1 − r/h)⁴ (1 + 4r/h) dA = π h²/7 per l0²: a lattice of any spacing reads
    the density of its area."""
    l0 = 0.01
    c = lattice_constants(radius, l0)
    assert (c.n0_smooth + 1.0) * l0**2 == pytest.approx(math.pi * (radius * l0) ** 2 / 7.0,
                                                        rel=SMOOTH_LATTICE_INTEGRAL_REL)


# --- scenes ------------------------------------------------------------------------------------------------
def enclosed_box_scene(gradient: str, *overrides: str):
    """A 40 × 40 water square closed by walls on all four sides: no free surface, every fluid particle full.

    Zero gravity and zero compressibility: the prepare step moves nothing and A is the bare Laplacian. The source
    is KO96's density source with its weight, whatever the defaults, unless ``overrides`` set others.
    """
    return build_scene(
        overrides=[f"mps.gradient={gradient}", 'mps.source="density"', 'mps.source_weight="ko96"', *overrides],
        domain={"x_min": 0.0, "x_max": BOX, "z_min": 0.0, "z_max": BOX},
        physics={"gravity": 0.0},
        mps={"particle_spacing": SPACING, "compressibility": 0.0},
        fluid=[{"kind": "box", "x_min": 0.0, "x_max": BOX, "z_min": 0.0, "z_max": BOX}],
        wall=[{"kind": "polyline", "points": [[0.0, BOX], [0.0, 0.0], [BOX, 0.0], [BOX, BOX], [0.0, BOX]]}],
    )


class Prepared:
    """A solver whose PPE is assembled on the initial lattice, with host copies of its state and system."""

    def __init__(self, scene):
        self.solver = build_simulation(scene).stage("fluid")
        s = self.solver
        self.x0 = s.state.x.to_numpy().copy()
        s.prepare_pressure_system(DT)
        self.x = s.state.x.to_numpy().copy()
        self.kind = s.state.kind.to_numpy()
        self.flag = s.fields.flag.to_numpy()
        self.number_density = s.fields.number_density.to_numpy()
        self.A, self.b = s.assembled_system()

    def restore(self) -> None:
        """Put back positions, zero velocity and pressure (after a test ran ``correct``)."""
        s = self.solver
        s.state.x.from_numpy(self.x)
        s.state.v.fill(0.0)
        s.state.p.fill(0.0)


_prepared: dict[str, Prepared] = {}


@pytest.fixture(scope="module", params=["ko96", "cmps"])
def box(request) -> Prepared:
    if request.param not in _prepared:
        _prepared[request.param] = Prepared(enclosed_box_scene(request.param))
    return _prepared[request.param]


@pytest.fixture(scope="module")
def ko96_box() -> Prepared:
    if "ko96" not in _prepared:
        _prepared["ko96"] = Prepared(enclosed_box_scene("ko96"))
    return _prepared["ko96"]


@pytest.fixture(scope="module", params=["ko96", "higher_order"])
def laplacian_box(request) -> Prepared:
    """The box with each Laplacian (``mps.laplacian``): KO96's weight, or the higher-order one of Khayyer & Gotoh
    (2010) with its lattice normalisation (docs/physics.md §2.3)."""
    key = f"laplacian={request.param}"
    if key not in _prepared:
        _prepared[key] = Prepared(enclosed_box_scene("ko96", f'mps.laplacian="{request.param}"'))
    return _prepared[key]


def pairs_within(x: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, j, |x_j − x_i|) for every ordered pair i ≠ j closer than ``radius`` (brute force through a k-d tree)."""
    tree = cKDTree(x)
    pairs = tree.query_pairs(radius, output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    d = np.linalg.norm(x[j] - x[i], axis=1)
    keep = d < radius
    return i[keep], j[keep], d[keep]


def weight(r: np.ndarray, re: float) -> np.ndarray:
    return np.where((r > 0) & (r < re), re / np.maximum(r, 1e-300) - 1.0, 0.0)


def test_prepare_step_moved_nothing(box):
    """Guard on the fixture: zero gravity and zero velocity leave the lattice where it was."""
    np.testing.assert_array_equal(box.x, box.x0)


# --- number density and surface flags ---------------------------------------------------------------------
def test_number_density_is_n0_for_every_fluid_particle_of_the_enclosed_box(ko96_box):
    b = ko96_box
    n0 = b.solver.const_n.n0
    fluid = b.kind == FLUID
    assert fluid.sum() == round(BOX / SPACING) ** 2
    np.testing.assert_allclose(b.number_density[fluid], n0, rtol=LATTICE_EXACT_REL, atol=0)
    assert np.all(b.flag[fluid] == UNKNOWN)
    assert np.all(b.flag[b.kind == DUMMY] == EXCLUDED)


def test_number_density_equals_the_host_sum_for_every_particle(ko96_box):
    b = ko96_box
    re = b.solver.const_n.re
    i, j, d = pairs_within(b.x, re)
    expected = np.bincount(i, weights=weight(d, re), minlength=len(b.x))
    np.testing.assert_allclose(b.number_density, expected, rtol=HOST_KERNEL_REL, atol=0)


@pytest.fixture(scope="module")
def dam_break_lattice():
    """The coarse dam break's initial lattice with n* and flags computed on it (no predictor step)."""
    scene = load_named_scene("dam_break", ["mps.particle_spacing=0.0073"])
    s = build_simulation(scene).stage("fluid")
    P.compute_number_density(s.state, s.neighbors, s.fields)
    return scene, s.state.x.to_numpy(), s.state.kind.to_numpy(), s.fields.number_density.to_numpy(), \
        s.fields.flag.to_numpy(), s.const_n


def test_dam_break_interior_density_is_n0_and_only_the_free_edges_are_surface(dam_break_lattice):
    scene, x, kind, n, flag, cn = dam_break_lattice
    l0 = scene.mps.particle_spacing
    region = scene.fluid[0]
    fluid = kind == FLUID
    full = fluid & (x[:, 0] + cn.re < region.x_max) & (x[:, 1] + cn.re < region.z_max)
    assert full.sum() == (round(region.x_max / l0) - 2) * (round(region.z_max / l0) - 2)
    np.testing.assert_allclose(n[full], cn.n0, rtol=LATTICE_EXACT_REL, atol=0)
    # the top row and the right column of the column of water (n*/n0 ≈ 0.68) are free surface; the second row
    # from the top misses one site at 2 l0 (n*/n0 ≈ 0.992 > β) and is not
    edge = fluid & ((x[:, 0] > region.x_max - l0) | (x[:, 1] > region.z_max - l0))
    assert np.all(flag[edge] == SURFACE)
    assert np.all(flag[fluid & ~edge] == UNKNOWN)


# --- Laplacian (the PPE operator with α_c = 0) ------------------------------------------------------------
def full_laplacian_rows(b: Prepared) -> np.ndarray:
    """Fluid rows whose whole r_e,l lattice disc is present, non-dummy and unknown (so A holds all of it)."""
    cl = b.solver.const_l
    i, j, _ = pairs_within(b.x, cl.re)
    usable = (b.kind[j] != DUMMY) & (b.flag[j] == UNKNOWN)
    count = np.bincount(i[usable], minlength=len(b.x))
    spoiled = np.bincount(i[~usable], minlength=len(b.x)) > 0
    return np.flatnonzero((b.kind == FLUID) & (b.flag == UNKNOWN) & (count == cl.neighbours) & ~spoiled)


def test_full_rows_are_the_interior(ko96_box):
    """Guard: only the outermost fluid ring sees a dummy (at exactly 3 l0 < r_e,l); all other rows are full."""
    rows = full_laplacian_rows(ko96_box)
    assert len(rows) == (round(BOX / SPACING) - 2) ** 2
    system = ko96_box.solver.fields.system
    row_count = system.row_end.to_numpy() - system.row_start.to_numpy()[:-1]
    assert np.all(row_count[rows] == ko96_box.solver.const_l.neighbours)


def test_the_higher_order_laplacian_has_its_published_weight(laplacian_box):
    """The off-diagonal entries of a full row are −a w(r) with w = r_e/r − 1 (KO96) or 3 r_e/r³ (Khayyer & Gotoh
    2010), a = 2d / Σ r² w on the lattice: each entry over the row's nearest-neighbour entry follows the weight's
    own ratio, and the diagonal is their sum."""
    b = laplacian_box
    higher = b.solver.settings.laplacian == "higher_order"
    re = b.solver.const_l.re
    row = full_laplacian_rows(b)[0]
    start, end = b.A.indptr[row], b.A.indptr[row + 1]
    columns, values = b.A.indices[start:end], b.A.data[start:end]
    off = columns != row
    r = np.linalg.norm(b.x[columns[off]] - b.x[row], axis=1)
    w = 3.0 * re / r**3 if higher else re / r - 1.0
    nearest = np.argmin(r)
    np.testing.assert_allclose(values[off] / values[off][nearest], w / w[nearest], rtol=STORED_WEIGHT_REL)
    np.testing.assert_allclose(-values[off].sum(), b.A.diagonal()[row], rtol=STORED_WEIGHT_REL)


def test_full_rows_have_the_lattice_diagonal(ko96_box):
    """With α_c = 0 the diagonal is a Σ w = (2d/(λ n0)) n0 = 4/λ."""
    b = ko96_box
    rows = full_laplacian_rows(b)
    diag = b.A.diagonal()[rows]
    np.testing.assert_allclose(diag, 4.0 / b.solver.const_l.lam, rtol=STORED_WEIGHT_REL, atol=0)


@pytest.mark.parametrize(
    "field, laplacian",
    [
        (lambda x, z: x**2 + 2 * z**2 + x * z, 6.0),
        (lambda x, z: x**2 - z**2, 0.0),
        (lambda x, z: 3 * x - 5 * z + 7, 0.0),
    ],
    ids=["x2+2z2+xz", "x2-z2", "linear"],
)
def test_laplacian_of_a_quadratic_is_exact_in_the_interior(laplacian_box, field, laplacian):
    """A is −⟨∇²⟩ on unknown rows (α_c = 0): (A p)_i = −∇²p exactly on the lattice for quadratic p, up to the
    round-off of the f32-stored weights; for the higher-order Laplacian through its lattice normalisation (without
    it, 3 r_e/r³ over n0 reads 7.427 for ∇²|r|² = 4 at r_e = 3.1 l0)."""
    b = laplacian_box
    rows = full_laplacian_rows(b)
    p = field(b.x[:, 0], b.x[:, 1])
    got = (b.A @ p)[rows]
    scale = (abs(b.A) @ np.abs(p))[rows]  # size of the terms that cancel: round-off is relative to this
    error = np.abs(got + laplacian)
    worst = np.argmax(error / scale)
    assert np.all(error <= STORED_WEIGHT_REL * scale), (
        f"row {rows[worst]} at {b.x[rows[worst]]}: (A p) = {got[worst]:.12g}, expected {-laplacian:g}")


# --- pressure gradient ----------------------------------------------------------------------------------
def run_correction(b: Prepared, p: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
    """Write p (and positions x, default the lattice), run p̂ and the correction from zero velocity; return Δu
    of every particle and restore the state."""
    s = b.solver
    try:
        s.state.x.from_numpy(b.x if x is None else x)
        s.state.v.fill(0.0)
        s.state.p.from_numpy(p)
        E.compute_minimum_pressure(s.state, s.neighbors, s.fields)
        E.correct(s.state, s.neighbors, s.fields, DT)
        return s.state.v.to_numpy()
    finally:
        b.restore()


def host_velocity_change(b: Prepared, p: np.ndarray, cmps: bool, x: np.ndarray | None = None) -> np.ndarray:
    """−Δt/ρ ⟨∇p⟩_i for fluid particles by docs/physics.md §1.2 (KO96 with p̂) or §2.1 (CMPS), on the host, with
    the gradient correction of §2.5 (M⁻¹ for the d/n0 normalisation) where the scene asks for it."""
    cn = b.solver.const_n
    x = b.x if x is None else x
    non_dummy = b.kind != DUMMY
    i, j, d = pairs_within(x, cn.re)
    keep = non_dummy[j]
    i, j, d = i[keep], j[keep], d[keep]
    p_min = p.copy()
    np.minimum.at(p_min, i, p[j])
    dp = p[j] - p_min[i]
    if cmps:
        dp = p[i] + p[j] - p_min[i] - p_min[j]
    rij = x[j] - x[i]
    w = weight(d, cn.re)
    terms = (dp * w / d**2)[:, None] * rij
    grad = np.zeros_like(x)
    np.add.at(grad, i, terms)
    scaled = (2.0 / cn.n0) * grad
    if b.solver.settings.gradient_correction:
        moment = np.zeros((len(x), 2, 2))
        np.add.at(moment, i, (w / d**2)[:, None, None] * rij[:, :, None] * rij[:, None, :])
        corrected = (b.flag == UNKNOWN) & (np.linalg.det(moment) > E.GC_MIN_DETERMINANT * (0.5 * cn.n0) ** 2)
        scaled[corrected] = np.linalg.solve(moment[corrected], grad[corrected][:, :, None])[:, :, 0]
    dv = -DT / DENSITY * scaled
    dv[b.kind != FLUID] = 0.0
    return dv


def test_gradient_scheme_comes_from_the_scene(box):
    scheme = box.solver.settings.gradient
    assert box.solver.fields.const[None].cmps == int(scheme == "cmps")


def test_gradient_kernel_equals_the_documented_formula(box):
    """On a non-linear, noisy pressure both schemes equal a host evaluation of their formula, particle by particle."""
    rng = np.random.default_rng(SEED)
    x, z = box.x[:, 0], box.x[:, 1]
    p = 1e4 * (x**2 + 2 * z**2 + x * z) + 50.0 * rng.standard_normal(len(x))
    dv = run_correction(box, p)
    expected = host_velocity_change(box, p, cmps=box.solver.settings.gradient == "cmps")
    scale = np.abs(expected).max()
    assert scale > 0
    np.testing.assert_allclose(dv, expected, rtol=0, atol=HOST_KERNEL_REL * scale)


LINEAR_GRADIENT = np.array([3.0, -5.0])  # ∇p [Pa/m] of p = 3 x − 5 z + 7


def linear_pressure(x: np.ndarray) -> np.ndarray:
    return LINEAR_GRADIENT[0] * x[:, 0] + LINEAR_GRADIENT[1] * x[:, 1] + 7.0


def test_ko96_gradient_of_a_linear_field_is_exact(ko96_box):
    """Every fluid particle of the enclosed box has its whole r_e,n disc in fluid or WALL (the first dummy is
    3 l0 away), so the KO96 gradient with p̂ is exact: Δu = −Δt/ρ ∇p, walls included in the sum."""
    b = ko96_box
    dv = run_correction(b, linear_pressure(b.x))
    fluid = b.kind == FLUID
    expected = -DT / DENSITY * LINEAR_GRADIENT
    scale = np.abs(expected).max()
    np.testing.assert_allclose(dv[fluid], np.broadcast_to(expected, dv[fluid].shape), rtol=0,
                               atol=LATTICE_EXACT_REL * scale)
    np.testing.assert_array_equal(dv[~fluid], 0.0)


JITTER = 0.1  # [l0] random displacement of every fluid particle: well inside the Verlet skin (0.3 l0)


def jittered(b: Prepared, rng) -> np.ndarray:
    x = b.x.copy()
    fluid = b.kind == FLUID
    x[fluid] += JITTER * SPACING * rng.uniform(-1.0, 1.0, (fluid.sum(), 2))
    return x


def test_corrected_gradient_equals_the_documented_formula_on_disordered_particles(ko96_box):
    rng = np.random.default_rng(SEED)
    x = jittered(ko96_box, rng)
    p = 1e4 * (x[:, 0] ** 2 + 2 * x[:, 1] ** 2 + x[:, 0] * x[:, 1]) + 50.0 * rng.standard_normal(len(x))
    dv = run_correction(ko96_box, p, x)
    expected = host_velocity_change(ko96_box, p, cmps=False, x=x)
    np.testing.assert_allclose(dv, expected, rtol=0, atol=HOST_KERNEL_REL * np.abs(expected).max())


STRAIN = np.array([[1.06, 0.04], [0.0, 0.97]])  # an affine map of the whole box: stretch and shear


def test_corrected_gradient_of_a_linear_field_is_exact_on_strained_particles(ko96_box):
    """Khayyer & Gotoh (2011), docs/physics.md §2.5. Mapping every particle by one affine map keeps each neighbourhood
    point-symmetric (so the p̂ term Σ r w / r² still vanishes) but makes it anisotropic: the plain d/n0
    normalisation then errs for a linear field, and M⁻¹ with M = Σ w r⊗r / r² is exact."""
    b = ko96_box
    assert b.solver.settings.gradient_correction
    x = b.x @ STRAIN.T
    fluid = b.kind == FLUID
    dv = run_correction(b, linear_pressure(x), x)
    expected = -DT / DENSITY * LINEAR_GRADIENT
    scale = np.abs(expected).max()
    np.testing.assert_allclose(dv[fluid], np.broadcast_to(expected, dv[fluid].shape), rtol=0,
                               atol=LATTICE_EXACT_REL * scale)
    b.solver.fields.const[None].gc = 0
    try:
        plain = run_correction(b, linear_pressure(x), x)
    finally:
        b.solver.fields.const[None].gc = 1
    assert np.abs(plain[fluid] - expected).max() > 0.02 * scale


@pytest.fixture(scope="module")
def cmps_box() -> Prepared:
    if "cmps" not in _prepared:
        _prepared["cmps"] = Prepared(enclosed_box_scene("cmps"))
    return _prepared["cmps"]


def test_cmps_gradient_of_a_linear_field_vanishes_in_the_interior(cmps_box):
    """Khayyer & Gotoh's pair term (p_i + p_j) − (p̂_i + p̂_j) (docs/physics.md §1.4) with p̂ the neighbourhood minimum:
    for linear p, p − p̂ is the same constant M at every particle whose neighbours all have full discs, so the
    antisymmetric sum of 2M r_ij w / r² vanishes on the lattice — CMPS is *not* exact for a linear pressure.
    This pins that property; particles within 2 r_e,n of the walls (where p̂ of a WALL misses its dummies) do move.
    """
    b = cmps_box
    dv = run_correction(b, linear_pressure(b.x))
    cn = b.solver.const_n
    tree = cKDTree(b.x[b.kind != FLUID])
    to_solid, _ = tree.query(b.x)
    fluid = b.kind == FLUID
    interior = fluid & (to_solid > 2 * cn.re)
    near_wall = fluid & ~interior
    scale = DT / DENSITY * np.abs(LINEAR_GRADIENT).max()
    assert interior.sum() > 1000
    np.testing.assert_allclose(dv[interior], 0.0, rtol=0, atol=LATTICE_EXACT_REL * scale)
    assert np.abs(dv[near_wall]).max() > LATTICE_EXACT_REL * scale  # well above round-off: ~0.5 scale


# --- mixed source (Tanaka & Masunaga 2010) ------------------------------------------------------------------
DIVERGENCE = (0.6, 0.3)  # [1/s] u = (a (x − x_c), b (z − z_c)): ∇·u = a + b


def test_mixed_source_is_the_velocity_divergence_plus_the_weighted_density_deviation():
    """docs/physics.md §2.7 with n* in the density term: b_i = ρ/Δt [γ (n*_i − n0)/(n0 Δt) − (1 − γ) ⟨∇·u*⟩_i],
    the divergence by the MPS operator (d/n0) Σ (u_j − u_i)·r_ij w / r² at r*, u*; exact in the interior for a
    linear field on the (very slightly strained) lattice."""
    gamma = 0.03
    scene = enclosed_box_scene("ko96", 'mps.source="mixed"', f"mps.density_weight={gamma}")
    solver = build_simulation(scene).stage("fluid")
    x = solver.state.x.to_numpy()
    kind = solver.state.kind.to_numpy()
    v = np.zeros_like(x)
    fluid = kind == FLUID
    v[fluid] = np.array(DIVERGENCE) * (x[fluid] - 0.5 * BOX)
    solver.state.v.from_numpy(v)
    solver.prepare_pressure_system(DT)
    x, v = solver.state.x.to_numpy(), solver.state.v.to_numpy()
    flag, n = solver.fields.flag.to_numpy(), solver.fields.number_density.to_numpy()
    _, b = solver.assembled_system()
    cn = solver.const_n
    i, j, d = pairs_within(x, cn.re)
    div = np.zeros(len(x))
    np.add.at(div, i, np.einsum("ij,ij->i", v[j] - v[i], x[j] - x[i]) * weight(d, cn.re) / d**2)
    div *= 2.0 / cn.n0
    rows = flag == UNKNOWN
    expected = DENSITY / DT * (gamma * (n - cn.n0) / cn.n0 / DT - (1.0 - gamma) * div)
    np.testing.assert_allclose(b[rows], expected[rows], rtol=0, atol=HOST_KERNEL_REL * np.abs(expected[rows]).max())
    interior = rows & fluid & (np.abs(x - 0.5 * BOX).max(axis=1) < 0.5 * BOX - 4 * SPACING)
    np.testing.assert_allclose(div[interior], sum(DIVERGENCE), rtol=1e-2)


@pytest.mark.parametrize("dt", [DT, 0.5 * DT])
def test_a_relaxation_time_makes_the_mixed_source_weight_dt_over_tau(dt):
    """mps.density_relaxation_time τ: the mixed source with γ = Δt/τ at every step, the same right-hand side as a
    fixed density_weight of Δt/τ (docs/physics.md §2.7), at either Δt."""
    tau = 50.0 * DT

    def rhs(*overrides):
        scene = enclosed_box_scene("ko96", 'mps.source="mixed"', *overrides)
        solver = build_simulation(scene).stage("fluid")
        x = solver.state.x.to_numpy()
        v = np.zeros_like(x)
        v[:] = np.array(DIVERGENCE) * (x - 0.5 * BOX)
        solver.state.v.from_numpy(v)
        solver.prepare_pressure_system(dt)
        return solver.assembled_system()[1]

    relaxed = rhs(f"mps.density_relaxation_time={tau}", "mps.density_weight=0.5")  # the weight is not used
    fixed = rhs(f"mps.density_weight={dt / tau}")
    assert np.abs(fixed).max() > 0
    np.testing.assert_allclose(relaxed, fixed, rtol=1e-12, atol=1e-12 * np.abs(fixed).max())


# --- HS + ECS source (Khayyer & Gotoh 2009, 2011) -------------------------------------------------------------
START_JITTER = 0.05  # [l0] standard deviation of the fluid's start positions about the lattice: εᵏ of both signs
START_SPEED = 0.05  # [m/s] of the random start velocities: Dn/Dt of both signs (the ECS terms act where
# the density error and its rate agree in sign and vanish where they do not)
FD_STEP = 1e-6  # [s] central difference of n(x + δt u) for the time derivative of the number density


def host_number_density(x: np.ndarray, re: float) -> np.ndarray:
    i, _, d = pairs_within(x, re)
    n = np.zeros(len(x))
    np.add.at(n, i, weight(d, re))
    return n


def host_density_rate(x: np.ndarray, v: np.ndarray, re: float) -> np.ndarray:
    """docs/physics.md §2.2: Dn/Dt_i = −Σ_j (r_e/r_ij³) r_ij·u_ij."""
    i, j, d = pairs_within(x, re)
    rate = np.zeros(len(x))
    np.add.at(rate, i, -re / d**3 * np.einsum("ij,ij->i", x[j] - x[i], v[j] - v[i]))
    return rate


def test_hs_ecs_source_is_the_time_derivative_of_n_plus_the_compensating_terms():
    """b_i = ρ/(n0 Δt) [D*_i + |εᵏ_i| Dᵏ_i + |Dᵏ_i| εᵏ_i] (docs/physics.md §2.2, §2.4), D at r*, u* and at the start of
    the step; and the kernel's Dn/Dt is the time derivative of the number density (a central difference)."""
    scene = enclosed_box_scene("ko96", 'mps.source="hs_ecs"')
    solver = build_simulation(scene).stage("fluid")
    x = solver.state.x.to_numpy()
    fluid = solver.state.kind.to_numpy() == FLUID
    rng = np.random.default_rng(SEED)
    x[fluid] += START_JITTER * SPACING * rng.standard_normal((fluid.sum(), 2))
    v = np.zeros_like(x)
    v[fluid] = START_SPEED * rng.standard_normal((fluid.sum(), 2))
    solver.state.x.from_numpy(x)
    solver.state.v.from_numpy(v)
    solver.prepare_pressure_system(DT)
    cn = solver.const_n
    rate_start = solver.fields.density_rate_start.to_numpy()
    n_start = solver.fields.number_density_start.to_numpy()
    np.testing.assert_allclose(n_start, host_number_density(x, cn.re), rtol=HOST_KERNEL_REL)
    np.testing.assert_allclose(rate_start, host_density_rate(x, v, cn.re), rtol=0,
                               atol=HOST_KERNEL_REL * np.abs(rate_start).max())
    difference = (host_number_density(x + FD_STEP * v, cn.re) - host_number_density(x - FD_STEP * v, cn.re)) / (
        2 * FD_STEP)
    np.testing.assert_allclose(rate_start, difference, rtol=0, atol=1e-6 * np.abs(rate_start).max())

    x_star, v_star = solver.state.x.to_numpy(), solver.state.v.to_numpy()
    rows = solver.fields.flag.to_numpy() == UNKNOWN
    _, b = solver.assembled_system()
    error = (n_start - cn.n0) / cn.n0
    compensation = np.abs(error) * rate_start + np.abs(rate_start) * error
    main = host_density_rate(x_star, v_star, cn.re)
    expected = DENSITY / (cn.n0 * DT) * (main + compensation)
    np.testing.assert_allclose(b[rows], expected[rows], rtol=0, atol=HOST_KERNEL_REL * np.abs(expected[rows]).max())
    agree = rows & (error * rate_start > 0)  # guard: both cases of the ECS terms are in the test
    assert agree.sum() > 100 and (rows & (error * rate_start < 0)).sum() > 100
    assert np.abs(compensation[agree]).min() > 0 and np.abs(compensation[rows & ~agree]).max() == 0
    assert np.abs(compensation[rows]).max() > 0.01 * np.abs(main[rows]).max()


def test_an_oscillation_time_makes_the_density_term_independent_of_dt():
    """mps.density_oscillation_time T: the KO96 source with γ_r = (Δt/T)² at every step, the same right-hand side
    as a fixed source_relaxation of (Δt/T)² (docs/physics.md §1.4), and so the same at Δt and Δt/2: the density
    term ρ (n* − n0)/(n0 T²) does not depend on the step."""
    period = 5.0 * DT

    def rhs(dt, *overrides):
        scene = enclosed_box_scene("ko96", *overrides)
        solver = build_simulation(scene).stage("fluid")
        x = solver.state.x.to_numpy()
        solver.state.x.from_numpy(0.5 * BOX + (x - 0.5 * BOX) * 0.99)  # compressed by 1 %: n* > n0
        solver.prepare_pressure_system(dt)
        return solver.assembled_system()[1]

    timed = {dt: rhs(dt, f"mps.density_oscillation_time={period}", "mps.source_relaxation=0.7")  # γ_r unused
             for dt in (DT, 0.5 * DT)}
    for dt, b in timed.items():
        fixed = rhs(dt, f"mps.source_relaxation={(dt / period) ** 2}")
        assert np.abs(fixed).max() > 0
        np.testing.assert_allclose(b, fixed, rtol=1e-12, atol=1e-12 * np.abs(fixed).max())
    np.testing.assert_allclose(timed[0.5 * DT], timed[DT], rtol=1e-9, atol=1e-9 * np.abs(timed[DT]).max())


def test_the_damped_source_weights_the_density_and_the_divergence_as_derived():
    """source = "damped" (docs/physics.md §2.8): b = (1 − q)² ρ (n* − n0)/(n0 Δt²) − 2q(1 − q) (ρ/Δt) ⟨∇·u*⟩,
    q = exp(−Δt/T), built here from the tested KO96 (γ_r = 1: the density term) and mixed (the divergence term)
    sources on a compressed lattice moving with a known divergence."""
    period, weight = 3.0 * DT, 0.3

    def rhs(*overrides):
        scene = enclosed_box_scene("ko96", *overrides)
        solver = build_simulation(scene).stage("fluid")
        x = solver.state.x.to_numpy()
        solver.state.x.from_numpy(0.5 * BOX + (x - 0.5 * BOX) * 0.995)
        v = np.zeros_like(x)
        v[:] = np.array(DIVERGENCE) * (x - 0.5 * BOX)
        solver.state.v.from_numpy(v)
        solver.prepare_pressure_system(DT)
        return solver.assembled_system()[1]

    density = rhs("mps.source_relaxation=1.0")
    mixed = rhs('mps.source="mixed"', f"mps.density_weight={weight}")
    divergence_term = (weight * density - mixed) / (1 - weight)  # (ρ/Δt) ⟨∇·u*⟩
    q = math.exp(-DT / period)
    expected = (1 - q) ** 2 * density - 2 * q * (1 - q) * divergence_term
    damped = rhs('mps.source="damped"', f"mps.density_oscillation_time={period}")
    # both terms matter here
    assert np.abs(2 * q * (1 - q) * divergence_term).max() > 0.1 * np.abs((1 - q) ** 2 * density).max()
    np.testing.assert_allclose(damped, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("radii", [(2.1, 3.1), (3.1, 2.1)])  # (radius_density, radius_laplacian): the default, swapped
def test_the_default_damped_source_with_the_smooth_weight_against_its_host_formula(radii):
    """The default source (docs/physics.md §2.8-2.9) on a jittered, moving column with a free surface: b_i = (ρ/Δt)
    [(1 − q)² ε_i/Δt − β_i ⟨∇·u*⟩_i], q = exp(−Δt/T), with ε_i = n_s,i/n0_s − 1 and β_i = 2q(1 − q) where the smooth
    support is full (n_s,i ≥ β n0_s), and ε_i = (n*_i − n0)/n0 and β_i = 0 where the free surface cuts it. n_s and the
    divergence are summed in the assembly's own visit of the neighbours (``kernels_ppe._visit_diagonal_and_upper``):
    this restates them from their definitions over all particles, for either order of the two radii."""
    radius_density, radius_laplacian = radii
    scene = build_scene(
        overrides=[f"mps.radius_density={radius_density}", f"mps.radius_laplacian={radius_laplacian}"],
        domain={"x_min": 0.0, "x_max": 0.3, "z_min": 0.0, "z_max": 0.3}, mps={"particle_spacing": SPACING},
        fluid=[{"kind": "box", "x_min": 0.0, "x_max": 0.2, "z_min": 0.0, "z_max": 0.15}],
        wall=[{"kind": "polyline", "points": [[0.0, 0.3], [0.0, 0.0], [0.3, 0.0], [0.3, 0.3]]}])
    solver = build_simulation(scene).stage("fluid")
    assert (scene.mps.source, scene.mps.effective_source_weight) == ("damped", "smooth")
    x = solver.state.x.to_numpy()
    fluid = solver.state.kind.to_numpy() == FLUID
    rng = np.random.default_rng(SEED)
    x[fluid] += JITTER * SPACING * rng.uniform(-1.0, 1.0, (fluid.sum(), 2))
    v = np.zeros_like(x)
    v[fluid] = START_SPEED * rng.standard_normal((fluid.sum(), 2))
    solver.state.x.from_numpy(x)
    solver.state.v.from_numpy(v)
    solver.prepare_pressure_system(DT)

    c, s = solver.fields.const[None], solver.settings
    x, v = solver.state.x.to_numpy(), solver.state.v.to_numpy()  # r*, u*
    n_star = solver.fields.number_density.to_numpy()
    i, j, d = pairs_within(x, c.re_l)
    q_l = d / c.re_l
    n_s = np.zeros(len(x))
    np.add.at(n_s, i, (1 - q_l) ** 4 * (1 + 4 * q_l))
    i, j, d = pairs_within(x, c.re_n)
    divergence = np.zeros(len(x))
    np.add.at(divergence, i, np.einsum("ij,ij->i", v[j] - v[i], x[j] - x[i]) * weight(d, c.re_n) / d**2)
    divergence *= 2.0 / c.n0_n
    full = n_s >= s.surface_threshold * c.n0_s
    error = np.where(full, n_s / c.n0_s - 1.0, (n_star - c.n0_n) / c.n0_n)
    q = math.exp(-DT / scene.mps.effective_density_oscillation_time)
    damping = np.where(full, 2 * q * (1 - q), 0.0)
    expected = DENSITY / DT * ((1 - q) ** 2 * error / DT - damping * divergence)

    rows = solver.fields.flag.to_numpy() == UNKNOWN
    assert (rows & full).sum() > 100 and (rows & ~full).sum() > 20  # both branches, in the bulk and below the surface
    _, b = solver.assembled_system()
    np.testing.assert_allclose(b[rows], expected[rows], rtol=0, atol=HOST_KERNEL_REL * np.abs(expected[rows]).max())
