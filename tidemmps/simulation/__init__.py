"""Several solvers on one clock: the stage loop (``simulation.py``), its step rule (``clock.py``), schedules and
callbacks (output, progress, health, stop rules)."""

from tidemmps.simulation.callbacks import (
    FrameOutput,
    HealthCheck,
    ObserveSteps,
    ProgressReport,
    RunSummary,
    StepStatistics,
    WallTimeLimit,
)
from tidemmps.simulation.clock import Clock
from tidemmps.simulation.schedules import IterationInterval, Schedule, TimeInterval, WallTimeInterval
from tidemmps.simulation.simulation import Simulation

__all__ = ["Clock", "FrameOutput", "HealthCheck", "IterationInterval", "ObserveSteps", "ProgressReport",
           "RunSummary", "Schedule", "Simulation", "StepStatistics", "TimeInterval", "WallTimeInterval",
           "WallTimeLimit", "add_output"]


def add_output(sim: Simulation, recorder, frame_interval: float) -> StepStatistics:
    """Send ``recorder`` every step's statistics (in blocks) and a frame every ``frame_interval`` [s] of simulated
    time, starting at the current time; returns the statistics buffer. Call ``sim.finish(status)`` before closing
    the recorder: it hands over the statistics still buffered."""
    statistics = StepStatistics(recorder)
    sim.add_callback(statistics, IterationInterval(1))
    sim.add_callback(FrameOutput(recorder, statistics), TimeInterval(frame_interval))
    return statistics
