"""The things that run between steps, each on a schedule (``schedules.py``): the health check, per-step
observers, step statistics and output frames for a recorder, a run summary, progress on the console, and stop
rules. A callback is a callable ``callback(sim)``; it may also have ``start(sim)`` (before the first step) and
``finish(status)`` (after the last).
"""

from __future__ import annotations

import datetime
import sys
import time as wallclock
from collections.abc import Callable
from typing import TextIO

from tidemmps.contract.recorder import Recorder
from tidemmps.errors import SimulationError

STATISTICS_BLOCK_STEPS = 200  # step statistics are handed to the recorders in blocks of this many steps


class HealthCheck:
    """Stops the run (``SimulationError``) at the first stage whose health report names a problem; checks the start
    too (a block faster than allowed from the outset)."""

    def start(self, sim) -> None:
        self(sim)

    def __call__(self, sim) -> None:
        for stage in sim.stages:
            problem = stage.check_health().problem
            if problem is not None:
                raise SimulationError(problem)


class ObserveSteps:
    """Hands the probes that observe steps the stages' step views after each step (event probes log what they see,
    a ``wall_pressure`` probe adds up its reading)."""

    def __init__(self, probes):
        self.probes = list(probes)

    def __call__(self, sim) -> None:
        view = sim.step_view()
        for probe in self.probes:
            probe.observe_step(sim.time, view)


class StepStatistics:
    """Collects every step's statistics and hands them to ``recorder`` in blocks (and on ``flush``)."""

    def __init__(self, recorder: Recorder, block_steps: int = STATISTICS_BLOCK_STEPS):
        self.recorder, self.block_steps = recorder, block_steps
        self._pending = []

    def __call__(self, sim) -> None:
        self._pending.append(sim.last_step)
        if len(self._pending) >= self.block_steps:
            self.flush()

    def flush(self) -> None:
        if self._pending:
            steps, self._pending = self._pending, []
            self.recorder.record_steps(steps)

    def finish(self, status: str) -> None:
        self.flush()


class FrameOutput:
    """Hands ``recorder`` an output frame (``sim.snapshot()``), after the step statistics so far."""

    def __init__(self, recorder: Recorder, statistics: StepStatistics | None = None):
        self.recorder, self.statistics = recorder, statistics

    def __call__(self, sim) -> None:
        if self.statistics is not None:
            self.statistics.flush()
        self.recorder.record_frame(sim.snapshot())


class RunSummary:
    """Counts the steps and keeps the mean and maximum of the statistics ``names`` (PPE iterations, contacts)."""

    def __init__(self, names: tuple[str, ...]):
        self.names = names
        self.steps = 0
        self._sum = dict.fromkeys(names, 0)
        self._max = dict.fromkeys(names, 0)

    def __call__(self, sim) -> None:
        self.steps += 1
        values = sim.last_step.values
        for name in self.names:
            self._sum[name] += values[name]
            self._max[name] = max(self._max[name], values[name])

    def summary(self) -> dict:
        out = {}
        for name in self.names:
            out[f"{name}_mean"] = self._sum[name] / self.steps if self.steps else 0.0
            out[f"{name}_max"] = int(self._max[name])
        return out


def format_duration(seconds: float) -> str:
    """Wall-clock duration as H:MM:SS, e.g. 0:00:03."""
    return str(datetime.timedelta(seconds=max(0, round(seconds))))


LINE_INTERVAL_S = 5.0  # wall-clock seconds between plain progress lines
_POSTFIX_INTERVAL_S = 0.5  # wall-clock seconds between steps/s updates on the bar
# Steps before the ETA's rate is measured: the first steps compile kernels (seconds each on a cold cache).
WARMUP_STEPS = 5


class ProgressReport:
    """Simulated time, steps per second and ETA on the console, after every step (schedule it every step).

    On an interactive terminal (``stream.isatty()``) a tqdm bar over [0, stop_time] s; otherwise lines such as
    ``t=0.120/0.400 s  step 812  312 steps/s  ETA 0:00:03`` at most every :data:`LINE_INTERVAL_S` seconds of wall
    time, and one final line at ``finish``. The ETA is the remaining simulated time over the simulated-time rate
    since the first :data:`WARMUP_STEPS` steps (which compile kernels), ``?`` before. ``clock`` (wall time in
    seconds) is injectable for tests.
    """

    checkpoint_skip = True  # console output: a resumed run starts its own

    def __init__(self, stop_time: float, name: str = "run", stream: TextIO | None = None, *,
                 interactive: bool | None = None, clock: Callable[[], float] = wallclock.monotonic):
        if not stop_time > 0:
            raise ValueError(f"stop_time must be positive, got {stop_time}")
        self.stop_time, self.name = float(stop_time), name
        self.stream = stream if stream is not None else sys.stderr
        self._interactive = interactive
        self._clock = clock
        self._bar = None
        self._started = False
        self._finished = False
        self._start_wall = 0.0
        self._last = (0.0, 0.0, 0)  # (wall, sim time, steps seen) at the previous report
        self._warm: tuple[float, float] | None = None  # (wall, sim time) once warmed up
        self._latest = None
        self._steps_seen = 0

    def start(self, sim) -> None:
        self._started = True
        self._start_wall = self._clock()
        self._last = (self._start_wall, sim.time, 0)
        interactive = self._interactive
        if interactive is None:
            interactive = bool(getattr(self.stream, "isatty", lambda: False)())
        if interactive:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.stop_time, file=self.stream, desc=self.name, dynamic_ncols=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| t={n:.3f}/{total:.3f} s [{elapsed}{postfix}]")

    def __call__(self, sim) -> None:
        if not self._started or self._finished:
            return
        stats = sim.last_step
        previous_time = self._latest.time if self._latest else 0.0
        self._latest = stats
        self._steps_seen += 1
        now = self._clock()
        if self._steps_seen == WARMUP_STEPS:
            self._warm = (now, stats.time)
        wall0, _, step0 = self._last
        if self._bar is not None:
            self._bar.update(min(stats.time, self.stop_time) - min(previous_time, self.stop_time))
            if now - wall0 >= _POSTFIX_INTERVAL_S:
                rate = (self._steps_seen - step0) / (now - wall0)
                self._bar.set_postfix_str(f"step {stats.step}, {rate:.0f} steps/s, ETA {self.eta(now, stats.time)}",
                                          refresh=False)
                self._last = (now, stats.time, self._steps_seen)
        elif now - wall0 >= LINE_INTERVAL_S:
            self._write_line(now, stats)
            self._last = (now, stats.time, self._steps_seen)

    def eta(self, now: float, time: float) -> str:
        """The wall time still needed at the simulated-time rate since warm-up, as H:MM:SS; ``?`` before."""
        if self._warm is None:
            return "?"
        wall0, time0 = self._warm
        sim_rate = (time - time0) / (now - wall0) if now > wall0 else 0.0
        return format_duration((self.stop_time - time) / sim_rate) if sim_rate > 0 else "?"

    def finish(self, status: str) -> None:
        if self._finished or not self._started:
            self._finished = True
            return
        self._finished = True
        if self._bar is not None:
            self._bar.close()
        elapsed = self._clock() - self._start_wall
        rate = self._steps_seen / elapsed if elapsed > 0 else 0.0
        t = self._latest.time if self._latest else 0.0
        step = self._latest.step if self._latest else 0
        self.stream.write(f"t={t:.3f}/{self.stop_time:.3f} s  step {step}  {rate:.0f} steps/s  "
                          f"wall {format_duration(elapsed)}  {status}\n")
        self.stream.flush()

    def _write_line(self, now: float, stats) -> None:
        wall0, _, step0 = self._last
        rate = (self._steps_seen - step0) / (now - wall0)
        self.stream.write(f"t={stats.time:.3f}/{self.stop_time:.3f} s  step {stats.step}  "
                          f"{rate:.0f} steps/s  ETA {self.eta(now, stats.time)}\n")
        self.stream.flush()


class WallTimeLimit:
    """Ends the run cleanly (status ``stopped: …``) once it has used ``seconds`` of wall time (a resumed run counts
    afresh)."""

    checkpoint_skip = True

    def __init__(self, seconds: float, clock: Callable[[], float] = wallclock.monotonic):
        self.seconds, self._clock = seconds, clock
        self._start = 0.0

    def start(self, sim) -> None:
        self._start = self._clock()

    def __call__(self, sim) -> None:
        if self._clock() - self._start >= self.seconds:
            sim.request_stop(f"wall-time limit of {self.seconds:g} s reached (time.wall_time_limit)")


