"""``tidemmps validate``: the shift scan on a synthetic record with a known delay, the shipped Martin & Moyce
numbers against the reference data files (tests/data), and the command end to end on a short recorded dam break (and bad input)."""

import csv
import json
import math
import shutil

import h5py
import numpy as np
import pytest

from tests.unit.test_cli_and_recordings import tidemmps
from tidemmps.commands.validate import SHIFTS_T
from tidemmps.commands.validate_pressure import layout_of
from tidemmps.contract.frames import ParticleFrame, Snapshot
from tidemmps.contract.kinds import FLUID, WALL
from tidemmps.diagnostics import marin, martin_moyce
from tidemmps.diagnostics.probes import ProbeContext, build_probe
from tidemmps.diagnostics.validation import (
    best_shift,
    first_crossing,
    read_reference,
    running_mean,
    shift_scan,
    wall_pressure_errors,
)
from tidemmps.errors import SceneError
from tidemmps.scene import load_scene
from tidemmps.scene.build import build_simulation

L, G = 0.146, 9.81
T_PER_S, TAU_PER_S = math.sqrt(2 * G / L), math.sqrt(G / L)
SYNTHETIC_DELAY_T = 0.17  # the experiment's release delay built into the synthetic record [T units]
EXACT = 1e-3  # interpolating a record sampled every 0.1 ms: the errors at the built-in delay vanish to this


def synthetic_record(delay_T: float):
    """A model record that is the experiment exactly, but ``delay_T`` earlier (the same delay for both series)."""
    t = np.arange(0.0, 0.45, 1e-4)
    front = L * np.interp(t * T_PER_S + delay_T, *martin_moyce.FRONT.T)
    height = 2 * L * np.interp(t * TAU_PER_S + delay_T / math.sqrt(2), *martin_moyce.HEIGHT.T)
    return t, front, height


def test_the_scan_finds_a_common_delay_in_both_records():
    t, front, height = synthetic_record(SYNTHETIC_DELAY_T)
    scan = shift_scan(t, front, height, L, G, SHIFTS_T, martin_moyce.FRONT, martin_moyce.HEIGHT)
    at = {round(r["shift_T"], 2): r for r in scan}
    assert at[SYNTHETIC_DELAY_T]["front_max_error"] < EXACT
    assert at[SYNTHETIC_DELAY_T]["height_max_error"] < EXACT
    assert at[SYNTHETIC_DELAY_T]["front_points"] == 13 and at[SYNTHETIC_DELAY_T]["height_points"] == 12
    for off in (0.0, 0.3):  # away from the delay both records disagree
        assert at[off]["front_max_error"] > 10 * EXACT and at[off]["height_max_error"] > 10 * EXACT
    assert best_shift(scan, 0.10, 0.08)["shift_T"] == pytest.approx(SYNTHETIC_DELAY_T)


def test_best_shift_balances_the_two_errors_against_their_bounds():
    scan = [{"shift_T": 0.0, "front_max_error": 0.20, "height_max_error": 0.04},
            {"shift_T": 0.1, "front_max_error": 0.12, "height_max_error": 0.09},
            {"shift_T": 0.2, "front_max_error": 0.08, "height_max_error": 0.15}]
    assert best_shift(scan, 0.10, 0.08)["shift_T"] == 0.1  # worst ratios 2.0, 1.2, 1.9


def test_shipped_numbers_equal_the_reference_data(reference_data):
    _, front = read_reference(reference_data / "martin_moyce_1952_n2_2_front_table.csv")
    _, height = read_reference(reference_data / "martin_moyce_1952_n2_2_height_table.csv")
    np.testing.assert_array_equal(martin_moyce.FRONT, front)
    np.testing.assert_array_equal(martin_moyce.HEIGHT, height)


@pytest.fixture(scope="module")
def dam_break_run(tmp_path_factory, repo_root):
    """A coarse (L/20) dam break up to T = 1.56, tau = 1.11: a few reference points of each kind."""
    out = tmp_path_factory.mktemp("dam_break")
    result = tidemmps("run", repo_root / "scenes" / "dam_break.toml", "--set", "mps.particle_spacing=0.0073",
                      "--set", "time.stop=0.135", "--set", "output.interval=0.0025", "--out", out, "--quiet",
                      "--threads", "2")
    assert result.returncode == 0, result.stderr
    return out


def test_validate_writes_the_scan_the_points_and_the_chart(dam_break_run):
    result = tidemmps("validate", dam_break_run, "--shift", "0.2")
    assert result.returncode == 0, result.stderr
    folder = dam_break_run / "validation"
    for name in ("shift_scan.csv", "points.csv", "martin_moyce.png", "summary.json"):
        assert (folder / name).stat().st_size > 0, name
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["shift_T"] == 0.2 and summary["shift_chosen_by"] == "--shift"
    assert summary["record_ends_early"] and "warning: the record ends" in result.stdout  # stops at T = 1.56
    with (folder / "shift_scan.csv").open() as f:
        scan = list(csv.DictReader(f))
    assert [round(float(r["shift_T"]), 2) for r in scan] == [round(0.01 * k, 2) for k in range(31)]
    assert int(scan[0]["front_points"]) == 4 and int(scan[0]["height_points"]) == 4  # T <= 1.56, tau <= 1.11
    unshifted = float(scan[0]["front_max_error"])
    printed = next(line for line in result.stdout.splitlines() if line.strip().startswith("unshifted:"))
    assert f"front {100 * unshifted:5.1f} %" in printed  # the printed summary is the scan's first row
    with (folder / "points.csv").open() as f:
        points = list(csv.DictReader(f))
    assert {p["quantity"].split()[0] for p in points} == {"front", "height"}
    unshifted_front = [float(p["error_unshifted"]) for p in points if p["quantity"].startswith("front")
                       and p["error_unshifted"]]  # a point only the shifted record reaches is blank here
    assert len(unshifted_front) == 4
    worst = max(unshifted_front)
    assert worst == pytest.approx(unshifted, rel=1e-4)
    assert summary["unshifted"]["front_max_error"] == pytest.approx(unshifted, rel=1e-12)


def test_validate_rejects_a_run_that_is_not_the_martin_moyce_column(dam_break_run, tmp_path):
    bad = tmp_path / "wide"
    shutil.copytree(dam_break_run, bad, ignore=shutil.ignore_patterns("run.rrd", "validation"))
    scene = bad / "scene.resolved.toml"
    scene.write_text(scene.read_text().replace("z_max = 0.292", "z_max = 0.146", 1))
    result = tidemmps("validate", bad)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "fluid[0]" in result.stderr and str(scene) in result.stderr
    missing = tidemmps("validate", tmp_path / "nothing")
    assert missing.returncode == 2 and "scene.resolved.toml" in missing.stderr
    assert len(missing.stderr.strip().splitlines()) == 1
    out_of_range = tidemmps("validate", dam_break_run, "--shift", "0.5")
    assert out_of_range.returncode == 2 and "--shift" in out_of_range.stderr
    bad_bound = tidemmps("validate", dam_break_run, "--height-bound", "0")
    assert bad_bound.returncode == 2 and "--height-bound" in bad_bound.stderr


def test_validate_refuses_a_record_without_water(dam_break_run, tmp_path):
    dry = tmp_path / "dry"
    shutil.copytree(dam_break_run, dry, ignore=shutil.ignore_patterns("run.rrd", "validation"))
    with h5py.File(dry / "run.h5", "r+") as f:
        f["probes/front/value"][...] = np.nan
    result = tidemmps("validate", dry)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "run.h5" in result.stderr and "/probes" in result.stderr


def test_validate_bounds_decide_which_shifts_pass(dam_break_run, tmp_path):
    """Loose bounds admit every shift, tight ones none; the summary lists them."""
    loose = tidemmps("validate", dam_break_run, "--out", tmp_path / "loose", "--front-bound", "10",
                     "--height-bound", "10")
    tight = tidemmps("validate", dam_break_run, "--out", tmp_path / "tight", "--front-bound", "1e-9",
                     "--height-bound", "1e-9")
    assert loose.returncode == 0 and tight.returncode == 0
    assert len(json.loads((tmp_path / "loose" / "summary.json").read_text())["shifts_meeting_both_bounds"]) == 31
    assert json.loads((tmp_path / "tight" / "summary.json").read_text())["shifts_meeting_both_bounds"] == []


def test_shipped_wall_pressures_equal_the_reference_data(reference_data):
    lines = [line for line in (reference_data / "buchner2002_zhou1999_damBreak_pressure.csv").read_text()
             .splitlines() if line and not line.startswith("#")][1:]
    rows = [line.split(",") for line in lines]
    for sensor, shipped in (("P1", marin.P1), ("P2", marin.P2)):
        data = np.array([[float(r[1]), float(r[2])] for r in rows if r[0] == sensor])
        np.testing.assert_array_equal(shipped, data)


def test_wall_pressure_features_find_a_known_delay():
    """A model record that is the measurement 0.2 t* late, sampled every 0.02 t* with noise that the running mean
    removes: the impact and the secondary peak come 0.2 t* late, the plateau (flat) is the same."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 7.4, 0.02)
    clean = np.interp(t - 0.2, *marin.P1.T, left=0.0)
    noisy = clean + rng.normal(0.0, 0.02, len(t)) * (clean > 0.05)
    e = wall_pressure_errors(t, noisy, marin.P1)
    assert e["impact_dt"] == pytest.approx(0.2, abs=0.02)
    assert e["secondary_dt"] == pytest.approx(0.2, abs=0.05)
    assert abs(e["plateau_error"]) < 0.02
    late = wall_pressure_errors(t, 0.7 * clean, marin.P1)  # 30 % low: the plateau error says so
    assert late["plateau_error"] == pytest.approx(-0.3, abs=0.01)


def test_running_mean_and_first_crossing():
    t = np.arange(11.0)
    assert np.allclose(running_mean(t, t.copy(), 2.0)[1:-1], t[1:-1])  # a ramp is unbiased by a centred mean
    assert first_crossing(t, t.copy(), 2.5) == pytest.approx(2.5)
    assert math.isnan(first_crossing(t, t.copy(), 20.0))


@pytest.mark.parametrize("override, key", [("domain.x_max=4.0", "domain.x_max"), ("probe[0].z=0.3", "probe"),
                                           ("fluid[0].x_max=0.6", "fluid[0]")])
def test_the_marin_layout_names_what_does_not_fit(scene_path, override, key):
    scene = load_scene(scene_path("marin_dam_break"), [override])
    with pytest.raises(SceneError) as err:
        layout_of(scene)
    assert err.value.key == key


def test_a_sensor_face_smaller_than_a_spacing_is_read_over_two_spacings(scene_path):
    """The MARIN scene's P1 (a 9-mm face centred 0.16 m up the far wall) on a far wall of two layers at l0 = 2 cm
    carrying p = 1000 (0.6 − z) + 10⁵ (z − 0.16)² Pa: the face is read over 2 l0, the six wall particles within
    0.04 m (z = 0.13 … 0.19 on the first layer, 0.15 and 0.17 on the second), 440 + 36.7 Pa; a face of 9 cm reads
    its own eight (z = 0.13 … 0.19 on both), 440 + 50 Pa; the water beside the wall is not read."""
    scene = load_scene(scene_path("marin_dam_break"))
    l0 = scene.mps.particle_spacing
    z = np.arange(0.5 * l0, 0.6, l0)
    wall = np.array([(x, zk) for x in (3.22 + 0.5 * l0, 3.22 + 1.5 * l0) for zk in z])
    water = np.array([(3.22 - 0.5 * l0, zk) for zk in z])
    position = np.vstack([wall, water])
    kind = np.array([WALL] * len(wall) + [FLUID] * len(water))
    pressure = np.where(kind == WALL, 1000.0 * (0.6 - position[:, 1]) + 1.0e5 * (position[:, 1] - 0.16) ** 2, 5.0e4)
    snap = Snapshot(0, 0.0, ParticleFrame(position, np.zeros_like(position), pressure, kind))
    context = ProbeContext(particle_spacing=l0, floor=0.0)
    p1 = next(t for t in scene.probe if t.name == "P1")
    assert p1.radius < 0.5 * l0  # the shipped face is below a spacing
    assert build_probe(p1, context).measure(snap)[0] == pytest.approx(440.0 + 1.0e5 * 0.0022 / 6)
    wide = p1.model_copy(update={"radius": 0.045})
    assert build_probe(wide, context).measure(snap)[0] == pytest.approx(490.0)
    off_wall = p1.model_copy(update={"x": 1.0})
    assert np.isnan(build_probe(off_wall, context).measure(snap)[0])


@pytest.mark.parametrize("sampling", ["interval_mean", "instant"])
def test_a_wall_pressure_frame_is_the_mean_of_the_steps_since_the_last_one(scene_path, sampling):
    """The MARIN scene with P1 moved to the left wall, 0.3 m up, under the collapsing column: its reading changes
    from step to step. A frame before any step reads that instant; after four steps an ``interval_mean`` frame reads
    the mean of the four steps' readings, an ``instant`` one the last; the next frame starts a new mean."""
    scene = load_scene(scene_path("marin_dam_break"), ["probe[0].x=0.0", "probe[0].z=0.3",
                                                       f'probe[0].sampling="{sampling}"', "output.rerun=false"])
    sim = build_simulation(scene)
    fluid, probe = sim.stage("fluid"), next(p for p in sim.probes if p.name == "P1")
    assert sim.snapshot().probes["P1"][0] == pytest.approx(probe.reading(fluid.particles()))
    for _ in range(2):
        readings = []
        for _ in range(4):
            sim.step()
            readings.append(probe.reading(fluid.particles()))
        assert np.ptp(readings) > 1e-3 * np.mean(readings) > 0  # the steps differ: the mean is not any one step
        expected = np.mean(readings) if sampling == "interval_mean" else readings[-1]
        assert sim.snapshot().probes["P1"][0] == pytest.approx(expected, rel=1e-12)


def test_validate_refuses_a_marin_record_that_ends_before_the_secondary_window(scene_path, tmp_path):
    """A MARIN run stopped at t = 0.3 s (t* = 1.2, before the water reaches the far wall): exit 2, one line naming
    the file, P1's record and the stop time that would reach t* = 6.6."""
    run = tidemmps("run", scene_path("marin_dam_break"), "--out", tmp_path, "--quiet", "--set",
                   "time.stop=0.3", "--set", "output.rerun=false")
    assert run.returncode == 0, run.stderr
    result = tidemmps("validate", tmp_path)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "run.h5" in result.stderr and "/probes/P1" in result.stderr and "time.stop >= 1.63 s" in result.stderr
