"""Variants of a validated scene that commands need (the scene itself stays unchanged)."""

from __future__ import annotations

from tidemmps.scene.loader import scene_from_dict


def with_fixed_blocks(scene):
    """The scene with every block and block row held fixed (``calibrate``)."""
    data = scene.model_dump(mode="python", exclude_none=True)
    for entry in data.get("block", []) + data.get("block_row", []):
        entry["fixed"] = True
    fixed = scene_from_dict(data, scene.source_path)
    fixed.name = scene.name
    return fixed
