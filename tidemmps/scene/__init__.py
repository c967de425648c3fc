"""Scenes: the validated schema of a scene TOML file, its loader with ``--set`` overrides, and the resolved dump."""

from tidemmps.scene.loader import load_scene, resolved_toml, scene_from_dict, write_resolved
from tidemmps.scene.schema import Scene, schema_reference_markdown

__all__ = ["Scene", "load_scene", "resolved_toml", "scene_from_dict", "schema_reference_markdown", "write_resolved"]
