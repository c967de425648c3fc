"""The scenes that ship with the package (``scenes/*.toml``, installed as ``tidemmps.scenes``), found by name."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

DEFAULT_SCENE = "caisson_mound_blocks"


def builtin_scene_names() -> list[str]:
    return sorted(Path(entry.name).stem for entry in resources.files("tidemmps.scenes").iterdir()
                  if entry.name.endswith(".toml"))


def builtin_scene_path(name: str = DEFAULT_SCENE) -> Path:
    """The file of the built-in scene ``name`` (with or without ``.toml``)."""
    return Path(str(resources.files("tidemmps.scenes") / f"{Path(name).stem}.toml"))


def scene_path(argument: str | None) -> Path:
    """What a scene argument on the command line names: an existing file, else a built-in scene of that name, else
    the path as given (so that loading it reports the missing file). ``None``: the default scene."""
    if argument is None:
        return builtin_scene_path(DEFAULT_SCENE)
    path = Path(argument)
    if path.is_file() or path.suffix not in ("", ".toml") or len(path.parts) > 1:
        return path
    builtin = builtin_scene_path(path.stem)
    return builtin if builtin.is_file() else path
