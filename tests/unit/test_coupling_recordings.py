"""Blocks in water and mounds end to end through the command line: fluid-load series in HDF5 and rerun, band
and mound particles in the recording, `tidemmps calibrate`."""

import json

import h5py
import numpy as np
import pytest

from tests.conftest import REPO
from tests.unit.test_cli_and_recordings import tidemmps

BLOCK_DAM_BREAK = REPO / "scenes" / "dam_break_block.toml"
POROUS = REPO / "scenes" / "porous_dam_break.toml"
STILL = REPO / "scenes" / "block_in_still_water.toml"


@pytest.fixture(scope="module")
def block_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dam_break_block")
    result = tidemmps("run", BLOCK_DAM_BREAK, "--set", "time.stop=0.05", "--out", out, "--threads", "2", "--quiet")
    assert result.returncode == 0, result.stderr
    return out


def test_hdf5_splits_the_fluid_load_into_its_parts(block_run):
    with h5py.File(block_run / "run.h5", "r") as f:
        block = f["blocks/block"]
        frames = f["blocks/time"].shape[0]
        for name, units in (("pressure_force", "N/m"), ("pressure_torque", "N m/m"), ("drag_force", "N/m"),
                            ("drag_torque", "N m/m"), ("buoyancy_reference", "N/m")):
            assert block[name].shape[0] == frames and block[name].attrs["units"] == units, name
        assert f["blocks"].attrs["alpha_b"] == 1.0  # consistent mode
        # resting on the floor under still water (the front has not arrived yet): the held load is the buoyancy
        buoyancy = block["buoyancy_reference"][-1]
        assert buoyancy == pytest.approx(1000 * 9.81 * 0.08 * 0.04, rel=1e-9) or buoyancy == 0.0
        np.testing.assert_allclose(block["external_force"][-1], block["pressure_force"][-1] + block["drag_force"][-1])


def test_rerun_shows_band_particles_and_fluid_load_series(block_run):
    from rerun.chunk import RrdReader

    paths = set(RrdReader(block_run / "run.rrd").store().schema().entity_paths())
    for entity in ("/world/band", "/world/fluid", "/world/blocks/block", "/blocks/pressure_force_z/block",
                   "/blocks/drag_force_x/block", "/blocks/buoyancy_reference/block", "/blocks/contact_force_z/block"):
        assert entity in paths, entity


def test_mound_water_has_its_own_entity(tmp_path):
    out = tmp_path / "porous"
    result = tidemmps("run", POROUS, "--set", "time.stop=0.02", "--out", out, "--threads", "2", "--quiet")
    assert result.returncode == 0, result.stderr
    from rerun.chunk import RrdReader

    paths = set(RrdReader(out / "run.rrd").store().schema().entity_paths())
    assert {"/world/mound_water", "/world/mounds/0", "/world/fluid"} <= paths
    summary = json.loads((out / "run.json").read_text())
    assert summary["status"] == "completed"

@pytest.mark.slow
def test_calibrate_reports_both_modes_and_the_alpha_b_that_restores_buoyancy(tmp_path):
    table = tmp_path / "calibration.json"
    result = tidemmps("calibrate", STILL, "--time", "0.6", "--out", table, "--threads", "2")
    assert result.returncode == 0, result.stderr
    assert "alpha_b" in result.stdout and "submerged" in result.stdout
    rows = {row["block"]: row for row in json.loads(table.read_text())}
    assert set(rows) == {"submerged", "floating", "sinker"}
    submerged = rows["submerged"]  # 4 d0 thick, r_elb = 4 l0: the paper's alpha_b = 0.5
    assert submerged["buoyancy_reference_N_per_m"] == pytest.approx(1000 * 9.81 * 0.08 * 0.04)
    assert submerged["paper_alpha_b"] == pytest.approx(0.5, rel=0.1)
    assert submerged["consistent_alpha_b"] == pytest.approx(1.0, rel=0.05)


def test_calibrate_refuses_a_scene_without_water(tmp_path):
    result = tidemmps("calibrate", REPO / "scenes" / "block_drop.toml")
    assert result.returncode == 2 and "block_drop.toml" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_check_describes_the_coupling_and_the_mound():
    result = tidemmps("check", BLOCK_DAM_BREAK)
    assert result.returncode == 0, result.stderr
    assert "coupling: consistent mode, alpha_b = 1" in result.stdout and "K_b = 200 1/m" in result.stdout
    result = tidemmps("check", POROUS)
    assert result.returncode == 0 and "drag constant K = 300 1/m" in result.stdout  # ½·4·1.5/0.01


@pytest.fixture(scope="module")
def still_paper_run(tmp_path_factory):
    """Three blocks in still water in the paper's mode (α_b = 0.5, no drag reaction), a few frames."""
    out = tmp_path_factory.mktemp("still_paper")
    result = tidemmps("run", STILL, "--set", "time.stop=0.03", "--set", "coupling.mode=paper", "--out", out,
                      "--threads", "2", "--quiet")
    assert result.returncode == 0, result.stderr
    return out


def test_rerun_draws_each_blocks_loads_at_the_scale_its_legend_states(still_paper_run):
    import re

    from rerun.chunk import RrdReader

    from tests.unit.test_rerun_loads import ARC_POINTS, rows, signed_sweep_deg

    reader = RrdReader(still_paper_run / "run.rrd")
    (legend,) = rows(reader, "/legend", "TextDocument:text", static=True).values()
    legend = legend.to_pylist()[0]
    force_scale = float(re.search(r"\(([0-9.e+-]+) m per N/m", legend).group(1))
    torque_scale = float(re.search(r"\*\*([0-9.e+-]+)° per N m/m\*\*", legend).group(1))
    assert force_scale == 0.002 and torque_scale == 100.0  # 8 x 4 cm blocks: ρ g A = 31.4 N/m reads 6.3 cm
    assert "α_b = 0.5" in legend and "not applied" in legend  # the paper's mode: no drag reaction
    with h5py.File(still_paper_run / "run.h5", "r") as f:
        assert f"{f.attrs['pressure_color_max']:.4g} Pa" in legend
        steps = f["step"][:]
        names = list(f["blocks"].attrs["names"])
        block = {name: f[f"blocks/{name}"] for name in names}
        pressure = np.stack([block[n]["pressure_force"][:] for n in names], axis=1)  # [F, B, 2], before α_b
        drag = np.stack([block[n]["drag_force"][:] for n in names], axis=1)
        contact = np.stack([block[n]["contact_force"][:] for n in names], axis=1)
        centre = np.stack([block[n]["position"][:] for n in names], axis=1)
        torque = np.stack([block[n]["external_torque"][:] + block[n]["contact_torque"][:] for n in names], axis=1)
        pose_angle = f["probes/sinker_pose/value"][:, 2]
    assert np.abs(pressure[1:, 0, 1]).min() > 10.0  # the submerged block feels its buoyancy from the first step
    arrows = {kind: rows(reader, f"/world/forces/{kind}", "Arrows2D:vectors") for kind in ("pressure", "drag",
                                                                                          "contact")}
    arcs = rows(reader, "/world/forces/torque", "LineStrips2D:strips")
    for frame, step in enumerate(steps):
        for kind, force in (("pressure", 0.5 * pressure), ("drag", drag), ("contact", contact)):
            drawn = arrows[kind][step].flatten().to_numpy().reshape(-1, 2)
            assert drawn.shape == (3, 2)  # one arrow per block
            np.testing.assert_allclose(drawn, force[frame] * force_scale, rtol=1e-4, atol=1e-6, err_msg=kind)
        for b in range(3):
            strip = arcs[step][b].values.flatten().to_numpy().reshape(-1, 2)
            sweep = signed_sweep_deg(strip, centre[frame, b])
            assert sweep == pytest.approx(np.clip(torque[frame, b] * torque_scale, -330, 330), abs=1e-2)
            assert len(strip) == ARC_POINTS + 3
    angle = rows(reader, "/probes/sinker_pose/angle", "Scalars:scalars")
    np.testing.assert_allclose([angle[s].to_numpy()[0] for s in steps], np.degrees(pose_angle), atol=1e-9)
    # frame 0: the pressure is not solved yet, the water is drawn in one neutral colour and a note says why
    colors = rows(reader, "/world/fluid", "Points2D:colors")
    assert len(set(colors[0].to_numpy().tolist())) == 1 and len(set(colors[steps[-1]].to_numpy().tolist())) > 1
    assert 0 in rows(reader, "/world/note", "Points2D:labels")
