"""Rerun output of a run (``run.rrd``), optionally streamed live to a viewer that is already listening.

This is the only module of the project that imports ``rerun``. Entity paths and the embedded blueprint are
documented in ``docs/output.md``; in short:

- ``world``           static Transform3D that turns the simulation's z-up plane into rerun's y-down 2D space
- ``world/domain``    static LineStrips2D, the domain outline
- ``world/walls``     static Points2D, wall particles grey and dummy particles darker grey
- ``world/fluid``     Points2D per frame, coloured by pressure on the fixed scale [0, pressure_color_max] Pa
- ``world/mound_water``  Points2D per frame: the water inside a permeable mound, the pressure colour blended with
  brown; ``world/mounds/<k>`` the mound outlines (static)
- ``world/band``      Points2D per frame: the band particles of ``coupling.highlight_block``
- ``world/wall_segments``  static LineStrips2D, the wall surfaces blocks touch (scenes with blocks)
- ``world/supports``  static Points2D, fixed support discs
- ``world/blocks/<name>``  Transform3D per frame carrying the block's pose (translation r_G, rotation θ about z);
  below it, static in the body frame: ``outline`` (LineStrips2D) and, with ``output.block_particles``,
  ``particles`` (Points2D)
- ``world/contacts``  Arrows2D per frame: the strongest ``output.contact_arrows`` contacts, force on the block
  particle, length = force × ``contact_force_scale``
- ``probes/<name>``   Scalars per frame (a velocity probe has two series, u and w; a block_pose probe has
  ``probes/<name>/<component>`` series because its components have different units)
- ``blocks/<quantity>/<name>``  Scalars per frame per block: x, z [m], angle [deg], speed [m/s],
  contact_force (magnitude) [N/m], contact_torque [N m/m]; in water also pressure_force_x/z (before α_b),
  drag_force_x/z, contact_force_x/z [N/m], pressure_torque, drag_torque [N m/m], buoyancy_reference [N/m]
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
import socket
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.contract.recorder import Recorder
from tidemmps.contract.run_info import RunInfo
from tidemmps.recorders.colors import map_scalar_to_rgb

__all__ = ["RerunRecorder", "viewer_listening", "build_blueprint", "solver_series", "DEFAULT_PORT"]

DEFAULT_PORT = 9876
VIEWER_PROBE_TIMEOUT_S = 0.2
WAVE_COLOR = (60, 130, 230)
BED_COLOR = (140, 110, 70)
GAUGE_COLOR = (230, 80, 60)
GAUGE_MARK_HEIGHT = 0.25  # gauge marks reach this fraction of the deepest water above the still level

# Per-block time series: quantity -> units.
BLOCK_QUANTITIES: dict[str, str] = {
    "x": "m", "z": "m", "angle": "deg", "speed": "m/s", "contact_force": "N/m", "contact_torque": "N m/m",
}
# With water, the fluid load on each block, split into its parts (pressure before α_b, drag reaction).
COUPLED_BLOCK_QUANTITIES: dict[str, str] = {
    "pressure_force_x": "N/m", "pressure_force_z": "N/m", "drag_force_x": "N/m", "drag_force_z": "N/m",
    "contact_force_x": "N/m", "contact_force_z": "N/m", "pressure_torque": "N m/m", "drag_torque": "N m/m",
    "buoyancy_reference": "N/m",
}
# Draw order (rerun: higher on top; points default to 30): block outlines, mound outlines and contact arrows over
# the water, the highlighted band particles over the other water particles.
DRAW_ON_TOP = 50.0
DRAW_BAND = 40.0
MOUND_COLOR = (150, 100, 50)
BAND_COLOR = (255, 60, 200)
BLOCK_COLOR = (230, 160, 40)
FIXED_BLOCK_COLOR = (120, 120, 160)
SUPPORT_COLOR = (110, 90, 70)
CONTACT_COLOR = (220, 40, 40)

WALL_COLOR = (150, 150, 150)
DUMMY_COLOR = (85, 85, 85)
DOMAIN_COLOR = (200, 200, 200)
_BOUNDS_MARGIN = 0.05  # fraction of the domain size added around it in the 2D view
_Z_UP = [1.0, -1.0, 1.0]


def viewer_listening(port: int = DEFAULT_PORT, host: str = "127.0.0.1",
                     timeout: float = VIEWER_PROBE_TIMEOUT_S) -> bool:
    """Whether something accepts TCP connections on host:port within ``timeout`` seconds."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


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

    def open(self, info: RunInfo) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._info = info
        kind = np.asarray(info.particle_kind)
        self._radius = 0.5 * float(info.particle_spacing)
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        self.recording_id = f"{info.run_name}-{stamp}"

        rec = self._rec = rr.RecordingStream(info.app_id, recording_id=self.recording_id)
        rec.set_log_time_enabled(False)
        sinks: list = [rr.FileSink(str(self.path))]
        if self.live:
            if viewer_listening(self.port):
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
        if info.particle_count or info.blocks:  # a wave-only run has no world to draw
            rec.log("world", rr.Transform3D(scale=_Z_UP), static=True)
            x0, x1, z0, z1 = (float(v) for v in info.domain)
            outline = [[x0, z0], [x1, z0], [x1, z1], [x0, z1], [x0, z0]]
            rec.log("world/domain", rr.LineStrips2D([outline], colors=[DOMAIN_COLOR]), static=True)
        still = np.ones(len(kind), dtype=bool)
        if info.moving_particles is not None:
            still[np.asarray(info.moving_particles, dtype=int)] = False
        boundary = np.flatnonzero(((kind == WALL) | (kind == DUMMY)) & still)
        if len(boundary):
            colors = np.where((kind[boundary] == DUMMY)[:, None], DUMMY_COLOR, WALL_COLOR).astype(np.uint8)
            position = np.asarray(info.initial_position, dtype=np.float32)[boundary]
            rec.log("world/walls", rr.Points2D(position, colors=colors, radii=self._radius), static=True)

        for spec in info.probes:
            if spec.component_units:
                for index, component in enumerate(spec.components):
                    rec.log(f"probes/{spec.name}/{component}",
                            rr.SeriesLines(names=[f"{spec.name} {component} [{spec.unit_of(index)}]"]), static=True)
            elif len(spec.components) == 1:
                rec.log(f"probes/{spec.name}", rr.SeriesLines(names=[f"{spec.name} [{spec.units}]"]), static=True)
            else:
                names = [f"{spec.name} {c} [{spec.units}]" for c in spec.components]
                rec.log(f"probes/{spec.name}", rr.SeriesLines(names=names), static=True)
        for field, units in solver_series(info).items():
            rec.log(f"solver/{field}", rr.SeriesLines(names=[f"{field} [{units}]"]), static=True)
        if info.blocks:
            self._log_static_blocks(info)
        if info.waves is not None:
            self._log_static_waves(info)
        for k, polygon in enumerate(info.mound_polygons):
            outline = np.vstack([polygon, polygon[:1]]).astype(np.float32)
            rec.log(f"world/mounds/{k}", rr.LineStrips2D([outline], colors=[MOUND_COLOR], draw_order=DRAW_ON_TOP),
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
                rec.log(f"blocks/{quantity}/{spec.name}", rr.SeriesLines(names=[f"{spec.name} [{units}]"]),
                        static=True)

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
                for component, item in zip(spec.components, value):
                    rec.log(f"probes/{name}/{component}", rr.Scalars([item]))
            else:
                rec.log(f"probes/{name}", rr.Scalars(value))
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
        water = fluid[~in_mound]
        if len(fluid):
            colors = map_scalar_to_rgb(pressure[water], 0.0, scale)
            rec.log("world/fluid", rr.Points2D(position[water].astype(np.float32), colors=colors,
                                               radii=self._radius))
        if info.mound_polygons:
            mound = fluid[in_mound]
            tint = (0.5 * map_scalar_to_rgb(pressure[mound], 0.0, scale) + 0.5 * np.array(MOUND_COLOR)).astype(np.uint8)
            rec.log("world/mound_water", rr.Points2D(position[mound].astype(np.float32), colors=tint,
                                                     radii=self._radius))
        band_mask = snap.loads.band_mask if snap.loads is not None else None
        if band_mask is not None:
            band = np.flatnonzero(np.asarray(band_mask))
            rec.log("world/band", rr.Points2D(position[band].astype(np.float32), colors=[BAND_COLOR],
                                              radii=0.6 * float(info.particle_spacing), draw_order=DRAW_BAND))

    def _log_blocks(self, snap: Snapshot) -> None:
        rec, info, state = self._rec, self._info, snap.blocks
        if state is None:
            raise ValueError("snapshot has no block state but the run has blocks")
        speed = np.linalg.norm(state.velocity, axis=1)
        force = np.linalg.norm(state.contact_force, axis=1)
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
                    buoyancy_reference=loads.buoyancy_reference[index])
            for quantity, value in values.items():
                rec.log(f"blocks/{quantity}/{spec.name}", rr.Scalars([float(value)]))
        points, forces = np.asarray(state.contact_points), np.asarray(state.contact_forces)
        if len(points) and info.contact_arrows > 0:
            strongest = np.argsort(-np.linalg.norm(forces, axis=1), kind="stable")[: info.contact_arrows]
            rec.log("world/contacts", rr.Arrows2D(
                origins=points[strongest].astype(np.float32),
                vectors=(forces[strongest] * info.contact_force_scale).astype(np.float32),
                colors=[CONTACT_COLOR], radii=0.1 * info.block_spacing, draw_order=DRAW_ON_TOP + 1))
        else:
            rec.log("world/contacts", rr.Clear(recursive=False))

    def close(self, status: str) -> None:
        rec, self._rec = self._rec, None
        if rec is not None:
            rec.disconnect()  # writes the footer; without it readers cannot index the file

    def _require_open(self) -> rr.RecordingStream:
        if self._rec is None:
            raise RuntimeError(f"RerunRecorder({self.path}) is not open")
        return self._rec


def block_quantities(info: RunInfo) -> dict[str, str]:
    """The per-block series of this run: pose and contacts, and the fluid-load parts when blocks are in water."""
    return {**BLOCK_QUANTITIES, **(COUPLED_BLOCK_QUANTITIES if info.coupled else {})}


def solver_series(info: RunInfo) -> dict[str, str]:
    """The step statistics plotted for this run: whatever its stages report, then dt, with their units."""
    return {**{spec.name: spec.units for spec in info.statistics}, "dt": "s"}


def view_bounds(info: RunInfo) -> tuple[float, float, float, float]:
    """(x0, x1, z0, z1) [m] the world view opens on: the domain, or in a wave flume (blocks and a wave model) whose
    blocks take less than half its length, the blocks with room around them (the mound, the structure)."""
    x0, x1, z0, z1 = (float(v) for v in info.domain)
    if not info.blocks or info.waves is None:
        return x0, x1, z0, z1
    corners = np.vstack([np.asarray(spec.outline, float) + np.asarray(spec.center, float) for spec in info.blocks])
    bx0, bz0 = corners.min(axis=0)
    bx1, bz1 = corners.max(axis=0)
    if bx1 - bx0 >= 0.5 * (x1 - x0):
        return x0, x1, z0, z1
    room = max(0.5 * (bx1 - bx0), 0.3)
    return max(x0, bx0 - room), min(x1, bx1 + room), z0, min(z1, bz1 + room)


def build_blueprint(info: RunInfo) -> rrb.Blueprint:
    """The layout embedded in the file: the 2D scene on the left, probe and solver plots stacked on the right.

    Probes are grouped into one plot per unit (pressures and water levels differ by orders of magnitude); the
    solver statistics, which differ just as much, get one plot each in a tab group.
    """
    x0, x1, z0, z1 = view_bounds(info)
    margin = _BOUNDS_MARGIN * max(x1 - x0, z1 - z0)
    # Bounds are in the view's (root) space, where y = -z.
    scene = rrb.Spatial2DView(
        name="world", origin="/", contents=["/world/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=[x0 - margin, x1 + margin], y_range=[-z1 - margin, -z0 + margin]))

    by_units: dict[str, list[str]] = {}
    for spec in info.probes:
        if spec.component_units:
            for index, component in enumerate(spec.components):
                by_units.setdefault(spec.unit_of(index), []).append(f"/probes/{spec.name}/{component}")
        else:
            by_units.setdefault(spec.units, []).append(f"/probes/{spec.name}")
    probe_views = [
        rrb.TimeSeriesView(name="probes" if len(by_units) == 1 else f"probes [{units}]",
                           origin="/probes", contents=paths)
        for units, paths in by_units.items()
    ]
    solver_views = rrb.Tabs(
        *[rrb.TimeSeriesView(name=f"solver: {field}", origin=f"/solver/{field}") for field in solver_series(info)],
        name="solver", active_tab=0)
    block_views = []
    if info.blocks:
        block_views.append(rrb.Tabs(
            *[rrb.TimeSeriesView(name=f"blocks: {quantity} [{units}]", origin=f"/blocks/{quantity}")
              for quantity, units in block_quantities(info).items()],
            name="blocks", active_tab=0))
    events = [f"/events/{spec.name}" for spec in info.probes if spec.events]
    if events:
        block_views.append(rrb.TextLogView(name="events", origin="/events"))
    plots = rrb.Vertical(*probe_views, *block_views, solver_views)
    scenes = [scene] if info.particle_count or info.blocks else []
    if info.waves is not None:
        scenes.append(wave_view(info))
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
