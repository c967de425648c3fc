"""The window's loop, one frame at a time:

    the user's keys and clicks since the last frame → controls (pause, step, speed, colour, selection, requests)
    quit / restart as asked
    the steps the controls ask for, on the recorded run (its recorders write as `tidemmps run` would)
    the frame's state (no probes or events: those belong to the recorded frames) → a picture → the canvas

A run that reaches its stop time pauses the window (offscreen: ends the play); a run that fails closes its files
and the error propagates after the last picture is drawn.
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable
from pathlib import Path

from tidemmps.simulation.interrupts import Interrupts
from tidemmps.window.controls import Controls
from tidemmps.window.picture import Layout, compose

FRAME_FILE = "frame_{:04d}.png"
SAVED_FILE = "play_{:04d}.png"


class Player:
    """Plays the run that ``start_run()`` builds (a ``tidemmps.commands.run.RecordedRun``) on ``canvas``;
    ``frame_dir``: every drawn frame also to ``frame_dir/frame_NNNN.png``; ``max_frames``: stop after that many (0: no
    limit)."""

    def __init__(self, start_run: Callable[[], object], canvas, *, steps_per_frame: int = 0,
                 max_frames: int = 0, frame_dir: Path | None = None, save_dir: Path = Path(".")):
        self.start_run, self.canvas = start_run, canvas
        self.max_frames, self.frame_dir, self.save_dir = max_frames, frame_dir, save_dir
        self.frames = 0
        self.saved: list[Path] = []
        self.summaries: list[dict] = []
        # Costs after the first frame (which compiles kernels and loads fonts): drawing (the frame's state, composing,
        # drawing; not the PNG writes), stepping.
        self.draw_seconds = self.step_seconds = 0.0
        self.timed_frames = self.steps = 0
        self._last_draw = 0.0
        self._open_run(steps_per_frame)

    def _open_run(self, steps_per_frame: int, controls: Controls | None = None) -> None:
        """Build the run; a restart keeps the ``controls`` (speed, colour field, pause) but not the selection."""
        self.run = self.start_run()
        scene = self.run.scene
        speed = math.sqrt(2.0 * scene.physics.gravity * max(self.run.info.domain[3] - self.run.info.domain[2], 1e-9))
        self.layout = Layout(self.run.info, self.canvas.size, speed_max=speed)
        if controls is not None:
            controls.selected_block = controls.selected_particle = None
            self.controls = controls
        else:
            if not steps_per_frame:
                steps_per_frame = max(1, round(scene.output.interval / scene.time.dt))
            self.controls = Controls(steps_per_frame)
        self.state = self.run.simulation.state()
        self._rate = 0.0

    def request_stop(self, reason: str) -> None:
        """A first Ctrl-C or SIGTERM (``Interrupts``): quit after this frame, the files closed as on q."""
        self.controls.requests.add("quit")

    # --- input ------------------------------------------------------------------------------------------------
    def handle(self, event: tuple) -> None:
        """One input event: ("key", name), ("click", (u, v)) in the window's unit square, or ("close",)."""
        if event[0] == "key":
            self.controls.key(event[1])
        elif event[0] == "click":
            self.controls.click(self.layout.viewport.to_world(event[1]), self.layout, self.state)
        elif event[0] == "close":
            self.controls.requests.add("close")

    # --- one frame --------------------------------------------------------------------------------------------
    def tick(self) -> str | None:
        """Handle the input, step, draw one frame; returns why the play ends, or ``None`` to go on."""
        for event in self.canvas.events():
            self.handle(event)
        c = self.controls
        if c.take("close"):
            return "window closed"
        if c.take("quit"):
            return "quit from the window"
        if c.take("restart"):
            run, self.run = self.run, None  # closed: a failure to build the next one must not close it again
            self.summaries.append(run.close(f"stopped: restarted from the window at t = {run.simulation.time:.4g} s"))
            self._open_run(c.steps_per_frame, c)
        steps = c.take_steps()
        failure = None
        if steps and not self.run.at_end:
            start = wallclock.perf_counter()
            first = self.run.simulation.iteration
            try:
                self.run.simulation.run(max_steps=steps)
            except BaseException as exc:  # draw what there is, then let it end the play
                failure = exc
            done = self.run.simulation.iteration - first
            elapsed = wallclock.perf_counter() - start
            if self.frames:
                self.step_seconds += elapsed
                self.steps += done
            self._rate = done / elapsed if elapsed > 0 else 0.0
        self.draw(timed=bool(steps))
        if failure is not None:
            raise failure
        if c.take("save"):
            self.save()
        if self.max_frames and self.frames >= self.max_frames:
            return f"{self.frames} frames drawn (--frames)"
        if self.run.at_end:
            if self.canvas.offscreen:
                return "end"
            c.paused = True
        return None

    def draw(self, timed: bool = True) -> None:
        """The frame now; ``timed``: it follows steps, so its cost counts in ``costs`` (paused frames do not)."""
        start = wallclock.perf_counter()
        self.state = self.run.simulation.state()
        picture = compose(self.layout, self.state, self.controls, self.status_lines())
        self.canvas.draw(picture)
        self._last_draw = wallclock.perf_counter() - start
        if self.frames and timed:
            self.draw_seconds += self._last_draw
            self.timed_frames += 1
        self.frames += 1
        path = self.frame_dir / FRAME_FILE.format(self.frames) if self.frame_dir is not None else None
        self.canvas.show(path)

    def save(self) -> None:
        """The frame just drawn, again, to ``save_dir/play_NNNN.png`` (s)."""
        path = self.save_dir / SAVED_FILE.format(len(self.saved) + 1)
        self.canvas.draw(compose(self.layout, self.state, self.controls, self.status_lines()))
        self.canvas.show(path)
        self.saved.append(path)

    def status_lines(self) -> list[str]:
        """The status line: time, step, rate, steps per frame, state, colour field, and what drawing costs."""
        sim, c = self.run.simulation, self.controls
        state = "finished" if self.run.at_end else ("paused" if c.paused else "running")
        draw_ms = 1000 * self._last_draw
        step_ms = 1000 / self._rate if self._rate > 0 else 0.0
        share = draw_ms / (c.steps_per_frame * step_ms) if step_ms > 0 else 0.0
        return [f"{self.run.plan.name}   t = {sim.time:.4f} s   step {sim.iteration}   {self._rate:.0f} steps/s "
                f"({step_ms:.1f} ms)   {c.steps_per_frame} steps/frame   {state}   colour: {c.color_field}   "
                f"drawing {draw_ms:.1f} ms/frame ({100 * share:.0f} % of its steps)   h: keys"]

    # --- the whole play ---------------------------------------------------------------------------------------
    def play(self) -> dict:
        """Frames until the run ends, the user quits or the frame limit; closes the run's files and returns the last
        run's summary (``run.json``)."""
        signals = Interrupts(self)
        try:
            with signals:
                while True:
                    reason = self.tick()
                    if reason is not None:
                        break
        except BaseException as exc:
            if self.run is not None:
                self.summaries.append(self.run.fail(exc))
            raise
        if signals.received is not None and reason == "quit from the window":
            reason = f"interrupted by {signals.name}"
        status = "completed" if self.run.at_end and self.run.simulation.stop_reason is None else None
        if status is None:
            stop = self.run.simulation.stop_reason
            status = f"stopped: {stop}" if stop else f"stopped: {reason} at t = {self.run.simulation.time:.4g} s"
        summary = self.run.close(status)
        self.summaries.append(summary)
        return summary

    def costs(self) -> dict[str, float]:
        """Mean drawing time per frame and stepping time per step [s] after the first frame, over the frames that
        followed steps, and their ratio (what drawing adds to the stepping)."""
        draw = self.draw_seconds / self.timed_frames if self.timed_frames else 0.0
        step = self.step_seconds / self.steps if self.steps else 0.0
        share = self.draw_seconds / self.step_seconds if self.step_seconds > 0 else 0.0
        return {"draw_s_per_frame": draw, "step_s": step, "draw_share": share}
