"""The piston interface between the Boussinesq wave model and the MPS water (issue 14, docs/physics.md §9),
through the scene loader.

- the wave model's open end alone: in one-way mode it lets a wave out of the grid (what the two-way end does when
  the MPS surface beside it moves with the wave), and it never sends back more than a shorter wave brings;
- the coupled flume of ``scenes/coupled_wall.toml`` against the same flume in the wave model alone
  (``scenes/coupled_wall_boussinesq.toml``): the standing wave in front of the wall, the wave reflected offshore
  through the interface into the sponge, the piston's travel.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.conftest import load_named_scene, run_in_memory
from tidemmps.boussinesq import dispersion
from tidemmps.contract.kinds import FLUID
from tidemmps.diagnostics.waves import harmonic_amplitude, incident_reflected, period_heights
from tidemmps.scene.settings import interface_celerity
from tidemmps.scene.wave_model import wave_model

GRAVITY = 9.81
PERIOD = 1.9          # coupled_wall.toml
HEIGHT = 0.08
STILL_WATER_LEVEL = 0.4
MEASURED_PERIODS = 10  # the 10 periods, the last of the 25 s run
STOP = 25.0          # the scene's: the 3-period ramp, the travel to the wall and back, 10 periods
MPS_GAUGES = ("m10_5", "m11_0", "m11_5", "m12_0", "m12_5", "m12_9")


class PassiveEnd:
    """The wave model's partner at a one-way open end: it is never asked for an elevation."""

    two_way = False

    def __init__(self, celerity: float):
        self.celerity = celerity

    def elevation(self) -> float:
        raise AssertionError("a one-way end reads no MPS surface")


def reflection_coefficient(x, times, eta, period, depth, x_range, start):
    """|A_R| / |A_I| fitted to the grid's η over cells in ``x_range`` and times after ``start``."""
    omega = 2.0 * math.pi / period
    k = dispersion.wavenumber(omega, depth, GRAVITY)
    cells = (x > x_range[0]) & (x < x_range[1])
    late = times > start
    amplitudes = np.array([harmonic_amplitude(times[late], eta[late, j], omega) for j in np.flatnonzero(cells)])
    incident, reflected = incident_reflected(x[cells], amplitudes, k)
    return abs(reflected) / abs(incident), 2.0 * abs(incident)


def open_end_reflection(solver, stop, period, depth, x_range, periods):
    """Step the wave model alone to ``stop`` and fit (reflection, incident height) over its last ``periods``."""
    times, records = [], []
    while solver.time < stop:
        solver.step()
        times.append(solver.time)
        records.append(solver.eta.copy())
    return reflection_coefficient(solver.grid.x, np.array(times), np.array(records), period, depth, x_range,
                                  stop - periods * period)


def test_one_way_open_end_lets_a_wave_out():
    """regular_waves_flat without its right sponge, its right end open (one-way, with the phase speed of the
    wave): the wave leaving there is reflected by less than 5 % (measured 3.7 %, kh = 0.82; a bare wall reflects
    100 %)."""
    scene = load_named_scene("regular_waves_flat", ["boussinesq.sponge_right=0"])
    omega = 2.0 * math.pi / 1.9
    solver = wave_model(scene, PassiveEnd(omega / dispersion.wavenumber(omega, 0.5, GRAVITY)))
    # the front reaches the end at ~25 s, what it reflects is back at 20 m by ~50 s
    ratio, height = open_end_reflection(solver, 60.0, 1.9, 0.5, (20.0, 51.0), MEASURED_PERIODS)
    print(f"one-way open end: reflection {ratio:.4f}, incident height {height:.4g} m")
    assert ratio < 0.05


@pytest.mark.parametrize("period", [1.2, 0.95, 0.85, 0.75, 0.65, 0.55])
def test_open_end_never_amplifies_a_shorter_wave(period):
    """coupled_wall's wave grid, its end open (one-way, c that of the scene's 1.9 s wave), a 4 mm wave of a shorter
    period (the second harmonic and below, kh = 1.2 ... 5.3): the end sends back less than arrives. A c condition
    cannot absorb such waves (measured 0.15 at 1.2 s, 0.32 at 0.95 s, 0.92 at 0.55 s); an end that sends back more
    (the cubic ghost: 15 times at 0.85 s) builds an oscillation up in the coupled flume (docs/validation/coupling.md
    §7d)."""
    scene = load_named_scene("coupled_wall", [f"wave_maker[0].period={period}", "wave_maker[0].height=0.004",
                                              f"interface.absorption_period={PERIOD}"])
    solver = wave_model(scene, PassiveEnd(interface_celerity(scene)))
    # the front is at the end by ~2 s; 8 periods are fitted at the end
    ratio, height = open_end_reflection(solver, 30.0, period, STILL_WATER_LEVEL, (8.3, 9.9), 8)
    print(f"T = {period} s: reflection {ratio:.3f}, incident height {height:.4g} m")
    assert ratio < 1.0


@pytest.fixture(scope="module")
def flumes():
    """(coupled recorder, Boussinesq-only recorder) of the coupled-wall flume."""
    settings = ["output.interval=0.04", f"time.stop={STOP}"]
    # two MPS steps per 5 ms exchange (gravity-wave number 0.25): the test's run, 20 % cheaper than the scene's
    _, coupled = run_in_memory(load_named_scene("coupled_wall", settings + ["time.dt=2.5e-3"]))
    _, alone = run_in_memory(load_named_scene("coupled_wall_boussinesq", settings))
    return coupled, alone


def measured_start(recorder) -> float:
    return recorder.frame_times()[-1] - MEASURED_PERIODS * PERIOD


@pytest.mark.slow
def test_coupled_standing_wave_matches_the_wave_model_alone(flumes):
    """Over the measured periods, the mean wave height at each MPS gauge in front of the wall (depth-method gauges)
    is that of the same gauge in the Boussinesq-only flume within 10 % of H, over the issue's 10 periods, since the
    MPS surface beside the piston is read beyond the wall particles' reach (3–9 l0). Measured on this run (Δt =
    2.5 ms, two MPS steps per exchange) with the dilu default on an AMD EPYC machine: −0.043 … +0.069 H. Over ten
    round-off paths of this run on that machine (SSOR and dilu, PPE tolerances 3e-7 … 2e-6) the worst gauge read
    0.046–0.101 H, one path over the bound; m12_0 reads +0.072 ± 0.020 H on all ten (docs/validation/coupling.md
    §7e): the bound is the issue's, and one run is a draw from that spread. The SSOR path read −0.087 … +0.044 H
    on the earlier machine, dilu 0.106 H there. The documented runs at Δt = 2 ms: worst 0.080 H two-way
    and 0.086 H one-way on the shipped code, 0.052 and 0.080 H two-way on two other round-off paths, 0.095 H at
    l0 = 1 cm; with the old 0.5–4.5 l0 strip 0.10–0.14 H
    (docs/validation/coupling.md §7e). A 12 s run of 4 periods, the build-up included, is no proxy for it: on two
    round-off paths it read 0.096 and 0.146 H."""
    coupled, alone = flumes
    worst = 0.0
    for name in MPS_GAUGES:
        a = period_heights(*_series(coupled, name), PERIOD, measured_start(coupled))
        b = period_heights(*_series(alone, name), PERIOD, measured_start(alone))
        print(f"{name}: coupled {np.round(a, 4)}, alone {np.round(b, 4)}, mean difference "
              f"{(a.mean() - b.mean()) / HEIGHT:+.3f} H")
        worst = max(worst, abs(a.mean() - b.mean()) / HEIGHT)
    print(f"largest mean height difference: {worst:.3f} H")
    assert worst < 0.10


@pytest.mark.slow
def test_reflected_wave_leaves_offshore(flumes):
    """The standing wave does not grow (the reflected wave leaves through the interface into the sponge): from
    the first two measured periods to the last two, the mean height changes by less than 15 % of H more than in
    the wave model alone, averaged over the six gauges. An interface that traps the reflection grows every gauge:
    +0.12 … +0.72 H, +0.38 H on average (docs/validation/coupling.md §7c). One gauge's change is no measure of
    growth: the MPS gauges wander by ±0.1–0.2 H from one pair of periods to another (on one round-off path the
    wall gauge m12_9 read +0.185 H over periods 1–10 and −0.05 H from periods 2–10 to 11–20 of a 44 s run; §7e).
    The offshore wave heights and the reflection coefficient on the wave grid are printed (§7e: 0.61–0.63 against
    the wave model's 0.84 in the 25 s runs)."""
    coupled, alone = flumes
    growths = []
    for name in MPS_GAUGES:
        a = period_heights(*_series(coupled, name), PERIOD, measured_start(coupled))
        b = period_heights(*_series(alone, name), PERIOD, measured_start(alone))
        growths.append((a[-2:].mean() - a[:2].mean()) - (b[-2:].mean() - b[:2].mean()))
        print(f"{name}: growth beyond the wave model's {growths[-1] / HEIGHT:+.3f} H")
    print(f"mean growth over the gauges: {np.mean(growths) / HEIGHT:+.3f} H")
    assert np.mean(growths) < 0.15 * HEIGHT, np.round(np.array(growths) / HEIGHT, 3)
    a = period_heights(*_series(coupled, "offshore"), PERIOD, measured_start(coupled))
    b = period_heights(*_series(alone, "offshore"), PERIOD, measured_start(alone))
    print(f"offshore heights: coupled {np.round(a, 4)}, alone {np.round(b, 4)}")
    ratios = []
    for recorder in (coupled, alone):
        times, eta = recorder.wave_series()
        x = np.asarray(recorder.info.waves.x)
        ratios.append(reflection_coefficient(x, times, eta, PERIOD, STILL_WATER_LEVEL, (8.3, 9.9),
                                             measured_start(recorder)))
    print(f"offshore reflection coefficient: coupled {ratios[0][0]:.3f} (H_I {ratios[0][1]:.4f} m), "
          f"wave model alone {ratios[1][0]:.3f} (H_I {ratios[1][1]:.4f} m)")


@pytest.mark.slow
def test_piston_stays_near_its_start(flumes):
    """The piston's excursion stays within two thirds of its stroke (its mean wanders by ±5 cm from period to
    period: printed)."""
    coupled, _ = flumes
    t, travel = coupled.solver_series("piston_displacement")
    start = measured_start(coupled)
    early = (t >= start) & (t < start + 2 * PERIOD)
    late = t >= t[-1] - 2 * PERIOD
    print(f"piston travel: {travel.min():+.4f} .. {travel.max():+.4f} m; mean {travel[early].mean():+.4f} -> "
          f"{travel[late].mean():+.4f} m")
    assert np.abs(travel).max() < 0.2  # two thirds of interface.max_stroke = 0.3 m


def _series(recorder, name):
    t, v = recorder.probe_series(name)
    return t, v[:, 0] - STILL_WATER_LEVEL


def test_still_water_beside_the_piston_is_hydrostatic():
    """The coupled wall with the waves off (0.1 mm), its 2 ms steps inside the 5 ms exchanges: the mean pressure at
    mid-depth is ρ g d within 6 % from 0.2 s to 0.6 s (measured 0.953). The loop's 2, 2, 1 ms steps per exchange
    once held it at 2.4 ρ g d (the density source scales as 1/Δt²; docs/validation/coupling.md §7c)."""
    scene = load_named_scene("coupled_wall", ["wave_maker[0].height=0.0001", "time.stop=0.6",
                                              "output.interval=0.02"])
    _, recorder = run_in_memory(scene)
    ratios = []
    for frame in recorder.frames:
        if frame.time < 0.2:
            continue
        z, p = frame.particles.position[:, 1], frame.particles.pressure
        band = (frame.particles.kind == FLUID) & (z > 0.15) & (z < 0.25)
        ratios.append(np.mean(p[band] / (scene.physics.density * GRAVITY * (STILL_WATER_LEVEL - z[band]))))
    print(f"still water beside the piston: p / rho g d at mid-depth {np.mean(ratios):.3f}")
    assert abs(np.mean(ratios) - 1.0) < 0.06
