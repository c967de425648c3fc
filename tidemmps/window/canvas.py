"""The window itself: Taichi's ti.GUI, on screen or off screen (``show_gui=False``, which needs no display and
renders the same pixels to PNG files). The only module of the window that talks to the GUI toolkit.

ti.GUI rasterises on the CPU, so it runs on every backend and machine; Taichi's GGUI would need Vulkan and adds
nothing a 2-D view of particles needs (docs/window.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tidemmps.window.picture import BACKGROUND, Picture


class GuiCanvas:
    """A ti.GUI of ``size`` (width, height) pixels; ``offscreen``: no window, frames only saved."""

    def __init__(self, size: tuple[int, int], *, offscreen: bool, title: str = "tidemmps"):
        import taichi as ti

        self._ti = ti
        self.size, self.offscreen = size, offscreen
        self.gui = ti.GUI(title, res=size, background_color=BACKGROUND, show_gui=not offscreen)

    @property
    def open(self) -> bool:
        """False once the user has closed the window."""
        return bool(self.gui.running)

    def events(self) -> list[tuple]:
        """The user's input since the last call: ("key", name), ("click", (u, v)) or ("close",)."""
        if self.offscreen:
            return []
        gui, out = self.gui, []
        for event in gui.get_events():
            if event.key == gui.EXIT:
                out.append(("close",))
            elif event.type == gui.PRESS and event.key == gui.LMB:
                out.append(("click", tuple(float(v) for v in event.pos)))
            elif event.type == gui.PRESS and event.key not in (gui.LMB, gui.MMB, gui.RMB, gui.WHEEL, gui.MOVE):
                out.append(("key", event.key))
        if not gui.running:
            out.append(("close",))
        return out

    def draw(self, picture: Picture) -> None:
        gui = self.gui
        for group in picture.triangles:
            gui.triangles(group.a, group.b, group.c, color=np.asarray(group.color, dtype=np.uint32))
        for group in picture.circles:
            if len(group.pos):
                color = int(group.color) if np.isscalar(group.color) else np.asarray(group.color, dtype=np.uint32)
                gui.circles(np.asarray(group.pos), radius=group.radius, color=color)
        for group in picture.segments:
            if len(group.begin):
                if group.arrow:
                    gui.arrows(np.asarray(group.begin), np.asarray(group.end) - np.asarray(group.begin),
                               radius=group.radius, color=group.color)
                else:
                    gui.lines(np.asarray(group.begin), np.asarray(group.end), radius=group.radius, color=group.color)
        for text in picture.texts:
            gui.text(text.text, text.pos, font_size=text.size, color=text.color)

    def show(self, path: Path | None = None) -> None:
        """Put the frame on the screen (and, with ``path``, into that PNG file); starts the next frame blank."""
        self.gui.show(str(path) if path is not None else None)

    def close(self) -> None:
        if self.gui.running:
            self.gui.close()
