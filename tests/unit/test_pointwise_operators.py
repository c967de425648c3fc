"""Each pointwise MPS operator (``tidemmps.mps.operators``) and the two folds (neighbour list, cell stencil), one by
one, against a host evaluation of its formula on disordered particles with random velocities and pressures.

The particles are a water box with a free surface in a walled tank (fluid, wall and dummy neighbours), every fluid
particle jittered by up to ±0.1 l0 and the neighbour lists rebuilt; a collision distance of 0.95 l0 makes the
collision operator act on real pairs.
"""

from contextlib import contextmanager

import numpy as np
import pytest
import taichi as ti
from scipy.spatial import cKDTree

from tests.conftest import build_scene
from tests.tolerances import HOST_KERNEL_REL
from tidemmps.contract.kinds import DUMMY, FLUID
from tidemmps.mps import operators as op
from tidemmps.mps.kernels_explicit import GC_MIN_DETERMINANT
from tidemmps.mps.kernels_ppe import compute_number_density
from tidemmps.scene.build import build_simulation

SPACING = 0.01  # [m]
JITTER = 0.1  # [l0]
COLLISION = 0.95  # [l0] collision distance, so that jittered neighbours collide
SEED = 11


@ti.kernel
def _apply(state: ti.template(), nb: ti.template(), f: ti.template(), operator: ti.template(), out: ti.template()):
    """out[i] = operator(state, nb, f, c, i) for every particle (a scalar or a vector field ``out``)."""
    c = f.const[None]
    for i in range(state.count):
        out[i] = operator(state, nb, f, c, i)


@ti.kernel
def _apply_gradient(state: ti.template(), nb: ti.template(), f: ti.template(), grad: ti.template(),
                    moment: ti.template(), scaled: ti.template()):
    c = f.const[None]
    for i in range(state.count):
        sums = op.gradient_sums(state, nb, f, c, i)
        grad[i] = sums.grad
        moment[i] = sums.moment
        scaled[i] = op.pressure_gradient(sums, c, f.flag[i] == op.UNKNOWN, GC_MIN_DETERMINANT)


@ti.func
def _visit_order(state: ti.template(), f: ti.template(), c, i, j, acc):
    return (acc * 31 + j) % 1000003  # not commutative: tells the visiting order


@ti.kernel
def _fold_order(state: ti.template(), nb: ti.template(), f: ti.template(), out: ti.template()):
    c = f.const[None]
    for i in range(state.count):
        out[i] = op.fold_neighbors(nb, i, _visit_order, state, f, c, 0)


STENCIL_RADIUS = 0.02  # [m] a radius within the cell size of the list (re_l + skin)


@ti.func
def _visit_count_within(x: ti.template(), point, i, j, count):
    d = x[j] - point
    if j != i and d.dot(d) < STENCIL_RADIUS * STENCIL_RADIUS:
        count += 1
    return count


@ti.kernel
def _stencil_counts(cells: ti.template(), x: ti.template(), n: ti.i32, out: ti.template()):
    for i in range(n):
        out[i] = cells.fold_stencil(x[i], _visit_count_within, x, i, 0)


class Particles:
    """The solver of the tank scene with jittered fluid, random u and p, its lists rebuilt; host copies. Its source
    weight is KO96's whatever the default (the smooth cases switch it with ``smooth_source_weight``)."""

    def __init__(self):
        scene = build_scene(
            overrides=[f"mps.collision_distance={COLLISION}", 'mps.source_weight="ko96"'],
            domain={"x_min": 0.0, "x_max": 0.3, "z_min": 0.0, "z_max": 0.3}, mps={"particle_spacing": SPACING},
            fluid=[{"kind": "box", "x_min": 0.0, "x_max": 0.2, "z_min": 0.0, "z_max": 0.15}],
            wall=[{"kind": "polyline", "points": [[0.0, 0.3], [0.0, 0.0], [0.3, 0.0], [0.3, 0.3]]}])
        self.solver = s = build_simulation(scene).stage("fluid")
        rng = np.random.default_rng(SEED)
        kind = s.state.kind.to_numpy()
        x = s.state.x.to_numpy()
        fluid = kind == FLUID
        x[fluid] += JITTER * SPACING * rng.uniform(-1.0, 1.0, (fluid.sum(), 2))
        v = np.zeros_like(x)
        v[fluid] = 0.3 * rng.standard_normal((fluid.sum(), 2))
        p = 1e3 * rng.uniform(0.0, 1.0, len(x))
        s.state.x.from_numpy(x)
        s.state.v.from_numpy(v)
        s.state.p.from_numpy(p)
        s.neighbors.update(s.state.x, s.state.count)
        compute_number_density(s.state, s.neighbors, s.fields)  # flags for the gradient correction
        s.fields.p_min.from_numpy(self.host_minimum_pressure(x, p, kind))
        self.x, self.v, self.p, self.kind = x, v, p, kind
        self.flag = s.fields.flag.to_numpy()
        self.n = s.state.count

    def pairs(self, radius: float):
        """(i, j, r_ij) for every ordered pair closer than ``radius``."""
        pairs = cKDTree(self.x).query_pairs(radius, output_type="ndarray")
        i = np.concatenate([pairs[:, 0], pairs[:, 1]])
        j = np.concatenate([pairs[:, 1], pairs[:, 0]])
        r = np.linalg.norm(self.x[j] - self.x[i], axis=1)
        keep = r < radius
        return i[keep], j[keep], r[keep]

    def host_minimum_pressure(self, x, p, kind):
        re = self.solver.const_n.re
        pairs = cKDTree(x).query_pairs(re, output_type="ndarray")
        i = np.concatenate([pairs[:, 0], pairs[:, 1]])
        j = np.concatenate([pairs[:, 1], pairs[:, 0]])
        keep = (kind[j] != DUMMY) & (np.linalg.norm(x[j] - x[i], axis=1) < re)
        out = p.copy()
        np.minimum.at(out, i[keep], p[j[keep]])
        return out

    def scalar(self, operator) -> np.ndarray:
        return self._apply(operator, ti.field(float, self.n))

    def vector(self, operator) -> np.ndarray:
        return self._apply(operator, ti.Vector.field(2, float, self.n))

    def _apply(self, operator, out) -> np.ndarray:
        s = self.solver
        _apply(s.state, s.neighbors, s.fields, operator, out)
        return out.to_numpy()


def weight(r, re):
    return np.where((r > 0) & (r < re), re / np.maximum(r, 1e-300) - 1.0, 0.0)


def assert_equal_to_host(got, expected):
    scale = np.abs(expected).max()
    assert scale > 0
    np.testing.assert_allclose(got, expected, rtol=0, atol=HOST_KERNEL_REL * scale)


@pytest.fixture(scope="module")
def particles() -> Particles:
    return Particles()


def test_the_fixture_is_disordered_and_has_every_kind_of_neighbour(particles):
    i, j, _ = particles.pairs(particles.solver.const_l.re)
    fluid = particles.kind[i] == FLUID
    assert {int(k) for k in np.unique(particles.kind[j[fluid]])} == {0, 1, 2}
    offsets = (particles.x[particles.kind == FLUID] / SPACING - 0.5) % 1.0
    assert np.abs(offsets - np.round(offsets)).max() > 0.05  # off the lattice


def test_number_density(particles):
    re = particles.solver.const_n.re
    i, _, r = particles.pairs(re)
    assert_equal_to_host(particles.scalar(op.number_density), np.bincount(i, weight(r, re), particles.n))


def smooth_weight(r, h):
    q = r / h
    return np.where((q > 0) & (q < 1), (1.0 - q) ** 4 * (1.0 + 4.0 * q), 0.0)


def host_densities(particles):
    """(n*/n0 with the KO96 weight of re_n, n_s/n0_s with the smooth weight of re_l) of every particle."""
    s = particles.solver
    i, _, r = particles.pairs(s.const_n.re)
    singular = np.bincount(i, weight(r, s.const_n.re), particles.n) / s.const_n.n0
    i, _, r = particles.pairs(s.const_l.re)
    smooth = np.bincount(i, smooth_weight(r, s.const_l.re), particles.n) / s.const_l.n0_smooth
    return singular, smooth


@contextmanager
def smooth_source_weight(solver):
    solver.fields.const[None].source_weight = 1
    try:
        yield
    finally:
        solver.fields.const[None].source_weight = 0


@pytest.mark.parametrize("source_weight", ["ko96", "smooth"])
def test_source_deviation(particles, source_weight):
    """ε of the PPE source: the KO96 number density's (n* − n0)/n0, or the smooth weight's sum over re_l against
    its lattice sum where that support is full (n_s ≥ β n0_s), the KO96 error where the free surface cuts it."""
    singular, smooth = host_densities(particles)
    if source_weight == "ko96":
        expected = singular - 1.0
        got = particles.scalar(op.source_deviation)
    else:
        cut = smooth < particles.solver.settings.surface_threshold
        fluid = particles.kind == FLUID
        assert np.any(cut & fluid) and np.any(~cut & fluid)  # both branches are taken
        expected = np.where(cut, singular, smooth) - 1.0
        with smooth_source_weight(particles.solver):
            got = particles.scalar(op.source_deviation)
    assert_equal_to_host(got, expected)


@pytest.mark.parametrize("source_weight", ["ko96", "smooth"])
def test_surface_flags(particles, source_weight):
    """A particle is on the free surface when n* < β n0 (KO96); with the smooth source weight also n_s < β n0_s,
    which keeps the jittered bulk's particles whose n* alone dips below β n0 off the surface."""
    s = particles.solver
    beta = s.settings.surface_threshold
    singular, smooth = host_densities(particles)
    solid = particles.kind != DUMMY
    expected = singular < beta
    if source_weight == "smooth":
        assert np.any(expected & (smooth >= beta) & solid)  # the guard has particles to keep off
        expected &= smooth < beta
        with smooth_source_weight(s):
            compute_number_density(s.state, s.neighbors, s.fields)
            flag = s.fields.flag.to_numpy()
        compute_number_density(s.state, s.neighbors, s.fields)  # the fixture's KO96 flags back
    else:
        flag = s.fields.flag.to_numpy()
    np.testing.assert_array_equal(flag[solid] == op.SURFACE, expected[solid])
    assert np.all(flag[~solid] == op.EXCLUDED)


def test_density_rate(particles):
    re = particles.solver.const_n.re
    i, j, r = particles.pairs(re)
    d, u = particles.x[j] - particles.x[i], particles.v[j] - particles.v[i]
    expected = np.bincount(i, -re / r**3 * np.einsum("ij,ij->i", d, u), particles.n)
    assert_equal_to_host(particles.scalar(op.density_rate), expected)


def test_divergence(particles):
    cn = particles.solver.const_n
    i, j, r = particles.pairs(cn.re)
    d, u = particles.x[j] - particles.x[i], particles.v[j] - particles.v[i]
    expected = 2.0 / cn.n0 * np.bincount(i, np.einsum("ij,ij->i", d, u) * weight(r, cn.re) / r**2, particles.n)
    assert_equal_to_host(particles.scalar(op.divergence), expected)


def test_velocity_laplacian_sum(particles):
    re = particles.solver.const_l.re
    i, j, r = particles.pairs(re)
    terms = (particles.v[j] - particles.v[i]) * weight(r, re)[:, None]
    expected = np.stack([np.bincount(i, terms[:, k], particles.n) for k in range(2)], axis=1)
    assert_equal_to_host(particles.vector(op.velocity_laplacian_sum), expected)


def test_minimum_pressure(particles):
    got = particles.scalar(op.minimum_pressure)
    np.testing.assert_array_equal(got, particles.solver.fields.p_min.to_numpy())  # min is exact
    assert (got < particles.p).sum() > 0.5 * particles.n  # it really is a neighbourhood minimum


def test_gradient_sums_and_the_corrected_gradient(particles):
    s, cn = particles.solver, particles.solver.const_n
    grad, moment = ti.Vector.field(2, float, particles.n), ti.Matrix.field(2, 2, float, particles.n)
    scaled = ti.Vector.field(2, float, particles.n)
    _apply_gradient(s.state, s.neighbors, s.fields, grad, moment, scaled)
    i, j, r = particles.pairs(cn.re)
    keep = particles.kind[j] != DUMMY
    i, j, r = i[keep], j[keep], r[keep]
    p_min = s.fields.p_min.to_numpy()
    d, w = particles.x[j] - particles.x[i], weight(r, cn.re)
    terms = ((particles.p[j] - p_min[i]) * w / r**2)[:, None] * d
    expected_grad = np.stack([np.bincount(i, terms[:, k], particles.n) for k in range(2)], axis=1)
    expected_moment = np.zeros((particles.n, 2, 2))
    np.add.at(expected_moment, i, (w / r**2)[:, None, None] * d[:, :, None] * d[:, None, :])
    assert_equal_to_host(grad.to_numpy(), expected_grad)
    assert_equal_to_host(moment.to_numpy(), expected_moment)
    plain = 2.0 / cn.n0 * expected_grad
    corrected = (particles.flag == op.UNKNOWN) & (np.linalg.det(expected_moment)
                                                  > GC_MIN_DETERMINANT * (0.5 * cn.n0) ** 2)
    expected = plain.copy()
    expected[corrected] = np.linalg.solve(expected_moment[corrected], expected_grad[corrected][:, :, None])[:, :, 0]
    assert corrected.sum() > 100 and (~corrected & (particles.kind == FLUID)).sum() > 10  # both branches
    assert_equal_to_host(scaled.to_numpy(), expected)


def test_collision_impulse(particles):
    s = particles.solver
    e = s.settings.collision_restitution
    i, j, r = particles.pairs(COLLISION * SPACING)
    n = (particles.x[j] - particles.x[i]) / r[:, None]
    approach = np.einsum("ij,ij->i", particles.v[j] - particles.v[i], n)
    share = np.where(particles.kind[j] == FLUID, 0.5, 1.0)
    acting = approach < 0.0
    terms = (share * (1.0 + e) * approach)[:, None] * n
    terms[~acting] = 0.0
    expected = np.stack([np.bincount(i, terms[:, k], particles.n) for k in range(2)], axis=1)
    assert acting.sum() > 50  # real collisions in the fixture
    assert_equal_to_host(particles.vector(op.collision_impulse), expected)


def test_fold_neighbors_visits_the_list_in_order(particles):
    s = particles.solver
    out = ti.field(ti.i64, particles.n)
    _fold_order(s.state, s.neighbors, s.fields, out)
    lists, counts = s.neighbors.neighbors.to_numpy(), s.neighbors.neighbor_count.to_numpy()
    expected = np.zeros(particles.n, np.int64)
    for i in range(particles.n):
        acc = 0
        for j in lists[i, : counts[i]]:
            acc = (acc * 31 + int(j)) % 1000003
        expected[i] = acc
    np.testing.assert_array_equal(out.to_numpy(), expected)


def test_fold_stencil_finds_every_particle_within_a_cell(particles):
    s = particles.solver
    out = ti.field(ti.i32, particles.n)
    assert STENCIL_RADIUS <= s.neighbors.cell_size
    _stencil_counts(s.neighbors, s.state.x, particles.n, out)
    i, _, _ = particles.pairs(STENCIL_RADIUS)
    np.testing.assert_array_equal(out.to_numpy(), np.bincount(i, minlength=particles.n))
