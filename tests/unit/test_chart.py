"""``tidemmps chart``: the Pareto front and the observed orders of a sweep table (a sweep.csv written here, with
errors that follow known power laws), the PNGs it writes, and bad input."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from tidemmps.cli import main
from tidemmps.commands.chart import chart, observed_order, pareto_front


def _write_sweep(path, rows):
    columns = ["point", "mps.particle_spacing", "time.dt", "mps.source", "status", "p_mid", "wall_time_s"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows(rows)
    return path


@pytest.fixture
def sweep_csv(tmp_path):
    rows = []
    for source, scale in (("density", 2.0), ("mixed", 0.5)):
        for l0 in (0.005, 0.0025):
            for dt in (1e-3, 5e-4, 2.5e-4):
                error = scale * (l0 / 0.005) ** 2 * (dt / 1e-3)  # order 2 in l0, 1 in dt
                rows.append({"point": f"{source}{l0}{dt}", "mps.particle_spacing": l0, "time.dt": dt,
                             "mps.source": source, "status": "completed", "p_mid": 1.0 + error,
                             "wall_time_s": 1.0 / (l0**2 * dt)})
    rows.append({"point": "x", "mps.particle_spacing": 0.01, "time.dt": 1e-3, "mps.source": "density",
                 "status": "failed", "p_mid": "nan", "wall_time_s": 1.0})
    return _write_sweep(tmp_path / "sweep.csv", rows)


def test_pareto_front_keeps_only_points_nothing_beats():
    cost = np.array([1.0, 2.0, 3.0, 4.0, 2.0])
    error = np.array([0.5, 0.6, 0.1, 0.05, 0.3])
    assert pareto_front(cost, error).tolist() == [0, 4, 2, 3]


def test_observed_order_of_a_power_law():
    x = np.array([1.0, 0.5, 0.25])
    assert observed_order(x, 3.0 * x**1.5) == pytest.approx(1.5)
    assert np.isnan(observed_order(np.array([1.0]), np.array([1.0])))


def test_chart_writes_the_frontier_the_convergence_and_the_orders(sweep_csv):
    files = chart(sweep_csv, ["p_mid=1"])
    names = sorted(f.name for f in files)
    assert names == ["convergence_p_mid_error.png", "frontier_p_mid_error.png", "orders.csv"]
    assert all(f.stat().st_size > 1000 for f in files if f.suffix == ".png")
    with (sweep_csv.parent / "orders.csv").open() as handle:
        orders = list(csv.DictReader(handle))
    by_key = {}
    for row in orders:
        by_key.setdefault(row["key"], []).append(float(row["observed_order"]))
    assert set(by_key) == {"mps.particle_spacing", "time.dt"}  # the failed point is left out, the source is a label
    assert by_key["mps.particle_spacing"] == pytest.approx([2.0] * 6)
    assert by_key["time.dt"] == pytest.approx([1.0] * 4)


@pytest.mark.parametrize("arguments, named", [
    (["missing.csv", "--error", "p_mid=1"], "missing.csv"),
    (["SWEEP", "--error", "no_such=1"], "no_such"),
    (["SWEEP", "--error", "p_mid=one"], "p_mid=one"),
])
def test_bad_input_is_one_line_and_exit_2(arguments, named, sweep_csv, capsys):
    arguments = [str(sweep_csv) if a == "SWEEP" else a for a in arguments]
    assert main(["chart", *arguments]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err, err
