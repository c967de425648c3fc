"""Placement refused before the run (issue 13): blocks in or against walls, other blocks and supports, probes and
fluid regions buried in walls, a tank polyline drawn the wrong way round, ``--out`` into an earlier run; and the
``solid`` key. Each through the real loader or the command line: one line naming the file and key, exit status 2."""

import copy
import subprocess
import sys

import pytest

from tests.conftest import REPO
from tidemmps.errors import SceneError
from tidemmps.scene import scene_from_dict

TANK = {
    "domain": {"x_min": -0.1, "x_max": 0.4, "z_min": -0.05, "z_max": 0.35}, "time": {"stop": 0.1, "dt": 1e-3},
    "mps": {"particle_spacing": 0.01},
    "fluid": [{"kind": "box", "x_min": 0.0, "x_max": 0.4, "z_min": 0.0, "z_max": 0.2}],
    "wall": [{"kind": "polyline", "points": [[0.0, 0.35], [0.0, 0.0], [0.4, 0.0], [0.4, 0.35]]}],
    "block": [{"kind": "rectangle", "name": "b", "center": [0.2, 0.025], "width": 0.1, "height": 0.05}],
}


def scene_with(change):
    tables = copy.deepcopy(TANK)
    change(tables)
    return scene_from_dict(tables, "tank.toml")


def refusal(change) -> SceneError:
    with pytest.raises(SceneError) as error:
        scene_with(change)
    assert str(error.value).startswith("tank.toml: ") and "\n" not in str(error.value)
    return error.value


def test_blocks_touching_the_floor_and_each_other_are_accepted():
    def touching(t):
        t["block"].append({"kind": "rectangle", "name": "top", "center": [0.2, 0.07], "width": 0.06, "height": 0.04})
        t["block"].append({"kind": "rectangle", "name": "side", "center": [0.3, 0.025], "width": 0.1,
                           "height": 0.05})
    scene_with(touching)


@pytest.mark.parametrize("name, change, key, words", [
    ("sunk into the floor", lambda t: t["block"][0].update(center=[0.2, 0.015]), "block[0]", "lies inside wall[0]"),
    ("through the side wall", lambda t: t["block"][0].update(center=[0.03, 0.1]), "block[0]", "lies inside wall[0]"),
    ("against the wall, closer than d0/2", lambda t: t["wall"].append(
        {"kind": "box", "x_min": 0.248, "x_max": 0.3, "z_min": 0.0, "z_max": 0.2}), "block[0]", "overlaps wall[1]"),
    ("overlapping another block", lambda t: t["block"].append(
        {"kind": "rectangle", "name": "c", "center": [0.25, 0.065], "width": 0.06, "height": 0.04}), "block[1]",
     "overlaps block 'b'"),
    ("sitting in the support discs", lambda t: t.update(
        support=[{"kind": "polyline", "points": [[0.1, 0.005], [0.3, 0.005]]}]), "block[0]", "support discs"),
    ("a probe in the floor", lambda t: t.update(probe=[{"kind": "pressure", "name": "p", "x": 0.2, "z": -0.01}]),
     "probe[0].z", "inside wall[0]"),
    ("a probe in a solid block", lambda t: (t["block"][0].update(fixed=True, solid=True), t.update(
        probe=[{"kind": "pressure", "name": "p", "x": 0.2, "z": 0.02}])), "probe[0].z", "solid block 'b'"),
    ("a fluid region inside the floor", lambda t: t["fluid"].append(
        {"kind": "box", "x_min": 0.0, "x_max": 0.4, "z_min": -0.04, "z_max": 0.0}), "fluid[1]", "inside a wall"),
    ("the tank drawn the wrong way round", lambda t: t["wall"][0].update(points=TANK["wall"][0]["points"][::-1]),
     "wall[0].points", "opposite order"),
    ("a solid block that moves", lambda t: t["block"][0].update(solid=True), "block[0].solid", "must be fixed"),
])
def test_overlapping_placements_are_refused_naming_the_key(name, change, key, words):
    error = refusal(change)
    assert error.key == key, (name, str(error))
    assert words in error.message, (name, str(error))


def test_a_solid_block_is_a_wall_to_the_water():
    from tidemmps.contract.kinds import FLUID, WALL
    from tidemmps.scene.geometry import particle_set

    def solid(t):
        t["block"][0].update(fixed=True, solid=True)
    porous, walled = particle_set(scene_with(lambda t: None)), particle_set(scene_with(solid))
    assert (porous.kind == FLUID).sum() - (walled.kind == FLUID).sum() == 10 * 5  # the block's 10 x 5 sites
    assert (walled.kind == WALL).sum() > (porous.kind == WALL).sum()


def tidemmps(*args):
    return subprocess.run([sys.executable, "-m", "tidemmps", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


def test_the_reversed_tank_of_the_issue_is_refused_by_check(tmp_path):
    scene = tmp_path / "reversed.toml"
    drawn = "points = [[0.0, 0.3], [0.0, 0.0], [0.2, 0.0], [0.2, 0.3]]"
    text = (REPO / "scenes" / "hydrostatic_tank.toml").read_text()
    assert drawn in text
    scene.write_text(text.replace(drawn, "points = [[0.2, 0.3], [0.2, 0.0], [0.0, 0.0], [0.0, 0.3]]"))
    result = tidemmps("check", scene)
    assert result.returncode == 2
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1 and "reversed.toml: wall[0].points" in line and "opposite order" in line


def test_out_into_an_earlier_run_is_refused_unless_overwrite(tmp_path):
    out = tmp_path / "run"
    args = ["run", "hydrostatic_tank", "--set", "time.stop=0.002", "--set", "output.rerun=false", "--out", out,
            "--quiet", "--threads", "2"]
    assert tidemmps(*args).returncode == 0
    again = tidemmps(*args)
    assert again.returncode == 2
    line = again.stderr.strip()
    assert len(line.splitlines()) == 1 and "--out" in line and "--overwrite" in line
    assert tidemmps(*args, "--overwrite").returncode == 0
