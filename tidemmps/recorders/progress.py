"""Console progress over simulated time: a tqdm bar on a terminal, plain throttled lines otherwise (logs, CI)."""

from __future__ import annotations

import datetime
import sys
import time
from typing import Callable, TextIO

from .base import Recorder, RunInfo, Snapshot, StepStats

__all__ = ["ProgressRecorder", "format_duration"]

LINE_INTERVAL_S = 5.0  # wall-clock seconds between plain progress lines
_POSTFIX_INTERVAL_S = 0.5  # wall-clock seconds between steps/s updates on the bar


def format_duration(seconds: float) -> str:
    """Wall-clock duration as H:MM:SS, e.g. 0:00:03."""
    return str(datetime.timedelta(seconds=max(0, round(seconds))))


class ProgressRecorder(Recorder):
    """Reports simulated time, steps per second and ETA. Uses ``record_step`` only.

    On an interactive terminal (``stream.isatty()``) it draws a tqdm bar over [0, stop_time] s; otherwise it
    writes lines such as ``t=0.120/0.400 s  step 812  312 steps/s  ETA 0:00:03`` at most every
    :data:`LINE_INTERVAL_S` seconds of wall time, and one final line at close.
    ``clock`` (wall time in seconds) is injectable for tests.
    """

    def __init__(self, stop_time: float, stream: TextIO | None = None, *,
                 interactive: bool | None = None, clock: Callable[[], float] = time.monotonic):
        if not stop_time > 0:
            raise ValueError(f"stop_time must be positive, got {stop_time}")
        self.stop_time = float(stop_time)
        self.stream = stream if stream is not None else sys.stderr
        self._interactive = interactive
        self._clock = clock
        self._bar = None
        self._opened = False
        self._closed = False
        self._start_wall = 0.0
        self._last = None  # (wall, sim time, step) at the previous report
        self._latest: StepStats | None = None
        self._steps_seen = 0

    def open(self, info: RunInfo) -> None:
        self._opened = True
        self._start_wall = self._clock()
        self._last = (self._start_wall, 0.0, 0)
        interactive = self._interactive
        if interactive is None:
            interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        if interactive:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.stop_time, file=self.stream, desc=info.run_name, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.3f}/{total:.3f} s "
                           "[{elapsed}<{remaining}{postfix}]")

    def record_step(self, stats: StepStats) -> None:
        if not self._opened or self._closed:
            return
        previous_time = self._latest.time if self._latest else 0.0
        self._latest = stats
        self._steps_seen += 1
        now = self._clock()
        wall0, _, step0 = self._last
        if self._bar is not None:
            self._bar.update(min(stats.time, self.stop_time) - min(previous_time, self.stop_time))
            if now - wall0 >= _POSTFIX_INTERVAL_S:
                rate = (self._steps_seen - step0) / (now - wall0)
                self._bar.set_postfix_str(f"step {stats.step}, {rate:.0f} steps/s", refresh=False)
                self._last = (now, stats.time, self._steps_seen)
        elif now - wall0 >= LINE_INTERVAL_S:
            self._write_line(now, stats)
            self._last = (now, stats.time, self._steps_seen)

    def record_frame(self, snap: Snapshot) -> None:
        pass

    def close(self, status: str) -> None:
        if self._closed or not self._opened:
            self._closed = True
            return
        self._closed = True
        if self._bar is not None:
            self._bar.close()
        elapsed = self._clock() - self._start_wall
        rate = self._steps_seen / elapsed if elapsed > 0 else 0.0
        t = self._latest.time if self._latest else 0.0
        step = self._latest.step if self._latest else 0
        self.stream.write(f"t={t:.3f}/{self.stop_time:.3f} s  step {step}  {rate:.0f} steps/s  "
                          f"wall {format_duration(elapsed)}  {status}\n")
        self.stream.flush()

    def _write_line(self, now: float, stats: StepStats) -> None:
        wall0, time0, step0 = self._last
        interval = now - wall0
        rate = (self._steps_seen - step0) / interval
        sim_rate = (stats.time - time0) / interval
        remaining = self.stop_time - stats.time
        eta = format_duration(remaining / sim_rate) if sim_rate > 0 else "?"
        self.stream.write(f"t={stats.time:.3f}/{self.stop_time:.3f} s  step {stats.step}  "
                          f"{rate:.0f} steps/s  ETA {eta}\n")
        self.stream.flush()
