"""The cell list against brute force: every j ≠ i with |x_j − x_i| < radius, on a real scene's lattice (walls,
corners) and on jittered positions that reach into the first and last cells and outside the grid."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_scene
from tolerances import NEIGHBOR_RADIUS_TIE_REL

from tidemmps.contract.kinds import FLUID
from tidemmps.errors import SimulationError
from tidemmps.scene.build import build_simulation

SPACING = 0.01  # [m]
SEED = 20240607


@pytest.fixture(scope="module")
def solver():
    """A small tank (left wall, floor, right wall: two corners) with a block of water in its left corner."""
    scene = build_scene(
        domain={"x_min": 0.0, "x_max": 0.2, "z_min": 0.0, "z_max": 0.15},
        mps={"particle_spacing": SPACING},
        fluid=[{"kind": "box", "x_min": 0.0, "x_max": 0.1, "z_min": 0.0, "z_max": 0.08}],
        wall=[{"kind": "polyline", "points": [[0.0, 0.15], [0.0, 0.0], [0.2, 0.0], [0.2, 0.15]]}],
    )
    return build_simulation(scene).stage("fluid")


@pytest.fixture(scope="module")
def lattice(solver) -> np.ndarray:
    """The scene's initial positions (in the solver's cell order), before any test writes its own."""
    return solver.state.x.to_numpy().copy()


def use_positions(solver, x: np.ndarray) -> None:
    """Write ``x`` into the solver's state and rebuild its lists (each test sets the positions it needs)."""
    solver.state.x.from_numpy(x)
    solver.neighbors.update(solver.state.x, solver.state.count)


def brute_force(x: np.ndarray, radius: float) -> tuple[list[set[int]], np.ndarray]:
    """Neighbour sets by the definition, and |d|² − r² for every pair (to recognise ties at the radius)."""
    d = x[None, :, :] - x[:, None, :]
    d2 = np.einsum("ijk,ijk->ij", d, d)
    inside = d2 < radius * radius
    np.fill_diagonal(inside, False)
    return [set(np.flatnonzero(row).tolist()) for row in inside], d2 - radius * radius


def listed(cell_list, n: int) -> list[np.ndarray]:
    neighbors = cell_list.neighbors.to_numpy()
    counts = cell_list.neighbor_count.to_numpy()
    return [neighbors[i, : counts[i]] for i in range(n)]


def assert_matches_brute_force(cell_list, x: np.ndarray) -> None:
    n = len(x)
    expected, gap = brute_force(x, cell_list.radius)
    tie = NEIGHBOR_RADIUS_TIE_REL * cell_list.radius**2
    for i, row in enumerate(listed(cell_list, n)):
        got = row.tolist()
        assert len(got) == len(set(got)), f"particle {i} lists a neighbour twice: {sorted(got)}"
        for j in set(got) ^ expected[i]:
            distance = np.sqrt(gap[i, j] + cell_list.radius**2)
            assert abs(gap[i, j]) <= tie, (
                f"particle {i} at {x[i]}: neighbour {j} at {x[j]} (|d| = {distance:.6g}, radius "
                f"{cell_list.radius:.6g}) is {'listed but outside' if j in got else 'missing'}")


def test_lattice_lists_equal_brute_force(solver, lattice):
    state, cell_list = solver.state, solver.neighbors
    use_positions(solver, lattice)
    assert_matches_brute_force(cell_list, lattice)
    counts = cell_list.neighbor_count.to_numpy()
    # a full lattice disc of r = 3.4 l0 holds 36 sites; walls and dummies complete it for fluid at the walls
    fluid = state.kind.to_numpy() == FLUID
    assert counts[fluid].max() == 36


def test_lists_are_symmetric(solver, lattice):
    use_positions(solver, lattice)
    n = solver.state.count
    pairs = {(i, int(j)) for i, row in enumerate(listed(solver.neighbors, n)) for j in row}
    assert pairs == {(j, i) for i, j in pairs}


def grid_box(cell_list) -> tuple[np.ndarray, np.ndarray]:
    """Lower corner and the upper corner of the last cell [m] (the grid may reach past the requested box)."""
    lower = np.array([cell_list.lower[0], cell_list.lower[1]], dtype=float)
    upper = lower + cell_list.cell_size * np.array([cell_list.nx, cell_list.nz])
    return lower, upper


def jittered_positions(solver, lattice: np.ndarray) -> np.ndarray:
    """The scene's lattice jittered by up to ±0.4 l0, then a few particles sent to the grid's edges and beyond."""
    rng = np.random.default_rng(SEED)
    x = lattice.copy()
    x += rng.uniform(-0.4, 0.4, x.shape) * SPACING
    lower, upper = grid_box(solver.neighbors)
    h = solver.neighbors.cell_size
    r = solver.neighbors.radius
    chosen = iter(rng.permutation(len(x)))

    def place(points):
        for p in np.atleast_2d(points):
            x[next(chosen)] = p

    place(lower + rng.uniform(0.0, 1.0, (6, 2)) * h)  # the first cell, (0, 0)
    place(lower)  # exactly on the grid's lower corner
    place(upper - rng.uniform(1e-6, 1.0, (6, 2)) * h)  # the last cell, (nx-1, nz-1)
    place([lower[0] + rng.uniform(0, h), upper[1] - rng.uniform(1e-6, h)])  # cell (0, nz-1)
    place([upper[0] - rng.uniform(1e-6, h), lower[1] + rng.uniform(0, h)])  # cell (nx-1, 0)
    place(upper)  # exactly on the grid's upper corner
    # outside the grid, clamped into border cells: clusters so that outside–outside pairs exist, and
    # outside–inside pairs across the grid edge
    mid_z = 0.5 * (lower[1] + upper[1])
    place(np.column_stack([lower[0] - rng.uniform(0.05, 0.9, 5) * r, mid_z + rng.uniform(-0.5, 0.5, 5) * r]))
    place(np.column_stack([lower[0] + rng.uniform(0.0, 0.5, 3) * r, mid_z + rng.uniform(-0.5, 0.5, 3) * r]))
    place(upper + rng.uniform(0.1, 0.6, (5, 2)) * r)  # beyond the upper corner, both axes
    place(np.column_stack([lower[0] - rng.uniform(2.0, 3.0, 4) * r, lower[1] - rng.uniform(2.0, 3.0, 4) * r]))
    place([[lower[0] - 1.0, upper[1] + 1.0]])  # a metre outside: alone
    place(np.column_stack([upper[0] + rng.uniform(0.0, 0.4, 4) * r, mid_z + rng.uniform(-0.4, 0.4, 4) * r]))
    return x


@pytest.fixture
def jittered(solver, lattice):
    """Jittered positions written into the solver's state, lists rebuilt (the solver is not stepped again)."""
    x = jittered_positions(solver, lattice)
    use_positions(solver, x)
    return x


def test_jittered_lists_equal_brute_force(solver, jittered):
    assert_matches_brute_force(solver.neighbors, jittered)


def test_jittered_scene_really_reaches_the_grid_edges(solver, jittered):
    """Guard on the fixture: particles sit in the first and last cells and outside, with neighbours there."""
    cell_list = solver.neighbors
    lower, upper = grid_box(cell_list)
    cells = np.floor((jittered - lower) / cell_list.cell_size).astype(int)
    outside = np.any((cells < 0) | (cells >= [cell_list.nx, cell_list.nz]), axis=1)
    first = np.all(cells == 0, axis=1)
    last = np.all(cells == [cell_list.nx - 1, cell_list.nz - 1], axis=1)
    assert first.sum() >= 6 and last.sum() >= 6 and outside.sum() >= 15
    counts = cell_list.neighbor_count.to_numpy()
    assert counts[outside].sum() > 0 and counts[first].min() > 0 and counts[last].min() > 0
    expected, _ = brute_force(jittered, cell_list.radius)
    outside_outside = sum(len([j for j in expected[i] if outside[j]]) for i in np.flatnonzero(outside))
    outside_inside = sum(len([j for j in expected[i] if not outside[j]]) for i in np.flatnonzero(outside))
    assert outside_outside > 0 and outside_inside > 0


def test_order_is_deterministic(solver, jittered):
    n = solver.state.count
    cell_list = solver.neighbors
    first = cell_list.neighbors.to_numpy(), cell_list.neighbor_count.to_numpy()
    cell_list.update(solver.state.x, n)
    second = cell_list.neighbors.to_numpy(), cell_list.neighbor_count.to_numpy()
    np.testing.assert_array_equal(first[1], second[1])
    for i in range(n):
        np.testing.assert_array_equal(first[0][i, : first[1][i]], second[0][i, : second[1][i]])


def test_cell_order_is_a_permutation_sorted_within_cells(solver, jittered):
    cell_list = solver.neighbors
    n = solver.state.count
    order = cell_list.cell_order()[:n]
    assert sorted(order.tolist()) == list(range(n))
    lower, _ = grid_box(cell_list)
    cells = np.floor((jittered - lower) / cell_list.cell_size).astype(int)
    cells = np.clip(cells, 0, [cell_list.nx - 1, cell_list.nz - 1])
    cell_id = cells[:, 0] * cell_list.nz + cells[:, 1]
    key = cell_id[order]
    assert np.all(np.diff(key) >= 0), "particles are not grouped by cell"
    same = np.diff(key) == 0
    assert np.all(np.diff(order)[same] > 0), "indices within a cell are not ascending"


def test_overflow_is_an_error_not_a_truncation(solver, lattice):
    """More neighbours than list slots must stop the run with a message, never drop pairs silently."""
    x = lattice.copy()
    crowd = solver.neighbors.max_neighbors + 5
    x[:crowd] = x[0] + np.linspace(0.0, 0.1, crowd)[:, None] * SPACING
    with pytest.raises(SimulationError, match=rf"overflow: a particle has \d+ neighbours .*capacity {crowd - 5}\)"):
        use_positions(solver, x)
