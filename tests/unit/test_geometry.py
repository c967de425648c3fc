"""Initial particles from real scenes: the dam break's counts and wall layering, and a scene with a polygon of
water and a sloped polygon wall checked site by site against an independent classification. Host only."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_scene, load_named_scene
from scipy.spatial import cKDTree
from tolerances import POSITION_ON_LATTICE_ABS

from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.geometry.lattice import wall_layer_counts
from tidemmps.mps.lattice_constants import lattice_constants
from tidemmps.scene.geometry import particle_set

WALL_LAYERS, TOTAL_LAYERS = 2, 4  # for the default radii 2.1 / 3.1 l0


def lattice_indices(particles, scene) -> np.ndarray:
    """Integer site (i, k) of every particle: position = domain corner + (index + 1/2) l0; asserts it is one."""
    l0, d = scene.mps.particle_spacing, scene.domain
    s = (particles.position - [d.x_min, d.z_min]) / l0 - 0.5
    index = np.rint(s).astype(int)
    assert np.abs(s - index).max() <= POSITION_ON_LATTICE_ABS, "a particle is off the lattice"
    return index


def test_wall_layer_counts():
    assert wall_layer_counts(2.1, 3.1) == (WALL_LAYERS, TOTAL_LAYERS)
    # the deepest WALL particle needs a full r_e,n disc, and no fluid radius may reach past the last layer
    for radius_density, radius_laplacian in [(2.1, 4.0), (3.1, 3.1), (2.1, 2.1), (1.5, 4.5)]:
        wall, total = wall_layer_counts(radius_density, radius_laplacian)
        assert wall == 2
        assert total >= wall + np.floor(radius_density)
        assert total >= np.ceil(max(radius_density, radius_laplacian))


# --- the dam break ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def dam_break():
    scene = load_named_scene("dam_break")
    particles = particle_set(scene)
    return scene, particles, lattice_indices(particles, scene)


def test_dam_break_fluid_is_the_column_l_by_2l(dam_break):
    scene, particles, index = dam_break
    l0, column = scene.mps.particle_spacing, scene.fluid[0]
    columns, rows = round(column.x_max / l0), round(column.z_max / l0)
    assert (columns, rows) == (40, 80)
    assert particles.count_of(FLUID) == columns * rows
    fluid = {tuple(s) for s in index[particles.kind == FLUID]}
    assert fluid == {(i, k) for i in range(columns) for k in range(rows)}
    np.testing.assert_array_equal(particles.velocity, 0.0)


def test_dam_break_has_no_duplicate_particles(dam_break):
    _, particles, index = dam_break
    assert len(np.unique(index, axis=0)) == particles.count


def test_dam_break_straight_walls_have_two_wall_and_two_dummy_layers(dam_break):
    """Left wall, floor and right wall, away from the corners and the open top: WALL at 1–2 l0 behind the
    surface, DUMMY at 3–4 l0, nothing deeper."""
    scene, particles, index = dam_break
    l0, d = scene.mps.particle_spacing, scene.domain
    nx, nz = round((d.x_max - d.x_min) / l0), round((d.z_max - d.z_min) / l0)
    kinds = {tuple(s): k for s, k in zip(index, particles.kind)}
    expected = [WALL] * WALL_LAYERS + [DUMMY] * (TOTAL_LAYERS - WALL_LAYERS) + [None]
    margin = TOTAL_LAYERS + 1
    for k in range(margin, nz - margin):
        assert [kinds.get((-1 - depth, k)) for depth in range(len(expected))] == expected, f"left wall, row {k}"
        assert [kinds.get((nx + depth, k)) for depth in range(len(expected))] == expected, f"right wall, row {k}"
    for i in range(margin, nx - margin):
        assert [kinds.get((i, -1 - depth)) for depth in range(len(expected))] == expected, f"floor, column {i}"
    assert particles.count_of(WALL) > 2 * (2 * nz + nx)  # the straight runs alone hold this many


def test_dam_break_wall_surface_is_one_spacing_from_the_fluid(dam_break):
    scene, particles, _ = dam_break
    l0 = scene.mps.particle_spacing
    fluid = particles.position[particles.kind == FLUID]
    wall = particles.position[particles.kind == WALL]
    to_fluid, _ = cKDTree(fluid).query(wall)
    assert to_fluid.min() == pytest.approx(l0, abs=POSITION_ON_LATTICE_ABS * l0)
    # every fluid particle on the left edge and the bottom row has a WALL particle exactly l0 away
    column = scene.fluid[0]
    touching = fluid[(fluid[:, 0] < column.x_min + l0) | (fluid[:, 1] < column.z_min + l0)]
    to_wall, _ = cKDTree(wall).query(touching)
    np.testing.assert_allclose(to_wall, l0, rtol=0, atol=POSITION_ON_LATTICE_ABS * l0)
    assert len(touching) == 40 + 80 - 1


def test_dam_break_fluid_sees_only_wall_within_the_gradient_radius(dam_break):
    """The gradient drops dummies: no DUMMY may lie within r_e,n of a fluid particle (or corners would leak)."""
    scene, particles, _ = dam_break
    l0 = scene.mps.particle_spacing
    re_n = lattice_constants(scene.mps.radius_density, l0).re
    fluid = particles.position[particles.kind == FLUID]
    dummy = particles.position[particles.kind == DUMMY]
    nearest, _ = cKDTree(fluid).query(dummy)
    assert nearest.min() > re_n


@pytest.mark.parametrize("who, radius_of", [
    ("fluid", lambda m: max(m.radius_density, m.radius_laplacian)),
    ("wall", lambda m: m.radius_density),
])
def test_dam_break_solid_support_is_complete(dam_break, who, radius_of):
    """Every lattice site outside the domain within the operator radius of a fluid particle (number density,
    Laplacian) or of a WALL particle (number density) is a particle: the dummy layers are thick enough,
    corners included. WALL particles near the open top are left out (air above them is legitimately empty)."""
    scene, particles, index = dam_break
    m, d = scene.mps, scene.domain
    l0 = m.particle_spacing
    nx, nz = round((d.x_max - d.x_min) / l0), round((d.z_max - d.z_min) / l0)
    reach = radius_of(m)
    present = {tuple(s) for s in index}
    kind = FLUID if who == "fluid" else WALL
    centres = index[particles.kind == kind]
    centres = centres[centres[:, 1] < nz - 1 - int(np.ceil(reach))]
    span = int(np.ceil(reach))
    offsets = [(a, b) for a in range(-span, span + 1) for b in range(-span, span + 1) if np.hypot(a, b) < reach]
    missing = []
    for i, k in centres:
        for a, b in offsets:
            site = (i + a, k + b)
            outside = not (0 <= site[0] < nx and 0 <= site[1] < nz)
            if outside and site not in present:
                missing.append(((int(i), int(k)), site))
    assert not missing, f"{len(missing)} solid sites missing, e.g. {missing[:3]}"
    assert len(centres) > 100


# --- a polygon of water over a sloped polygon wall, against an independent classification ------------------
SPACING = 0.01  # [m]
DOMAIN = {"x_min": 0.0, "x_max": 0.3, "z_min": 0.0, "z_max": 0.2}
# A 2:5 slope from (12 l0, 0) to (30 l0, 7.2 l0): no lattice site (half-integers) lies on it.
RAMP = [[0.12, 0.0], [0.3, 0.0], [0.3, 0.072]]
# Water with a sloped top, z = 0.15 − x/6 (no site on it either), reaching down over the ramp.
WATER = [[0.0, 0.0], [0.3, 0.0], [0.3, 0.1], [0.0, 0.15]]
TANK = [  # boxes on multiples of l0, extending outside the domain
    {"kind": "box", "x_min": -0.06, "x_max": 0.0, "z_min": -0.06, "z_max": 0.2},
    {"kind": "box", "x_min": -0.06, "x_max": 0.36, "z_min": -0.06, "z_max": 0.0},
    {"kind": "box", "x_min": 0.3, "x_max": 0.36, "z_min": -0.06, "z_max": 0.2},
]


def inside_convex(points: np.ndarray, vertices) -> np.ndarray:
    """Strictly inside a convex polygon given counter-clockwise: left of every edge (half-plane test)."""
    v = np.asarray(vertices, dtype=float)
    inside = np.ones(len(points), dtype=bool)
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        cross = (b[0] - a[0]) * (points[:, 1] - a[1]) - (b[1] - a[1]) * (points[:, 0] - a[0])
        inside &= cross > 0
    return inside


def inside_rectangle(points: np.ndarray, box: dict) -> np.ndarray:
    x, z = points[:, 0], points[:, 1]
    return (box["x_min"] < x) & (x < box["x_max"]) & (box["z_min"] < z) & (z < box["z_max"])


@pytest.fixture(scope="module")
def sloped():
    scene = build_scene(
        domain=DOMAIN,
        mps={"particle_spacing": SPACING},
        fluid=[{"kind": "polygon", "points": WATER, "velocity": [0.1, 0.0]}],
        wall=TANK + [{"kind": "polygon", "points": RAMP, "name": "ramp"}],
    )
    particles = particle_set(scene)
    return scene, particles, lattice_indices(particles, scene)


def expected_kinds(scene) -> dict[tuple[int, int], int]:
    """Every lattice site's kind by the definition (lattice.py docstring), with its own geometry tests and a
    brute-force nearest-wet-site distance instead of a distance transform."""
    l0 = scene.mps.particle_spacing
    i, k = np.meshgrid(np.arange(-12, 43), np.arange(-12, 33), indexing="ij")
    sites = np.column_stack([i.ravel(), k.ravel()])
    points = (sites + 0.5) * l0 + [DOMAIN["x_min"], DOMAIN["z_min"]]
    solid = inside_convex(points, RAMP)
    for box in TANK:
        solid |= inside_rectangle(points, box)
    in_domain = inside_rectangle(points, DOMAIN)
    wet = in_domain & ~solid
    depth = np.full(len(points), np.inf)
    depth[solid], _ = cKDTree(sites[wet]).query(sites[solid])
    kinds = {}
    for site, is_wet, s, dep, p in zip(map(tuple, sites), wet, solid, depth, points):
        if s and dep <= WALL_LAYERS:
            kinds[site] = WALL
        elif s and dep <= TOTAL_LAYERS:
            kinds[site] = DUMMY
        elif is_wet and inside_convex(p[None, :], WATER)[0]:
            kinds[site] = FLUID
    return kinds


def test_sloped_scene_matches_the_definition_site_by_site(sloped):
    scene, particles, index = sloped
    got = {tuple(s): int(k) for s, k in zip(index, particles.kind)}
    assert len(got) == particles.count, "two particles on one site"
    expected = expected_kinds(scene)
    wrong = {site: (got.get(site), expected.get(site)) for site in set(got) | set(expected)
             if got.get(site) != expected.get(site)}
    assert not wrong, f"{len(wrong)} sites differ (got, expected), e.g. {dict(list(wrong.items())[:5])}"


def test_sloped_scene_fluid_lies_only_inside_the_water_and_outside_the_ramp(sloped):
    _, particles, _ = sloped
    fluid = particles.position[particles.kind == FLUID]
    assert inside_convex(fluid, WATER).all()
    assert not inside_convex(fluid, RAMP).any()
    np.testing.assert_array_equal(particles.velocity[particles.kind == FLUID], [[0.1, 0.0]] * len(fluid))
    np.testing.assert_array_equal(particles.velocity[particles.kind != FLUID], 0.0)
    # the ramp took its share: fewer fluid sites than under the whole water polygon
    l0 = SPACING
    area_water = 0.3 * (0.1 + 0.15) / 2
    area_ramp = 0.5 * 0.18 * 0.072
    assert abs(len(fluid) - (area_water - area_ramp) / l0**2) < (0.3 + 0.15 + 0.3 + 0.2) / l0


def test_sloped_scene_solid_lies_only_inside_the_walls(sloped):
    _, particles, _ = sloped
    solid = particles.position[particles.kind != FLUID]
    in_tank = np.zeros(len(solid), dtype=bool)
    for box in TANK:
        in_tank |= inside_rectangle(solid, box)
    assert (in_tank | inside_convex(solid, RAMP)).all()
    ramp = solid[inside_convex(solid, RAMP) & ~in_tank]
    assert len(ramp) > 0
    # the ramp is solid under its whole slope: WALL right under the surface, up to the tip
    ramp_wall = particles.position[(particles.kind == WALL) & inside_convex(particles.position, RAMP)]
    assert ramp_wall[:, 0].min() < RAMP[0][0] + 3 * SPACING
