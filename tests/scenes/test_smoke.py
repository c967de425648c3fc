"""Every shipped scene loads, builds and runs a few steps (coarse, through the real loader)."""

import math

import numpy as np
import pytest

from tidemmps.recorders import MemoryRecorder
from tidemmps.scene import load_scene
from tidemmps.scene.build import build_simulation, describe
from tests.conftest import REPO

SCENES = sorted((REPO / "scenes").glob("*.toml"))
SMOKE_STEPS = 5


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_scene_runs_a_few_steps(path):
    scene = load_scene(path)
    info = describe(scene)
    assert info["particles"]["total"] > 0 or info["blocks"] or info["waves"]
    rec = MemoryRecorder()
    sim = build_simulation(scene)
    sim.run(rec, max_steps=SMOKE_STEPS)
    assert sim.step_count == SMOKE_STEPS
    assert len(rec.steps) == SMOKE_STEPS
    assert all(math.isfinite(s.max_speed) and s.ppe_residual <= scene.mps.solver_tolerance for s in rec.steps)
    assert np.isfinite(rec.frames[0].pressure).all()


def test_scenes_are_shipped():
    assert {"dam_break", "hydrostatic_tank"} <= {p.stem for p in SCENES}
