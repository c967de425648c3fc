"""Particles on the initial square lattice: fluid, wall and dummy layers from the scene's regions.

Lattice sites sit at ``origin + (i + 1/2) l0`` with ``origin`` the domain's lower-left corner, so that a region
edge on a multiple of l0 lies half a spacing from the nearest particle centre, and fluid and wall particles
share one lattice (a wall surface particle sits exactly l0 from the first fluid particle).

Wall layers are classified by the Euclidean distance (in spacings) from a solid site to the nearest *wet* site
(inside the domain and not solid): distance ≤ ``wall_layers`` → WALL (in the PPE), ≤ ``total_layers`` → DUMMY
(number density only), deeper sites are dropped. This gives the right layering for any mix of boxes, polygons
and polylines without special cases at corners.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.contract.particles import ParticleSet
from tidemmps.geometry.shapes import Box, Polyline, Region, Wall


def wall_layer_counts(radius_density: float, radius_laplacian: float) -> tuple[int, int]:
    """(WALL layers, WALL + DUMMY layers) for effective radii given in spacings.

    Two WALL layers; enough DUMMY layers that the deepest WALL particle has a full number-density
    support and that no fluid particle's largest radius reaches past the last layer.
    """
    wall = 2
    total = max(wall + int(np.floor(radius_density)), int(np.ceil(max(radius_density, radius_laplacian))))
    return wall, total


def build_particles(domain: Box, spacing: float, walls: Sequence[Wall], fluids: Sequence[tuple[Region, tuple]],
                    wall_layers: int, total_layers: int) -> ParticleSet:
    """Sample ``fluids`` (regions with their initial velocity [m/s], earlier ones first) and ``walls`` on the lattice
    of ``spacing`` l0 [m] anchored at the ``domain``'s lower-left corner. Blocks do not displace water: they are
    porous and invisible to the MPS sums."""
    l0, d = spacing, domain
    pad = (total_layers + 1) * l0
    i = np.arange(int(np.floor(-pad / l0)), int(np.ceil((d.x_max - d.x_min + pad) / l0)))
    k = np.arange(int(np.floor(-pad / l0)), int(np.ceil((d.z_max - d.z_min + pad) / l0)))
    xs = d.x_min + (i + 0.5) * l0
    zs = d.z_min + (k + 0.5) * l0
    grid_x, grid_z = np.meshgrid(xs, zs, indexing="ij")
    points = np.column_stack([grid_x.ravel(), grid_z.ravel()])
    shape = grid_x.shape

    solid = np.zeros(len(points), dtype=bool)
    for wall in walls:
        solid |= wall.solid(points, (total_layers + 0.5) * l0) if isinstance(wall, Polyline) else wall.contains(points)
    wet = domain.contains(points) & ~solid

    depth = ndimage.distance_transform_edt(~wet.reshape(shape)).ravel()  # spacings to the nearest wet site
    eps = 1e-9
    is_wall = solid & (depth <= wall_layers + eps)
    is_dummy = solid & (depth > wall_layers + eps) & (depth <= total_layers + eps)

    is_fluid = np.zeros(len(points), dtype=bool)
    velocity = np.zeros_like(points)
    for region, region_velocity in fluids:
        mask = wet & region.contains(points) & ~is_fluid
        velocity[mask] = region_velocity
        is_fluid |= mask

    kind = np.full(len(points), -1, dtype=np.int8)
    kind[is_fluid], kind[is_wall], kind[is_dummy] = FLUID, WALL, DUMMY
    keep = kind >= 0
    order = np.argsort(kind[keep], kind="stable")  # fluid first, then wall, then dummy
    return ParticleSet(points[keep][order], velocity[keep][order], kind[keep][order])
