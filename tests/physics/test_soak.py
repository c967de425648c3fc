"""The soak of issue 17 (``scenes/soak_mound_blocks.toml``) through the scene loader: the flume's armour blocks on
its rubble mound under still water stay where they sat down, and the water keeps its volume. The test runs the
first 3 s; the 60 s run is documented in docs/checkpoints.md."""

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import load_named_scene, run_in_memory

pytestmark = pytest.mark.slow  # 1 500 coupled steps

FILL_LEVEL = 0.4  # [m] the scene's still water
GAUGES = ("level_offshore", "level_slope", "level_crest")


@pytest.fixture(scope="module")
def soak():
    scene = load_named_scene("soak_mound_blocks", [f"time.stop={tol.SOAK_TEST_TIME}"])
    simulation, recorder = run_in_memory(scene)
    (pickup,) = [probe for probe in simulation.probes if probe.name == "pickup"]
    return scene, simulation, recorder, pickup.results()


def test_resting_blocks_do_not_creep(soak):
    scene, _, _, rows = soak
    d0 = scene.dem.particle_spacing
    creep = max(row["final_displacement_m"] for row in rows)
    assert creep < tol.SOAK_CREEP_D0 * d0, f"creep {creep / d0:.4f} d0"
    assert all(row["first_motion_s"] is None and not row["left_place"] for row in rows)


def test_the_water_keeps_its_volume(soak):
    scene, simulation, recorder, _ = soak
    assert simulation.counts()["removed"] == 0  # no water leaves: the mass is exact
    levels = []
    for name in GAUGES:
        t, value = recorder.probe_series(name)
        levels.append(value[t > 1.0, 0].mean())
    rise = np.mean(levels) - FILL_LEVEL
    l0 = scene.mps.particle_spacing
    assert abs(rise) < tol.SOAK_LEVEL_L0 * l0, f"mean level {rise * 1e3:+.2f} mm = {rise / l0:+.3f} l0"
