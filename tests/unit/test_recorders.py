"""Recorders on synthetic data: HDF5 layout and crash safety, rerun file contents, live fallback, colour map,
memory recorder, the progress callback, fan-out, the HDF5 reader. No Taichi, no simulation."""

from __future__ import annotations

import io
import os
import shutil
import socket
import subprocess
import sys
import textwrap
import time
import warnings

os.environ["CI"] = "1"  # rerun CLI: no usage-data banner, analytics off

import h5py
import numpy as np
import pytest

from tidemmps.contract.frames import ParticleFrame, Snapshot, StepStats
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.contract.recorder import Recorder
from tidemmps.contract.run_info import ProbeSpec, RunInfo, StatisticSpec
from tidemmps.errors import SceneError
from tidemmps.recorders import MemoryRecorder, RecorderSet, RunFile, open_recorders
from tidemmps.recorders.colors import (
    INVALID_COLOR,
    SEQUENTIAL_ANCHORS,
    map_scalar_to_rgb,
    relative_luminance,
    sample_colormap,
)
from tidemmps.recorders.hdf5 import FORMAT, HDF5Recorder, solver_datasets
from tidemmps.recorders.rerun import RerunRecorder, solver_series
from tidemmps.simulation import ProgressReport

LIVE_FALLBACK_MAX_S = 1.0  # the brief: a live recorder with no viewer must not block for seconds
# Rounding each channel to 8 bits can lower Y between colours that are nearly equal; about 4e-4 is seen.
COLOR_ROUNDING_LUMINANCE = 1e-3
DENSITY, GRAVITY = 1000.0, 9.81

PROBES = (
    ProbeSpec("p_bottom", "pressure", "Pa", ("value",)),
    ProbeSpec("u_gate", "velocity", "m/s", ("u", "w")),
    ProbeSpec("level", "water_level", "m", ("value",)),
)
STATISTICS = (StatisticSpec("ppe_iterations", "1", integer=True), StatisticSpec("ppe_residual", "1"),
              StatisticSpec("max_speed", "m/s"), StatisticSpec("particle_count", "1", integer=True))


def make_info(store_particles: bool = True) -> RunInfo:
    """A 3 x 4 water column on a floor of wall particles with dummies below."""
    dx = 0.1
    xs, zs = np.meshgrid(np.arange(3) * dx + dx / 2, np.arange(4) * dx + dx / 2)
    fluid = np.c_[xs.ravel(), zs.ravel()]
    floor_x = np.arange(-1, 5) * dx
    wall = np.c_[floor_x, np.full_like(floor_x, -dx / 2)]
    dummy = np.c_[floor_x[:4], np.full(4, -1.5 * dx)]
    position = np.r_[fluid, wall, dummy]
    kind = np.r_[np.full(len(fluid), FLUID), np.full(len(wall), WALL), np.full(len(dummy), DUMMY)].astype(np.int8)
    return RunInfo(
        app_id="tidemmps", run_name="synthetic_column", scene_text='schema_version = 1\nname = "column"\n',
        package_version="0.1.0", git_commit="0123abc", particle_kind=kind, initial_position=position,
        particle_spacing=dx, domain=(-0.2, 0.6, -0.3, 0.6), pressure_color_max=DENSITY * GRAVITY * 0.4,
        probes=PROBES, store_particles=store_particles, statistics=STATISTICS)


def make_snapshot(info: RunInfo, frame: int) -> Snapshot:
    """Hydrostatic column that sinks by 1 cm per frame."""
    t = 0.05 * frame
    position = info.initial_position.copy()
    fluid = info.particle_kind == FLUID
    position[fluid, 1] -= 0.01 * frame
    height = 0.4 - 0.01 * frame
    pressure = np.where(fluid, DENSITY * GRAVITY * (height - position[:, 1]), 0.0)
    velocity = np.zeros_like(position)
    velocity[fluid, 1] = -0.2
    particles = ParticleFrame(position, velocity, pressure, info.particle_kind)
    return Snapshot(step=10 * frame, time=t, particles=particles, probes={
        "p_bottom": np.array([DENSITY * GRAVITY * height]),
        "u_gate": np.array([0.1 * frame, -0.2]),
        "level": np.array([height]),
    })


def make_steps(count: int) -> list[StepStats]:
    return [StepStats(step=k + 1, time=0.005 * (k + 1), dt=0.005, values={
        "ppe_iterations": 30 + k % 5, "ppe_residual": 1e-9 * (1 + k % 3), "max_speed": 0.2, "particle_count": 22})
        for k in range(count)]


def drive(recorder: Recorder, info: RunInfo, frames: int, steps_per_frame: int = 10) -> None:
    """Open, then per frame the statistics of its steps (in one block, as the loop hands them over) and the frame."""
    recorder.open(info)
    steps = make_steps(frames * steps_per_frame)
    for frame in range(frames):
        recorder.record_steps(steps[frame * steps_per_frame:(frame + 1) * steps_per_frame])
        recorder.record_frame(make_snapshot(info, frame))


# ---------------------------------------------------------------- HDF5

def all_datasets(f: h5py.File) -> dict[str, h5py.Dataset]:
    found = {}
    f.visititems(lambda name, obj: found.__setitem__(name, obj) if isinstance(obj, h5py.Dataset) else None)
    return found


def test_hdf5_layout_round_trip(tmp_path):
    info = make_info()
    path = tmp_path / "run.h5"
    recorder = HDF5Recorder(path)
    frames, steps_per_frame = 5, 90
    drive(recorder, info, frames, steps_per_frame)
    recorder.close("completed")

    n = info.particle_count
    with h5py.File(path, "r") as f:
        assert dict(f.attrs)["format"] == FORMAT
        assert f.attrs["status"] == "completed"
        assert f.attrs["scene"] == info.scene_text
        assert f.attrs["package_version"] == "0.1.0" and f.attrs["git_commit"] == "0123abc"
        assert f.attrs["particle_spacing"] == info.particle_spacing
        np.testing.assert_array_equal(f.attrs["domain"], info.domain)

        datasets = all_datasets(f)
        for name, dataset in datasets.items():
            assert dataset.attrs.get("units", ""), f"/{name} has no units"
        assert {"time", "step", "particles/position", "particles/velocity", "particles/pressure",
                "particles/kind", "particles/initial_position"} <= set(datasets)

        assert f["time"].shape == (frames,) and f["time"].attrs["units"] == "s"
        np.testing.assert_array_equal(f["step"][:], [10 * k for k in range(frames)])
        assert f["particles/position"].shape == (frames, n, 2) and f["particles/position"].dtype == np.float64
        assert f["particles/velocity"].shape == (frames, n, 2) and f["particles/velocity"].attrs["units"] == "m/s"
        assert f["particles/pressure"].shape == (frames, n) and f["particles/pressure"].attrs["units"] == "Pa"
        last = make_snapshot(info, frames - 1)
        np.testing.assert_array_equal(f["particles/position"][-1], last.particles.position)
        np.testing.assert_array_equal(f["particles/pressure"][-1], last.particles.pressure)
        np.testing.assert_array_equal(f["particles/kind"][:], info.particle_kind)
        assert f["particles/kind"].attrs["legend"] == "0=fluid,1=wall,2=dummy,3=removed"
        np.testing.assert_array_equal(f["particles/initial_position"][:], info.initial_position)

        for spec in PROBES:
            group = f["probes"][spec.name]
            assert group["value"].shape == (frames, len(spec.components))
            assert group["value"].attrs["units"] == spec.units and group["value"].attrs["kind"] == spec.kind
            assert list(group["value"].attrs["components"]) == list(spec.components)
            np.testing.assert_array_equal(group["time"][:], f["time"][:])
        np.testing.assert_array_equal(f["probes/u_gate/value"][-1], last.probes["u_gate"])

        names = {spec.name for spec in solver_datasets(info)}
        assert set(f["solver"]) == names == {"step", "time", "dt", *(spec.name for spec in STATISTICS)}
        for name in names:
            assert f["solver"][name].shape == (frames * steps_per_frame,)
        assert f["solver/ppe_iterations"].dtype == np.int64 and f["solver/ppe_residual"].dtype == np.float64
        np.testing.assert_array_equal(f["solver/step"][:], np.arange(1, frames * steps_per_frame + 1))
        assert f["solver/dt"].attrs["units"] == "s" and f["solver/max_speed"].attrs["units"] == "m/s"


def test_hdf5_failed_run_leaves_readable_file_with_status(tmp_path):
    info = make_info()
    path = tmp_path / "run.h5"
    recorder = HDF5Recorder(path)
    drive(recorder, info, frames=2, steps_per_frame=7)
    recorder.record_steps(make_steps(15)[-1:])  # a step after the last frame
    recorder.close("failed: NaN")
    recorder.close("completed")  # second close is a no-op

    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "failed: NaN"
        assert f["time"].shape == (2,)
        assert f["particles/position"].shape == (2, info.particle_count, 2)
        assert f["solver/step"].shape == (15,)


def test_hdf5_crashed_process_leaves_readable_frames(tmp_path):
    """A process that dies without close() still leaves every flushed frame readable."""
    path = tmp_path / "run.h5"
    script = textwrap.dedent(f"""
        import importlib.util, os, sys
        sys.path[:0] = {sys.path!r}
        spec = importlib.util.spec_from_file_location("recorder_tests", {__file__!r})
        tests = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(tests)
        from tidemmps.recorders.hdf5 import HDF5Recorder
        tests.drive(HDF5Recorder({str(path)!r}), tests.make_info(), frames=3)
        os._exit(1)
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 1, result.stderr
    with h5py.File(path, "r") as f:
        assert f.attrs["status"] == "running"
        assert f["time"].shape == (3,)
        assert f["particles/pressure"].shape[0] == 3


def test_hdf5_without_particle_frames(tmp_path):
    info = make_info(store_particles=False)
    recorder = HDF5Recorder(tmp_path / "run.h5")
    drive(recorder, info, frames=2)
    recorder.close("completed")
    with h5py.File(tmp_path / "run.h5", "r") as f:
        assert set(f["particles"]) == {"kind", "initial_position"}
        assert f["probes/p_bottom/value"].shape == (2, 1)


def test_hdf5_rejects_snapshot_of_wrong_size(tmp_path):
    info = make_info()
    recorder = HDF5Recorder(tmp_path / "run.h5")
    recorder.open(info)
    snap = make_snapshot(info, 0)
    p = snap.particles
    bad = Snapshot(snap.step, snap.time, ParticleFrame(p.position[:-1], p.velocity, p.pressure, p.kind),
                   probes=snap.probes)
    with pytest.raises(ValueError, match="position"):
        recorder.record_frame(bad)
    recorder.close("failed: bad snapshot")


# ---------------------------------------------------------------- rerun

def rerun_cli() -> list[str]:
    exe = shutil.which("rerun")
    return [exe] if exe else [sys.executable, "-m", "rerun"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_rerun_file_has_entities_timelines_and_blueprint(tmp_path):
    from rerun.chunk import RrdReader

    info = make_info()
    path = tmp_path / "run.rrd"
    recorder = RerunRecorder(path)
    drive(recorder, info, frames=3)
    recorder.close("completed")
    recorder.close("completed")

    verify = subprocess.run([*rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True,
                            timeout=60, env=dict(os.environ, CI="1"))
    assert verify.returncode == 0, verify.stderr

    reader = RrdReader(path)
    (entry,) = reader.recordings()
    assert entry.application_id == "tidemmps" and entry.recording_id.startswith("synthetic_column-")
    assert reader.blueprints(), "no blueprint embedded"
    schema = reader.store().schema()
    paths = set(schema.entity_paths())
    expected = {"/world", "/world/domain", "/world/fluid", "/world/walls",
                *(f"/probes/{p.name}" for p in PROBES), *(f"/solver/{name}" for name in solver_series(info))}
    assert expected <= paths
    assert {c.name for c in schema.index_columns()} == {"step", "sim_time"}  # no log_time: reproducible files

    def static_cells(entity, component):
        chunks = reader.stream().filter(content=entity, components=component, is_static=True).to_chunks()
        return [cell.values.flatten().to_numpy() for c in chunks
                for cell in c.to_record_batch().column(c.to_record_batch().schema.get_field_index(component))]

    # z up on screen: the static transform on /world mirrors y, the data below it stays in (x, z).
    (scale,) = static_cells("/world", "Transform3D:scale")
    np.testing.assert_array_equal(scale, [1.0, -1.0, 1.0])
    (walls,) = static_cells("/world/walls", "Points2D:positions")
    boundary = info.particle_kind != FLUID
    np.testing.assert_array_equal(walls.reshape(-1, 2), info.initial_position[boundary].astype(np.float32))

    fluid = info.particle_kind == FLUID
    seen_steps = []
    for chunk in reader.stream().filter(content="/world/fluid", components="Points2D:positions").to_chunks():
        batch = chunk.to_record_batch()
        steps = batch.column(batch.schema.get_field_index("step")).to_pylist()
        cells = batch.column(batch.schema.get_field_index("Points2D:positions"))
        for step, cell in zip(steps, cells):
            positions = cell.values.flatten().to_numpy().reshape(-1, 2)
            expected_positions = make_snapshot(info, step // 10).particles.position[fluid].astype(np.float32)
            np.testing.assert_array_equal(positions, expected_positions)
            seen_steps.append(step)
    assert sorted(seen_steps) == [0, 10, 20]


def test_rerun_live_without_viewer_warns_once_and_writes_file(tmp_path):
    info = make_info()
    port = free_port()  # bound and released: nothing listens there now
    recorder = RerunRecorder(tmp_path / "run.rrd", live=True, port=port)
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        drive(recorder, info, frames=2)
        recorder.close("completed")
    elapsed = time.perf_counter() - start
    assert elapsed < LIVE_FALLBACK_MAX_S
    messages = [str(w.message) for w in caught]
    assert messages == [f"no rerun viewer listening on 127.0.0.1:{port}; writing the file only"]
    assert not recorder.streaming
    assert (tmp_path / "run.rrd").stat().st_size > 0


# ---------------------------------------------------------------- colour map

def test_colormap_endpoints_clipping_and_nan():
    lo, hi = 0.0, 4000.0
    rgb = map_scalar_to_rgb(np.array([lo, hi, -50.0, 1e9, np.nan]), lo, hi)
    assert rgb.dtype == np.uint8 and rgb.shape == (5, 3)
    np.testing.assert_array_equal(rgb[0], SEQUENTIAL_ANCHORS[0])
    np.testing.assert_array_equal(rgb[1], SEQUENTIAL_ANCHORS[-1])
    np.testing.assert_array_equal(rgb[2], rgb[0])
    np.testing.assert_array_equal(rgb[3], rgb[1])
    np.testing.assert_array_equal(rgb[4], INVALID_COLOR)
    with pytest.raises(ValueError):
        map_scalar_to_rgb(np.zeros(2), 1.0, 1.0)


def test_colormap_luminance_increases_monotonically():
    coarse = relative_luminance(sample_colormap(np.linspace(0.0, 1.0, 65)))  # steps of 1/64 of the scale
    assert np.all(np.diff(coarse) > 0)
    assert coarse[-1] > 20 * coarse[0]
    fine = relative_luminance(sample_colormap(np.linspace(0.0, 1.0, 4097)))
    assert np.diff(fine).min() > -COLOR_ROUNDING_LUMINANCE


# ---------------------------------------------------------------- memory, progress, fan-out

def test_memory_recorder_keeps_copies_and_probe_series():
    info = make_info()
    recorder = MemoryRecorder()
    drive(recorder, info, frames=4)
    recorder.close("completed")
    recorder.close("failed: late")
    assert recorder.status == "completed" and len(recorder.steps) == 40 and len(recorder.frames) == 4
    t, values = recorder.probe_series("u_gate")
    np.testing.assert_array_equal(t, [0.0, 0.05, 0.1, 0.15000000000000002])
    assert values.shape == (4, 2)
    np.testing.assert_array_equal(values[:, 0], 0.1 * np.arange(4))
    with pytest.raises(KeyError):
        recorder.probe_series("nope")


class FakeClock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


class FakeSimulation:
    """What a progress callback reads from the loop: the time and the last step's statistics."""

    time = 0.0
    last_step = None


def report_steps(progress: ProgressReport, steps, clock=None) -> None:
    sim = FakeSimulation()
    progress.start(sim)
    for stats in steps:
        if clock is not None:
            clock.now += 0.25
        sim.time, sim.last_step = stats.time, stats
        progress(sim)
    progress.finish("completed")


def test_progress_plain_lines_are_throttled_to_five_seconds():
    clock, stream = FakeClock(), io.StringIO()
    progress = ProgressReport(stop_time=0.4, stream=stream, interactive=False, clock=clock)
    report_steps(progress, make_steps(60), clock)  # 0.25 s of wall time and 0.005 s of simulated time per step
    assert stream.getvalue().splitlines() == [
        "t=0.100/0.400 s  step 20  4 steps/s  ETA 0:00:15",
        "t=0.200/0.400 s  step 40  4 steps/s  ETA 0:00:10",
        "t=0.300/0.400 s  step 60  4 steps/s  ETA 0:00:05",
        "t=0.300/0.400 s  step 60  4 steps/s  wall 0:00:15  completed",
    ]


class CompilingClock(FakeClock):
    """The first step takes 60 s (kernels compiling), every later one 0.25 s."""

    def __init__(self):
        super().__init__()
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return self.now + (60.0 if self.calls > 1 else 0.0)


def test_progress_eta_comes_from_the_warmed_up_rate():
    clock, stream = CompilingClock(), io.StringIO()
    progress = ProgressReport(stop_time=0.4, stream=stream, interactive=False, clock=clock)
    report_steps(progress, make_steps(60), clock)
    first = stream.getvalue().splitlines()[0]
    # The compile minute is before the warm-up point: the ETA is the 0.25 s/step rate's, not the first step's.
    assert first == "t=0.005/0.400 s  step 1  0 steps/s  ETA ?", first
    assert stream.getvalue().splitlines()[1] == "t=0.105/0.400 s  step 21  4 steps/s  ETA 0:00:15"  # 0.295 s at 0.02 s/s


def test_progress_bar_on_terminal():
    stream = io.StringIO()
    report_steps(ProgressReport(stop_time=0.2, stream=stream, interactive=True), make_steps(40))
    assert "t=0.200/0.200 s" in stream.getvalue()


class Exploding(MemoryRecorder):
    def close(self, status):
        super().close(status)
        raise OSError("disk full")


def test_recorder_set_closes_all_even_if_one_raises():
    first, broken, last = MemoryRecorder(), Exploding(), MemoryRecorder()
    recorders = RecorderSet([first, broken, last])
    drive(recorders, make_info(), frames=1)
    with pytest.raises(OSError, match="disk full"):
        recorders.close("completed")
    assert first.status == last.status == "completed"
    recorders.close("completed")  # idempotent


def test_recorder_set_context_manager_reports_failure():
    memory = MemoryRecorder()
    with pytest.raises(FloatingPointError):
        with RecorderSet([memory]) as recorders:
            recorders.open(make_info())
            raise FloatingPointError("NaN in pressure")
    assert memory.status == "failed: NaN in pressure"


def test_open_recorders_writes_both_files(tmp_path):
    info = make_info()
    with open_recorders(tmp_path / "out", info) as fan_out:
        assert [type(r).__name__ for r in fan_out.recorders] == ["HDF5Recorder", "RerunRecorder"]
        fan_out.record_steps(make_steps(1))
        fan_out.record_frame(make_snapshot(info, 0))
    with h5py.File(tmp_path / "out" / "run.h5", "r") as f:
        assert f.attrs["status"] == "completed"
    assert (tmp_path / "out" / "run.rrd").stat().st_size > 0


def test_run_file_reads_back_what_the_hdf5_recorder_wrote(tmp_path):
    info = make_info()
    recorder = HDF5Recorder(tmp_path / "run.h5")
    drive(recorder, info, frames=3)
    recorder.close("completed")
    with RunFile(tmp_path) as run:  # a run folder
        assert run.status == "completed" and run.scene_text == info.scene_text
        np.testing.assert_array_equal(run.time, [0.0, 0.05, 0.1])
        t, value = run.probe("u_gate")
        np.testing.assert_array_equal(t, run.time)
        np.testing.assert_array_equal(value[-1], make_snapshot(info, 2).probes["u_gate"])
        assert run.probe_units("u_gate") == "m/s" and set(run.probe_names) == {p.name for p in PROBES}
        np.testing.assert_array_equal(run.solver("step"), np.arange(1, 31))
        np.testing.assert_array_equal(run.fluid_positions(-1),
                                      make_snapshot(info, 2).particles.position[info.particle_kind == FLUID])
    with pytest.raises(SceneError, match=r"run.h5: /probes/nope/time: cannot read"):
        RunFile(tmp_path / "run.h5").probe("nope")
    with pytest.raises(SceneError, match="file not found"):
        RunFile(tmp_path / "missing")


def test_probe_spec_validation():
    with pytest.raises(ValueError, match="kind"):
        ProbeSpec("p", "", "K", ("value",))
    with pytest.raises(ValueError, match="name"):
        ProbeSpec("a/b", "pressure", "Pa", ("value",))
    with pytest.raises(ValueError, match="units"):
        ProbeSpec("p", "pressure", "", ("value",))
