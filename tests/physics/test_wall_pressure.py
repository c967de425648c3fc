"""The MARIN dam break (scenes/marin_dam_break.toml, H = 0.6 m, l0 = H/30) against the pressure Buchner (2002)
measured at sensor P1 on the far wall, through ``tidemmps run`` and ``tidemmps validate`` (issue 15): impact time
within 0.05 t*, the plateau 3.3 < t* < 4.6 within 10 %, the secondary peak's time within 0.1 t*.

The default damped source (T = 3 ms, smooth weight) meets none of the three on this run: on seven round-off paths
(docs/validation/mps.md, thirteenth pass: the 9-mm sensor read over 2 l0, each frame the mean of the steps since
the last) the impact comes +0.32 … +0.57 t* late, the plateau is 26-32 % low and the secondary peak −0.31 …
+0.72 t* off (within 0.1 t* on none). So the three assertions are strict xfails carrying the numbers. The plateau
converges with l0 (−9 % on average over six paths at H/90, −6 … −12 %; −2 … −4 % on two at H/120); the impact
stays 0.36-0.44 t* late at H/90, and an independent weakly compressible SPH run at H/320 (TrixiParticles.jl's
reference record, the same sensor) reads +0.26 t* and −33 %. KO96 (the default until 2026-12-24) read +0.07 …
+0.19 t*, −30 … −36 % and +0.41 … +0.64 t* (second pass, over a 9-cm face). The run itself, the record and the
command's outputs are asserted.
"""

import json

import pytest

from tests.unit.test_cli_and_recordings import tidemmps

pytestmark = pytest.mark.slow  # the full 1.83 s run (about 25 s)


@pytest.fixture(scope="module")
def validated(tmp_path_factory, scene_path):
    out = tmp_path_factory.mktemp("marin")
    run = tidemmps("run", scene_path("marin_dam_break"), "--out", out, "--quiet", "--threads", "2",
                   "--set", "output.rerun=false")
    assert run.returncode == 0, run.stderr
    result = tidemmps("validate", out)
    assert result.returncode == 0, result.stderr
    return out, result, json.loads((out / "validation" / "summary.json").read_text())


def test_the_run_keeps_its_water_and_validate_writes_its_files(validated):
    out, result, summary = validated
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed"
    for name in ("points.csv", "marin_pressure.png", "summary.json"):
        assert (out / "validation" / name).stat().st_size > 0, name
    assert set(summary["sensors"]) == {"P1", "P2"}
    assert "impact (p* = 0.1)" in result.stdout and "secondary peak" in result.stdout
    # the water reaches the wall: P1 rises from 0 to a plateau and falls back
    assert 0.2 < summary["model"]["plateau"] < 1.0 and summary["model"]["secondary_peak"] > summary["model"]["plateau"]


@pytest.mark.xfail(strict=True, reason="damped source, T = 3 ms: the impact at P1 comes 0.32-0.57 t* late on seven "
                   "round-off paths (l0 = H/30; 0.36-0.44 on six at H/90; a WCSPH run at H/320 0.26)")
def test_impact_time(validated):
    assert abs(validated[2]["impact_dt"]) <= 0.05


@pytest.mark.xfail(strict=True, reason="damped source, T = 3 ms: the P1 plateau is 26-32 % low on seven round-off "
                   "paths (l0 = H/30; 6-12 % on six at H/90, 2-4 % on two at H/120)")
def test_plateau(validated):
    assert abs(validated[2]["plateau_error"]) <= 0.10


@pytest.mark.xfail(strict=True, reason="damped source, T = 3 ms: the secondary peak at P1 comes -0.31 … +0.72 t* "
                   "off on seven round-off paths (l0 = H/30), +0.72 on this one; its window holds several peaks of "
                   "like size")
def test_secondary_peak_time(validated):
    assert abs(validated[2]["secondary_dt"]) <= 0.1
