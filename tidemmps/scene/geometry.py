"""Scene tables → the host geometry of ``tidemmps.geometry``: regions, walls, blocks, support discs, particles.

The one place where the scene's geometric tables become geometry objects; used by the schema's cross-table checks
(blocks buildable on their lattice) and by the builder.
"""

from __future__ import annotations

import math

import numpy as np

from tidemmps.contract.kinds import FLUID
from tidemmps.contract.particles import ParticleSet
from tidemmps.diagnostics.probes.water_level import reads_wave_grid
from tidemmps.geometry.blocks import (
    BlockShape,
    polygon_shape,
    rectangle_shape,
    row_shapes,
    support_points,
    upward_chains,
)
from tidemmps.geometry.lattice import build_particles, wall_layer_counts
from tidemmps.geometry.shapes import Box, Polygon, Polyline, Region, Wall, wall_segments


def region(table) -> Region:
    """A ``[[fluid]]``, ``[[mound]]`` or box/polygon ``[[wall]]`` table as a geometry region."""
    if table.kind == "box":
        return Box(table.x_min, table.x_max, table.z_min, table.z_max)
    return Polygon(np.asarray(table.points, dtype=float))


def wall(table) -> Wall:
    return Polyline(np.asarray(table.points, dtype=float)) if table.kind == "polyline" else region(table)


def domain_box(scene) -> Box:
    d = scene.domain
    return Box(d.x_min, d.x_max, d.z_min, d.z_max)


def has_fluid(scene) -> bool:
    """MPS water: fluid regions or filled mounds."""
    return bool(scene.fluid) or any(m.fill for m in scene.mound)


def has_blocks(scene) -> bool:
    return bool(scene.block or scene.block_row)


def has_waves(scene) -> bool:
    """An offshore wave model: a ``[boussinesq]`` table."""
    return scene.boussinesq is not None


def has_interface(scene) -> bool:
    """The wave model joined to the MPS water: an ``[interface]`` table."""
    return scene.interface is not None


def is_wave_gauge(scene, probe) -> bool:
    """A ``water_level`` probe that reads the wave grid (``water_level.reads_wave_grid``, the probe's own rule)."""
    interface_x = scene.boussinesq.x_max if has_interface(scene) else None
    return probe.kind == "water_level" and reads_wave_grid(probe.x, has_waves(scene), interface_x)


def piston_thickness(scene) -> float:
    """The interface piston's thickness [m]: its WALL and DUMMY layers."""
    m = scene.mps
    return wall_layer_counts(m.radius_density, m.radius_laplacian)[1] * m.particle_spacing


def interface_depth(scene) -> float:
    """The wave model's still-water depth at the interface x_I [m]."""
    b = scene.boussinesq
    return float(np.interp(b.x_max, *np.asarray(b.profile(), float).T))


def piston_box(scene) -> Box:
    """The piston at the start: from x_I − thickness to x_I, from the floor at the interface (the still-water
    level less the wave model's depth there) to above the domain."""
    b = scene.boussinesq
    x_i = b.x_max
    floor = b.still_water_level - interface_depth(scene)
    top = scene.domain.z_max + piston_thickness(scene)
    return Box(x_i - piston_thickness(scene), x_i, floor, top)


def mps_walls(scene) -> list[Wall]:
    """What the water sees as solid: the ``[[wall]]`` tables, the outlines of ``solid`` blocks, the interface piston."""
    walls = [wall(w) for w in scene.wall] + [Polygon(s.world_outline()) for s in block_shapes(scene) if s.solid]
    return walls + ([piston_box(scene)] if has_interface(scene) else [])


def piston_particles(scene, particles: ParticleSet) -> np.ndarray:
    """Ids of the wall and dummy particles of the interface piston (inside its box; the floor below stays)."""
    box = piston_box(scene)
    inside = box.contains(particles.position) & (particles.position[:, 1] > box.z_min)
    return np.flatnonzero(inside & (particles.kind != FLUID))


def particle_set(scene) -> ParticleSet:
    """The MPS particles (fluid, wall, dummy): ``[[fluid]]`` regions, then filled mounds; empty without water."""
    if not has_fluid(scene):
        return ParticleSet.empty()
    m = scene.mps
    wall_layers, total_layers = wall_layer_counts(m.radius_density, m.radius_laplacian)
    fluids = [(region(f), tuple(f.velocity)) for f in scene.fluid]
    fluids += [(region(mound), (0.0, 0.0)) for mound in scene.mound if mound.fill]
    return build_particles(domain_box(scene), m.particle_spacing, mps_walls(scene), fluids, wall_layers, total_layers)


def block_spacing(scene) -> float:
    """d0 [m]: ``dem.particle_spacing``, or the MPS spacing when that is 0."""
    return scene.dem.particle_spacing or scene.mps.particle_spacing


def entry_shapes(entry, spacing: float) -> list[BlockShape]:
    """The blocks of one ``[[block]]`` (one) or ``[[block_row]]`` (a row or layers) entry; ValueError if the entry
    cannot be built on the lattice of ``spacing`` d0 [m]."""
    material = dict(density=entry.density, velocity=entry.velocity, angular_velocity=entry.angular_velocity,
                    fixed=entry.fixed, release_time=entry.release_time, solid=entry.solid)
    if not hasattr(entry, "kind"):  # a [[block_row]]
        return row_shapes(entry.name, entry.start, entry.end, entry.width, entry.height, spacing, count=entry.count,
                          gap=entry.gap, offset=entry.offset, clearance=entry.clearance, layers=entry.layers,
                          stagger=entry.stagger, **material)
    angle = float(np.radians(entry.angle_deg))
    if entry.kind == "rectangle":
        return [rectangle_shape(entry.name, entry.center, entry.width, entry.height, angle, spacing, **material)]
    return [polygon_shape(entry.name, entry.points, angle, spacing, **material)]


def entry_size(entry, spacing: float) -> tuple[float, float]:
    """(blocks, particles per block) that :func:`entry_shapes` would build for ``entry`` at d0 = ``spacing`` [m],
    estimated without building them (at least the true numbers; ``inf`` where they overflow)."""
    if not hasattr(entry, "kind"):  # a [[block_row]]: as many as fit along the line, or count, per layer
        length = math.hypot(entry.end[0] - entry.start[0], entry.end[1] - entry.start[1])
        fit = max(0.0, (length - entry.offset + entry.gap) / (entry.width + entry.gap))
        blocks = entry.layers * (min(entry.count, fit) if entry.count else fit)
        return blocks, (entry.width / spacing + 1) * (entry.height / spacing + 1)
    if entry.kind == "rectangle":
        return 1.0, (entry.width / spacing + 1) * (entry.height / spacing + 1)
    xs, zs = [p[0] for p in entry.points], [p[1] for p in entry.points]
    return 1.0, ((max(xs) - min(xs)) / spacing + 1) * ((max(zs) - min(zs)) / spacing + 1)


def support_disc_count(points, spacing: float) -> float:
    """The number of support discs :func:`~tidemmps.geometry.blocks.support_points` puts along ``points`` every
    ``spacing`` [m] (at most; ``inf`` where it overflows)."""
    return 1.0 + sum(max(1.0, math.hypot(b[0] - a[0], b[1] - a[1]) / spacing + 0.5) for a, b in zip(points, points[1:]))


def block_shapes(scene) -> list[BlockShape]:
    """Every block of the scene, ``[[block]]`` entries first, then the ``[[block_row]]`` blocks, in file order."""
    d0 = block_spacing(scene)
    return [shape for entry in [*scene.block, *scene.block_row] for shape in entry_shapes(entry, d0)]


def block_walls(scene) -> np.ndarray:
    """The wall surfaces blocks touch, as segments [k, 2, 2] [m]."""
    return wall_segments([wall(w) for w in scene.wall])


def support_discs(scene) -> np.ndarray:
    """Centres [k, 2] [m] of every ``[[support]]`` disc and of the support discs on mounds with ``supports``."""
    d0 = block_spacing(scene)
    rows = [support_points(s.points, s.spacing or d0) for s in scene.support]
    for mound in scene.mound:
        if mound.supports:
            rows += [support_points(chain, d0) for chain in upward_chains(mound.points)]
    return np.concatenate(rows) if rows else np.zeros((0, 2))
