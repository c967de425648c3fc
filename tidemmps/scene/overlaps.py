"""Placement checks before a run: nothing starts inside something else (listed in docs/scene_reference.md).

Each check raises :class:`~tidemmps.contract.tables.SceneValueError` naming the key to change:

- a block particle closer than d0/2 to a ``[[wall]]`` surface or inside a wall region (the DEM would push it out
  with an impact's force at the first step), closer than d0 to a particle of another block or to a support disc;
- a block particle buried in a ``[[mound]]``, more than d0/2 inside its polygon (the DEM does not see the mound's
  stones: the block would sink through them; blocks rest on its surface, on its support discs);
- a point probe buried in a wall or a solid block;
- a ``[[fluid]]`` region (or a filled mound) that holds no lattice site, or of which every lattice site lies in a
  wall;
- a wall polyline drawn the wrong way round: its solid side (right of the direction of travel) covers the water
  and its other side holds little of it.

Exact touching (a block resting on the floor, two blocks face to face) passes: distances are compared with a
tolerance of ``TOUCH_TOLERANCE`` d0.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from tidemmps.contract.tables import SceneValueError
from tidemmps.geometry.blocks import BlockShape
from tidemmps.geometry.lattice import wall_layer_counts
from tidemmps.geometry.shapes import Polygon, Polyline, right_of_polyline
from tidemmps.scene.geometry import block_spacing, domain_box, has_fluid, region, support_discs, wall

TOUCH_TOLERANCE = 1e-3  # [d0]: closer than this to touching counts as touching (placement in floating point)
# A polyline whose other side holds fewer water sites than this fraction of those its solid side removes is
# reversed: a correct wall removes nothing, or, cutting through a fluid region, about as much as it keeps beside it.
REVERSED_WET_FRACTION = 0.25
REVERSED_MIN_SITES = 10  # a polyline removing fewer water sites than this is not judged (a region's ragged edge)


def check_placement(scene, blocks: list[tuple[str, BlockShape]]) -> None:
    """Refuse overlapping placements; ``blocks``: every block with the key of the table it comes from."""
    thickness = _wall_thickness(scene)
    walls = [wall(w) for w in scene.wall]
    if has_fluid(scene):
        _check_water(scene, blocks, walls, thickness)
    _check_blocks_against_walls(scene, blocks, walls, thickness)
    _check_blocks_against_mounds(scene, blocks)
    _check_blocks_against_blocks(scene, blocks)
    _check_probes(scene, blocks, walls, thickness)


def _wall_thickness(scene) -> float:
    """How deep a polyline's solid side reaches [m]: its MPS wall and dummy layers, at least d0."""
    m = scene.mps
    _, total = wall_layer_counts(m.radius_density, m.radius_laplacian)
    return max((total + 0.5) * m.particle_spacing, block_spacing(scene))


def _inside(shape, points: np.ndarray, thickness: float) -> np.ndarray:
    if isinstance(shape, Polyline):
        return shape.solid(points, thickness)
    return shape.contains(points)


def _segments(shape) -> np.ndarray:
    points = np.asarray(shape.points, float) if isinstance(shape, Polyline) else shape.corners()
    if not isinstance(shape, Polyline):
        points = np.vstack([points, points[:1]])
    return np.stack([points[:-1], points[1:]], axis=1)


def _distance_to_segments(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    best = np.full(len(points), np.inf)
    for a, b in segments:
        ab = b - a
        t = np.clip(((points - a) @ ab) / float(ab @ ab), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
    return best


def _check_blocks_against_walls(scene, blocks, walls, thickness: float) -> None:
    d0 = block_spacing(scene)
    for key, shape in blocks:
        particles = shape.particle_positions()
        for index, solid in enumerate(walls):
            gap = _distance_to_segments(particles, _segments(solid))
            inside = _inside(solid, particles, thickness)
            if inside.any():
                raise SceneValueError(key, f"block '{shape.name}' lies inside wall[{index}] ({inside.sum()} of its "
                                      f"{shape.particle_count} particles on the wall's solid side): move it out")
            if gap.min() < 0.5 * d0 * (1.0 - TOUCH_TOLERANCE):
                raise SceneValueError(key, f"block '{shape.name}' overlaps wall[{index}] (a particle centre "
                                      f"{gap.min() * 1e3:.3g} mm from its surface, less than d0/2 = "
                                      f"{0.5 * d0 * 1e3:.3g} mm): move the block off the wall")


def _check_blocks_against_mounds(scene, blocks) -> None:
    d0 = block_spacing(scene)
    for index, mound in enumerate(scene.mound):
        shape = region(mound)
        for key, block in blocks:
            particles = block.particle_positions()
            buried = shape.contains(particles) & (_distance_to_segments(particles, _segments(shape)) > 0.5 * d0 * (
                1.0 + TOUCH_TOLERANCE))
            if buried.any():
                raise SceneValueError(key, f"block '{block.name}' lies inside mound[{index}] ({buried.sum()} of its "
                                      f"{block.particle_count} particles more than d0/2 inside): the blocks do not "
                                      "see the mound's stones and would sink through them; put it on the surface "
                                      f"(mound[{index}].supports = true gives the discs it rests on)")


def _check_blocks_against_blocks(scene, blocks) -> None:
    d0 = block_spacing(scene)
    reach = d0 * (1.0 - TOUCH_TOLERANCE)
    if blocks:
        points = np.concatenate([shape.particle_positions() for _, shape in blocks])
        owner = np.concatenate([np.full(shape.particle_count, k) for k, (_, shape) in enumerate(blocks)])
        pairs = cKDTree(points).query_pairs(reach, output_type="ndarray")
        pairs = pairs[owner[pairs[:, 0]] != owner[pairs[:, 1]]]
        if len(pairs):
            first, second = sorted({int(owner[pairs[0, 0]]), int(owner[pairs[0, 1]])})
            key, shape = blocks[second]
            raise SceneValueError(key, f"block '{shape.name}' overlaps block '{blocks[first][1].name}' (particle "
                                  f"centres closer than d0 = {d0 * 1e3:.3g} mm): move one of them")
    discs = support_discs(scene)
    if len(discs) and blocks:
        tree = cKDTree(discs)
        for key, shape in blocks:
            near = tree.query_ball_point(shape.particle_positions(), reach)
            if any(near):
                raise SceneValueError(key, f"block '{shape.name}' overlaps the support discs (a particle closer "
                                      f"than d0 = {d0 * 1e3:.3g} mm to a disc centre): raise it onto them")


def _check_probes(scene, blocks, walls, thickness: float) -> None:
    solids = [(f"wall[{k}]", w) for k, w in enumerate(walls)]
    solids += [(f"solid block '{s.name}'", Polygon(s.world_outline())) for _, s in blocks if s.solid]
    for index, probe in enumerate(scene.probe):
        if getattr(probe, "x", None) is None or getattr(probe, "z", None) is None:
            continue
        point = np.array([[probe.x, probe.z]], float)
        for name, solid in solids:
            if _inside(solid, point, thickness)[0]:
                raise SceneValueError(f"probe[{index}].z", f"({probe.x:g}, {probe.z:g}) lies inside {name}: move "
                                      "the probe into the water")


def _check_water(scene, blocks, walls, thickness: float) -> None:
    """Every fluid region keeps water; no polyline buries the water on its solid side."""
    domain = domain_box(scene)
    l0 = scene.mps.particle_spacing
    nx = int(round((domain.x_max - domain.x_min) / l0))
    nz = int(round((domain.z_max - domain.z_min) / l0))
    i, k = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
    sites = np.column_stack([domain.x_min + (i.ravel() + 0.5) * l0, domain.z_min + (k.ravel() + 0.5) * l0])
    solids = walls + [Polygon(s.world_outline()) for _, s in blocks if s.solid]
    solid = np.zeros(len(sites), bool)
    for shape in solids:
        solid |= _inside(shape, sites, thickness)
    regions = [(f"fluid[{k}]", region(f)) for k, f in enumerate(scene.fluid)]
    regions += [(f"mound[{k}]", region(m)) for k, m in enumerate(scene.mound) if m.fill]
    water = np.zeros(len(sites), bool)
    for key, shape in regions:
        inside = shape.contains(sites)
        if not inside.any():
            raise SceneValueError(key, f"the region holds no particle site of the lattice of l0 = {l0:g} m (sites "
                                  "at the domain's lower-left corner + (i + 1/2) l0): it would start without water; "
                                  "make it larger or remove it")
        if (inside & ~solid).sum() == 0:
            raise SceneValueError(key, f"every particle site of the region ({inside.sum()}) lies inside a wall or a "
                                  "solid block: move the region into the water")
        water |= inside
    for index, table in enumerate(scene.wall):
        if table.kind != "polyline":
            continue
        line = np.asarray(table.points, float)
        removed = int((water & right_of_polyline(sites, line, thickness)).sum())
        kept = int((water & right_of_polyline(sites, line[::-1], thickness)).sum())
        if removed >= REVERSED_MIN_SITES and kept < REVERSED_WET_FRACTION * removed:
            raise SceneValueError(f"wall[{index}].points", f"the polyline's solid side (right of the direction of "
                                  f"travel) faces the water: it removes {removed} particle sites of the fluid "
                                  f"regions and has {kept} on its other side; list its points in the opposite order")
