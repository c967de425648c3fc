"""The step-size rule of the loop: Δt = min(time.dt, every stage's stable Δt)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Clock:
    """``stop`` [s] the end of the run; ``dt_max`` [s] the largest step (``time.dt``)."""

    stop: float
    dt_max: float

    def dt(self, stages) -> float:
        """The largest step every stage accepts."""
        return min([self.dt_max, *(stage.stable_dt() for stage in stages)])
