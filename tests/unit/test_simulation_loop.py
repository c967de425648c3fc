"""The stage loop on stand-in stages (no Taichi): the step rule, landing on frame, exchange and stop times, the
callbacks and their schedules, the health check, stop rules."""

import math

import pytest

from tidemmps.contract.run_info import StatisticSpec
from tidemmps.contract.stage import Health, Stage
from tidemmps.errors import SimulationError
from tidemmps.simulation import Clock, IterationInterval, Simulation, TimeInterval, WallTimeInterval, WallTimeLimit


class Adaptive(Stage):
    """A stage that accepts any step up to ``limit`` and records the steps it was given."""

    name = "adaptive"

    def __init__(self, limit=math.inf, problem_at=None, name="adaptive"):
        self.limit, self.problem_at, self.name = limit, problem_at, name
        self.steps: list[tuple[float, float]] = []

    def advance(self, dt, time):
        self.steps.append((time, dt))

    def stable_dt(self):
        return self.limit

    def check_health(self):
        late = self.problem_at is not None and len(self.steps) >= self.problem_at
        return Health(1.0, "it broke at step 3; change something" if late else None)

    def statistic_specs(self):
        return (StatisticSpec("given", "s"),)

    def statistics(self):
        return {"given": self.steps[-1][1]}


class Clocked(Stage):
    """A stage on its own clock of fixed steps ``h``, like the Boussinesq model."""

    name = "clocked"

    def __init__(self, h):
        self.h, self.time, self.steps = h, 0.0, 0

    def advance(self, dt, time):
        while self.time + self.h <= time + dt + 1e-9 * self.h:
            self.time += self.h
            self.steps += 1

    def stable_dt(self):
        return self.h

    def next_exchange_time(self):
        return self.time + self.h

    def check_health(self):
        return Health()


class Recorded:
    """A callback that keeps the times it ran at."""

    def __init__(self):
        self.times = []

    def __call__(self, sim):
        self.times.append(sim.time)


def test_the_step_is_the_smallest_of_the_stage_limits_and_time_dt():
    a, b = Adaptive(3e-3), Adaptive(2e-3, name="other")
    sim = Simulation([a, b], Clock(stop=1.0, dt_max=5e-3))
    assert sim.step().dt == 2e-3
    assert sim.step()["given"] == 2e-3  # the statistics of the stages, the later one's value kept
    assert [s.name for s in sim.stages] == ["adaptive", "other"]
    with pytest.raises(ValueError, match="unique"):
        Simulation([Adaptive(), Adaptive()], Clock(1.0, 1.0))


def test_steps_land_on_frame_times_and_on_the_stop_time():
    stage = Adaptive(0.3e-3)  # 0.3 ms does not divide the 1 ms frame interval
    sim = Simulation([stage], Clock(stop=0.0105, dt_max=1.0))
    frames = Recorded()
    sim.add_callback(frames, TimeInterval(1e-3))
    sim.run()
    assert frames.times == pytest.approx([k * 1e-3 for k in range(11)], abs=1e-15)
    assert sim.time == pytest.approx(0.0105, abs=1e-15)
    steps = [dt for _, dt in stage.steps]
    assert steps[:4] == pytest.approx([0.25e-3] * 4)  # four equal steps to the frame, none longer than 0.3 ms
    assert max(steps) <= 0.3e-3


def test_the_time_to_a_target_is_cut_into_equal_steps():
    stage = Adaptive(0.3e-3)
    sim = Simulation([stage], Clock(stop=0.62e-3, dt_max=1.0))
    sim.run()
    # 0.62 ms at most 0.3 ms a step: three steps of 0.2067 ms, not 0.3 + 0.3 + 0.02 (the MPS source scales as 1/dt^2)
    assert [dt for _, dt in stage.steps] == pytest.approx([0.62e-3 / 3] * 3)


def test_a_step_that_reaches_a_frame_within_round_off_is_not_shortened():
    stage = Adaptive(1e-3)
    sim = Simulation([stage], Clock(stop=0.01, dt_max=1.0))
    sim.add_callback(Recorded(), TimeInterval(1e-3))
    sim.run()
    assert {dt for _, dt in stage.steps} == {1e-3}  # 0.001 accumulated ten times is not exactly 0.01: no matter


def test_a_stage_on_its_own_clock_is_landed_on_and_advances_by_whole_steps():
    clocked, adaptive = Clocked(0.25e-3 * 3), Adaptive(0.3e-3)
    sim = Simulation([adaptive, clocked], Clock(stop=0.009, dt_max=1.0))
    sim.run()
    assert clocked.steps == 12 and clocked.time == pytest.approx(0.009)
    exchange_times = {round(t / clocked.h, 9) for t, dt in adaptive.steps} | {round(sim.time / clocked.h, 9)}
    assert {float(k) for k in range(13)} <= exchange_times  # every exchange time is a step boundary


def test_a_run_on_fixed_clocks_only_takes_frames_at_the_first_step_past_them():
    clocked = Clocked(0.3e-3)
    sim = Simulation([clocked], Clock(stop=0.003, dt_max=1.0))
    frames = Recorded()
    sim.add_callback(frames, TimeInterval(1e-3))
    sim.run()
    assert sim.last_step.dt == 0.3e-3
    assert frames.times == pytest.approx([0.0, 1.2e-3, 2.1e-3, 3.0e-3])


def test_schedules_fire_as_announced():
    sim = Simulation([Adaptive(1e-3)], Clock(stop=0.01, dt_max=1.0))
    every_third, at_start = Recorded(), Recorded()
    sim.add_callback(every_third, IterationInterval(3))
    sim.add_callback(at_start, TimeInterval(1.0))
    wall_clock = iter(range(1000))
    wall = Recorded()
    sim.add_callback(wall, WallTimeInterval(4, clock=lambda: next(wall_clock)))
    sim.run()
    assert len(every_third.times) == 3 and at_start.times == [0.0]
    assert len(wall.times) == 2  # the clock ticks once per call: fires every fourth step after the start


def test_a_callback_added_during_a_run_starts_at_the_current_time():
    sim = Simulation([Adaptive(1e-3)], Clock(stop=0.01, dt_max=1.0))
    for _ in range(4):
        sim.step()
    late = Recorded()
    sim.add_callback(late, TimeInterval(2e-3))
    sim.run()
    assert late.times == pytest.approx([0.004, 0.006, 0.008, 0.010])


def test_the_health_check_stops_the_run_with_the_stage_message():
    sim = Simulation([Adaptive(1e-3, problem_at=3)], Clock(stop=1.0, dt_max=1.0))
    with pytest.raises(SimulationError, match="it broke at step 3; change something"):
        sim.run()
    assert sim.iteration == 3


def test_the_health_check_runs_before_the_first_step():
    sim = Simulation([Adaptive(1e-3, problem_at=0)], Clock(stop=1.0, dt_max=1.0))
    with pytest.raises(SimulationError):
        sim.run()
    assert sim.iteration == 0


def test_a_wall_time_limit_ends_the_run_cleanly():
    ticks = iter(range(1000))
    sim = Simulation([Adaptive(1e-3)], Clock(stop=1.0, dt_max=1.0))
    sim.add_callback(WallTimeLimit(5, clock=lambda: next(ticks)), IterationInterval(1))
    sim.run()
    assert sim.iteration == 5 and sim.stop_reason.startswith("wall-time limit of 5 s reached")


def test_max_steps_and_a_later_stop():
    sim = Simulation([Adaptive(1e-3)], Clock(stop=0.01, dt_max=1.0))
    sim.run(max_steps=3)
    assert sim.iteration == 3
    sim.run(stop=0.02)
    assert sim.time == pytest.approx(0.02)


def test_time_reached_fires_once_per_step_past_its_times_and_never_loops_on_a_tiny_interval():
    from tidemmps.simulation.schedules import TimeReached

    class Clock:
        time, time_tolerance = 0.0, 1e-12

    sim = Clock()
    schedule = TimeReached(0.1)
    assert schedule.start(sim) is False
    fired = []
    for k in range(1, 36):
        sim.time = 0.01 * k
        if schedule.due(sim):
            fired.append(k)
    assert fired == [10, 20, 30]
    tiny = TimeReached(1e-300)  # a step passes ~1e298 of its times: the next one is computed, not counted to
    sim.time = 0.0
    tiny.start(sim)
    for k in (1, 2):
        sim.time = 0.01 * k
        assert tiny.due(sim)  # at once, every step
