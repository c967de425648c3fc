"""When a callback runs: every N steps, every T seconds of simulated time, every W seconds of wall time.

A schedule is asked ``start(sim)`` once before the first step (whether the callback runs at the start) and
``due(sim)`` after every step. A :class:`TimeInterval` also names its next time (``next_time``) so that the loop can
land on it.
"""

from __future__ import annotations

import math
import time as wallclock


class Schedule:
    def start(self, sim) -> bool:
        return False

    def due(self, sim) -> bool:
        raise NotImplementedError

    def next_time(self) -> float | None:
        """The next simulated time [s] this schedule fires at, for the loop to land on; ``None``: not time-based."""
        return None


class IterationInterval(Schedule):
    """After every ``steps``-th step."""

    def __init__(self, steps: int = 1):
        if steps < 1:
            raise ValueError(f"IterationInterval needs steps >= 1 (got {steps})")
        self.steps = steps

    def due(self, sim) -> bool:
        return sim.iteration % self.steps == 0


class TimeInterval(Schedule):
    """At the start and then at every multiple of ``interval`` [s] of simulated time after it. The loop lands on
    these times (``next_time``); a step that reaches one within the loop's tolerance fires it."""

    def __init__(self, interval: float):
        if not interval > 0:
            raise ValueError(f"TimeInterval needs interval > 0 (got {interval})")
        self.interval = interval
        self._first = 0.0
        self._count = 0  # times fired

    def start(self, sim) -> bool:
        self._first, self._count = sim.time, 0
        return self.due(sim)

    def due(self, sim) -> bool:
        if sim.time >= self.next_time() - sim.time_tolerance:
            self._count += 1
            return True
        return False

    def next_time(self) -> float:
        return self._first + self._count * self.interval


class TimeReached(Schedule):
    """After the first step that reaches each ``interval`` [s] of simulated time after the start (the schedule's
    ``start``; a resumed run starts it anew), not at the start itself. The loop does not land on these times, so a
    callback on this schedule (a checkpoint) leaves the steps as they are."""

    def __init__(self, interval: float):
        if not interval > 0:
            raise ValueError(f"TimeReached needs interval > 0 (got {interval})")
        self.interval = interval
        self._next = interval

    def start(self, sim) -> bool:
        self._next = sim.time + self.interval
        return False

    def due(self, sim) -> bool:
        if sim.time >= self._next - sim.time_tolerance:
            passed = math.floor((sim.time + sim.time_tolerance - self._next) / self.interval) + 1
            self._next += max(passed, 1) * self.interval  # the next one ahead, however many a long step passed
            self._next = max(self._next, math.nextafter(sim.time + sim.time_tolerance, math.inf))
            return True
        return False


class WallTimeInterval(Schedule):
    """After a step when at least ``seconds`` of wall time have passed since the schedule last fired (or started)."""

    def __init__(self, seconds: float, clock=wallclock.monotonic):
        self.seconds, self._clock = seconds, clock
        self._last = 0.0

    def start(self, sim) -> bool:
        self._last = self._clock()
        return False

    def due(self, sim) -> bool:
        now = self._clock()
        if now - self._last >= self.seconds:
            self._last = now
            return True
        return False
