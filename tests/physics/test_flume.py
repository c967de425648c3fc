"""The flume of the paper (issue 14, scenes/caisson_mound_blocks.toml, the default scene), a short run through
the real command: the files it writes, the water balance and the block pick-up table. The full-length runs are
documented in docs/flume.md."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from tests.conftest import load_named_scene
from tidemmps.commands.run import run_scene
from tidemmps.scene import DEFAULT_SCENE


@pytest.fixture(scope="module")
def flume_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("flume") / "run"
    scene = load_named_scene("caisson_mound_blocks", ["time.stop=1.0", "output.rerun=false"])
    summary = run_scene(scene, out, progress=False, threads=2)
    return out, summary


def test_the_flume_is_the_default_scene():
    assert DEFAULT_SCENE == "caisson_mound_blocks"


def test_water_balance_of_the_flume(flume_run):
    """The water in the MPS domain plus the drained and lost less the re-injected is the water at the start, to
    the particle; the piston stays inside its stroke."""
    out, summary = flume_run
    assert summary["status"] == "completed"
    water = summary["water"]
    l0 = 0.02
    with h5py.File(out / "run.h5") as f:
        kind = f["particles/kind"][:]
        start = int(np.count_nonzero(kind == 0))
        count = f["solver/particle_count"][-1]
    fluid_now = summary["particle_counts"]["fluid"]
    balance = fluid_now + round(water["drained_m2"] / l0**2) + round(water["lost_m2"] / l0**2) \
        - round(water["reinjected_m2"] / l0**2)
    assert balance == start
    assert count == summary["particle_counts"]["fluid"] + summary["particle_counts"]["wall"] \
        + summary["particle_counts"]["dummy"]
    low, high = water["piston_excursion_m"]
    assert -0.5 < low <= high < 0.5


def test_block_pickup_table_in_run_json_and_hdf5(flume_run):
    """Every block has its row in run.json and /blocks/pickup; under the still water of the first second the
    crest blocks (the shoulder among them) stay where they settled."""
    out, summary = flume_run
    rows = {row["block"]: row for row in json.loads((out / "run.json").read_text())["block_pickup"]["pickup"]}
    assert set(rows) == {"toe", "crest_0_0", "crest_0_1", "crest_0_2"} | {f"slope_0_{i}" for i in range(6)}
    with h5py.File(out / "run.h5") as f:
        names = [n.decode() if isinstance(n, bytes) else n for n in f["blocks/pickup/pickup/block"][:]]
        assert names == list(rows)
        assert np.allclose(f["blocks/pickup/pickup/max_lift_m"][:], [rows[n]["max_lift_m"] for n in names])
    for name in ("crest_0_0", "crest_0_1", "crest_0_2"):
        assert not rows[name]["left_place"] and rows[name]["final_displacement_m"] < 0.005, rows[name]
    assert rows["toe"]["first_motion_s"] is None  # fixed
