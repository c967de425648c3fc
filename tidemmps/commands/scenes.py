"""``tidemmps scenes``: the built-in scenes, each with the first sentence of its header comment."""

from __future__ import annotations

import re

from tidemmps.scene.builtin import DEFAULT_SCENE, builtin_scene_names, builtin_scene_path

SUMMARY_WIDTH = 100  # characters of a scene's first sentence shown


def summary(name: str) -> str:
    """The first sentence of the scene file's leading ``#`` comment, cut to :data:`SUMMARY_WIDTH` characters (empty
    without a comment)."""
    lines = []
    for line in builtin_scene_path(name).read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(line for line in lines if line)
    sentence = re.split(r"(?<=\.)\s+(?=[A-Z])", text, maxsplit=1)[0]
    return sentence if len(sentence) <= SUMMARY_WIDTH else sentence[: SUMMARY_WIDTH - 3].rstrip(" ,;:") + "..."


def command(args) -> int:
    names = builtin_scene_names()
    width = max(map(len, names))
    for name in names:
        mark = " (default)" if name == DEFAULT_SCENE else ""
        print(f"{name:<{width}}  {summary(name)}{mark}")
    print("\nrun one with: tidemmps run NAME; see its settings with: tidemmps check NAME")
    return 0
