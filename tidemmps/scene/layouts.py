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
    boxes = [r for r in scene.fluid if r.kind == "box"]
    if len(scene.fluid) != 1 or not boxes:
        raise SceneError(source, "fluid", f"validate needs exactly one fluid box, the column "
                         f"(found {len(scene.fluid)} fluid region(s))")
    box = boxes[0]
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


def _one_probe(scene, kind: str):
    """(index, table) of the scene's one probe of ``kind``."""
    found = [(i, p) for i, p in enumerate(scene.probe) if p.kind == kind]
    if len(found) != 1:
        raise SceneError(scene.source_path, "probe", f"validate needs exactly one [[probe]] of kind {kind!r} "
                         f"(found {len(found)})")
    return found[0]
