"""The loop: stages advance on one clock, callbacks run on their schedules.

    before the first step: the callbacks due at the start (the frame at t = 0)
    until the stop time, a step limit or a stop request, step():
        dt = min(time.dt, every stage's stable Δt); the time to the next output, exchange or stop cut into equal
             steps no longer than that
        every stage advances from t to t + dt, in order
        t ← t + dt; the step's statistics are gathered from the stages
        the callbacks due now run, in the order they were added (health first)

The loop knows the list of stages (``tidemmps.contract.stage.Stage``), not the physics: a scene without blocks
simply has no block stage. A callback is a callable ``callback(sim)`` with an optional ``start(sim)`` and
``finish(status)``; the schedules are in ``schedules.py``, the standard callbacks in ``callbacks.py``.
"""

from __future__ import annotations

import math
import time as wallclock
from dataclasses import replace

import numpy as np

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.run_info import StatisticSpec
from tidemmps.contract.stage import Stage
from tidemmps.simulation.callbacks import HealthCheck, ObserveSteps, RunSummary
from tidemmps.simulation.clock import Clock
from tidemmps.simulation.schedules import IterationInterval, Schedule

TIME_TOLERANCE_REL = 1e-12  # a time within this fraction of max(1 s, the stop time) of a target counts as reached
# Steps that reach a target: gap/dt within this of a whole number counts as that number of steps (round-off).
WHOLE_STEPS_TOLERANCE = 1e-9


class Simulation:
    """A scene's stages and probes on one clock. ``stages`` in the order they advance; ``probes`` measure every
    output frame (``snapshot``) and, those that ``observes_steps`` (event probes, step means), every step."""

    def __init__(self, stages: list[Stage], clock: Clock, probes=()):
        names = [stage.name for stage in stages]
        if len(set(names)) != len(names):
            raise ValueError(f"stage names must be unique, got {names}")
        self.stages, self.clock, self.probes = list(stages), clock, list(probes)
        self.time = 0.0
        self.iteration = 0
        self.wall_time = 0.0
        self._run_start: float | None = None
        self.last_step: StepStats | None = None
        self.stop_reason: str | None = None
        self.time_tolerance = TIME_TOLERANCE_REL * max(1.0, clock.stop)
        self._stop = clock.stop
        self.callbacks: list[tuple[Schedule, object]] = []
        self._started = False
        self.add_callback(HealthCheck(), IterationInterval(1))
        watchers = [probe for probe in self.probes if probe.observes_steps]
        if watchers:
            self.add_callback(ObserveSteps(watchers), IterationInterval(1))
        self.summary = RunSummary(tuple(spec.name for spec in self.statistic_specs() if spec.summarize))
        self.add_callback(self.summary, IterationInterval(1))

    # --- what the simulation is made of ---------------------------------------------------------------------
    def stage(self, name: str) -> Stage:
        for stage in self.stages:
            if stage.name == name:
                return stage
        raise KeyError(f"no stage named {name!r}; this simulation has {[s.name for s in self.stages]}")

    def has_stage(self, name: str) -> bool:
        return any(stage.name == name for stage in self.stages)

    def statistic_specs(self) -> tuple[StatisticSpec, ...]:
        return tuple(spec for stage in self.stages for spec in stage.statistic_specs())

    def counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for stage in self.stages:
            counts.update(stage.counts())
        return counts

    def add_callback(self, callback, schedule: Schedule) -> None:
        """Run ``callback(sim)`` whenever ``schedule`` is due, after the callbacks added before it; added to a run
        that has started, it starts at the current time."""
        self.callbacks.append((schedule, callback))
        if self._started:
            self._start_one(schedule, callback)

    def request_stop(self, reason: str) -> None:
        """End the run after the current step (a stop rule's way out); ``reason`` becomes the run's status."""
        self.stop_reason = reason

    # --- one step ------------------------------------------------------------------------------------------------
    def step(self) -> StepStats:
        """Advance every stage by one step of the clock, then run the callbacks due; returns (and keeps as
        ``last_step``) the step's statistics. The first call also runs the callbacks due at the start."""
        if not self._started:
            self._start()
        dt = self._aligned(self.clock.dt(self.stages))
        for stage in self.stages:
            stage.advance(dt, self.time)
        self.time += dt
        self.iteration += 1
        values: dict[str, float] = {}
        for stage in self.stages:
            values.update(stage.statistics())
        self.last_step = StepStats(self.iteration, self.time, dt, values)
        for schedule, callback in self.callbacks:
            if schedule.due(self):
                callback(self)
        return self.last_step

    def _aligned(self, dt: float) -> float:
        """The time to the next target cut into the fewest equal steps no longer than ``dt``. Targets: the next step
        of a stage on its own clock, and — unless every stage runs on such a clock (a wave-only run, whose frames
        come at the first step at or after each output time) — the next time a time-scheduled callback runs, and
        the stop time.

        Equal steps, not full steps and a remainder: the MPS density-deviation source scales as 1/Δt², and a step
        sequence such as 2, 2, 1 ms per 5 ms exchange of the wave interface left the still water's pressure at
        2.4 times hydrostatic, oscillating with the pattern (docs/validation/coupling.md §7c)."""
        targets = [t for t in (stage.next_exchange_time() for stage in self.stages) if t is not None]
        if len(targets) < len(self.stages):
            targets += [t for t in (schedule.next_time() for schedule, _ in self.callbacks) if t is not None]
            targets.append(self._stop)
        tolerance = self.time_tolerance
        ahead = [t for t in targets if t > self.time + tolerance]
        if not ahead:
            return dt
        gap = min(ahead) - self.time
        if dt >= gap - tolerance:
            return dt if dt <= gap + tolerance else gap
        return gap / math.ceil(gap / dt - WHOLE_STEPS_TOLERANCE)

    def _start(self) -> None:
        self._started = True
        for schedule, callback in self.callbacks:
            self._start_one(schedule, callback)

    def _start_one(self, schedule: Schedule, callback) -> None:
        if hasattr(callback, "start"):
            callback.start(self)
        if schedule.start(self):
            callback(self)

    def step_view(self) -> dict[str, object]:
        view: dict[str, object] = {}
        for stage in self.stages:
            view.update(stage.step_view())
        return view

    def state(self) -> Snapshot:
        """Every stage's part of a frame now (one device-to-host copy each), without probes or events: what a window
        draws between output frames, leaving the probes' state to the recorded frames."""
        parts: dict[str, object] = {}
        for stage in self.stages:
            parts.update(stage.frame())
        return Snapshot(self.iteration, self.time, **parts)

    def snapshot(self) -> Snapshot:
        """The output frame now: every stage's part (``state``), the probes, the new events."""
        snap = self.state()
        values = {p.name: np.asarray(p.measure(snap), dtype=np.float64) for p in self.probes}
        events = tuple(event for p in self.probes for event in p.take_events())
        return replace(snap, probes=values, events=events)

    # --- the run -------------------------------------------------------------------------------------------------
    def run(self, stop: float | None = None, max_steps: int | None = None) -> None:
        """Step to ``stop`` (default the clock's), ``max_steps`` more steps or a stop request; exceptions propagate
        after the wall time is counted (the files the callbacks wrote stay as they are: whoever opened them closes
        them)."""
        stop = self.clock.stop if stop is None else stop
        self.time_tolerance = TIME_TOLERANCE_REL * max(1.0, stop)
        self._stop = stop
        first = self.iteration
        start = self._run_start = wallclock.perf_counter()
        try:
            if not self._started:
                self._start()
            while not (self.time >= stop - self.time_tolerance or self.stop_reason is not None
                       or (max_steps is not None and self.iteration - first >= max_steps)):
                self.step()
        finally:
            self.wall_time += wallclock.perf_counter() - start
            self._run_start = None

    def elapsed_wall_time(self) -> float:
        """``wall_time`` including the ``run`` under way (a checkpoint written from a callback)."""
        if self._run_start is None:
            return self.wall_time
        return self.wall_time + wallclock.perf_counter() - self._run_start

    def finish(self, status: str) -> None:
        """Tell every callback the run is over (flushes buffered output); call once, before closing recorders."""
        for _, callback in self.callbacks:
            if hasattr(callback, "finish"):
                callback.finish(status)
