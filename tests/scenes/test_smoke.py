"""Every shipped scene loads, builds and runs a few steps (coarse, through the real loader)."""

import math

import numpy as np
import pytest

from tests.conftest import REPO, run_in_memory
from tidemmps.scene import load_scene
from tidemmps.scene.describe import describe

SCENES = sorted((REPO / "scenes").glob("*.toml"))
SMOKE_STEPS = 5


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_scene_runs_a_few_steps(path):
    scene = load_scene(path)
    info = describe(scene)
    assert info["particles"]["total"] > 0 or info["blocks"] or info["waves"]
    sim, rec = run_in_memory(scene, max_steps=SMOKE_STEPS)
    assert sim.iteration == SMOKE_STEPS
    assert len(rec.steps) == SMOKE_STEPS
    for stats in rec.steps:
        assert all(math.isfinite(value) for value in stats.values.values())
        assert stats.values.get("ppe_residual", 0.0) <= scene.mps.solver_tolerance
    first = rec.frames[0]
    assert first.particles is None or np.isfinite(first.particles.pressure).all()


def test_scenes_are_shipped():
    assert {"dam_break", "hydrostatic_tank"} <= {p.stem for p in SCENES}
