"""Runs that survive (issue 17): a run stopped at a checkpoint and resumed writes ``run.h5`` datasets bit-identical
to an uninterrupted run (CPU, f64, one thread) for the dam break, a block scene and a coupled wave scene; SIGINT
mid-run writes a checkpoint, closes the files and says how to resume; SIGKILL leaves a readable ``run.h5``; an
unwritable output folder or a full disk ends with one line."""

import json
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from tests.conftest import REPO
from tests.tools.compare_runs import datasets
from tests.unit.test_cli_and_recordings import cli_env, tidemmps, verify_rrd

CASES = {  # scene -> (overrides, steps before the stop); the block scene also writes and resumes its rerun file
    # (the dam break alone is the SIGINT test's: interrupted, resumed and compared in the same way)
    "dam_break_block": (["time.stop=0.04", "output.interval=0.01"], 20),
    "coupled_wall": (["time.stop=0.4", "output.interval=0.05", "output.rerun=false"], 60),
}


def sets(overrides):
    return [arg for o in overrides for arg in ("--set", o)]


def assert_identical(a_path, b_path):
    a, b = datasets(a_path), datasets(b_path)
    assert sorted(a) == sorted(b)
    different = [k for k in a if a[k].shape != b[k].shape or not np.array_equal(a[k], b[k])]
    assert not different, different


@pytest.mark.parametrize("scene", CASES)
def test_a_resumed_run_is_bit_identical_to_an_uninterrupted_one(scene, tmp_path):
    overrides, steps = CASES[scene]
    common = ["--threads", 1, "--quiet", *sets([*overrides, "output.checkpoint_interval=1"])]
    whole = tidemmps("run", scene, "--out", tmp_path / "whole", *common)
    assert whole.returncode == 0, whole.stderr
    part = tidemmps("run", scene, "--out", tmp_path / "part", *common, env={"TIDEMMPS_MAX_STEPS": str(steps)})
    assert part.returncode == 0, part.stderr
    assert json.loads((tmp_path / "part" / "run.json").read_text())["steps"] == steps
    resumed = tidemmps("run", "--resume", tmp_path / "part", "--threads", 1, "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads((tmp_path / "part" / "run.json").read_text())
    assert summary["status"] == "completed" and summary["resumed_from_s"] > 0
    assert_identical(tmp_path / "whole" / "run.h5", tmp_path / "part" / "run.h5")
    if "output.rerun=false" not in overrides:  # one recording: both parts merged, every step in it
        from rerun.chunk import RrdReader

        assert not (tmp_path / "part" / "run.rrd.resumed").exists()
        verify_rrd(tmp_path / "part" / "run.rrd")
        batches = [chunk.to_record_batch() for chunk in RrdReader(tmp_path / "part" / "run.rrd").stream().filter(
                   content="/solver/dt").to_chunks()]
        steps = [step for b in batches if "step" in b.schema.names for step in b.column("step").to_pylist()]
        assert sorted(set(steps)) == list(range(1, summary["steps"] + 1))


def wait_for_frames(path, frames, process, timeout=120):
    """Until ``run.h5`` at ``path`` holds ``frames`` frames (read without locking, as the writer has it open)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        try:
            with h5py.File(path, "r", locking=False) as f:
                if f["time"].shape[0] >= frames:
                    return
        except (OSError, KeyError):
            pass
        time.sleep(0.2)
    raise AssertionError(f"no {frames} frames in {path} within {timeout} s")


def start(scene, out, overrides):
    return subprocess.Popen([sys.executable, "-m", "tidemmps", "run", scene, "--out", str(out), "--threads", "1",
                             "--quiet", *sets(overrides)], cwd=REPO, env=cli_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_sigint_checkpoints_closes_and_resumes_to_the_same_run(tmp_path):
    # interrupted at about 0.04 s; at L/20, as a resumed run's identity does not depend on the resolution
    overrides = ["time.stop=0.12", "output.interval=0.01", "output.rerun=false", "mps.particle_spacing=0.0073"]
    process = start("dam_break", tmp_path / "run", overrides)
    wait_for_frames(tmp_path / "run" / "run.h5", 4, process)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    (line,) = err.strip().splitlines()
    assert "interrupted by SIGINT" in line and f"tidemmps run --resume {tmp_path / 'run'}" in line
    summary = json.loads((tmp_path / "run" / "run.json").read_text())
    assert summary["status"].startswith("interrupted") and summary["checkpoint"]["time_s"] == summary["sim_time_s"]
    with h5py.File(tmp_path / "run" / "run.h5") as f:  # closed cleanly: readable, with its status
        assert f.attrs["status"].startswith("interrupted") and f["time"].shape[0] >= 4
    resumed = tidemmps("run", "--resume", tmp_path / "run", "--threads", 1, "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    whole = tidemmps("run", "dam_break", "--out", tmp_path / "whole", "--threads", 1, "--quiet", *sets(overrides))
    assert whole.returncode == 0, whole.stderr
    assert_identical(tmp_path / "whole" / "run.h5", tmp_path / "run" / "run.h5")


def test_sigkill_leaves_run_h5_readable_up_to_the_last_flush(tmp_path):
    process = start("dam_break", tmp_path / "run", ["time.stop=0.3", "output.interval=0.005"])
    wait_for_frames(tmp_path / "run" / "run.h5", 5, process)
    process.kill()
    process.communicate(timeout=60)
    from tidemmps.recorders import RunFile

    with RunFile(tmp_path / "run" / "run.h5") as run:
        frames = len(run.time)
        assert frames >= 5 and run.status == "running"
        assert run.particle_positions(frames - 1).shape[1] == 2
        for name in run.probe_names:
            assert len(run.probe(name)[0]) == frames
        assert np.all(np.diff(run.time) > 0)


def test_an_unwritable_output_folder_is_one_line_and_exit_2(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    result = tidemmps("run", "dam_break", "--out", blocker / "run")
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert "--out" in line and "is a file" in line


def test_a_full_disk_during_the_run_stops_with_one_line_and_keeps_the_frames(tmp_path, monkeypatch, capsys):
    import errno

    from tidemmps.cli import main
    from tidemmps.recorders.hdf5 import HDF5Recorder

    written = {"frames": 0}
    record = HDF5Recorder.record_frame

    def filling(self, snap):
        if written["frames"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        record(self, snap)
        written["frames"] += 1

    monkeypatch.setattr(HDF5Recorder, "record_frame", filling)
    status = main(["run", "dam_break", "--out", str(tmp_path / "run"), "--quiet", "--threads", "2",
                   "--set", "time.stop=0.05", "--set", "output.interval=0.005", "--set", "output.rerun=false"])
    assert status == 3
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "No space left on device" in line and "kept" in line
    with h5py.File(tmp_path / "run" / "run.h5") as f:
        assert f["time"].shape[0] == 3 and f.attrs["status"].startswith("failed")
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"].startswith("failed")


def test_a_run_gone_bad_stops_at_once_keeping_its_last_frame_and_checkpoint_and_resumes_with_a_smaller_step(tmp_path):
    # The still tank at 7 ms with its Courant cap raised to 1 (gravity-wave number 1.96; steps of 6.25 ms between
    # the frames): stable for ~0.4 s, then its water speeds up.
    out = tmp_path / "run"
    bad = tidemmps("run", "hydrostatic_tank", "--out", out, "--threads", 1, "--quiet", *sets([
        "time.dt=0.007", "time.courant=1.0", "output.interval=0.05", "output.rerun=false",
        "output.checkpoint_interval=0.1"]))
    assert bad.returncode == 3
    (line,) = bad.stderr.strip().splitlines()
    assert "energy growth" in line and f"tidemmps run --resume {out}" in line and "the last checkpoint (t = " in line
    summary = json.loads((out / "run.json").read_text())
    assert summary["status"].startswith("failed: energy growth")
    kept = summary["checkpoint"]["time_s"]
    assert 0 < kept < summary["sim_time_s"] < kept + 0.1
    with h5py.File(out / "run.h5") as f:  # the last good frame
        assert summary["sim_time_s"] - 0.05 < f["time"][-1] <= summary["sim_time_s"]
        assert np.all(np.isfinite(f["particles/position"][-1]))
    # From the kept checkpoint with a seventh of the step and the Courant cap back, the tank calms down and completes.
    again = tidemmps("run", "--resume", out, "--threads", 1, "--quiet", "--set", "time.dt=0.001",
                    "--set", "time.courant=0.2", "--set", f"time.stop={kept + 0.2}")
    assert again.returncode == 0, again.stderr
    summary = json.loads((out / "run.json").read_text())
    assert summary["status"] == "completed" and summary["resumed_from_s"] == kept
    assert "\ndt = 0.001\n" in (out / "scene.resolved.toml").read_text()  # the change is the run's scene now
    result = tidemmps("run", "--resume", out, "--set", "mps.particle_spacing=0.01")
    assert result.returncode == 2 and "cannot change when resuming" in result.stderr


def test_a_resume_that_cannot_fit_its_files_is_one_line_exit_2_and_touches_nothing(tmp_path):
    out = tmp_path / "run"
    first = tidemmps("run", "dam_break", "--out", out, "--threads", 1, "--quiet", *sets([
        "time.stop=0.004", "output.interval=0.002", "output.checkpoint_interval=1"]))
    assert first.returncode == 0, first.stderr
    rows = h5py.File(out / "run.h5")["time"].shape[0]
    (out / "run.h5").rename(tmp_path / "moved.h5")  # the run's file is gone: nothing is created in its place
    result = tidemmps("run", "--resume", out, "--set", "time.stop=0.008")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "--resume" in result.stderr and not (out / "run.h5").exists()
    (tmp_path / "moved.h5").rename(out / "run.h5")
    (out / "checkpoint.pkl").write_bytes(b"not a pickle")
    result = tidemmps("run", "--resume", out)
    assert result.returncode == 2 and "unreadable checkpoint" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert h5py.File(out / "run.h5")["time"].shape[0] == rows


def test_a_checkpoint_of_another_version_is_refused_in_one_line(tmp_path):
    """The version changes with what a step computes or a run records (CHANGELOG.md): a checkpoint written by
    another version is refused (exit 2, one line naming both versions), so old code's state never continues under
    new code."""
    from tidemmps.simulation import checkpoint as checkpoints
    from tidemmps.version import __version__

    out = tmp_path / "run"
    first = tidemmps("run", "dam_break", "--out", out, "--threads", 1, "--quiet", *sets([
        "time.stop=0.004", "output.interval=0.002", "output.checkpoint_interval=1"]))
    assert first.returncode == 0, first.stderr
    payload = checkpoints.read(out / "checkpoint.pkl")
    assert payload["package_version"] == __version__
    checkpoints.write_atomically(out / "checkpoint.pkl", {**payload, "package_version": "0.1.0"})
    result = tidemmps("run", "--resume", out, "--set", "time.stop=0.008")
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert f"written by tidemmps 0.1.0, this is {__version__}" in result.stderr and "CHANGELOG.md" in result.stderr

