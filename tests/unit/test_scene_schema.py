"""Scene schema and loader: valid scenes round-trip, every kind of bad input is one SceneError naming file and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from tidemmps.errors import SceneError
from tidemmps.scene import load_scene, resolved_toml, scene_from_dict, schema_reference_markdown, write_resolved

REPOSITORY = Path(__file__).resolve().parents[2]

MINIMAL = """\
schema_version = 1

[domain]
x_max = 0.584
z_max = 0.6

[mps]
particle_spacing = 0.008

[[fluid]]
kind = "box"
x_min = 0.0
x_max = 0.146
z_min = 0.0
z_max = 0.292

[[wall]]
kind = "polyline"
points = [[0.0, 0.6], [0.0, 0.0], [0.584, 0.0], [0.584, 0.6]]

[[probe]]
kind = "pressure"
name = "p1"
x = 0.584
z = 0.003

[[probe]]
kind = "front"
name = "front"

[[probe]]
kind = "water_level"
name = "gauge-1"
x = 0.3
"""


def write_scene(tmp_path: Path, text: str, name: str = "dam_break.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def scene_error(path: Path, overrides: tuple[str, ...] = ()) -> SceneError:
    with pytest.raises(SceneError) as caught:
        load_scene(path, list(overrides))
    return caught.value


def assert_reported(error: SceneError, path: Path, key: str, fragment: str = "") -> None:
    text = str(error)
    assert "\n" not in text
    assert text.startswith(f"{path}: {key}: "), text
    assert error.key == key
    assert fragment in error.message, text


def test_minimal_scene_loads_with_defaults(tmp_path):
    path = write_scene(tmp_path, MINIMAL)
    scene = load_scene(path)
    assert scene.name == "dam_break"
    assert scene.source_path == str(path)
    assert scene.mps.pressure_solver == "cg"
    assert scene.time.dt == 1e-3
    assert scene.probe_names() == ["p1", "front", "gauge-1"]
    assert scene.probe[1].z_floor is None and scene.probe[1].direction == 1
    assert scene.fluid[0].velocity == [0.0, 0.0]


def test_resolved_toml_round_trips(tmp_path):
    scene = load_scene(write_scene(tmp_path, MINIMAL), ["mps.pressure_solver=jacobi"])
    resolved = write_resolved(scene, tmp_path / "run" / "scene.resolved.toml")
    again = load_scene(resolved)
    assert again.model_dump() == scene.model_dump()
    assert resolved_toml(again).splitlines()[1:] == resolved_toml(scene).splitlines()[1:]
    assert "solver_tolerance = 1e-06" in resolved.read_text()
    # a key whose default follows another stays unset (so it reads back the same) and says what it resolves to
    assert "density_oscillation_time =" not in resolved.read_text()
    assert "# density_oscillation_time unset: resolves to 0.003" in resolved.read_text()


def test_empty_dict_is_a_valid_scene():
    scene = scene_from_dict({})
    assert scene.source_path == "<dict>"
    assert scene.fluid == [] and scene.wall == [] and scene.probe == []
    assert scene_from_dict(scene.model_dump(exclude_none=True)).model_dump() == scene.model_dump()


@pytest.mark.parametrize(
    ("edit", "key", "fragment"),
    [
        (("schema_version = 1", "schema_version = 1\ncolour = 3"), "colour", "unknown key"),
        (("particle_spacing = 0.008", "particle_spacing = 0.008\nspacing = 1"), "mps.spacing", "unknown key"),
        (('name = "p1"', 'name = "p1"\nheight = 2.0'), "probe[0].height", "unknown key"),
        (("particle_spacing = 0.008", 'particle_spacing = "abc"'), "mps.particle_spacing",
         "expected a number (got 'abc')"),
        (("particle_spacing = 0.008", "particle_spacing = true"), "mps.particle_spacing", "expected a number"),
        (("particle_spacing = 0.008", "particle_spacing = -0.01"), "mps.particle_spacing", "must be > 0 (got -0.01)"),
        (("particle_spacing = 0.008", "particle_spacing = 0.5"), "mps.particle_spacing", "2 spacings"),
        (("x_max = 0.146", "x_max = 0.9"), "fluid[0]", "region lies outside the domain [0, 0.584] x [0, 0.6]"),
        (("x = 0.3", "x = 0.7"), "probe[2].x", "outside the domain"),
        (('name = "front"', 'name = "p1"'), "probe[1].name", "duplicate probe name 'p1'"),
        (('name = "front"', 'name = "front 1"'), "probe[1].name", "only letters"),
        (("x = 0.3", 'x = 0.3\n[[probe]]\nkind = "pressure"\nx = 0.1\nz = 0.1'), "probe[3].name",
         "required key missing"),
        (('kind = "front"', 'kind = "wave"'), "probe[1].kind", "unknown kind 'wave'"),
        (("[mps]", '[mps]\npressure_solver = "bicgstab"'), "mps.pressure_solver", "must be 'cg' or 'jacobi'"),
        (("[mps]", "[mps]\nsolver_max_iterations = 10.5"), "mps.solver_max_iterations", "expected an integer"),
        (("x_max = 0.584", "x_max = -1.0"), "domain.x_max", "must be > x_min"),
        (("[mps]", "[time]\ndt = 2.0\n[mps]"), "time.dt", "must be <= time.stop"),
        (("[mps]", "[time]\nstop = nan\n[mps]"), "time.stop", "finite"),
        (("[0.584, 0.6]]", "[0.584]]"), "wall[0].points[3]", "needs at least 2 items"),
        (("schema_version = 1", "schema_version = 2"), "schema_version", "unsupported schema version 2"),
    ],
)
def test_invalid_scene_names_file_and_key(tmp_path, edit, key, fragment):
    old, new = edit
    assert old in MINIMAL
    path = write_scene(tmp_path, MINIMAL.replace(old, new, 1))
    assert_reported(scene_error(path), path, key, fragment)


def test_missing_file(tmp_path):
    path = tmp_path / "absent.toml"
    error = scene_error(path)
    assert str(error) == f"{path}: file not found"


def test_malformed_toml_reports_line(tmp_path):
    path = write_scene(tmp_path, MINIMAL.replace("[mps]", "[mps\n"))
    error = scene_error(path)
    text = str(error)
    assert text.startswith(f"{path}: malformed TOML: ") and "line" in text and "\n" not in text


def test_overrides_set_number_string_bool_and_array_entries(tmp_path):
    overrides = [
        "mps.particle_spacing=4e-3",
        "mps.pressure_solver=jacobi",
        'mps.gradient="cmps"',
        "output.rerun=false",
        "time.stop=2",
        "probe.0.x=0.2",
        "probe[1].direction=-1",
        "fluid[0].velocity=[1.0, 0.5]",
        "physics.viscosity=0",
    ]
    scene = load_scene(write_scene(tmp_path, MINIMAL), overrides)
    assert scene.mps.particle_spacing == 4e-3
    assert scene.mps.pressure_solver == "jacobi" and scene.mps.gradient == "cmps"
    assert scene.output.rerun is False
    assert scene.time.stop == 2.0
    assert scene.probe[0].x == 0.2 and scene.probe[1].direction == -1
    assert scene.fluid[0].velocity == [1.0, 0.5]


def test_override_of_table_absent_from_file(tmp_path):
    scene = load_scene(write_scene(tmp_path, MINIMAL), ["time.dt=5e-4", "output.particles=false"])
    assert scene.time.dt == 5e-4 and scene.output.particles is False


@pytest.mark.parametrize(
    ("override", "key", "fragment"),
    [
        ("mps.particle_spacin=0.1", "mps.particle_spacin", "unknown key"),
        ("solver.tolerance=0.1", "solver", "unknown key"),
        ("probe[0].height=1", "probe[0].height", "unknown key"),
        ("probe[9].x=1", "probe[9]", "no such entry"),
        ("time.stop.value=1", "time.stop", "not a table"),
        ("mps.particle_spacing=abc", "mps.particle_spacing", "expected a number (got 'abc')"),
        ("mps.pressure_solver=gmres", "mps.pressure_solver", "must be 'cg' or 'jacobi'"),
    ],
)
def test_bad_override_names_key(tmp_path, override, key, fragment):
    path = write_scene(tmp_path, MINIMAL)
    assert_reported(scene_error(path, (override,)), path, key, fragment)


def test_scene_from_dict_does_not_modify_input():
    data = {"time": {"stop": 0.5}}
    scene = scene_from_dict(data, overrides=["time.stop=0.25", "mps.particle_spacing=0.02"])
    assert scene.time.stop == 0.25 and data == {"time": {"stop": 0.5}}


def test_scene_reference_is_up_to_date():
    reference = REPOSITORY / "docs" / "scene_reference.md"
    assert reference.read_text(encoding="utf-8") == schema_reference_markdown(), (
        "regenerate docs/scene_reference.md with tidemmps.scene.schema.schema_reference_markdown()"
    )
    for key in ("particle_spacing", "pressure_solver", "column_height", "z_floor"):
        assert key in reference.read_text(encoding="utf-8")


def test_a_probe_that_reads_the_water_needs_water():
    """A pressure probe in a scene of blocks alone would read particles that do not exist: refused on its kind."""
    blocks = {"block": [{"kind": "rectangle", "name": "b", "center": [0.5, 0.5], "width": 0.04, "height": 0.02}]}
    with pytest.raises(SceneError, match=r"<dict>: probe\[0\]\.kind: 'pressure' reads the MPS water; the scene has none"):
        scene_from_dict({**blocks, "probe": [{"kind": "pressure", "name": "p", "x": 0.5, "z": 0.5}]})
    scene_from_dict({**blocks, "probe": [{"kind": "block_pose", "name": "p", "block": "b"}]})  # this one may


@pytest.mark.parametrize(
    ("override", "key", "fragment"),
    [
        ("boussinesq.x_max=9.0", "interface.max_stroke", "outside the domain"),
        ("boussinesq.x_max=14.0", "fluid[0]", "landward of the interface"),
        ("interface.max_stroke=0.6", "interface.max_stroke", "outside the domain"),
        ("boussinesq.sponge_right=1.0", "boussinesq.sponge_right", "must be 0 with an [interface]"),
        ("interface.mode=both", "interface.mode", "must be 'two_way' or 'one_way'"),
        ("interface.exchange_interval=0", "interface.exchange_interval", "must be > 0"),
        ("mps.wall_pressure=mirrored", "mps.wall_pressure", "needs fixed walls"),
    ],
)
def test_bad_interface_names_key(override, key, fragment):
    """An interface outside either domain, a piston stroke that would leave the domain, a sponge at the open end,
    mirrored wall pressure with the moving piston:
    one line naming the file and the key (``tidemmps run`` turns it into exit status 2 before writing anything)."""
    path = REPOSITORY / "scenes" / "coupled_wall.toml"
    assert_reported(scene_error(path, (override,)), path, key, fragment)


@pytest.mark.parametrize(
    ("override", "key", "fragment"),
    [
        ("block_row[1].end=[13.995,0.2]", "block_row[1]", "lies inside mound[0]"),  # the berm row sunk into it
        ("block[0].center=[11.2,0.025]", "block[0]", "seaward of the piston's reach"),  # the toe stone offshore
    ],
)
def test_blocks_off_the_mound_name_key(override, key, fragment):
    """Blocks buried in the mound (the DEM does not see its stones) or where the piston travels, in the flume."""
    path = REPOSITORY / "scenes" / "caisson_mound_blocks.toml"
    assert_reported(scene_error(path, (override,)), path, key, fragment)


def test_mps_water_with_waves_needs_an_interface():
    """The coupled wall without its [interface]: refused on the wave model, and an interface without a wave model
    on the interface."""
    import tomllib

    path = REPOSITORY / "scenes" / "coupled_wall.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    assert load_scene(path).interface.mode == "two_way"
    without = {key: value for key, value in data.items() if key != "interface"}
    with pytest.raises(SceneError) as caught:
        scene_from_dict(without)
    assert caught.value.key == "boussinesq" and "needs an [interface]" in caught.value.message
    alone = {key: value for key, value in data.items() if key not in ("boussinesq", "wave_maker")}
    alone["probe"] = [p for p in data["probe"] if p["name"] != "offshore"]
    with pytest.raises(SceneError) as caught:
        scene_from_dict(alone)
    assert caught.value.key == "interface" and "needs a [boussinesq]" in caught.value.message


@pytest.mark.parametrize(
    ("drain", "fragment"),
    [
        ("{x_min=0.1, x_max=0.2, z_min=0.0, z_max=0.1}", "overlaps the water of fluid[0]"),
        ("{x_min=1.0, x_max=1.2, z_min=0.0, z_max=0.1}", "lies outside the domain"),
        ("{x_min=0.5, x_max=0.4, z_min=0.0, z_max=0.1}", "must be > x_min"),
    ],
)
def test_bad_drain_names_key(tmp_path, drain, fragment):
    """A drain over the water at rest, outside the domain or inverted: one line naming the file and the key."""
    path = write_scene(tmp_path, MINIMAL)
    error = scene_error(path, (f"drain=[{drain}]",))
    assert error.key.startswith("drain[0]") and fragment in error.message, str(error)


@pytest.mark.parametrize("overrides, expected", [
    ([], ("damped", 0.003, "smooth")),  # the default source with the time constant and weight it was measured with
    (['mps.source="density"'], ("density", 0.0, "ko96")),  # KO96 whole: the fixed gamma_r and its own weight
    (['mps.source="mixed"'], ("mixed", 0.0, "ko96")),
    (['mps.source="density"', "mps.density_oscillation_time=0.004"], ("density", 0.004, "ko96")),
    (["mps.density_oscillation_time=0.002", 'mps.source_weight="ko96"'], ("damped", 0.002, "ko96")),
])
def test_the_source_s_time_constant_and_weight_follow_the_source_unless_set(overrides, expected):
    from tidemmps.scene.settings import mps_settings

    settings = mps_settings(scene_from_dict({}, overrides=overrides))
    assert (settings.source, settings.density_oscillation_time, settings.source_weight) == expected


def test_the_damped_source_refuses_a_time_constant_of_zero():
    with pytest.raises(SceneError, match="mps.density_oscillation_time"):
        scene_from_dict({}, overrides=["mps.density_oscillation_time=0"])
