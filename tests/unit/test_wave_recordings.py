"""The Boussinesq model end to end through the command line: a wave-only run builds no particles, writes
/waves to HDF5 and waves/eta to rerun, and bad wave tables are refused with one line and exit status 2."""

import json

import h5py
import numpy as np
import pytest

from tests.conftest import REPO
from tests.unit.test_cli_and_recordings import tidemmps, verify_rrd
from tidemmps.recorders import RunFile

SOLITARY = REPO / "scenes" / "solitary_wave.toml"


@pytest.fixture(scope="module")
def solitary_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("solitary")
    result = tidemmps("run", SOLITARY, "--set", "time.stop=0.5", "--set", "output.interval=0.1", "--out", out,
                      "--quiet")
    assert result.returncode == 0, result.stderr
    return out


def test_wave_run_builds_no_particles(solitary_dir):
    summary = json.loads((solitary_dir / "run.json").read_text())
    assert summary["status"] == "completed"
    assert summary["particle_counts"] == {"wave_cells": 500}
    assert "ppe_iterations_max" not in summary  # no pressure equation was built


def test_hdf5_holds_the_wave_profile_with_units(solitary_dir):
    with h5py.File(solitary_dir / "run.h5", "r") as f:
        frames = f["time"].shape[0]
        assert frames == 6 and "particles/position" not in f
        waves = f["waves"]
        assert waves["x"].shape == (500,) and waves["x"].attrs["units"] == "m"
        assert waves["x_faces"].shape == (501,) and waves["depth"].attrs["units"] == "m"
        np.testing.assert_allclose(waves["depth"][:], 0.5)
        assert waves["eta"].shape == (frames, 500) and waves["eta"].attrs["units"] == "m"
        assert waves["discharge"].shape == (frames, 501) and waves["discharge"].attrs["units"] == "m^2/s"
        np.testing.assert_allclose(waves["time"][:], f["time"][:])
        assert waves["eta"][0].max() == pytest.approx(0.05, rel=1e-3)  # the initial crest
        # the gauge at the initial crest reads the grid: z = still level (0) + eta
        gauge = f["probes/x12h/value"][:, 0]
        assert gauge[0] == pytest.approx(np.interp(6.0, waves["x"][:], waves["eta"][0]))
        assert f["solver/wave_max_elevation"].attrs["units"] == "m" and f["solver/wave_max_elevation"][0] > 0.04


def test_rerun_recording_holds_the_wave_entities(solitary_dir):
    from rerun.chunk import RrdReader

    rrd = solitary_dir / "run.rrd"
    verify_rrd(rrd)
    paths = set(RrdReader(rrd).store().schema().entity_paths())
    for entity in ("/waves", "/waves/eta", "/waves/bed", "/waves/still_water", "/waves/gauges",
                   "/probes/x12h", "/solver/wave_max_elevation", "/solver/dt"):
        assert entity in paths, entity
    assert "/world/fluid" not in paths and "/solver/ppe_iterations" not in paths


def test_check_describes_the_wave_model():
    result = tidemmps("check", REPO / "scenes" / "regular_waves_flat.toml")
    assert result.returncode == 0, result.stderr
    assert "waves (Boussinesq): 547 cells" in result.stdout and "kh = 0.823" in result.stdout
    assert "particles" not in result.stdout


WAVES = "schema_version = 1\n[boussinesq]\nx_max = 10.0\n"


@pytest.mark.parametrize("text, key", [
    (WAVES + "[[wave_maker]]\nkind = 'regular'\nx = 12.0\nheight = 0.01\nperiod = 2.0\n", "wave_maker[0].x"),
    (WAVES.replace("x_max = 10.0", "x_max = 10.0\nsponge_left = 3.0") +
     "[[wave_maker]]\nkind = 'regular'\nx = 2.0\nheight = 0.01\nperiod = 2.0\n", "wave_maker[0].x"),
    ("schema_version = 1\n[[wave_maker]]\nkind = 'regular'\nx = 2.0\nheight = 0.01\nperiod = 2.0\n",
     "wave_maker[0]"),
    (WAVES + "[[wave_maker]]\nkind = 'swell'\nx = 2.0\n", "wave_maker[0].kind"),
    (WAVES.replace("x_max = 10.0", "x_max = 10.0\nbathymetry = [[0.0, 0.5], [0.0, 0.4]]"), "boussinesq.bathymetry"),
    (WAVES.replace("x_max = 10.0", "x_max = 10.0\nbathymetry = [[0.0, 0.5], [5.0, -0.1]]"), "boussinesq.bathymetry"),
    (WAVES.replace("x_max = 10.0", "x_max = 10.0\ncell_size = 2.0"), "boussinesq.cell_size"),
    (WAVES + "[[probe]]\nkind = 'water_level'\nname = 'g'\nx = 11.0\n", "probe[0].x"),
    (WAVES + "[[fluid]]\nkind = 'box'\nx_min = 0.0\nx_max = 0.5\nz_min = 0.0\nz_max = 0.5\n", "boussinesq"),
    (WAVES + "[[wave_maker]]\nkind = 'irregular'\nx = 5.0\nsignificant_height = 0.01\npeak_period = 2.0\n"
     "frequency_min = 2.0\nfrequency_max = 1.0\n", "wave_maker[0].frequency_max"),
])
def test_bad_wave_tables_give_one_line_and_status_2(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    result = tidemmps("check", path)
    assert result.returncode == 2, result.stdout + result.stderr
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in line
    assert f"bad.toml: {key}:" in line, line


def test_an_unphysical_wave_run_stops_with_a_message_and_readable_files(tmp_path):
    """A steep solitary wave (H/h = 0.4) driven onto a 5 cm shelf without breaking grows past twice the local
    depth; the run stops (exit 3) naming the model, the place and what to change, and leaves run.h5 readable."""
    out = tmp_path / "unstable"
    result = tidemmps("run", SOLITARY, "--set", "wave_maker[0].height=0.2", "--set",
                      "boussinesq.bathymetry=[[8.0, 0.5], [15.0, 0.05]]", "--set", "boussinesq.x_max=30.0",
                      "--set", "time.stop=10.0", "--out", out, "--quiet")
    assert result.returncode == 3, result.stdout + result.stderr
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1 and line.startswith("tidemmps: Boussinesq:") and "boussinesq." in line
    with RunFile(out) as run:
        assert run.status.startswith("failed:") and run.waves()[2].shape[0] >= 1
