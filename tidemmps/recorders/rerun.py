"""Rerun output of a run (``run.rrd``), optionally streamed live to a viewer that is already listening.

This is the only module of the project that imports ``rerun``. Entity paths and the embedded blueprint are
documented in ``docs/output.md``; in short:

- ``world``           static Transform3D that turns the simulation's z-up plane into rerun's y-down 2D space
- ``world/domain``    static LineStrips2D, the domain outline
- ``world/walls``     static Points2D, wall particles grey and dummy particles darker grey
- ``world/fluid``     Points2D per frame, coloured by pressure on the fixed scale [0, pressure_color_max] Pa
- ``probes/<name>``   Scalars per frame (a velocity probe has two series, u and w)
- ``solver/<field>``  Scalars per step: ppe_iterations, ppe_residual, dt, max_speed, particle_count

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
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from .base import DUMMY, FLUID, WALL, Recorder, RunInfo, Snapshot, StepStats
from .colors import map_scalar_to_rgb

__all__ = ["RerunRecorder", "viewer_listening", "build_blueprint", "SOLVER_SERIES", "DEFAULT_PORT"]

DEFAULT_PORT = 9876
VIEWER_PROBE_TIMEOUT_S = 0.2
SOLVER_BLOCK_STEPS = 200  # solver statistics are sent in columns of this many steps (and at every frame)

# StepStats field -> units, in the order of the solver plots.
SOLVER_SERIES: dict[str, str] = {
    "ppe_iterations": "1",
    "ppe_residual": "1",
    "dt": "s",
    "max_speed": "m/s",
    "particle_count": "1",
}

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
        self._fluid: np.ndarray | None = None
        self._radius = 0.0
        self._pending_steps: list[StepStats] = []

    def open(self, info: RunInfo) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._info = info
        kind = np.asarray(info.particle_kind)
        self._fluid = np.flatnonzero(kind == FLUID)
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
        rec.log("world", rr.Transform3D(scale=_Z_UP), static=True)
        x0, x1, z0, z1 = (float(v) for v in info.domain)
        outline = [[x0, z0], [x1, z0], [x1, z1], [x0, z1], [x0, z0]]
        rec.log("world/domain", rr.LineStrips2D([outline], colors=[DOMAIN_COLOR]), static=True)

        boundary = np.flatnonzero((kind == WALL) | (kind == DUMMY))
        colors = np.where((kind[boundary] == DUMMY)[:, None], DUMMY_COLOR, WALL_COLOR).astype(np.uint8)
        position = np.asarray(info.initial_position, dtype=np.float32)[boundary]
        rec.log("world/walls", rr.Points2D(position, colors=colors, radii=self._radius), static=True)

        for spec in info.probes:
            if len(spec.components) == 1:
                names = [f"{spec.name} [{spec.units}]"]
            else:
                names = [f"{spec.name} {c} [{spec.units}]" for c in spec.components]
            rec.log(f"probes/{spec.name}", rr.SeriesLines(names=names), static=True)
        for field, units in SOLVER_SERIES.items():
            rec.log(f"solver/{field}", rr.SeriesLines(names=[f"{field} [{units}]"]), static=True)

    def record_step(self, stats: StepStats) -> None:
        self._pending_steps.append(stats)
        if len(self._pending_steps) >= SOLVER_BLOCK_STEPS:
            self._send_pending_steps()

    def record_frame(self, snap: Snapshot) -> None:
        rec = self._require_open()
        info = self._info
        rec.set_time("step", sequence=int(snap.step))
        rec.set_time("sim_time", duration=float(snap.time))
        position = np.asarray(snap.position)
        pressure = np.asarray(snap.pressure)
        if position.shape != (info.particle_count, 2) or pressure.shape != (info.particle_count,):
            raise ValueError(f"snapshot position {position.shape} / pressure {pressure.shape} do not match "
                             f"particle_count {info.particle_count}")
        fluid = self._fluid
        colors = map_scalar_to_rgb(pressure[fluid], 0.0, float(info.pressure_color_max))
        rec.log("world/fluid", rr.Points2D(position[fluid].astype(np.float32), colors=colors, radii=self._radius))
        for name, value in snap.probes.items():
            info.probe(name)  # KeyError for an undeclared probe
            rec.log(f"probes/{name}", rr.Scalars(np.asarray(value, dtype=np.float64).reshape(-1)))
        self._send_pending_steps()

    def close(self, status: str) -> None:
        rec, self._rec = self._rec, None
        if rec is None:
            return
        try:
            self._send_pending_steps(rec)
        finally:
            rec.disconnect()  # writes the footer; without it readers cannot index the file

    def _require_open(self) -> rr.RecordingStream:
        if self._rec is None:
            raise RuntimeError(f"RerunRecorder({self.path}) is not open")
        return self._rec

    def _send_pending_steps(self, rec: rr.RecordingStream | None = None) -> None:
        if not self._pending_steps:
            return
        if rec is None:
            rec = self._require_open()
        steps, self._pending_steps = self._pending_steps, []
        indexes = [
            rr.TimeColumn("step", sequence=np.array([s.step for s in steps], dtype=np.int64)),
            rr.TimeColumn("sim_time", duration=np.array([s.time for s in steps], dtype=np.float64)),
        ]
        for field in SOLVER_SERIES:
            values = np.array([getattr(s, field) for s in steps], dtype=np.float64)
            rec.send_columns(f"solver/{field}", indexes=indexes, columns=rr.Scalars.columns(scalars=values))


def build_blueprint(info: RunInfo) -> rrb.Blueprint:
    """The layout embedded in the file: the 2D scene on the left, probe and solver plots stacked on the right.

    Probes are grouped into one plot per unit (pressures and water levels differ by orders of magnitude); the
    solver statistics, which differ just as much, get one plot each in a tab group.
    """
    x0, x1, z0, z1 = (float(v) for v in info.domain)
    margin = _BOUNDS_MARGIN * max(x1 - x0, z1 - z0)
    # Bounds are in the view's (root) space, where y = -z.
    scene = rrb.Spatial2DView(
        name="world", origin="/", contents=["/world/**"],
        visual_bounds=rrb.VisualBounds2D(x_range=[x0 - margin, x1 + margin], y_range=[-z1 - margin, -z0 + margin]))

    by_units: dict[str, list[str]] = {}
    for spec in info.probes:
        by_units.setdefault(spec.units, []).append(f"/probes/{spec.name}")
    probe_views = [
        rrb.TimeSeriesView(name="probes" if len(by_units) == 1 else f"probes [{units}]",
                           origin="/probes", contents=paths)
        for units, paths in by_units.items()
    ]
    solver_views = rrb.Tabs(
        *[rrb.TimeSeriesView(name=f"solver: {field}", origin=f"/solver/{field}") for field in SOLVER_SERIES],
        name="solver", active_tab=0)
    plots = rrb.Vertical(*probe_views, solver_views)
    return rrb.Blueprint(
        rrb.Horizontal(scene, plots, column_shares=[3, 2]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
    )
