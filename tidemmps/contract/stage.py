"""The interface every solver and every exchange between solvers offers the simulation loop.

A :class:`Stage` is one part of the physics of a scene: the MPS water, the DEM blocks, the Boussinesq wave model,
or an exchange between two of them (the water's band pressure handed to the blocks). The loop
(``tidemmps.simulation``) holds an ordered list of stages and knows nothing else about them:

    dt = min(time.dt, every stage's stable_dt(), the time to the next scheduled event)
    for stage in stages: stage.advance(dt, time)
    then the callbacks: health (every stage's check_health()), statistics, frames, …

A stage that runs on a clock of its own (the Boussinesq model's fixed step) advances that clock inside
``advance`` and names its next step in ``next_exchange_time`` so that the loop lands on it. A stage computes what
its health and stable step depend on during ``advance`` (one pass); the queries below only report it.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

from tidemmps.contract.run_info import StatisticSpec


@dataclass(frozen=True)
class Health:
    """A stage's state after a step: ``max_speed`` [m/s] of its fastest material point, and ``problem``, ``None``
    when healthy, else one line saying what went wrong, where, and what to change."""

    max_speed: float = 0.0
    problem: str | None = None


class Stage(abc.ABC):
    """One part of a scene's physics, advanced by the simulation loop (see the module docstring)."""

    name: str = ""  # unique within a simulation: "fluid", "blocks", "fluid_blocks", "waves"

    @abc.abstractmethod
    def advance(self, dt: float, time: float) -> None:
        """Advance from ``time`` to ``time + dt`` [s]."""

    @abc.abstractmethod
    def check_health(self) -> Health:
        """The health after the last ``advance`` (or at the start)."""

    def stable_dt(self) -> float:
        """The largest step [s] this stage accepts next (its Courant, viscous or own-clock limit); ``inf``: none."""
        return math.inf

    def next_exchange_time(self) -> float | None:
        """For a stage on its own clock: the time [s] of its next step, which the loop lands on; else ``None``."""
        return None

    def statistic_specs(self) -> tuple[StatisticSpec, ...]:
        """The per-step statistics :meth:`statistics` reports."""
        return ()

    def statistics(self) -> dict[str, float]:
        """This stage's statistics of the last ``advance`` (names as in :meth:`statistic_specs`)."""
        return {}

    def frame(self) -> dict[str, object]:
        """This stage's part of an output frame: ``Snapshot`` field name -> value (one device-to-host copy)."""
        return {}

    def step_view(self) -> dict[str, object]:
        """What observers that run every step (``Probe.observes_steps``) may read after a step: host data the stage
        already holds, or a call that copies device data on demand (made at most once a step, and only when an
        observer asks)."""
        return {}

    def counts(self) -> dict[str, int]:
        """What the stage is made of (particles by kind, blocks, cells), for ``run.json`` and ``tidemmps check``."""
        return {}
