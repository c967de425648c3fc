"""Scenes: the validated schema of a scene TOML file, its loader with ``--set`` overrides, the resolved dump, the
built-in scenes; ``build`` turns a scene into a simulation (the only module that wires solvers together)."""

from tidemmps.scene.builtin import DEFAULT_SCENE, builtin_scene_names, builtin_scene_path, scene_path
from tidemmps.scene.loader import load_scene, resolved_toml, scene_from_dict, write_resolved
from tidemmps.scene.schema import Scene, schema_reference_markdown

__all__ = ["DEFAULT_SCENE", "Scene", "builtin_scene_names", "builtin_scene_path", "load_scene", "resolved_toml",
           "scene_from_dict", "scene_path", "schema_reference_markdown", "write_resolved"]
