"""``tidemmps sweep``: a grid of still-tank runs, its CSV, a restart that reruns only what is missing, the same
grid on a Dask LocalCluster giving the same numbers, and bad input refused before anything runs."""

from __future__ import annotations

import csv
import math

import pytest

from tidemmps.cli import main
from tidemmps.commands.sweep import CSV_NAME, parse_grid, point_id, sweep

# A coarse, short still tank (400 particles, 0.55 s): the metrics read the 10 frames after the 0.5 s settling.
BASE = ["mps.particle_spacing=0.01", "time.dt=2e-3", "time.stop=0.55", "output.interval=0.005"]
GRID = {"mps.source": ["density", "damped"]}
METRICS = ["still_pressure_bottom", "still_level", "wall_time_s"]


def _rows(folder):
    with (folder / CSV_NAME).open(newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def first_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    rows = sweep("hydrostatic_tank", GRID, METRICS, out, base=BASE, workers=2, report=lambda _: None)
    return out, rows


def test_every_point_is_a_row_with_its_metrics_and_resolved_settings(first_sweep):
    out, rows = first_sweep
    written = _rows(out)
    assert [r["mps.source"] for r in written] == ["density", "damped"]
    for row in written:
        assert row["status"] == "completed" and row["exit_status"] == "0"
        assert row["point"] == point_id({"mps.source": row["mps.source"]}, BASE)
        assert float(row["mps.particle_spacing"]) == 0.01 and float(row["time.dt"]) == 0.002  # resolved settings
        assert row["output.rerun"] == "False" and row["precision"] == "f64"
        # settled still water: the bottom pressure near rho g d, the level near the fill height
        assert 0.8 < float(row["still_pressure_bottom"]) < 1.2
        assert abs(float(row["still_level"])) < 2.0
        assert float(row["wall_time_s"]) > 0
    # keys whose default follows the source are recorded with the value the run used
    assert [(r["mps.density_oscillation_time"], r["mps.source_weight"]) for r in written] == [
        ("0.0", "ko96"), ("0.003", "smooth")]


def test_a_restart_reruns_only_the_missing_point_and_measures_a_new_metric_from_the_folders(first_sweep):
    out, rows = first_sweep
    kept, dropped = rows
    kept_mtime = (out / "runs" / kept["point"] / "run.json").stat().st_mtime_ns
    dropped_mtime = (out / "runs" / dropped["point"] / "run.json").stat().st_mtime_ns
    written = _rows(out)
    with (out / CSV_NAME).open("w", newline="") as handle:  # as if the sweep had stopped after the first point
        writer = csv.DictWriter(handle, list(written[0]))
        writer.writeheader()
        writer.writerow(written[0])
    again = sweep("hydrostatic_tank", GRID, METRICS + ["still_pressure_noise"], out, base=BASE, workers=2,
                  report=lambda _: None)
    assert (out / "runs" / kept["point"] / "run.json").stat().st_mtime_ns == kept_mtime
    assert (out / "runs" / dropped["point"] / "run.json").stat().st_mtime_ns > dropped_mtime
    assert all(math.isfinite(float(r["still_pressure_noise"])) for r in _rows(out))
    # the rerun point gives the same numbers as before (CPU, f64, one thread per run)
    assert float(again[1]["still_pressure_bottom"]) == float(dropped["still_pressure_bottom"])


def test_the_same_grid_on_a_dask_cluster_gives_the_same_numbers(first_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    _, rows = first_sweep
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        on_dask = sweep("hydrostatic_tank", GRID, METRICS, tmp_path, base=BASE, scheduler=cluster.scheduler_address,
                        report=lambda _: None)
    for local, remote in zip(rows, on_dask):
        assert remote["status"] == "completed"
        for metric in ("still_pressure_bottom", "still_level"):
            assert float(remote[metric]) == float(local[metric]), metric


@pytest.mark.parametrize("arguments, named", [
    (["--grid", "mps.no_such_key=1,2"], "mps.no_such_key"),
    (["--grid", "mps.particle_spacing=-1,0.01"], "mps.particle_spacing"),
    (["--grid", "mps.particle_spacing"], "mps.particle_spacing"),
    (["--grid", "mps.source=density", "--metric", "no_such_metric"], "no_such_metric"),
])
def test_bad_input_is_one_line_and_exit_2_before_any_run(arguments, named, tmp_path, capsys):
    metric = [] if "--metric" in arguments else ["--metric", "still_level"]
    status = main(["sweep", "hydrostatic_tank", "--out", str(tmp_path / "s"), *arguments, *metric])
    err = capsys.readouterr().err.strip()
    assert status == 2 and len(err.splitlines()) == 1 and named in err, err
    assert not (tmp_path / "s" / CSV_NAME).exists()


def test_a_point_is_named_by_its_values_and_the_sweep_s_overrides():
    point = {"time.dt": "0.001", "mps.source": "mixed"}
    assert point_id(point, BASE) == point_id(dict(reversed(point.items())), BASE)
    assert point_id(point, BASE) != point_id(point, [*BASE, "mps.particle_spacing=0.005"])  # another sweep


def test_grid_values_keep_bracketed_commas():
    assert parse_grid(["probe[0].x=0.1,0.2", "a.b=[1, 2],[3, 4]"]) == {"probe[0].x": ["0.1", "0.2"],
                                                                       "a.b": ["[1, 2]", "[3, 4]"]}


def test_the_buoyancy_metric_compares_the_fixed_blocks_after_settling(tmp_path):
    """still_buoyancy_error on a run.h5 written here: α_b F_z against ρ g A_sub, means over t >= 0.5 s, the worst
    fixed block; a free block and the settling transient are left out."""
    import h5py
    import numpy as np

    from tidemmps.commands.metrics import METRICS as NAMED

    t = np.linspace(0.0, 1.0, 11)
    with h5py.File(tmp_path / "run.h5", "w") as f:
        blocks = f.create_group("blocks")
        blocks.attrs["names"] = ["held", "loose"]
        blocks.attrs["alpha_b"] = 0.5
        blocks["time"] = t
        for name, fixed, fz in (("held", True, 2.2), ("loose", False, 9.0)):
            group = blocks.create_group(name)
            group.attrs["fixed"] = fixed
            force = np.zeros((len(t), 2))
            force[:, 1] = np.where(t >= 0.5, fz, 100.0)  # the transient before 0.5 s must not count
            group["pressure_force"] = force
            group["buoyancy_reference"] = np.full(len(t), 1.0)
    assert NAMED["still_buoyancy_error"].function(tmp_path) == pytest.approx(0.1)  # 0.5 * 2.2 / 1 - 1
