"""The window's keys and clicks, as a small state machine that the player reads each frame.

Keys: space pause/resume, ``.`` one step (and pause), ``+``/``-`` double/halve the steps per frame, ``c`` the next
colour field, ``h`` the key help on or off, ``r`` restart, ``s`` save a PNG, ``q`` (or Escape) quit. A click selects
the block under the cursor, else the particle nearest to it within two particle spacings, else clears the selection.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tidemmps.contract.frames import Snapshot
from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.window.picture import FIELDS, Layout

# Key names as windowing systems report them (X11 keysyms and their characters).
PLUS_KEYS = {"+", "=", "plus", "equal", "KP_Add"}
MINUS_KEYS = {"-", "minus", "KP_Subtract", "_", "underscore"}
STEP_KEYS = {".", "period", "KP_Decimal"}
QUIT_KEYS = {"q", "Escape"}
MAX_STEPS_PER_FRAME = 4096
PICK_RADIUS_SPACINGS = 2.0


@dataclass
class Controls:
    steps_per_frame: int
    paused: bool = False
    color_field: str = "pressure"
    selected_block: int | None = None
    selected_particle: int | None = None
    show_help: bool = False
    requests: set[str] = field(default_factory=set)  # "restart", "save", "quit": the player takes them
    _single_steps: int = 0

    def key(self, name: str) -> None:
        if name in (" ", "space"):
            self.paused = not self.paused
        elif name in STEP_KEYS:
            self.paused = True
            self._single_steps += 1
        elif name in PLUS_KEYS:
            self.steps_per_frame = min(MAX_STEPS_PER_FRAME, 2 * self.steps_per_frame)
        elif name in MINUS_KEYS:
            self.steps_per_frame = max(1, self.steps_per_frame // 2)
        elif name == "c":
            names = list(FIELDS)
            self.color_field = names[(names.index(self.color_field) + 1) % len(names)]
        elif name == "h":
            self.show_help = not self.show_help
        elif name == "r":
            self.requests.add("restart")
        elif name == "s":
            self.requests.add("save")
        elif name in QUIT_KEYS:
            self.requests.add("quit")

    def take_steps(self) -> int:
        """How many steps to run before the next frame: the single steps asked for, else the steps per frame unless
        paused."""
        if self._single_steps:
            steps, self._single_steps = self._single_steps, 0
            return steps
        return 0 if self.paused else self.steps_per_frame

    def take(self, request: str) -> bool:
        """Whether ``request`` was made since it was last taken."""
        if request in self.requests:
            self.requests.discard(request)
            return True
        return False

    def click(self, xz, layout: Layout, frame: Snapshot) -> None:
        """Select what is at the world point ``xz`` [m] in ``frame``."""
        self.selected_block = self.selected_particle = None
        point = np.asarray(xz, dtype=np.float64)
        if layout.info.blocks and frame.blocks is not None:
            for index, outline in enumerate(layout.block_outlines(frame.blocks)):
                if inside_polygon(point, outline):
                    self.selected_block = index
                    return
        if frame.particles is not None:
            kind = np.asarray(frame.particles.kind)
            candidates = np.flatnonzero((kind == FLUID) | (kind == WALL) | (kind == DUMMY))
            if len(candidates):
                distance = np.linalg.norm(np.asarray(frame.particles.position)[candidates] - point, axis=1)
                nearest = int(np.argmin(distance))
                if distance[nearest] <= PICK_RADIUS_SPACINGS * layout.info.particle_spacing:
                    self.selected_particle = int(candidates[nearest])


def inside_polygon(point: np.ndarray, polygon: np.ndarray) -> bool:
    """Whether ``point`` lies inside the closed polygon ``polygon`` [k, 2] (even-odd rule)."""
    x, z = point
    a = np.asarray(polygon, dtype=np.float64)
    b = np.roll(a, -1, axis=0)
    crosses = (a[:, 1] > z) != (b[:, 1] > z)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (z - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return bool(np.count_nonzero(crosses & (x < x_at)) % 2)
