"""What a recorded run's scene says about the experiment it reproduces, for the comparisons of ``tidemmps
validate``: the layout is read from the scene here, like everything else, and checked against what the reference
needs."""

from __future__ import annotations

from dataclasses import dataclass

from tidemmps.errors import SceneError


@dataclass(frozen=True)
class DamBreakLayout:
    """A dam break's column and probes: ``column_width`` L [m], the wall behind the column at x = ``back_wall``
    [m], the ``front`` and ``column_height`` probes' names, gravity [m/s²]."""

    column_width: float
    back_wall: float
    front_probe: str
    height_probe: str
    gravity: float


def dam_break_layout(scene, height_over_width: float, aspect_tolerance: float) -> DamBreakLayout:
    """The layout of a dam-break scene: one fluid box ``height_over_width`` times as high as wide (to within
    ``aspect_tolerance``), one ``front`` probe and one ``column_height`` probe at the wall behind the column, both
    on the column's floor; otherwise a :class:`SceneError` naming the key."""
    source = scene.source_path
    box = _column(scene)
    width, high = box.x_max - box.x_min, box.z_max - box.z_min
    aspect = high / width
    if abs(aspect / height_over_width - 1) > aspect_tolerance:
        raise SceneError(source, "fluid[0]", f"Martin & Moyce's column is {height_over_width:g} times as high as wide; "
                         f"this one is {high:g} m high and {width:g} m wide (ratio {aspect:.3g})")
    (i_front, front), (i_height, height) = (_one_probe(scene, kind) for kind in ("front", "column_height"))
    back_wall = box.x_min if front.direction > 0 else box.x_max
    if abs(height.x - back_wall) > 2 * scene.mps.particle_spacing:
        raise SceneError(source, f"probe[{i_height}].x", f"the column_height probe must stand at the wall "
                         f"behind the column, x = {back_wall:g} m (got {height.x:g})")
    for i, spec in ((i_front, front), (i_height, height)):
        floor = scene.domain.z_min if spec.z_floor is None else spec.z_floor
        if abs(floor - box.z_min) > 0.5 * scene.mps.particle_spacing:
            raise SceneError(source, f"probe[{i}].z_floor", f"the probe's floor {floor:g} m is not the "
                             f"column's base z = {box.z_min:g} m")
    return DamBreakLayout(width, back_wall, front.name, height.name, scene.physics.gravity)


def _column(scene):
    """The scene's one fluid box, the column of a dam break; otherwise a :class:`SceneError` on ``fluid``."""
    if len(scene.fluid) != 1 or scene.fluid[0].kind != "box":
        raise SceneError(scene.source_path, "fluid", f"validate needs exactly one fluid box, the column "
                         f"(found {len(scene.fluid)} fluid region(s))")
    return scene.fluid[0]


def _one_probe(scene, kind: str):
    """(index, table) of the scene's one probe of ``kind``."""
    found = [(i, p) for i, p in enumerate(scene.probe) if p.kind == kind]
    if len(found) != 1:
        raise SceneError(scene.source_path, "probe", f"validate needs exactly one [[probe]] of kind {kind!r} "
                         f"(found {len(found)})")
    return found[0]


@dataclass(frozen=True)
class WallPressureLayout:
    """The MARIN dam break's column and sensors: column height H [m], the far wall at x = ``far_wall`` [m], the
    ``wall_pressure`` probes' names by sensor (P1, P2: those of the scene at the sensors' heights), ρ [kg/m³] and
    g [m/s²]."""

    column_height: float
    far_wall: float
    sensors: dict[str, str]
    density: float
    gravity: float


def wall_pressure_layout(scene, column_length_over_height: float, tank_length_over_height: float,
                         sensor_heights: dict[str, float], column_height: float, tolerance: float) -> WallPressureLayout:
    """The layout of a MARIN-type dam break: one fluid box ``column_length_over_height`` times as long as high at
    one end of a tank ``tank_length_over_height`` H long (both to within ``tolerance``), and a ``wall_pressure``
    probe on the far wall at the height of each sensor of ``sensor_heights`` (scaled by H / ``column_height``, to
    within a spacing); P1 is required. Otherwise a :class:`SceneError` naming the key."""
    source, l0 = scene.source_path, scene.mps.particle_spacing
    box = _column(scene)
    H, length = box.z_max - box.z_min, box.x_max - box.x_min
    if abs(length / H / column_length_over_height - 1) > tolerance:
        raise SceneError(source, "fluid[0]", f"the MARIN column is {column_length_over_height:g} times as long as "
                         f"high; this one is {length:g} m long and {H:g} m high")
    d = scene.domain
    at_left = abs(box.x_min - d.x_min) <= abs(box.x_max - d.x_max)
    far_wall = d.x_max if at_left else d.x_min
    tank = d.x_max - d.x_min
    if abs(tank / H / tank_length_over_height - 1) > tolerance:
        raise SceneError(source, "domain.x_max", f"the MARIN tank is {tank_length_over_height:g} H long; this one "
                         f"is {tank:g} m with H = {H:g} m")
    sensors = {}
    for p in (p for p in scene.probe if p.kind == "wall_pressure"):
        for sensor, z in sensor_heights.items():
            if abs(p.x - far_wall) <= l0 and abs(p.z - box.z_min - z * H / column_height) <= l0:
                sensors.setdefault(sensor, p.name)
    if "P1" not in sensors:
        raise SceneError(source, "probe", f"validate needs a [[probe]] of kind 'wall_pressure' on the far wall "
                         f"(x = {far_wall:g} m) at z = {box.z_min + sensor_heights['P1'] * H / column_height:g} m "
                         "(sensor P1)")
    return WallPressureLayout(H, far_wall, sensors, scene.physics.density, scene.physics.gravity)
