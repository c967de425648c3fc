"""Dam break (scenes/dam_break.toml, Koshizuka & Oka 1996 geometry) against Martin & Moyce (1952), n² = 2.

Front Z = x/L for T = t√(2g/L) ≤ 3 and column height h/2L for τ = t√(g/L) ≤ 3, after one common time shift
``tol.DAM_BREAK_TIME_SHIFT_T`` (in T units) that accounts for the experiment's late release.
"""

import math

import pytest

from tests import tolerances as tol
from tests.conftest import run_in_memory
from tidemmps.diagnostics.validation import dam_break_errors, read_reference
from tidemmps.scene import load_scene

pytestmark = pytest.mark.slow  # the full L/40 dam break (about 45 s)

L = 0.146


@pytest.fixture(scope="module")
def record(scene_path, reference_data):
    scene = load_scene(scene_path("dam_break"), ["output.interval=0.0025"])
    _, rec = run_in_memory(scene)
    t, front = rec.probe_series("front")
    _, height = rec.probe_series("column_height")
    g = scene.physics.gravity
    shift = tol.DAM_BREAK_TIME_SHIFT_T / math.sqrt(2 * g / L)
    _, front_ref = read_reference(reference_data / "martin_moyce_1952_n2_2_front_table.csv")
    _, height_ref = read_reference(reference_data / "martin_moyce_1952_n2_2_height_table.csv")
    return dam_break_errors(t, front[:, 0], height[:, 0], L, g, shift, front_ref, height_ref)


def test_shift_is_within_the_allowed_release_delay():
    assert 0.0 <= tol.DAM_BREAK_TIME_SHIFT_T <= 0.3


def test_front_position_matches_martin_moyce(record):
    assert len(record["front_T"]) >= 10
    assert record["front_max_error"] < tol.DAM_BREAK_FRONT_REL, record["front_error"]


@pytest.mark.xfail(strict=True, reason="not reached, measured at L/40 with the default damped source (dilu-CG, frames "
                   "every 2.5 ms): with the front's shift dT = 0.2 the column height error is 2.2-6.0 % for tau <= "
                   "1.84 but 6.7-10.8 % for tau >= 2 (the model column drains too slowly late); unshifted 3.9 % "
                   "while the front then errs by 20 %. KO96 (the default until 2026-12-24) read 11.0-17.5 % for "
                   "tau >= 2 at dT = 0.2 and 9.4 % unshifted. No shift in 0-0.3 meets both in any variant tried (L/80, dt, "
                   "viscosity, the mixed, HS + ECS and damped sources, a longer tank; docs/validation/mps.md, "
                   "tidemmps validate)")
def test_column_height_matches_martin_moyce(record):
    assert len(record["height_tau"]) >= 10
    assert record["height_max_error"] < tol.DAM_BREAK_HEIGHT_REL, record["height_error"]
