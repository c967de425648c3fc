"""Rerun output of a run (``run.rrd``), optionally streamed live to a viewer that is already listening.

This is the only module of the project that imports ``rerun``. Entity paths and the embedded blueprint are
documented in ``docs/output.md``; in short:

- ``world``           static Transform3D that turns the simulation's z-up plane into rerun's y-down 2D space
- ``world/domain``    static LineStrips2D, the domain outline
- ``world/walls``     static Points2D, wall particles grey and dummy particles darker grey
- ``world/fluid``     Points2D per frame, coloured by pressure on the fixed scale [0, pressure_color_max] Pa; at a
  frame 0 whose pressure is all zero (nothing solved yet) drawn in a neutral grey, with ``world/note`` saying so
- ``legend/colorbar``  static LineStrips2D, the pressure colour scale in a view of its own (x in Pa), and
  ``legend/colorbar/ticks`` (Points2D labelled with the pressures at its ends and middle)
- ``world/mound_water``  Points2D per frame: the water inside a permeable mound, the pressure colour blended with
  brown; ``world/mounds/<k>`` the mound outlines (static)
- ``world/band``      Points2D per frame: the band particles of ``coupling.highlight_block``, a halo drawn behind
  the water points (larger radius, lower draw order), so their pressure colours stay visible
- ``world/wall_segments``  static LineStrips2D, the wall surfaces blocks touch (scenes with blocks)
- ``world/supports``  static Points2D, fixed support discs
- ``world/blocks/<name>``  Transform3D per frame carrying the block's pose (translation r_G, rotation θ about z);
  below it, static in the body frame: ``outline`` (LineStrips2D) and, with ``output.block_particles``,
  ``particles`` (Points2D)
- ``world/forces/{pressure,drag,contact,weight}``  Arrows2D per frame, one arrow per block (``RunInfo.blocks``
  order) from its centroid: α_b × the band pressure force (after α_b), the overlap drag's reaction, the contact
  resultant, the weight of a free block; length = force × :func:`load_scales` ``.force``; ``world/forces/torque``
  LineStrips2D, one arc per block around its centroid whose sweep is the net torque × ``.torque``
  (counter-clockwise positive), with an arrowhead; ``world/forces/<kind>/underlay`` a wider black copy of each;
  ``world/forces/values`` (at most ``LABELLED_BLOCKS`` blocks) a label per block with the values
- ``world/contacts``  Arrows2D per frame: the strongest ``output.contact_arrows`` contacts, force on the block
  particle, length = force × ``contact_force_scale``
- ``legend``          static TextDocument (markdown): the colour scale, the arrow and arc scales, the colours
- ``probes/<name>``   Scalars per frame (a velocity probe has two series, u and w; a block_pose probe has
  ``probes/<name>/<component>`` series because its components have different units); angles in degrees
- ``blocks/<quantity>/<name>``  Scalars per frame per block: x, z [m], angle [deg], speed [m/s],
  contact_force (magnitude) [N/m], contact_torque [N m/m]; in water also pressure_force_x/z (before α_b),
  drag_force_x/z, contact_force_x/z [N/m], pressure_torque, drag_torque, torque (net) [N m/m],
  buoyancy_reference [N/m]
- ``events/<probe>``  TextLog, one entry per event (a block starting to move), at the event's own sim_time
- ``waves``           static Transform3D scaling the wave drawing vertically by ``RunInfo.waves.exaggeration`` (and
  turning it z-up); below it, in true (x, η) metres: ``waves/eta`` LineStrips2D per frame, the surface elevation
  at the cell centres; static ``waves/bed`` (at −h), ``waves/still_water`` (η = 0) and ``waves/gauges`` (a
  vertical mark per water_level gauge, labelled)
- ``solver/<field>``  Scalars per step: dt, and the statistics of the run's stages: ppe_iterations, ppe_residual,
  max_speed, particle_count (with fluid); block_max_speed, contact_count, max_overlap (with blocks);
  wave_max_elevation (with waves)

Everything under ``world`` is logged in simulation coordinates (x, z) [m]. Rerun's 2D views draw +y downwards
and have no setting for the opposite, so the static transform on ``world`` scales y by -1 and the 2D view's
origin is ``/`` (a view does not apply the transform of its own origin entity). Hover read-outs on entities
therefore show true (x, z), and anything logged later under ``world/`` is drawn z-up without further care.

Timelines: ``step`` (sequence) and ``sim_time`` (duration, seconds). Log time (wall clock) is disabled so that
files are reproducible.
"""

from __future__ import annotations

import datetime
import math
import os
import subprocess
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.contract.recorder import Recorder
from tidemmps.contract.run_info import RunInfo
from tidemmps.recorders.colors import map_scalar_to_rgb, qualitative_colors, sample_colormap
from tidemmps.recorders.glyphs import (
    ARC_RADIUS_FRACTION,
    MAX_SWEEP_DEG,
    LoadScales,
    block_size,
    load_scales,
    torque_arc,
)
from tidemmps.recorders.live_viewer import DEFAULT_PORT, listening

__all__ = ["RerunRecorder", "build_blueprint", "solver_series", "DEFAULT_PORT", "view_bounds",
           "colorbar_geometry", "legend_markdown", "display_unit", "block_series_colors"]

WAVE_COLOR = (60, 130, 230)
BED_COLOR = (140, 110, 70)
GAUGE_COLOR = (230, 80, 60)
GAUGE_MARK_HEIGHT = 0.25  # gauge marks reach this fraction of the deepest water above the still level

# Per-block time series: quantity -> units.
BLOCK_QUANTITIES: dict[str, str] = {
    "x": "m", "z": "m", "angle": "deg", "speed": "m/s", "contact_force": "N/m", "contact_torque": "N m/m",
}
# With water, the fluid load on each block, split into its parts (pressure before α_b, drag reaction), and the net
# torque the torque arc draws (α_b × pressure + drag when applied + contact).
COUPLED_BLOCK_QUANTITIES: dict[str, str] = {
    "pressure_force_x": "N/m", "pressure_force_z": "N/m", "drag_force_x": "N/m", "drag_force_z": "N/m",
    "contact_force_x": "N/m", "contact_force_z": "N/m", "pressure_torque": "N m/m", "drag_torque": "N m/m",
    "torque": "N m/m", "buoyancy_reference": "N/m",
}
# Draw order (rerun: higher on top; points default to 30): the band halo behind the water points, block outlines,
# mound outlines and arrows over the water.
DRAW_BAND_HALO = 20.0
DRAW_WATER = 30.0
DRAW_ON_TOP = 50.0
DRAW_CONTACTS = 51.0
DRAW_FORCES = 52.0
DRAW_NOTE = 60.0
MOUND_COLOR = (150, 100, 50)
BLOCK_COLOR = (230, 160, 40)
FIXED_BLOCK_COLOR = (120, 120, 160)
SUPPORT_COLOR = (110, 90, 70)

# The load glyphs, each named in the legend, none of them the NaN magenta: cyan, pink, red and grey are off the
# pressure map (violet - blue - green - yellow); the yellow arc, like every glyph, sits on a black underlay.
PRESSURE_FORCE_COLOR = (0, 215, 255)    # cyan
DRAG_FORCE_COLOR = (255, 120, 200)      # pink
CONTACT_COLOR = (240, 40, 40)           # red: the contact resultant and the single contacts
TORQUE_COLOR = (255, 220, 0)            # yellow
WEIGHT_COLOR = (200, 200, 200)          # light grey, thin: the weight m g of a free block (known, constant)
GLYPH_UNDERLAY_COLOR = (0, 0, 0)        # every glyph is drawn on a wider black copy of itself: readable on any colour
BUOYANCY_SERIES_COLOR = (148, 103, 189)  # purple: the buoyancy reference series (not drawn in the world)
GLYPH_COLOR_NAMES = {PRESSURE_FORCE_COLOR: "cyan", DRAG_FORCE_COLOR: "pink", CONTACT_COLOR: "red",
                     TORQUE_COLOR: "yellow", WEIGHT_COLOR: "thin grey"}
BAND_HALO_COLOR = (255, 255, 255)       # the band highlight, behind the water
BAND_HALO_RADIUS = 0.85                 # band halo radius, in particle spacings (the water points have 0.5)
NEUTRAL_WATER_COLOR = (125, 130, 140)   # water whose pressure is not solved yet (frame 0)
NOTE_COLOR = (230, 230, 230)

# Scales of the load glyphs (load_scales): ρ g × the mean block area (in water; else the mean weight) draws as long
# as the mean block size; that torque times half a block size sweeps a quarter turn; both rounded to 1-2-5.
ROOM_BLOCK_SIZES = 3.0          # the world view opens on the blocks with this many block sizes around them
LABEL_HEIGHT = 1.6              # the value labels sit this many block sizes above the centroid
LABELLED_BLOCKS = 3             # at most this many blocks: a label above each with the values of its glyphs
GROUPED_BLOCKS = 3              # at most this many blocks: one tab of force plots per block

# The pressure colour bar (colorbar_geometry), in a view of its own under the world view, in Pa (x) by Pa (y): a
# bar in the world runs under the weight and contact arrows of blocks on the floor and leaves the screen on a pan.
COLORBAR_SEGMENTS = 64
COLORBAR_HEIGHT = 0.035         # of the pressure range
COLORBAR_MARGIN = 0.06          # left and right of the bar, of the pressure range
COLORBAR_LABEL_ROOM = 0.06      # below the bar for its labels, of the pressure range

WALL_COLOR = (150, 150, 150)
DUMMY_COLOR = (85, 85, 85)
DOMAIN_COLOR = (200, 200, 200)
_BOUNDS_MARGIN = 0.05  # fraction of the domain size added around it in the 2D view
_Z_UP = [1.0, -1.0, 1.0]
_DEGREES = 180.0 / math.pi


class RerunRecorder(Recorder):
    """Writes ``path`` (always) and, with ``live=True``, streams to a viewer on 127.0.0.1:``port`` if one listens.

    Never blocks waiting for a viewer: with nothing listening it warns once and writes the file only.
    """

    def __init__(self, path: str | Path, live: bool = False, port: int = DEFAULT_PORT):
        self.path = Path(path)
        self.live = live
        self.port = port
        self.streaming = False
        self.recording_id: str | None = None
        self._rec: rr.RecordingStream | None = None
        self._info: RunInfo | None = None
        self._radius = 0.0
        self._scales: LoadScales | None = None
        self._resumed: Path | None = None  # the part a resumed run writes, merged into ``path`` on close
        self._weight = np.zeros((0, 2))
        self._note_shown = False

    def open(self, info: RunInfo) -> None:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        self._start(info, f"{info.run_name}-{stamp}", self.path)

    def mark(self) -> dict:
        """The recording id: a resumed run continues the same recording."""
        return {"recording_id": self.recording_id}

    def resume(self, info: RunInfo, mark: object) -> None:
        """Continue the recording of ``mark`` into ``run.rrd.resumed``, merged into ``run.rrd`` on ``close``.

        An .rrd cannot be cut back: frames the interrupted process logged after the checkpoint stay in it, and at
        equal times the viewer shows the resumed run's (logged later, so newer)."""
        if not isinstance(mark, dict) or "recording_id" not in mark:
            raise ValueError(f"{self.path}: the checkpoint has no rerun mark")
        self._resumed = self.path.with_name(self.path.name + ".resumed")
        if self._resumed.is_file():  # an earlier resume that never merged (killed): keep its frames first
            merge_recordings(self.path, self._resumed)
        self._start(info, str(mark["recording_id"]), self._resumed)

    def _start(self, info: RunInfo, recording_id: str, path: Path) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._info = info
        kind = np.asarray(info.particle_kind)
        self._radius = 0.5 * float(info.particle_spacing)
        self._scales = load_scales(info) if info.blocks else None
        # the weight of every free block, (0, -m g) [N/m]; a fixed block's is carried by whatever holds it
        self._weight = np.array([[0.0, 0.0 if spec.fixed else -spec.mass * info.gravity] for spec in info.blocks])
        self.recording_id = recording_id

        rec = self._rec = rr.RecordingStream(info.app_id, recording_id=self.recording_id)
        rec.set_log_time_enabled(False)
        sinks: list = [rr.FileSink(str(path))]
        if self.live:
            if listening(self.port):
                sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{self.port}/proxy"))
                self.streaming = True
            else:
                warnings.warn(f"no rerun viewer listening on 127.0.0.1:{self.port}; writing the file only",
                              RuntimeWarning, stacklevel=2)
        rec.set_sinks(*sinks, default_blueprint=build_blueprint(info))
        rec.send_recording_name(info.run_name)
        rec.send_property("tidemmps", rr.AnyValues(
            package_version=info.package_version, git_commit=info.git_commit, scene=info.scene_text))
        self._log_static(info, kind)

    def _log_static(self, info: RunInfo, kind: np.ndarray) -> None:
        rec = self._rec
        if _has_world(info):  # a wave-only run has no world to draw
            rec.log("world", rr.Transform3D(scale=_Z_UP), static=True)
            x0, x1, z0, z1 = (float(v) for v in info.domain)
            outline = [[x0, z0], [x1, z0], [x1, z1], [x0, z1], [x0, z0]]
            rec.log("world/domain", rr.LineStrips2D([outline], colors=[DOMAIN_COLOR]), static=True)
            rec.log("legend", rr.TextDocument(legend_markdown(info), media_type=rr.MediaType.MARKDOWN),
                    static=True)
        if _has_water(info):
            self._log_colorbar(info)
        still = np.ones(len(kind), dtype=bool)
        if info.moving_particles is not None:
            still[np.asarray(info.moving_particles, dtype=int)] = False
        boundary = np.flatnonzero(((kind == WALL) | (kind == DUMMY)) & still)
        if len(boundary):
            colors = np.where((kind[boundary] == DUMMY)[:, None], DUMMY_COLOR, WALL_COLOR).astype(np.uint8)
            position = np.asarray(info.initial_position, dtype=np.float32)[boundary]
            rec.log("world/walls", rr.Points2D(position, colors=colors, radii=self._radius), static=True)

        for view in _probe_groups(info).values():
            styles: dict[str, tuple[list, list]] = {}  # a multi-component probe: one entity, a series per component
            for (path, name), color in zip(view, qualitative_colors(len(view))):
                styles.setdefault(path, ([], []))
                styles[path][0].append(name)
                styles[path][1].append(color)
            for path, (names, colors) in styles.items():
                rec.log(path, rr.SeriesLines(names=names, colors=colors), static=True)
        for field, units in solver_series(info).items():
            rec.log(f"solver/{field}", rr.SeriesLines(names=[f"{field} [{units}]"], colors=[qualitative_colors(1)[0]]),
                    static=True)
        if info.blocks:
            self._log_static_blocks(info)
        if info.waves is not None:
            self._log_static_waves(info)
        for k, polygon in enumerate(info.mound_polygons):
            outline = np.vstack([polygon, polygon[:1]]).astype(np.float32)
            rec.log(f"world/mounds/{k}", rr.LineStrips2D([outline], colors=[MOUND_COLOR], draw_order=DRAW_ON_TOP),
                    static=True)

    def _log_colorbar(self, info: RunInfo) -> None:
        bar, rec = colorbar_geometry(info), self._rec
        # rerun draws boxes as outlines: the bar is a row of vertical strokes, each as wide as its colour's share
        rec.log("legend/colorbar", rr.LineStrips2D(bar.strokes, colors=bar.colors, radii=bar.stroke_radius),
                static=True)
        rec.log("legend/colorbar/ticks", rr.Points2D(bar.tick_positions, labels=bar.tick_labels, show_labels=True,
                                                     colors=[DOMAIN_COLOR], radii=0.1 * COLORBAR_HEIGHT * bar.range[1]),
                static=True)

    def _log_static_waves(self, info: RunInfo) -> None:
        rec, spec = self._rec, info.waves
        x = np.asarray(spec.x, np.float32)
        h_max = float(np.max(spec.depth))
        rec.log("waves", rr.Transform3D(scale=[1.0, -float(spec.exaggeration), 1.0]), static=True)
        rec.log("waves/bed", rr.LineStrips2D([np.column_stack([x, -np.asarray(spec.depth, np.float32)])],
                                             colors=[BED_COLOR]), static=True)
        ends = [[float(spec.x_faces[0]), 0.0], [float(spec.x_faces[-1]), 0.0]]
        rec.log("waves/still_water", rr.LineStrips2D([ends], colors=[DOMAIN_COLOR]), static=True)
        if spec.gauges:
            marks = [[[gx, -float(np.interp(gx, spec.x, spec.depth))], [gx, GAUGE_MARK_HEIGHT * h_max]]
                     for _, gx in spec.gauges]
            rec.log("waves/gauges", rr.LineStrips2D(marks, colors=[GAUGE_COLOR], labels=[n for n, _ in spec.gauges],
                                                    show_labels=True), static=True)

    def _log_static_blocks(self, info: RunInfo) -> None:
        rec = self._rec
        if info.wall_segments is not None and len(info.wall_segments):
            rec.log("world/wall_segments", rr.LineStrips2D(np.asarray(info.wall_segments, np.float32),
                                                           colors=[WALL_COLOR]), static=True)
        if info.support_position is not None and len(info.support_position):
            rec.log("world/supports", rr.Points2D(np.asarray(info.support_position, np.float32),
                                                  colors=[SUPPORT_COLOR], radii=0.5 * info.block_spacing),
                    static=True)
        colors = block_series_colors(info)
        for spec in info.blocks:
            outline = np.vstack([spec.outline, spec.outline[:1]]).astype(np.float32)
            color = FIXED_BLOCK_COLOR if spec.fixed else BLOCK_COLOR
            rec.log(f"world/blocks/{spec.name}/outline",
                    rr.LineStrips2D([outline], colors=[color], radii=0.15 * info.block_spacing,
                                    draw_order=DRAW_ON_TOP), static=True)
            if info.block_particles:
                rec.log(f"world/blocks/{spec.name}/particles",
                        rr.Points2D(np.asarray(spec.particle_offsets, np.float32), colors=[color],
                                    radii=0.5 * info.block_spacing), static=True)
            for quantity, units in block_quantities(info).items():
                rec.log(f"blocks/{quantity}/{spec.name}",
                        rr.SeriesLines(names=[_block_series_name(info, quantity, spec.name, units)],
                                       colors=[colors[quantity, spec.name]]), static=True)

    def record_steps(self, steps: Sequence[StepStats]) -> None:
        rec = self._require_open()
        indexes = [
            rr.TimeColumn("step", sequence=np.array([s.step for s in steps], dtype=np.int64)),
            rr.TimeColumn("sim_time", duration=np.array([s.time for s in steps], dtype=np.float64)),
        ]
        for field in solver_series(self._info):
            values = np.array([s[field] for s in steps], dtype=np.float64)
            rec.send_columns(f"solver/{field}", indexes=indexes, columns=rr.Scalars.columns(scalars=values))

    def record_frame(self, snap: Snapshot) -> None:
        rec = self._require_open()
        info = self._info
        rec.set_time("step", sequence=int(snap.step))
        rec.set_time("sim_time", duration=float(snap.time))
        if snap.particles is not None:
            self._log_particles(snap)
        for name, value in snap.probes.items():
            spec = info.probe(name)  # KeyError for an undeclared probe
            value = np.asarray(value, dtype=np.float64).reshape(-1)
            if spec.component_units:
                for index, (component, item) in enumerate(zip(spec.components, value)):
                    rec.log(f"probes/{name}/{component}", rr.Scalars([item * display_unit(spec.unit_of(index))[1]]))
            else:
                rec.log(f"probes/{name}", rr.Scalars(value * display_unit(spec.units)[1]))
        if info.blocks:
            self._log_blocks(snap)
        if info.waves is not None:
            if snap.waves is None:
                raise ValueError("snapshot has no wave state but the run has a wave model")
            line = np.column_stack([info.waves.x, snap.waves.eta]).astype(np.float32)
            rec.log("waves/eta", rr.LineStrips2D([line], colors=[WAVE_COLOR], draw_order=DRAW_ON_TOP))
        for event in snap.events:
            rec.set_time("sim_time", duration=float(event.time))
            rec.log(f"events/{event.probe}", rr.TextLog(event.message, level="INFO"))
        rec.set_time("sim_time", duration=float(snap.time))

    def _log_particles(self, snap: Snapshot) -> None:
        rec, info, particles = self._rec, self._info, snap.particles
        position, pressure = np.asarray(particles.position), np.asarray(particles.pressure)
        if position.shape != (info.particle_count, 2) or pressure.shape != (info.particle_count,):
            raise ValueError(f"snapshot position {position.shape} / pressure {pressure.shape} do not match "
                             f"particle_count {info.particle_count}")
        fluid = np.flatnonzero(np.asarray(particles.kind) == FLUID)  # the water still in the domain
        if info.moving_particles is not None:
            moving = np.asarray(info.moving_particles, dtype=int)
            rec.log("world/moving_walls", rr.Points2D(position[moving].astype(np.float32), colors=[WALL_COLOR],
                                                      radii=self._radius))
        mask = particles.mound_mask
        in_mound = np.zeros(len(fluid), dtype=bool) if mask is None else np.asarray(mask)[fluid]
        scale = float(info.pressure_color_max)
        # Before the first step nothing is solved: an all-zero pressure there is no reading, so it is not coloured.
        unsolved = snap.step == 0 and len(fluid) > 0 and not np.any(pressure[fluid])

        def colors_of(ids: np.ndarray) -> np.ndarray:
            if unsolved:
                return np.tile(np.array(NEUTRAL_WATER_COLOR, np.uint8), (len(ids), 1))
            return map_scalar_to_rgb(pressure[ids], 0.0, scale)

        water = fluid[~in_mound]
        if len(fluid):
            rec.log("world/fluid", rr.Points2D(position[water].astype(np.float32), colors=colors_of(water),
                                               radii=self._radius, draw_order=DRAW_WATER))
        if info.mound_polygons:
            mound = fluid[in_mound]
            tint = (0.5 * colors_of(mound) + 0.5 * np.array(MOUND_COLOR)).astype(np.uint8)
            rec.log("world/mound_water", rr.Points2D(position[mound].astype(np.float32), colors=tint,
                                                     radii=self._radius, draw_order=DRAW_WATER))
        if unsolved:
            x0, x1, _, z1 = view_region(info)
            rec.log("world/note", rr.Points2D(
                [[0.5 * (x0 + x1), z1]], colors=[NOTE_COLOR], radii=0.0, draw_order=DRAW_NOTE, show_labels=True,
                labels=["frame 0: nothing is solved before the first step (pressure, loads); water drawn grey"]))
            self._note_shown = True
        elif self._note_shown:
            rec.log("world/note", rr.Clear(recursive=False))
            self._note_shown = False
        band_mask = snap.loads.band_mask if snap.loads is not None else None
        if band_mask is not None:
            band = np.flatnonzero(np.asarray(band_mask))
            rec.log("world/band", rr.Points2D(position[band].astype(np.float32), colors=[BAND_HALO_COLOR],
                                              radii=BAND_HALO_RADIUS * float(info.particle_spacing),
                                              draw_order=DRAW_BAND_HALO))

    def _log_blocks(self, snap: Snapshot) -> None:
        rec, info, state = self._rec, self._info, snap.blocks
        if state is None:
            raise ValueError("snapshot has no block state but the run has blocks")
        speed = np.linalg.norm(state.velocity, axis=1)
        force = np.linalg.norm(state.contact_force, axis=1)
        torque = np.asarray(state.external_torque, float) + np.asarray(state.contact_torque, float)
        for index, spec in enumerate(info.blocks):
            x, z = (float(v) for v in state.position[index])
            angle = float(state.angle[index])
            rec.log(f"world/blocks/{spec.name}", rr.Transform3D(
                translation=[x, z, 0.0], rotation=rr.RotationAxisAngle(axis=[0.0, 0.0, 1.0], radians=angle)))
            values = {"x": x, "z": z, "angle": np.degrees(angle), "speed": speed[index],
                      "contact_force": force[index], "contact_torque": state.contact_torque[index]}
            if info.coupled:
                loads = snap.loads
                values.update(
                    pressure_force_x=loads.pressure_force[index, 0], pressure_force_z=loads.pressure_force[index, 1],
                    drag_force_x=loads.drag_force[index, 0], drag_force_z=loads.drag_force[index, 1],
                    contact_force_x=state.contact_force[index, 0], contact_force_z=state.contact_force[index, 1],
                    pressure_torque=loads.pressure_torque[index], drag_torque=loads.drag_torque[index],
                    torque=torque[index], buoyancy_reference=loads.buoyancy_reference[index])
            for quantity, value in values.items():
                rec.log(f"blocks/{quantity}/{spec.name}", rr.Scalars([float(value)]))
        self._log_load_glyphs(snap, torque)
        points, forces = np.asarray(state.contact_points), np.asarray(state.contact_forces)
        if len(points) and info.contact_arrows > 0:
            strongest = np.argsort(-np.linalg.norm(forces, axis=1), kind="stable")[: info.contact_arrows]
            rec.log("world/contacts", rr.Arrows2D(
                origins=points[strongest].astype(np.float32),
                vectors=(forces[strongest] * info.contact_force_scale).astype(np.float32),
                colors=[CONTACT_COLOR], radii=0.06 * info.block_spacing, draw_order=DRAW_CONTACTS))
        else:
            rec.log("world/contacts", rr.Clear(recursive=False))

    def _log_load_glyphs(self, snap: Snapshot, torque: np.ndarray) -> None:
        """The arrows of the forces on each block from its centroid and the arc of its net torque, each on a wider
        black copy of itself, and (few blocks) a label above each block with the values."""
        rec, info, state, scales = self._rec, self._info, snap.blocks, self._scales
        centre = np.asarray(state.position, np.float64)
        forces = {"contact": np.asarray(state.contact_force, np.float64), "weight": self._weight}
        if info.coupled:
            forces["pressure"] = info.alpha_b * np.asarray(snap.loads.pressure_force, np.float64)
            forces["drag"] = np.asarray(snap.loads.drag_force, np.float64)
        names = [spec.name for spec in info.blocks]
        d0 = info.block_spacing
        # the thickest arrow lowest, so that a thinner one along the same line leaves its edges visible
        for kind, width, order in (("weight", 0.12, 0.0), ("pressure", 0.3, 0.0), ("drag", 0.22, 0.2),
                                   ("contact", 0.15, 0.4)):
            if kind not in forces:
                continue
            origins, vectors = centre.astype(np.float32), (forces[kind] * scales.force).astype(np.float32)
            rec.log(f"world/forces/{kind}", rr.Arrows2D(
                origins=origins, vectors=vectors, colors=[_GLYPH_COLORS[kind]], radii=width * d0, show_labels=False,
                labels=[f"{name}: {kind} {np.hypot(*v):.3g} N/m" for name, v in zip(names, forces[kind])],
                draw_order=DRAW_FORCES + order + 0.1))
            rec.log(f"world/forces/{kind}/underlay", rr.Arrows2D(
                origins=origins, vectors=vectors, colors=[GLYPH_UNDERLAY_COLOR], radii=width * d0 + 0.08 * d0,
                draw_order=DRAW_FORCES + order))
        arcs = [torque_arc(centre[b], ARC_RADIUS_FRACTION * block_size(spec), torque[b] * scales.torque)
                .astype(np.float32) for b, spec in enumerate(info.blocks)]
        rec.log("world/forces/torque", rr.LineStrips2D(
            arcs, colors=[TORQUE_COLOR], radii=0.12 * d0, labels=[f"{n}: torque {t:.3g} N m/m" for n, t in
                                                                 zip(names, torque)],
            show_labels=False, draw_order=DRAW_FORCES + 0.7))
        rec.log("world/forces/torque/underlay", rr.LineStrips2D(
            arcs, colors=[GLYPH_UNDERLAY_COLOR], radii=0.2 * d0, draw_order=DRAW_FORCES + 0.6))
        if len(names) <= LABELLED_BLOCKS:  # the values, above each block (a label there covers no glyph)
            above = centre + np.array([0.0, LABEL_HEIGHT * max(block_size(spec) for spec in info.blocks)])
            labels = [f"{spec.name}{' (fixed)' if spec.fixed else ''}: "
                      + ", ".join(f"{kind} {np.hypot(*forces[kind][b]):.3g}" for kind in _FORCE_ORDER
                                  if kind in forces and not (kind == "weight" and spec.fixed))
                      + f" N/m; torque {torque[b]:.3g} N m/m" for b, spec in enumerate(info.blocks)]
            rec.log("world/forces/values", rr.Points2D(above.astype(np.float32), radii=0.0, labels=labels,
                                                       show_labels=True, colors=[NOTE_COLOR], draw_order=DRAW_NOTE))

    def close(self, status: str) -> None:
        rec, self._rec = self._rec, None
        if rec is not None:
            rec.disconnect()  # writes the footer; without it readers cannot index the file
        if self._resumed is not None and self._resumed.is_file():
            merge_recordings(self.path, self._resumed)

    def _require_open(self) -> rr.RecordingStream:
        if self._rec is None:
            raise RuntimeError(f"RerunRecorder({self.path}) is not open")
        return self._rec


_FORCE_ORDER = ("weight", "pressure", "drag", "contact")
_GLYPH_COLORS = {"pressure": PRESSURE_FORCE_COLOR, "drag": DRAG_FORCE_COLOR, "contact": CONTACT_COLOR,
                 "torque": TORQUE_COLOR, "weight": WEIGHT_COLOR}


# ---------------------------------------------------------------- scales and glyphs

def display_unit(units: str) -> tuple[str, float]:
    """The units a recording shows a quantity in and the factor from the stored units: angles in degrees."""
    if units == "rad":
        return "deg", _DEGREES
    if units == "rad/s":
        return "deg/s", _DEGREES
    return units, 1.0


# ---------------------------------------------------------------- the world view: region, colour bar, legend

def _has_world(info: RunInfo) -> bool:
    return bool(info.particle_count or info.blocks)


def _has_water(info: RunInfo) -> bool:
    return bool(np.any(np.asarray(info.particle_kind) == FLUID))


def view_region(info: RunInfo) -> tuple[float, float, float, float]:
    """(x0, x1, z0, z1) [m] of the scene the world view opens on: the domain, or with blocks, the blocks with room
    around them (half their extent, at least ``ROOM_BLOCK_SIZES`` block sizes) within the domain, down to its
    floor."""
    x0, x1, z0, z1 = (float(v) for v in info.domain)
    if not info.blocks:
        return x0, x1, z0, z1
    corners = np.vstack([np.asarray(spec.outline, float) + np.asarray(spec.center, float) for spec in info.blocks])
    bx0, bz0 = corners.min(axis=0)
    bx1, bz1 = corners.max(axis=0)
    size = max(block_size(spec) for spec in info.blocks)
    room = max(0.5 * (bx1 - bx0), ROOM_BLOCK_SIZES * size)
    return max(x0, bx0 - room), min(x1, bx1 + room), z0, min(z1, bz1 + room)


@dataclass(frozen=True, eq=False)
class ColorBar:
    """The pressure colour bar in its own view, x in Pa (hovering it reads the pressure), y downwards:
    ``strokes`` [k, 2, 2] (vertical strokes, one per colour, ``stroke_radius`` wide), their ``colors`` [k, 3], the
    ``tick_positions`` [3, 2] and ``tick_labels`` at its ends and middle, ``range`` (0, top) [Pa] and the visual
    ``bounds`` (x0, x1, y0, y1) of its view."""

    strokes: np.ndarray
    stroke_radius: float
    colors: np.ndarray
    tick_positions: np.ndarray
    tick_labels: list[str]
    range: tuple[float, float]
    bounds: tuple[float, float, float, float]


def format_pressure(value: float) -> str:
    """``1.47 kPa``, ``850 Pa``."""
    return f"{value / 1000.0:.3g} kPa" if abs(value) >= 1000.0 else f"{value:.3g} Pa"


def colorbar_geometry(info: RunInfo) -> ColorBar:
    """The colour bar of the pressure scale [0, ``pressure_color_max``]: ``COLORBAR_SEGMENTS`` strokes side by side
    from x = 0 to x = p_max [Pa], ``COLORBAR_HEIGHT`` p_max high, labelled at 0, half and the top of the scale."""
    p_max = float(info.pressure_color_max)
    step = p_max / COLORBAR_SEGMENTS
    x = step * (np.arange(COLORBAR_SEGMENTS) + 0.5)
    height = COLORBAR_HEIGHT * p_max
    strokes = np.stack([np.column_stack([x, np.zeros_like(x)]), np.column_stack([x, np.full_like(x, height)])],
                       axis=1)
    colors = sample_colormap((np.arange(COLORBAR_SEGMENTS) + 0.5) / COLORBAR_SEGMENTS)
    ticks = np.array([[f * p_max, height] for f in (0.0, 0.5, 1.0)])
    labels = [format_pressure(0.0), f"pressure {format_pressure(0.5 * p_max)}", format_pressure(p_max)]
    margin = COLORBAR_MARGIN * p_max
    bounds = (-margin, p_max + margin, -0.5 * height, height + COLORBAR_LABEL_ROOM * p_max)
    return ColorBar(strokes.astype(np.float32), 0.75 * step, colors, ticks.astype(np.float32), labels, (0.0, p_max),
                    bounds)


def view_bounds(info: RunInfo) -> tuple[float, float, float, float]:
    """(x0, x1, z0, z1) [m] the world view opens on (:func:`view_region`)."""
    return view_region(info)


def _length(metres: float) -> str:
    for unit, size in (("m", 1.0), ("cm", 0.01), ("mm", 0.001)):
        if metres >= size:
            return f"{metres / size:.3g} {unit}"
    return f"{metres:.3g} m"


def legend_markdown(info: RunInfo) -> str:
    """The legend shown under the world view: the pressure colour scale, the scales and colours of the load glyphs,
    the band halo and the units of angles (markdown, one bullet per item)."""
    lines = []
    if _has_water(info):
        p_max = float(info.pressure_color_max)
        lines.append(
            f"- **Pressure**: colour bar under the view, 0 Pa (violet) to {format_pressure(p_max)} = {p_max:.4g} Pa "
            "(yellow), fixed for the run (`output.pressure_color_max`), clipped at both ends, NaN magenta. "
            "Frame 0 is drawn grey when its pressure is all zero: nothing is solved before the first step.")
    if info.blocks:
        s = load_scales(info)
        unit = _length(s.unit_length)
        reference = "ρ g × mean block area" if info.water_density > 0.0 else "mean block weight"
        parts = []
        if info.coupled:
            drag = "" if info.drag_reaction else " (not applied to the blocks: `coupling.drag_reaction` off)"
            parts += [f"**{GLYPH_COLOR_NAMES[PRESSURE_FORCE_COLOR]}** pressure, after α_b (α_b = {info.alpha_b:.3g}; "
                      "the `blocks/pressure_force_*` plots are before α_b)",
                      f"**{GLYPH_COLOR_NAMES[DRAG_FORCE_COLOR]}** overlap drag{drag}"]
        parts.append(f"**{GLYPH_COLOR_NAMES[CONTACT_COLOR]}** contact resultant")
        parts.append(f"**{GLYPH_COLOR_NAMES[WEIGHT_COLOR]}** weight m g (free blocks)")
        lines.append(
            f"- **Forces** from each block's centroid: **{unit} = {s.force_per_unit_length:.3g} N/m** "
            f"({s.force:.3g} m per N/m; {reference} {s.reference_force:.3g} N/m draws "
            f"{_length(s.reference_force * s.force)}): " + ", ".join(parts) + ". Thin red arrows: single contacts, "
            f"{unit} = {s.unit_length / max(info.contact_force_scale, 1e-300):.3g} N/m.")
        net = "α_b × pressure + drag + contact" if info.coupled else "contact"
        lines.append(
            f"- **Torque**: {GLYPH_COLOR_NAMES[TORQUE_COLOR]} arc around the centroid, the net torque ({net}), "
            f"**{s.torque:.3g}° per N m/m**, counter-clockwise positive (z up), at most {MAX_SWEEP_DEG:.0f}°.")
    if info.coupled:
        lines.append("- **Band** of `coupling.highlight_block`: white rings behind its water particles. "
                     "Angles in degrees.")
    else:
        lines.append("- Angles in degrees.")
    return "\n".join(lines)


# ---------------------------------------------------------------- series and layout

def merge_recordings(path: Path, part: Path) -> None:
    """``path`` followed by ``part``, as one .rrd at ``path`` (``rerun rrd merge``; an earlier file without its
    footer, from a killed process, is read as far as it goes); ``part`` is removed. If the merge fails, both files
    stay and a warning says so."""
    merged = path.with_name(path.name + ".merged")
    inputs = [str(p) for p in (path, part) if p.is_file()]
    result = subprocess.run([sys.executable, "-m", "rerun", "rrd", "merge", "--continue-on-error", *inputs, "-o",
                             str(merged)], capture_output=True, text=True, env={**os.environ, "CI": "1"})
    if result.returncode != 0 or not merged.is_file():
        warnings.warn(f"could not merge {part} into {path} ({result.stderr.strip()[-200:]}); both are kept",
                      RuntimeWarning, stacklevel=2)
        return
    os.replace(merged, path)
    part.unlink()


def block_quantities(info: RunInfo) -> dict[str, str]:
    """The per-block series of this run: pose and contacts, and the fluid-load parts when blocks are in water."""
    return {**BLOCK_QUANTITIES, **(COUPLED_BLOCK_QUANTITIES if info.coupled else {})}


def _grouped(info: RunInfo) -> bool:
    """Few blocks: one tab of force and torque plots per block, the parts of the load in one plot."""
    return len(info.blocks) <= GROUPED_BLOCKS


def _block_force_views(info: RunInfo) -> list[tuple[str, str, list[str]]]:
    """(view name, units, quantities) of the force and torque plots of one block."""
    if info.coupled:
        return [("force x", "N/m", ["pressure_force_x", "drag_force_x", "contact_force_x"]),
                ("force z", "N/m", ["pressure_force_z", "drag_force_z", "contact_force_z", "buoyancy_reference"]),
                ("torque", "N m/m", ["pressure_torque", "drag_torque", "contact_torque", "torque"])]
    return [("contact force", "N/m", ["contact_force"]), ("torque", "N m/m", ["contact_torque"])]


_QUANTITY_COLORS = {
    "pressure_force_x": PRESSURE_FORCE_COLOR, "pressure_force_z": PRESSURE_FORCE_COLOR,
    "pressure_torque": PRESSURE_FORCE_COLOR, "drag_force_x": DRAG_FORCE_COLOR, "drag_force_z": DRAG_FORCE_COLOR,
    "drag_torque": DRAG_FORCE_COLOR, "contact_force_x": CONTACT_COLOR, "contact_force_z": CONTACT_COLOR,
    "contact_torque": CONTACT_COLOR, "contact_force": CONTACT_COLOR, "torque": TORQUE_COLOR,
    "buoyancy_reference": BUOYANCY_SERIES_COLOR,
}


def block_series_colors(info: RunInfo) -> dict[tuple[str, str], tuple[int, int, int]]:
    """(quantity, block) -> series colour. With few blocks the force and torque series take the colours of their
    glyphs in the world view (each block has its own plots); every plot of all blocks (and, with many blocks,
    every plot) gives block k the k-th colour of the qualitative palette."""
    palette = qualitative_colors(len(info.blocks))
    grouped = {q for _, _, quantities in _block_force_views(info) for q in quantities} if _grouped(info) else set()
    return {(quantity, spec.name): _QUANTITY_COLORS[quantity] if quantity in grouped else palette[k]
            for quantity in block_quantities(info) for k, spec in enumerate(info.blocks)}


_SERIES_LABELS = {
    "pressure_force_x": "pressure (before α_b)", "pressure_force_z": "pressure (before α_b)",
    "pressure_torque": "pressure (before α_b)", "drag_force_x": "drag", "drag_force_z": "drag",
    "drag_torque": "drag", "contact_force_x": "contact", "contact_force_z": "contact", "contact_torque": "contact",
    "contact_force": "contact |F|", "torque": "net (as drawn)", "buoyancy_reference": "ρ g A below the level",
}


def _block_series_name(info: RunInfo, quantity: str, name: str, units: str) -> str:
    if _grouped(info) and quantity in _SERIES_LABELS:
        return f"{name} {_SERIES_LABELS[quantity]} [{units}]"
    return f"{name} [{units}]"


def _block_views(info: RunInfo) -> rrb.Tabs:
    """Few blocks: per block a tab of its force plots (the parts of the load together) and one of its torque plot,
    then one tab per pose quantity with every block. Many blocks: one tab per quantity with every block."""
    names = [spec.name for spec in info.blocks]
    units = block_quantities(info)
    tabs: list = []
    if _grouped(info):
        pose = ["angle", "x", "z", "speed"]
        for name in names:
            views = [rrb.TimeSeriesView(name=f"{name}: {title} [{u}]", origin="/blocks",
                                        contents=[f"/blocks/{q}/{name}" for q in quantities])
                     for title, u, quantities in _block_force_views(info)]
            forces, torques = views[:-1], views[-1]
            tabs.append(forces[0] if len(forces) == 1 else rrb.Vertical(*forces, name=f"{name}: forces"))
            tabs.append(torques)
    else:
        forces_first = [q for _, _, quantities in _block_force_views(info) for q in quantities]
        pose = [*dict.fromkeys(forces_first), *(q for q in units if q not in forces_first)]
    for quantity in pose:
        tabs.append(rrb.TimeSeriesView(name=f"blocks: {quantity} [{units[quantity]}]", origin=f"/blocks/{quantity}"))
    return rrb.Tabs(*tabs, name="blocks", active_tab=0)


def _probe_groups(info: RunInfo) -> dict[str, list[tuple[str, str]]]:
    """Units shown -> [(entity path, series name)] of the probes: one plot per unit (pressures and water levels
    differ by orders of magnitude); a probe whose components differ in units has an entity per component."""
    groups: dict[str, list[tuple[str, str]]] = {}
    for spec in info.probes:
        if spec.component_units:
            for index, component in enumerate(spec.components):
                shown = display_unit(spec.unit_of(index))[0]
                groups.setdefault(shown, []).append(
                    (f"probes/{spec.name}/{component}", f"{spec.name} {component} [{shown}]"))
        else:
            shown = display_unit(spec.units)[0]
            for component in spec.components:
                name = f"{spec.name} [{shown}]" if len(spec.components) == 1 else f"{spec.name} {component} [{shown}]"
                groups.setdefault(shown, []).append((f"probes/{spec.name}", name))
    return groups


def solver_series(info: RunInfo) -> dict[str, str]:
    """The step statistics plotted for this run: whatever its stages report, then dt, with their units."""
    return {**{spec.name: spec.units for spec in info.statistics}, "dt": "s"}


def build_blueprint(info: RunInfo) -> rrb.Blueprint:
    """The layout embedded in the file: the 2D scene with its legend on the left, the plots on the right.

    Probes are grouped into one plot per unit (pressures and water levels differ by orders of magnitude); the
    solver statistics, which differ just as much, get one plot each in a tab group. With blocks the right column
    is led by the block plots (:func:`_block_views`) and the probe and solver plots share one tab group below.
    """
    x0, x1, z0, z1 = view_bounds(info)
    margin = _BOUNDS_MARGIN * max(x1 - x0, z1 - z0)
    # Bounds are in the view's (root) space, where y = -z.
    scene = rrb.Spatial2DView(
        name="world", origin="/", contents=["/world/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=[x0 - margin, x1 + margin], y_range=[-z1 - margin, -z0 + margin]))

    groups = _probe_groups(info)
    probe_views = [
        rrb.TimeSeriesView(name="probes" if len(groups) == 1 else f"probes [{units}]", origin="/probes",
                           contents=sorted({f"/{path}" for path, _ in series}))
        for units, series in groups.items()
    ]
    solver_views = [rrb.TimeSeriesView(name=f"solver: {field}", origin=f"/solver/{field}")
                    for field in solver_series(info)]
    events = [f"/events/{spec.name}" for spec in info.probes if spec.events]
    event_view = [rrb.TextLogView(name="events", origin="/events")] if events else []
    if info.blocks:
        plots = rrb.Vertical(_block_views(info), rrb.Tabs(*probe_views, *solver_views, name="probes and solver",
                                                          active_tab=0),
                             *event_view, row_shares=[4, 2, 1][: 2 + len(event_view)])
    else:
        plots = rrb.Vertical(*probe_views, *event_view, rrb.Tabs(*solver_views, name="solver", active_tab=0))
    scenes = [scene] if _has_world(info) else []
    if info.waves is not None:
        scenes.append(wave_view(info))
    if _has_world(info):
        shares = [6, 3][: len(scenes)]  # the world, and the wave profile under it
        if _has_water(info):
            x0, x1, y0, y1 = colorbar_geometry(info).bounds
            scenes.append(rrb.Spatial2DView(
                name="pressure colour scale [Pa]", origin="/legend/colorbar", contents=["/legend/colorbar/**"],
                visual_bounds=rrb.VisualBounds2D(x_range=[x0, x1], y_range=[y0, y1])))
            shares.append(1)
        scenes.append(rrb.TextDocumentView(name="legend", origin="/legend", contents=["/legend"]))
        shares.append(2)
        left = rrb.Vertical(*scenes, row_shares=shares)
    else:
        left = scenes[0] if len(scenes) == 1 else rrb.Vertical(*scenes)
    return rrb.Blueprint(
        rrb.Horizontal(left, plots, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
    )


def wave_view(info: RunInfo) -> rrb.Spatial2DView:
    """The Boussinesq profile: η(x) over the bed, both exaggerated vertically by ``info.waves.exaggeration``."""
    spec = info.waves
    x0, x1 = float(spec.x_faces[0]), float(spec.x_faces[-1])
    depth = float(spec.exaggeration) * float(np.max(spec.depth))
    margin = _BOUNDS_MARGIN * (x1 - x0)
    return rrb.Spatial2DView(
        name=f"waves (vertical x{spec.exaggeration:.3g})", origin="/", contents=["/waves/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=[x0 - margin, x1 + margin],
                                         y_range=[-(GAUGE_MARK_HEIGHT + 0.1) * depth, 1.05 * depth]))
