"""The command line end to end: a short recorded run (files, HDF5 layout, rerun entities), `check`, bad input."""

import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

from tests.conftest import REPO
from tidemmps.recorders import RunFile

TANK = REPO / "scenes" / "hydrostatic_tank.toml"


def verify_rrd(path) -> None:
    """``rerun rrd verify`` accepts the recording at ``path``."""
    verify = subprocess.run([sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True,
                            text=True, env={**os.environ, "CI": "1"}, timeout=120)
    assert verify.returncode == 0, verify.stderr


def cli_env(**extra) -> dict[str, str]:
    """The environment of a tidemmps subprocess in the tests, with ``extra`` variables (e.g. DISPLAY="")."""
    return {**os.environ, "CI": "1", "TI_SKIP_VERSION_CHECK": "ON", **extra}


def tidemmps(*args, cwd=None, env=None):
    """``python -m tidemmps ARGS`` in a subprocess; ``env``: extra environment variables."""
    return subprocess.run([sys.executable, "-m", "tidemmps", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or REPO, env=cli_env(**(env or {})), timeout=600)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    result = tidemmps("run", TANK, "--set", "time.stop=0.03", "--set", "output.interval=0.01", "--out", out,
                      "--threads", "2")
    assert result.returncode == 0, result.stderr
    return out


def test_run_writes_the_documented_files(run_dir):
    for name in ("scene.resolved.toml", "run.h5", "run.rrd", "run.json"):
        assert (run_dir / name).is_file(), name
    summary = json.loads((run_dir / "run.json").read_text())
    assert summary["status"] == "completed"
    assert summary["steps"] == 30
    assert summary["particle_counts"]["fluid"] == 1600
    assert summary["ppe_iterations_mean"] > 0 and summary["ppe_iterations_max"] >= summary["ppe_iterations_mean"]
    for package in ("tidemmps", "taichi", "rerun_sdk", "numpy", "h5py"):
        assert summary["versions"][package]


def test_resolved_scene_loads_back_identically(run_dir):
    from tidemmps.scene import load_scene

    again = load_scene(run_dir / "scene.resolved.toml")
    original = load_scene(TANK, ["time.stop=0.03", "output.interval=0.01"])
    assert again.model_dump() == original.model_dump()


def test_hdf5_layout(run_dir):
    with h5py.File(run_dir / "run.h5", "r") as f:
        frames = f["time"].shape[0]
        assert frames == 4  # t = 0, 0.01, 0.02, 0.03 (interval set on the command line)
        n = f["particles/kind"].shape[0]
        assert f["particles/position"].shape == (frames, n, 2)
        assert f["particles/velocity"].shape == (frames, n, 2)
        assert f["particles/pressure"].shape == (frames, n)
        for name in ("p_bottom", "p_mid", "level", "u_mid"):
            assert f[f"probes/{name}/time"].shape[0] == frames
        assert f["probes/u_mid/value"].shape == (frames, 2)
        assert f["solver/ppe_iterations"].shape[0] == 30

        def has_units(name, obj):
            if isinstance(obj, h5py.Dataset):
                assert obj.attrs.get("units"), name
        f.visititems(has_units)
        assert "schema_version = 1" in f.attrs["scene"]
        assert f.attrs["package_version"] and f.attrs["git_commit"]
        p = f["particles/pressure"][-1]
        assert np.isfinite(p).all() and p.max() > 0


def test_rerun_recording_verifies_and_holds_the_entities(run_dir):
    from rerun.chunk import RrdReader

    rrd = run_dir / "run.rrd"
    verify_rrd(rrd)
    paths = set(RrdReader(rrd).store().schema().entity_paths())
    for entity in ("/world/fluid", "/world/walls", "/world/domain", "/probes/p_bottom", "/probes/u_mid",
                   "/solver/ppe_iterations", "/solver/ppe_residual", "/solver/dt", "/solver/max_speed",
                   "/solver/particle_count"):
        assert entity in paths, entity
    assert RrdReader(rrd).blueprints()


def test_check_prints_what_it_would_build():
    result = tidemmps("check", TANK)
    assert result.returncode == 0, result.stderr
    assert "1600 fluid" in result.stdout and "n0 = 6.5397" in result.stdout and "Courant" in result.stdout
    assert "gravity-wave number" in result.stdout and "WARNING" not in result.stdout
    assert "damped source (T = 3 ms), smooth weight" in result.stdout  # the defaults that follow the source


def test_check_warns_of_a_time_step_too_long_for_the_spacing():
    """dt sqrt(g H)/l0 = 1e-3 * sqrt(9.81 * 0.2) / 0.0025 = 0.56: the still tank went unstable there."""
    result = tidemmps("check", TANK, "--set", "mps.particle_spacing=0.0025", "--set", "time.dt=1e-3")
    assert result.returncode == 0, result.stderr
    assert "WARNING: gravity-wave number dt_max sqrt(g H)/l0 = 0.56 is above 0.3" in result.stdout


@pytest.mark.parametrize("text, key", [
    ("schema_version = 1\n[mps]\nparticle_spacing = -0.01\n", "mps.particle_spacing"),
    ("schema_version = 1\n[mps]\nparticel_spacing = 0.01\n", "mps.particel_spacing"),
    ("schema_version = 1\n[time]\nstop = 'long'\n", "time.stop"),
    ("schema_version = 1\n[[fluid]]\nkind = 'box'\nx_min = 0.5\nx_max = 2.0\nz_min = 0\nz_max = 0.5\n", "fluid[0]"),
    ("schema_version = 1\n[[probe]]\nkind = 'pressure'\nname = 'p'\nx = 3.0\nz = 0.5\n", "probe[0].x"),
    ("schema_version = 1\n[time\nstop = 1\n", ""),
])
def test_bad_scene_gives_one_line_and_status_2(tmp_path, text, key):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    for command in ("check", "run"):
        result = tidemmps(command, scene)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
        assert "bad.toml" in lines[0] and key in lines[0]


def test_missing_scene_file_and_bad_override(tmp_path):
    result = tidemmps("check", tmp_path / "nope.toml")
    assert result.returncode == 2 and "nope.toml" in result.stderr
    result = tidemmps("check", TANK, "--set", "mps.no_such_key=1")
    assert result.returncode == 2 and "mps.no_such_key" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_scene_refused_while_building_writes_nothing(tmp_path):
    """The MPS water beside the interface not at the wave model's level is found when the particles are built:
    exit status 2, one line naming the key, and no output folder."""
    out = tmp_path / "run"
    result = tidemmps("run", REPO / "scenes" / "coupled_wall.toml", "--set", "boussinesq.still_water_level=0.45",
                      "--out", out, "--quiet")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "coupled_wall.toml: interface:" in lines[0], result.stderr
    assert not out.exists()


def test_unstable_run_stops_with_a_message_and_readable_files(tmp_path):
    out = tmp_path / "unstable"
    # the tank with its walls removed: the water falls out of the domain
    result = tidemmps("run", TANK, "--set", "wall=[]", "--set", "time.stop=0.5", "--out", out, "--quiet",
                      "--threads", "2")
    assert result.returncode == 3
    assert "left the domain" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    summary = json.loads((out / "run.json").read_text())
    assert summary["status"].startswith("failed:")
    with RunFile(out) as run:
        assert run.status.startswith("failed:") and run.time.shape[0] >= 1
