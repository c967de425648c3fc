"""What one frame of the window shows, as plain arrays in the window's unit square (origin bottom left): the water
coloured by pressure or speed, the walls, the mounds, the blocks' outlines with their load glyphs (fluid force,
contact force, torque arc), a colour bar with units, and the text lines (status, keys, the selection).

``Layout`` holds what stays fixed over a run (viewport, scales, static walls); ``compose`` makes a ``Picture`` of
a frame; ``canvas.py`` draws it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tidemmps.contract.frames import Snapshot
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.contract.run_info import RunInfo
from tidemmps.recorders.colors import map_scalar_to_rgb
from tidemmps.recorders.glyphs import ARC_RADIUS_FRACTION, block_size, load_scales, torque_arc
from tidemmps.window.viewport import Viewport

BACKGROUND = 0x15151C
TEXT_COLOR = 0xE8E8E8
DIM_TEXT_COLOR = 0xA0A0A8
DOMAIN_COLOR = 0x707078
WALL_COLOR = 0x8C8C8C
DUMMY_COLOR = 0x505050
MOUND_COLOR = 0x96643A
MOUND_TINT = np.array([150, 100, 50])
BLOCK_COLOR = 0xF0F0F0
FIXED_BLOCK_COLOR = 0x8C8CB4
SELECTED_COLOR = 0xFFD21E
# The glyph colours of the rerun recording (tidemmps.recorders.rerun), so that both read alike.
PRESSURE_FORCE_COLOR = 0x00D7FF  # cyan: the band pressure force the block feels (after alpha_b)
DRAG_FORCE_COLOR = 0xFF78C8      # pink: the overlap drag's reaction
CONTACT_FORCE_COLOR = 0xF02828   # red: the contact resultant
TORQUE_COLOR = 0xFFDC00          # yellow: the net torque
COLOR_BAR_STEPS = 48
WORLD_AREA = (0.0, 0.9, 0.0, 0.9)  # the world view; the top strip has the status, the right strip the colour bar
COLOR_BAR = (0.925, 0.945, 0.12, 0.78)  # (u0, u1, v0, v1)
BOUNDS_MARGIN = 0.03  # of the larger side of the view, around it
FIELDS = {"pressure": "Pa", "speed": "m/s"}
KEY_HELP = ("space pause   . one step   +/- steps per frame   c colour   h keys   r restart   s save PNG   q quit   "
            "click: select a block or a particle")
ZOOM_ROOM = 0.3  # [m] at least this much around the blocks when the view zooms onto them
ZOOM_SHARE = 1.0 / 3.0  # the view zooms onto the blocks when that region is below this share of the domain length
WALL_RADIUS_SPACINGS = 0.35  # walls drawn smaller than the water, so that they read as a boundary
PARTICLE_RADIUS_SPACINGS = 0.6  # drawn radius of a particle: a little over half the spacing, so the water reads solid


@dataclass
class Circles:
    pos: np.ndarray            # [N, 2]
    color: np.ndarray | int    # [N] 0xRRGGBB, or one colour
    radius: float              # pixels


@dataclass
class Segments:
    begin: np.ndarray  # [M, 2]
    end: np.ndarray    # [M, 2]
    color: int
    radius: float      # pixels (half the line width)
    arrow: bool = False  # drawn with an arrowhead at ``end``


@dataclass
class Triangles:
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    color: np.ndarray  # [M] 0xRRGGBB


@dataclass
class Text:
    text: str
    pos: tuple[float, float]  # top left
    size: int
    color: int = TEXT_COLOR


@dataclass
class Picture:
    circles: list[Circles] = field(default_factory=list)
    segments: list[Segments] = field(default_factory=list)
    triangles: list[Triangles] = field(default_factory=list)
    texts: list[Text] = field(default_factory=list)


def pack_rgb(rgb: np.ndarray) -> np.ndarray:
    """uint8 [..., 3] colours as 0xRRGGBB integers."""
    rgb = np.asarray(rgb, dtype=np.uint32)
    return (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]


def world_bounds(info: RunInfo) -> tuple[float, float, float, float]:
    """(x0, x1, z0, z1) [m] the view opens on: the domain, or where the blocks with room around them (the mound, the
    structure) take less than a third of its length (a flume), that region."""
    x0, x1, z0, z1 = (float(v) for v in info.domain)
    if not info.blocks:
        return x0, x1, z0, z1
    corners = np.vstack([block_outline(spec.outline, spec.center, 0.0) for spec in info.blocks])
    bx0, bz0 = corners.min(axis=0)
    bx1, bz1 = corners.max(axis=0)
    room = max(0.5 * (bx1 - bx0), ZOOM_ROOM)
    if (bx1 - bx0) + 2 * room > ZOOM_SHARE * (x1 - x0):
        return x0, x1, z0, z1
    return max(x0, bx0 - room), min(x1, bx1 + room), z0, min(z1, bz1 + room)


def block_outline(outline, center, angle: float) -> np.ndarray:
    """A block's outline [k, 2] in the world at centroid ``center`` and angle ``angle`` [rad] (counter-clockwise)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.asarray(outline, dtype=np.float64) @ np.array([[c, s], [-s, c]]) + np.asarray(center, dtype=np.float64)


class Layout:
    """What stays fixed over a run: the viewport, the glyph scales, the colour scales, the walls that do not move."""

    def __init__(self, info: RunInfo, size: tuple[int, int], *, speed_max: float):
        self.info, self.size = info, size
        x0, x1, z0, z1 = world_bounds(info)
        margin = BOUNDS_MARGIN * max(x1 - x0, z1 - z0)
        self.viewport = Viewport((x0 - margin, x1 + margin, z0 - margin, z1 + margin), size, WORLD_AREA)
        self.scales = {"pressure": float(info.pressure_color_max), "speed": max(float(speed_max), 1e-6)}
        self.glyph_scales = load_scales(info) if info.blocks else None
        self.radius_px = max(1.0, PARTICLE_RADIUS_SPACINGS * info.particle_spacing * self.viewport.pixels_per_metre)
        self.wall_radius_px = max(1.0, WALL_RADIUS_SPACINGS * info.particle_spacing * self.viewport.pixels_per_metre)
        kind = np.asarray(info.particle_kind)
        still = np.ones(len(kind), dtype=bool)
        if info.moving_particles is not None:
            still[np.asarray(info.moving_particles, dtype=int)] = False
        self.moving = np.flatnonzero(~still)
        position = np.asarray(info.initial_position, dtype=np.float64)
        self.static = []
        for k, color in ((WALL, WALL_COLOR), (DUMMY, DUMMY_COLOR)):
            chosen = np.flatnonzero((kind == k) & still)
            if len(chosen):
                self.static.append(Circles(self.viewport.to_screen(position[chosen]), color, self.wall_radius_px))
        domain = np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]])
        self.outlines = [_closed(self.viewport.to_screen(domain), DOMAIN_COLOR, 1.0)]
        self.outlines += [_closed(self.viewport.to_screen(p), MOUND_COLOR, 1.5) for p in info.mound_polygons]
        if info.wall_segments is not None and len(info.wall_segments):
            ends = np.asarray(info.wall_segments, dtype=np.float64)
            self.outlines.append(Segments(self.viewport.to_screen(ends[:, 0]), self.viewport.to_screen(ends[:, 1]),
                                          WALL_COLOR, 1.5))

    def block_outlines(self, state) -> list[np.ndarray]:
        """Every block's outline [k, 2] in the world at the frame's poses."""
        return [block_outline(spec.outline, state.position[i], float(state.angle[i]))
                for i, spec in enumerate(self.info.blocks)]


def _closed(points: np.ndarray, color: int, radius: float) -> Segments:
    return Segments(points, np.roll(points, -1, axis=0), color, radius)


def particle_colors(layout: Layout, frame: Snapshot, field_name: str, chosen: np.ndarray) -> np.ndarray:
    """0xRRGGBB of the water particles ``chosen`` on the fixed scale of ``field_name``; water in a mound tinted."""
    particles = frame.particles
    if field_name == "pressure":
        values = np.asarray(particles.pressure)[chosen]
    else:
        values = np.linalg.norm(np.asarray(particles.velocity)[chosen], axis=1)
    rgb = map_scalar_to_rgb(values, 0.0, layout.scales[field_name]).astype(np.float64)
    if particles.mound_mask is not None:
        inside = np.asarray(particles.mound_mask)[chosen]
        rgb[inside] = 0.55 * rgb[inside] + 0.45 * MOUND_TINT
    return pack_rgb(np.rint(rgb).astype(np.uint8))


def compose(layout: Layout, frame: Snapshot, controls, status: list[str]) -> Picture:
    """The picture of ``frame``: ``controls`` gives the colour field and the selection, ``status`` the text lines
    at the top."""
    picture = Picture()
    vp, info = layout.viewport, layout.info
    picture.circles.extend(layout.static)
    picture.segments.extend(layout.outlines)
    if frame.particles is not None:
        kind = np.asarray(frame.particles.kind)
        position = np.asarray(frame.particles.position)
        water = np.flatnonzero(kind == FLUID)
        if len(layout.moving):
            picture.circles.append(Circles(vp.to_screen(position[layout.moving]), WALL_COLOR, layout.wall_radius_px))
        if len(water):
            colors = particle_colors(layout, frame, controls.color_field, water)
            picture.circles.append(Circles(vp.to_screen(position[water]), colors, layout.radius_px))
    if info.blocks and frame.blocks is not None:
        add_blocks(picture, layout, frame, controls)
    add_color_bar(picture, layout, controls.color_field)
    add_text(picture, layout, frame, controls, status)
    return picture


def add_blocks(picture: Picture, layout: Layout, frame: Snapshot, controls) -> None:
    """Outlines at the frame's poses; per free block, from its centroid, the arrows of the pressure force (after
    α_b), the drag reaction and the contact resultant, and the arc of the net torque, at the run's glyph scales
    (``tidemmps.recorders.glyphs``, the recording's)."""
    vp, info, state = layout.viewport, layout.info, frame.blocks
    selected = controls.selected_block
    for index, (spec, outline) in enumerate(zip(info.blocks, layout.block_outlines(state))):
        color = SELECTED_COLOR if index == selected else (FIXED_BLOCK_COLOR if spec.fixed else BLOCK_COLOR)
        picture.segments.append(_closed(vp.to_screen(outline), color, 2.5 if index == selected else 1.5))
    free = np.flatnonzero([not spec.fixed for spec in info.blocks])
    scales = layout.glyph_scales
    if not len(free) or scales is None:
        return
    center = np.asarray(state.position, dtype=np.float64)[free]
    origin = vp.to_screen(center)
    forces = [(np.asarray(state.contact_force, dtype=np.float64), CONTACT_FORCE_COLOR)]
    if frame.loads is not None:
        forces.insert(0, (info.alpha_b * np.asarray(frame.loads.pressure_force, dtype=np.float64),
                          PRESSURE_FORCE_COLOR))
        if info.drag_reaction:
            forces.insert(1, (np.asarray(frame.loads.drag_force, dtype=np.float64), DRAG_FORCE_COLOR))
    else:
        forces.insert(0, (np.asarray(state.external_force, dtype=np.float64), PRESSURE_FORCE_COLOR))
    for force, color in forces:
        vector = vp.vector_to_screen(force[free] * scales.force)
        picture.segments.append(Segments(origin, origin + vector, color, 2.0, arrow=True))
    torque = np.asarray(state.external_torque, dtype=np.float64) + np.asarray(state.contact_torque, dtype=np.float64)
    for b in free:
        points = vp.to_screen(torque_arc(state.position[b], ARC_RADIUS_FRACTION * block_size(info.blocks[b]),
                                         torque[b] * scales.torque))
        if len(points) > 3 and np.ptp(points[:-3], axis=0).max() > 0:
            arc, head = points[:-3], points[-3:]
            picture.segments.append(Segments(arc[:-1], arc[1:], TORQUE_COLOR, 2.0))
            picture.segments.append(Segments(head[[0, 2]], head[[1, 1]], TORQUE_COLOR, 2.0))


def add_color_bar(picture: Picture, layout: Layout, field_name: str) -> None:
    u0, u1, v0, v1 = COLOR_BAR
    edges = np.linspace(v0, v1, COLOR_BAR_STEPS + 1)
    colors = pack_rgb(map_scalar_to_rgb((np.arange(COLOR_BAR_STEPS) + 0.5) / COLOR_BAR_STEPS, 0.0, 1.0))
    lo, hi = edges[:-1], edges[1:]
    a = np.column_stack([np.full_like(lo, u0), lo])
    b = np.column_stack([np.full_like(lo, u1), lo])
    c = np.column_stack([np.full_like(lo, u1), hi])
    d = np.column_stack([np.full_like(lo, u0), hi])
    picture.triangles.append(Triangles(np.vstack([a, a]), np.vstack([b, c]), np.vstack([c, d]),
                                       np.concatenate([colors, colors])))
    scale, units = layout.scales[field_name], FIELDS[field_name]
    picture.texts.append(Text(f"{field_name} [{units}]: 0 (bottom) to {scale:.4g} (top)", (u0 - 0.105, v1 + 0.05),
                              13))


def add_text(picture: Picture, layout: Layout, frame: Snapshot, controls, status: list[str]) -> None:
    """The status line; the key help when asked for (h) or paused; the glyph legend with blocks; the selection.

    Each text is one ti.GUI call of ~1.5 ms whatever its length, the largest part of drawing a frame: few, long
    lines."""
    lines = [Text(line, (0.01, 0.99), 15) for line in status]
    if controls.show_help or controls.paused:
        lines.append(Text(KEY_HELP, (0.01, 0.0), 13, DIM_TEXT_COLOR))
    scales = layout.glyph_scales
    if scales is not None:
        drag = "pink the drag, " if layout.info.coupled and layout.info.drag_reaction else ""
        lines.append(Text(
            f"arrows from block centroids, 1 cm = {0.01 / scales.force:.3g} N/m: cyan the pressure force (after "
            f"alpha_b = {layout.info.alpha_b:g}), {drag}red the contacts; yellow arc the net torque, "
            f"{scales.torque:.3g} deg per N m/m (counter-clockwise +)", (0.01, 0.0), 13, DIM_TEXT_COLOR))
    lines += [Text(line, (0.01, 0.0), 13, SELECTED_COLOR) for line in selection_lines(layout, frame, controls)]
    y = 0.99
    for text in lines:
        text.pos = (text.pos[0], y)
        y -= 0.03 if text.size > 13 else 0.026
    picture.texts.extend(lines)


def selection_lines(layout: Layout, frame: Snapshot, controls) -> list[str]:
    """The read-out of the selected block (pose, velocity, loads) or particle (kind, position, velocity,
    pressure)."""
    if controls.selected_block is not None and frame.blocks is not None:
        i, state, loads = controls.selected_block, frame.blocks, frame.loads
        spec = layout.info.blocks[i]
        x, z = state.position[i]
        lines = [f"block {spec.name}{' (fixed)' if spec.fixed else ''}: x {x:.4f} m, z {z:.4f} m, "
                 f"angle {math.degrees(float(state.angle[i])):+.2f} deg",
                 f"  velocity ({state.velocity[i][0]:+.3f}, {state.velocity[i][1]:+.3f}) m/s, "
                 f"rotation {math.degrees(float(state.angular_velocity[i])):+.2f} deg/s"]
        if loads is not None:
            lines.append(f"  pressure force ({loads.pressure_force[i][0]:+.4g}, {loads.pressure_force[i][1]:+.4g}) "
                         f"N/m before alpha_b = {layout.info.alpha_b:g}, drag ({loads.drag_force[i][0]:+.4g}, "
                         f"{loads.drag_force[i][1]:+.4g}) N/m")
            lines.append(f"  torques: pressure {loads.pressure_torque[i]:+.4g}, drag {loads.drag_torque[i]:+.4g}, "
                         f"contact {state.contact_torque[i]:+.4g} N m/m")
        lines.append(f"  fluid load held ({state.external_force[i][0]:+.4g}, {state.external_force[i][1]:+.4g}) N/m, "
                     f"contact force ({state.contact_force[i][0]:+.4g}, {state.contact_force[i][1]:+.4g}) N/m")
        return lines
    if controls.selected_particle is not None and frame.particles is not None:
        p, particles = controls.selected_particle, frame.particles
        kind = {FLUID: "water", WALL: "wall", DUMMY: "dummy"}.get(int(particles.kind[p]), f"kind {particles.kind[p]}")
        (x, z), (u, w) = particles.position[p], particles.velocity[p]
        return [f"particle {p} ({kind}): x {x:.4f} m, z {z:.4f} m, velocity ({u:+.3f}, {w:+.3f}) m/s, "
                f"pressure {particles.pressure[p]:.5g} Pa"]
    return []
