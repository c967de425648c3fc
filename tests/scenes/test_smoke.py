"""Every shipped scene loads, builds and runs a few steps (coarse, through the real loader)."""

import math

import numpy as np
import pytest

from tests.conftest import REPO, run_in_memory
from tidemmps.scene import load_scene
from tidemmps.scene.describe import describe

SCENES = sorted((REPO / "scenes").glob("*.toml"))
SMOKE_STEPS = 5
# Scenes that a physics test loads by name and runs through the same loader for longer than this smoke run, with at
# most its stop time, output or step changed (each costs 5-13 s of build here): scene -> that test file.
RUN_IN_FULL = {
    "blocks_at_rest": "tests/physics/test_resting_blocks.py",
    "caisson_mound_blocks": "tests/physics/test_flume.py",
    "coupled_wall": "tests/physics/test_wave_interface.py",
    "dam_break_block": "tests/physics/test_coupling.py",
    "soak_mound_blocks": "tests/physics/test_soak.py",
}
SMOKED = [p for p in SCENES if p.stem not in RUN_IN_FULL]


def test_the_scenes_left_out_here_are_run_by_their_physics_test():
    for name, test_file in RUN_IN_FULL.items():
        assert (REPO / "scenes" / f"{name}.toml").is_file(), name
        assert f'load_named_scene("{name}"' in (REPO / test_file).read_text(encoding="utf-8"), (name, test_file)


@pytest.mark.parametrize("path", SMOKED, ids=[p.stem for p in SMOKED])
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
