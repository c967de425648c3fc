"""The rerun recording shows what moves a block, on synthetic frames (no simulation): per block the arrows of the
pressure force (after α_b), the drag, the contact resultant and the weight at the stated scale, the torque arc
whose sweep follows the torque, the band halo behind the water, the pressure colour bar and the legend, frame 0's
unsolved pressure drawn neutral, angles in degrees, distinct series colours per plot, a view that opens on the
blocks."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest
import rerun.blueprint as rrb

from tidemmps.contract.frames import BlockLoads, BlockState, ParticleFrame, Snapshot
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.contract.run_info import BlockSpec, ProbeSpec, RunInfo
from tidemmps.recorders.colors import INVALID_COLOR
from tidemmps.recorders.glyphs import ARC_POINTS, load_scales, nice_125, torque_arc
from tidemmps.recorders.rerun import (
    BAND_HALO_RADIUS,
    DRAW_BAND_HALO,
    DRAW_WATER,
    GLYPH_COLOR_NAMES,
    NEUTRAL_WATER_COLOR,
    RerunRecorder,
    build_blueprint,
    view_bounds,
)

DX = 0.01            # water spacing [m]
ALPHA_B = 0.5        # not 1, so that "after α_b" is visible in the arrows
RHO, G = 1000.0, 9.81
NAMES = ("free", "held", "third", "fourth", "fifth")
FRAMES = 3


def rectangle(width, height):
    return np.array([[-width / 2, -height / 2], [width / 2, -height / 2], [width / 2, height / 2],
                     [-width / 2, height / 2]])


def make_info(blocks=2, coupled=True) -> RunInfo:
    """A 1.2 m long tank, 0.3 m of water, with small blocks near its right end (one free, one fixed)."""
    xs, zs = np.meshgrid(np.arange(0.005, 1.2, DX * 5), np.arange(0.005, 0.3, DX * 5))
    fluid = np.c_[xs.ravel(), zs.ravel()]
    floor = np.c_[np.arange(-0.02, 1.22, DX), np.full(124, -0.005)]
    dummy = np.c_[np.arange(-0.02, 1.22, DX), np.full(124, -0.015)]
    position = np.r_[fluid, floor, dummy]
    kind = np.r_[np.full(len(fluid), FLUID), np.full(len(floor), WALL), np.full(len(dummy), DUMMY)].astype(np.int8)
    specs = tuple(
        BlockSpec(name, rectangle(0.08, 0.04), rectangle(0.06, 0.02), mass=2300 * 0.08 * 0.04, inertia=1e-4,
                  density=2300.0, fixed=(k == 1), center=(0.9 + 0.1 * k if k < 2 else 0.1 * k, 0.02))
        for k, name in enumerate(NAMES[:blocks]))
    probes = (ProbeSpec("pose", "block_pose", "m", ("x", "z", "angle"), ("m", "m", "rad")),
              ProbeSpec("level", "water_level", "m", ("value",)),
              ProbeSpec("u_gate", "velocity", "m/s", ("u", "w")),
              ProbeSpec("front", "front", "m", ("value",)))
    return RunInfo(
        app_id="tidemmps", run_name="synthetic_blocks", scene_text="schema_version = 1\n", package_version="0",
        git_commit="0", particle_kind=kind, initial_position=position, particle_spacing=DX,
        domain=(0.0, 1.2, 0.0, 0.8), pressure_color_max=RHO * G * 0.3, probes=probes, store_particles=True,
        blocks=specs, block_spacing=DX, contact_force_scale=0.001, coupled=coupled, alpha_b=ALPHA_B,
        drag_reaction=True, water_density=RHO, gravity=G)


def loads_at(frame: int, blocks: int):
    """Known loads per frame: block 0 turns counter-clockwise (positive torque), block 1 clockwise."""
    pressure = np.resize([[12.0 * frame, 30.0], [-4.0, 25.0]], (blocks, 2))
    drag = np.resize([[3.0 * frame, -1.0], [0.5, 0.0]], (blocks, 2))
    contact = np.resize([[-2.0, 40.0], [0.0, 0.0]], (blocks, 2))
    pressure_torque = np.resize([0.4, -0.3], blocks) * frame
    drag_torque = np.resize([0.01, -0.02], blocks)
    contact_torque = np.resize([-0.05, 0.0], blocks)
    return pressure, drag, contact, pressure_torque, drag_torque, contact_torque


def make_snapshot(info: RunInfo, frame: int) -> Snapshot:
    n = info.particle_count
    fluid = info.particle_kind == FLUID
    position = info.initial_position.copy()
    pressure = np.where(fluid, RHO * G * (0.3 - position[:, 1]), 0.0) if frame else np.zeros(n)
    particles = ParticleFrame(position, np.zeros_like(position), pressure, info.particle_kind)
    b = len(info.blocks)
    p, d, c, pt, dt, ct = loads_at(frame, b)
    centre = np.array([spec.center for spec in info.blocks], float) + [0.01 * frame, 0.0]
    state = BlockState(
        position=centre, angle=np.resize([math.radians(10.0 * frame), 0.0], b), velocity=np.zeros((b, 2)),
        angular_velocity=np.zeros(b), contact_force=c, contact_torque=ct, external_force=ALPHA_B * p + d,
        external_torque=ALPHA_B * pt + dt, contact_points=centre[:1] - [0.0, 0.02], contact_forces=c[:1])
    band = np.zeros(n, dtype=bool)
    band[np.flatnonzero(fluid)[:5]] = True
    loads = BlockLoads(p, pt, d, dt, np.full(b, RHO * G * 0.0032), band) if info.coupled else None
    probes = {"pose": np.array([centre[0, 0], centre[0, 1], math.radians(10.0 * frame)]),
              "level": np.array([0.3]), "u_gate": np.array([0.1, -0.1]), "front": np.array([0.2])}
    return Snapshot(step=10 * frame, time=0.01 * frame, particles=particles, blocks=state, loads=loads,
                    probes=probes)


def record(tmp_path, info: RunInfo):
    from rerun.chunk import RrdReader

    path = tmp_path / "run.rrd"
    recorder = RerunRecorder(path)
    recorder.open(info)
    for frame in range(FRAMES):
        recorder.record_frame(make_snapshot(info, frame))
    recorder.close("completed")
    return RrdReader(path)


def rows(reader, entity: str, component: str, static: bool = False) -> dict:
    """step (None when static) -> the component's values at that row, for one entity (its children excluded)."""
    found = {}
    for chunk in reader.stream().filter(content=entity, components=component, is_static=static).to_chunks():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        column = batch.column(batch.schema.get_field_index(component))
        steps = batch.column(batch.schema.get_field_index("step")).to_pylist() if not static else [None] * len(column)
        for step, cell in zip(steps, column):
            if cell.is_valid:
                found[step] = cell.values
    return found


def points(values) -> np.ndarray:
    return values.flatten().to_numpy().reshape(-1, 2)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    info = make_info()
    return info, record(tmp_path_factory.mktemp("loads"), info)


def stated_scales(legend: str) -> tuple[float, float, float]:
    """(force scale [m per N/m], force per cm [N/m], torque scale [deg per N m/m]) as the legend states them."""
    per_cm = float(re.search(r"\*\*1 cm = ([0-9.e+-]+) N/m\*\*", legend).group(1))
    force = float(re.search(r"\(([0-9.e+-]+) m per N/m", legend).group(1))
    torque = float(re.search(r"\*\*([0-9.e+-]+)° per N m/m\*\*", legend).group(1))
    return force, per_cm, torque


def legend_text(reader) -> str:
    (text,) = rows(reader, "/legend", "TextDocument:text", static=True).values()
    return text.to_pylist()[0]


def test_scales_are_one_two_five_values_that_make_the_buoyancy_one_block_long():
    assert [nice_125(v) for v in (0.0026, 0.0034, 6.0, 71.6, 0.9, 1.0, 140.0)] == [0.002, 0.005, 5.0, 100.0, 1.0,
                                                                                    1.0, 100.0]
    scales = load_scales(make_info())
    assert scales.reference_force == pytest.approx(RHO * G * 0.08 * 0.04)
    assert scales.force == 0.002  # 0.08 m / 31.4 N/m = 2.5e-3 -> 2e-3 m per N/m
    assert 0.5 < scales.reference_force * scales.force / scales.block_size < 2.0
    assert scales.unit_length == 0.01 and scales.force_per_unit_length == pytest.approx(5.0)
    assert scales.torque == 100.0  # 90° / (31.4 N/m x 0.04 m) = 72 -> 100° per N m/m
    dry = load_scales(dataclasses.replace(make_info(coupled=False), water_density=0.0))
    assert dry.reference_force == pytest.approx(2300 * 0.08 * 0.04 * G)


def test_force_arrows_start_at_each_centroid_with_the_stated_scale(recording):
    info, reader = recording
    force_scale, per_cm, _ = stated_scales(legend_text(reader))
    assert per_cm == pytest.approx(0.01 / force_scale)
    assert force_scale == load_scales(info).force
    free = np.array([not spec.fixed for spec in info.blocks])
    for frame in range(FRAMES):
        snap = make_snapshot(info, frame)
        p, d, c, *_ = loads_at(frame, len(info.blocks))
        weight = np.array([[0.0, -spec.mass * G] for spec in info.blocks]) * free[:, None]
        expected = {"pressure": ALPHA_B * p, "drag": d, "contact": c, "weight": weight}  # pressure after α_b
        for kind, force in expected.items():
            entity = f"/world/forces/{kind}"
            origins = points(rows(reader, entity, "Arrows2D:origins")[10 * frame])
            vectors = points(rows(reader, entity, "Arrows2D:vectors")[10 * frame])
            assert len(vectors) == len(info.blocks), kind  # one arrow per block
            np.testing.assert_allclose(origins, snap.blocks.position, atol=1e-6)
            np.testing.assert_allclose(vectors, force * force_scale, rtol=1e-5, atol=1e-7, err_msg=kind)


def signed_sweep_deg(strip: np.ndarray, centre: np.ndarray) -> float:
    """The angle the arc part of a torque glyph turns through about ``centre``, counter-clockwise positive."""
    arc = strip[:ARC_POINTS] - centre
    return float(np.degrees(np.unwrap(np.arctan2(arc[:, 1], arc[:, 0]))[-1]
                            - np.arctan2(arc[0, 1], arc[0, 0])))


def test_the_torque_arc_turns_with_the_torque_at_the_stated_scale(recording):
    info, reader = recording
    _, _, torque_scale = stated_scales(legend_text(reader))
    strips = rows(reader, "/world/forces/torque", "LineStrips2D:strips")
    for frame in range(FRAMES):
        snap = make_snapshot(info, frame)
        torque = snap.blocks.external_torque + snap.blocks.contact_torque  # α_b p + drag + contact
        cells = strips[10 * frame]
        assert len(cells) == len(info.blocks)
        for b in range(len(info.blocks)):
            strip = cells[b].values.flatten().to_numpy().reshape(-1, 2)
            sweep = signed_sweep_deg(strip, snap.blocks.position[b])
            assert sweep == pytest.approx(torque[b] * torque_scale, abs=1e-3)
            if abs(torque[b]) > 1e-9:
                assert np.sign(sweep) == np.sign(torque[b])
    # frame 2: the free block turns counter-clockwise, the held one clockwise
    last = make_snapshot(info, 2).blocks
    assert last.external_torque[0] + last.contact_torque[0] > 0 > last.external_torque[1] + last.contact_torque[1]


def test_torque_arc_geometry():
    arc = torque_arc((0.0, 0.0), 0.1, 90.0)
    np.testing.assert_allclose(arc[0], [0.0, 0.1], atol=1e-12)           # starts straight above the centre
    np.testing.assert_allclose(arc[ARC_POINTS - 1], [-0.1, 0.0], atol=1e-12)  # a quarter turn counter-clockwise
    np.testing.assert_allclose(arc[ARC_POINTS + 1], arc[ARC_POINTS - 1])  # the arrowhead's tip is the arc's end
    np.testing.assert_allclose(torque_arc((0.0, 0.0), 0.1, -90.0)[ARC_POINTS - 1], [0.1, 0.0], atol=1e-12)
    assert signed_sweep_deg(torque_arc((0.0, 0.0), 0.1, 1000.0), np.zeros(2)) == pytest.approx(330.0)
    still = torque_arc((1.0, 2.0), 0.1, 0.0)
    np.testing.assert_allclose(still, np.tile([1.0, 2.1], (len(still), 1)), atol=1e-12)


def test_glyph_colours_are_distinct_and_none_is_the_nan_magenta():
    colours = list(GLYPH_COLOR_NAMES)
    assert len(set(colours)) == len(colours) == 5
    assert tuple(INVALID_COLOR) not in colours


def test_band_is_a_halo_behind_the_water_that_keeps_its_pressure_colours(recording):
    info, reader = recording
    order = rows(reader, "/world/band", "Points2D:draw_order")[10].to_numpy()
    water_order = rows(reader, "/world/fluid", "Points2D:draw_order")[10].to_numpy()
    assert order.max() < water_order.min() and water_order[0] == DRAW_WATER and order[0] == DRAW_BAND_HALO
    radius = rows(reader, "/world/band", "Points2D:radii")[10].to_numpy()
    water_radius = rows(reader, "/world/fluid", "Points2D:radii")[10].to_numpy()
    assert radius[0] == pytest.approx(BAND_HALO_RADIUS * DX) and radius[0] > water_radius[0]
    band = points(rows(reader, "/world/band", "Points2D:positions")[10])
    water = points(rows(reader, "/world/fluid", "Points2D:positions")[10])
    assert len(band) == 5 and all((water == p).all(axis=1).any() for p in band)  # still drawn as water on top
    colors = rows(reader, "/world/band", "Points2D:colors")[10].to_numpy()
    assert (colors >> 8 != int.from_bytes(bytes(INVALID_COLOR), "big")).all()  # not magenta (RGBA, alpha low byte)


def test_colour_bar_and_legend_give_the_runs_pressure_range(recording):
    info, reader = recording
    legend = legend_text(reader)
    assert "0 Pa" in legend and f"{info.pressure_color_max:.4g} Pa" in legend and "2.94 kPa" in legend
    for word in ("cyan", "pink", "red", "yellow", "grey", "after α_b", "degrees"):
        assert word in legend, word
    labels = rows(reader, "/legend/colorbar/ticks", "Points2D:labels", static=True)[None].to_pylist()
    assert labels == ["0 Pa", "pressure 1.47 kPa", "2.94 kPa"]
    ticks = points(rows(reader, "/legend/colorbar/ticks", "Points2D:positions", static=True)[None])
    np.testing.assert_allclose(ticks[:, 0], [0.0, 0.5 * info.pressure_color_max, info.pressure_color_max], rtol=1e-6)
    strokes = rows(reader, "/legend/colorbar", "LineStrips2D:strips", static=True)[None]
    x = np.vstack([s.values.flatten().to_numpy().reshape(-1, 2) for s in strokes])[:, 0]
    assert len(strokes) == 64 and 0.0 < x.min() < x.max() < info.pressure_color_max  # x in Pa: hover reads p
    colors = rows(reader, "/legend/colorbar", "LineStrips2D:colors", static=True)[None].to_numpy()
    assert len(set(colors.tolist())) > 32  # a gradient, not one colour
    views = {v.name: v for v in views_of(build_blueprint(info).root_container)}
    bar = views["pressure colour scale [Pa]"]
    assert isinstance(bar, rrb.Spatial2DView) and str(bar.origin) == "/legend/colorbar"
    assert isinstance(views["legend"], rrb.TextDocumentView)


def test_frame_zero_without_a_solved_pressure_is_drawn_neutral_and_says_so(recording):
    info, reader = recording
    colors = rows(reader, "/world/fluid", "Points2D:colors")
    neutral = (int.from_bytes(bytes(NEUTRAL_WATER_COLOR), "big") << 8) | 0xFF
    assert (colors[0].to_numpy() == neutral).all()
    assert not (colors[10].to_numpy() == neutral).any()
    note = rows(reader, "/world/note", "Points2D:labels")
    assert list(note) == [0] and "nothing is solved" in str(note[0].to_pylist()[0])


def test_angles_are_in_degrees(recording):
    info, reader = recording
    angle = rows(reader, "/probes/pose/angle", "Scalars:scalars")
    assert angle[20].to_numpy()[0] == pytest.approx(20.0)  # the probe reports 20° in radians
    (names,) = rows(reader, "/probes/pose/angle", "SeriesLines:names", static=True).values()
    assert names.to_pylist() == ["pose angle [deg]"]
    assert rows(reader, "/blocks/angle/free", "Scalars:scalars")[20].to_numpy()[0] == pytest.approx(20.0)


def views_of(container):
    """Every view of a blueprint container, depth first."""
    for item in container.contents:
        if hasattr(item, "origin"):
            yield item
        else:
            yield from views_of(item)


def series_entities(view, paths: set[str]) -> list[str]:
    contents = view.contents if view.contents is not None else "$origin/**"
    contents = [contents] if isinstance(contents, str) else contents
    found = []
    for entry in contents:
        entry = str(entry).replace("$origin", str(view.origin))
        found += sorted(p for p in paths if p == entry or (entry.endswith("/**") and
                                                          (p + "/").startswith(entry[:-2].rstrip("/") + "/")))
    return found


@pytest.mark.parametrize("blocks", [1, 2, 5])
def test_series_in_each_plot_have_distinct_colours(tmp_path, blocks):
    """A plot per force and torque of each block (at most 3 blocks), else a plot per quantity with every block."""
    info = make_info(blocks=blocks)
    reader = record(tmp_path, info)
    paths = set(reader.store().schema().entity_paths())
    styled = {p: rows(reader, p, "SeriesLines:colors", static=True) for p in paths
              if p.startswith(("/probes", "/blocks", "/solver"))}
    checked = 0
    for view in views_of(build_blueprint(info).root_container):
        if not isinstance(view, rrb.TimeSeriesView):
            continue
        colours = [c for p in series_entities(view, paths) if styled.get(p) for c in styled[p][None].to_pylist()]
        assert len(colours) == len(set(colours)), (view.name, colours)
        checked += len(colours) > 1
    assert checked >= (4 if blocks == 1 else 6)  # force and torque plots, pose plots, probes in metres


def test_the_world_view_opens_on_the_blocks():
    info = make_info()
    (view,) = [v for v in views_of(build_blueprint(info).root_container) if v.name == "world"]
    (bounds,) = view.properties["VisualBounds2D"].range.as_arrow_array().to_pylist()
    (bx0, bx1), (by0, by1) = bounds["x_range"], bounds["y_range"]
    x0, x1, z0, z1 = info.domain
    assert bx0 > x0 + 0.2 and by0 > -z1 + 0.2  # zoomed in: not the whole 1.2 x 0.8 m domain
    for spec in info.blocks:  # every block inside (the view's y is -z)
        corners = spec.outline + spec.center
        assert bx0 < corners[:, 0].min() and corners[:, 0].max() < bx1
        assert by0 < -corners[:, 1].max() and -corners[:, 1].min() < by1
    assert -by1 < view_bounds(info)[2] == z0  # down to the floor
