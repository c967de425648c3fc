"""Blocks end to end through the command line: recorded poses, forces and events in HDF5 and rerun, the
stability guard before a run (exit 2) and the unphysical-motion stop during one (exit 3)."""

import json

import h5py
import numpy as np
import pytest

from tests.conftest import REPO
from tests.unit.test_cli_and_recordings import tidemmps, verify_rrd
from tidemmps.recorders import RunFile

DROP = REPO / "scenes" / "block_drop.toml"
INCLINE = REPO / "scenes" / "block_on_incline.toml"


@pytest.fixture(scope="module")
def drop_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("drop")
    result = tidemmps("run", DROP, "--set", "time.stop=0.1", "--set", "output.interval=0.01",
                      "--set", "output.block_particles=true", "--out", out, "--threads", "2", "--quiet")
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="module")
def incline_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("incline")
    result = tidemmps("run", INCLINE, "--set", "time.stop=0.3", "--out", out, "--threads", "2", "--quiet")
    assert result.returncode == 0, result.stderr
    return out


def test_block_run_summary_counts_blocks_and_builds_no_fluid(drop_dir):
    summary = json.loads((drop_dir / "run.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 100
    assert summary["particle_counts"] == {"blocks": 1, "block_particles": 32, "supports": 0}
    assert "ppe_iterations_max" not in summary  # no pressure equation was built


def test_hdf5_holds_block_series_with_units(drop_dir):
    with h5py.File(drop_dir / "run.h5", "r") as f:
        frames = f["time"].shape[0]
        assert frames == 11
        assert "particles/position" not in f  # no fluid: no particle frames
        block = f["blocks/block"]
        assert block.attrs["mass"] == pytest.approx(2300 * 0.08 * 0.04)
        assert block["position"].shape == (frames, 2) and block["position"].attrs["units"] == "m"
        assert block["angle"].attrs["units"] == "rad" and block["contact_force"].attrs["units"] == "N/m"
        assert block["contact_torque"].attrs["units"] == "N m/m"
        assert f["blocks/particle_position"].shape == (frames, 32, 2)
        z = block["position"][:, 1]
        assert z[0] == pytest.approx(0.04) and z[-1] < z[0]  # it fell
        # at rest on the floor the contact force carries the weight
        assert block["contact_force"][-1, 1] == pytest.approx(2300 * 0.08 * 0.04 * 9.81, rel=0.05)
        pose = f["probes/pose/value"]
        assert pose.shape == (frames, 3) and list(pose.attrs["component_units"]) == ["m", "m", "rad"]
        np.testing.assert_allclose(pose[:, :2], block["position"][:])
        assert f["solver/contact_count"][-1] == 8


def test_motion_events_reach_hdf5_and_rerun(incline_dir):
    from rerun.chunk import RrdReader

    with RunFile(incline_dir) as run:
        (event,) = run.events("moves")
        assert event.block == "block_0_0" and 0.0 < event.time < 0.3 and event.displacement > 0.005
        assert run.probe("moves")[1][-1, 0] == 1.0
    paths = set(RrdReader(incline_dir / "run.rrd").store().schema().entity_paths())
    assert "/events/moves" in paths


def test_rerun_recording_holds_block_entities(drop_dir):
    from rerun.chunk import RrdReader

    rrd = drop_dir / "run.rrd"
    verify_rrd(rrd)
    reader = RrdReader(rrd)
    paths = set(reader.store().schema().entity_paths())
    for entity in ("/world/blocks/block", "/world/blocks/block/outline", "/world/blocks/block/particles",
                   "/world/contacts", "/world/wall_segments", "/blocks/x/block", "/blocks/angle/block",
                   "/blocks/contact_force/block", "/probes/pose/x", "/probes/pose/angle",
                   "/solver/block_max_speed", "/solver/contact_count"):
        assert entity in paths, entity
    assert "/solver/ppe_iterations" not in paths  # no fluid, no pressure solver
    columns = {c for chunk in reader.stream().filter(content="/world/blocks/block").to_chunks()
               for c in chunk.to_record_batch().schema.names}
    assert any("Transform3D:translation" in c for c in columns), columns
    assert any("Transform3D:rotation_axis_angle" in c for c in columns), columns


def test_too_few_substeps_are_refused_before_the_run(tmp_path):
    result = tidemmps("run", DROP, "--set", "dem.substeps=2", "--out", tmp_path / "refused", "--quiet")
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1 and "block_drop.toml: dem.substeps" in line and "critical step" in line
    assert "raise dem.substeps to at least" in line
    check = tidemmps("check", DROP, "--set", "dem.substeps=2")
    assert check.returncode == 2


def test_unphysical_block_speed_stops_the_run_naming_the_block(tmp_path):
    out = tmp_path / "fast"
    result = tidemmps("run", DROP, "--set", "dem.max_speed=0.3", "--out", out, "--quiet", "--threads", "2")
    assert result.returncode == 3
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1 and "block 'block'" in line and "dem.max_speed" in line
    summary = json.loads((out / "run.json").read_text())
    assert summary["status"].startswith("failed:")
    with RunFile(out) as run:
        assert run.status.startswith("failed:") and run.block("block", "position").shape[0] >= 1


def test_check_describes_blocks_and_the_stability_margin():
    result = tidemmps("check", DROP)
    assert result.returncode == 0, result.stderr
    assert "blocks: 1 (32 particles" in result.stdout and "critical step" in result.stdout
    assert "fluid" not in result.stdout


@pytest.mark.parametrize("text, key", [
    ("schema_version = 1\n[[block]]\nkind = 'rectangle'\nname = 'a'\ncenter = [0.5, 0.5]\nwidth = 0.085\n"
     "height = 0.04\n", "block[0]"),
    ("schema_version = 1\n[[block]]\nkind = 'rectangle'\nname = 'a'\ncenter = [0.5, 0.5]\nwidth = 0.08\n"
     "height = 0.04\ndensity = 0.0\n", "block[0].density"),
    ("schema_version = 1\n[[block]]\nkind = 'rectangle'\nname = 'a'\ncenter = [0.99, 0.5]\nwidth = 0.08\n"
     "height = 0.04\n", "block[0]"),
    ("schema_version = 1\n[[block_row]]\nname = 'r'\nstart = [0.1, 0.1]\nend = [0.12, 0.1]\nwidth = 0.08\n"
     "height = 0.04\n", "block_row[0]"),
    ("schema_version = 1\n[dem]\nsubsteps = 0\n", "dem.substeps"),
    ("schema_version = 1\n[[block]]\nkind = 'rectangle'\nname = 'a'\ncenter = [0.5, 0.5]\nwidth = 0.08\n"
     "height = 0.04\n[[probe]]\nkind = 'block_pose'\nname = 'p'\nblock = 'b'\n", "probe[0].block"),
])
def test_bad_block_tables_give_one_line_and_status_2(tmp_path, text, key):
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    result = tidemmps("check", scene)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.toml" in lines[0] and key in lines[0], lines


def test_rerun_draws_the_dry_blocks_contact_resultant_and_weight_and_angles_in_degrees(drop_dir):
    import re

    from rerun.chunk import RrdReader

    from tests.unit.test_rerun_loads import points, rows

    reader = RrdReader(drop_dir / "run.rrd")
    (legend,) = rows(reader, "/legend", "TextDocument:text", static=True).values()
    legend = legend.to_pylist()[0]
    assert "mean block weight" in legend and "Pressure" not in legend  # no water: no colour bar either
    scale = float(re.search(r"\(([0-9.e+-]+) m per N/m", legend).group(1))
    assert scale == 0.001  # 0.08 m / 72.2 N/m = 1.1e-3 -> 1e-3 m per N/m
    paths = set(reader.store().schema().entity_paths())
    assert {"/world/forces/contact", "/world/forces/weight", "/world/forces/torque"} <= paths
    assert "/world/forces/pressure" not in paths and "/world/colorbar" not in paths
    with h5py.File(drop_dir / "run.h5", "r") as f:
        steps, contact = f["step"][:], f["blocks/block/contact_force"][:]
        mass, pose = f["blocks/block"].attrs["mass"], f["probes/pose/value"][:]
    drawn = rows(reader, "/world/forces/contact", "Arrows2D:vectors")
    weight = rows(reader, "/world/forces/weight", "Arrows2D:vectors")
    for frame, step in enumerate(steps):
        np.testing.assert_allclose(points(drawn[step]), contact[frame:frame + 1] * scale,
                                   rtol=1e-4, atol=1e-7)
        np.testing.assert_allclose(points(weight[step]), [[0.0, -mass * 9.81 * scale]], rtol=1e-5)
    angle = rows(reader, "/probes/pose/angle", "Scalars:scalars")
    np.testing.assert_allclose([angle[s].to_numpy()[0] for s in steps], np.degrees(pose[:, 2]), atol=1e-9)
