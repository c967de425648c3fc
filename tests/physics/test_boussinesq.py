"""The modified Boussinesq wave model on its own (issue 5), through the scene loader: dispersion, the internal
source, sponges, mass conservation, the solitary wave, grid convergence and the submerged-bar experiment."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import load_named_scene, run_in_memory
from tidemmps.boussinesq import dispersion
from tidemmps.boussinesq.makers import solitary_celerity
from tidemmps.diagnostics.validation import read_reference
from tidemmps.diagnostics.waves import (
    best_shift,
    crest,
    gauge_error,
    harmonic_amplitude,
    incident_reflected,
    measured_wavenumber,
)
from tidemmps.scene.wave_model import wave_model

DEPTH = 0.5  # regular_waves_flat.toml
GRAVITY = 9.81
BETA = 1.0 / 15.0
# Unequally spaced and not L/2 apart, so that incident and reflected waves separate (the fit is singular for
# gauges a whole number of half wavelengths apart).
GAUGES_IN_WAVELENGTHS = (7.0, 7.3, 7.75, 8.4, 10.1)
MEASURED_PERIODS = 10


def flat_wave_run(kh: float, cells_per_wavelength: float = 40.0, sponge_right: bool = True):
    """regular_waves_flat rescaled to the wavelength of ``kh``: sponges 3 L, source at 4.5 L, gauges 7–10.1 L.

    Returns (gauge x, complex amplitudes at the gauges, model k, target height)."""
    k = kh / DEPTH
    wavelength = 2.0 * math.pi / k
    omega = dispersion.angular_frequency(k, DEPTH, GRAVITY, BETA)
    period = 2.0 * math.pi / omega
    gauges = [g * wavelength for g in GAUGES_IN_WAVELENGTHS]
    # the wave front reaches the right end and what it reflects returns past every gauge before the record
    travel = (2 * 16.0 - 4.5 - GAUGES_IN_WAVELENGTHS[0]) * wavelength / dispersion.group_speed(k, DEPTH, GRAVITY, BETA)
    stop = 3.0 * period + travel + (MEASURED_PERIODS + 4) * period
    overrides = [f"boussinesq.x_max={16 * wavelength}", f"boussinesq.cell_size={wavelength / cells_per_wavelength}",
                 f"boussinesq.sponge_left={3 * wavelength}",
                 f"boussinesq.sponge_right={3 * wavelength if sponge_right else 0.0}",
                 f"wave_maker[0].x={4.5 * wavelength}", f"wave_maker[0].period={period}", f"time.stop={stop}"]
    overrides += [f"probe[{i}].x={x}" for i, x in enumerate(gauges[:4])]  # the scene's four gauges, on the grid
    scene = load_named_scene("regular_waves_flat", overrides)
    solver = wave_model(scene)
    times, records = [], []
    while solver.time < stop:
        solver.step()
        if solver.time > stop - MEASURED_PERIODS * period:
            times.append(solver.time)
            records.append([solver.elevation_at(x) for x in gauges])
    times, records = np.array(times), np.array(records)
    amplitudes = np.array([harmonic_amplitude(times, records[:, j], omega) for j in range(len(gauges))])
    return np.array(gauges), amplitudes, k, scene.wave_maker[0].height


def test_dispersion_relation_matches_reference_table(reference_data):
    columns, rows = read_reference(reference_data / "dispersion_boussinesq_vs_airy.csv")
    kh = rows[:, columns.index("kh")]
    ms = [dispersion.phase_speed(q, 1.0, 1.0, BETA) for q in kh]
    airy = [dispersion.airy_phase_speed(q, 1.0, 1.0) for q in kh]
    np.testing.assert_allclose(ms, rows[:, columns.index("c_MS_B1_15_nd")], atol=tol.ANALYTIC_TABLE_ABS)
    np.testing.assert_allclose(airy, rows[:, columns.index("c_airy_nd")], atol=tol.ANALYTIC_TABLE_ABS)
    for q in (0.5, 1.5, 3.0):  # wavenumber() inverts ω(k); c_g = dω/dk
        omega = dispersion.angular_frequency(q, 1.0, 1.0)
        assert dispersion.wavenumber(omega, 1.0, 1.0) == pytest.approx(q, rel=1e-12)
        step = 1e-6 * q
        slope = (dispersion.angular_frequency(q + step, 1.0, 1.0) - dispersion.angular_frequency(q - step, 1.0, 1.0))
        assert dispersion.group_speed(q, 1.0, 1.0) == pytest.approx(slope / (2 * step), rel=1e-8)


@pytest.mark.parametrize("kh", [0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
def test_phase_speed_and_generated_height(kh, reference_data):
    """Phase speed from the phase fall over three wavelengths vs the model relation (and Airy, reported);
    the incident height separated from the sponge's reflection vs the source's target."""
    x, amplitudes, k, height = flat_wave_run(kh)
    k_measured = measured_wavenumber(x, amplitudes, k)
    error = k / k_measured - 1.0  # c = ω/k at the same ω
    incident, reflected = incident_reflected(x, amplitudes, k)
    c_model = dispersion.phase_speed(k, DEPTH, GRAVITY)
    airy = dispersion.airy_phase_speed(k, DEPTH, GRAVITY)  # at the same kh, as in the reference table
    print(f"kh = {kh}: c/c_model - 1 = {error:+.5f}, c/c_airy - 1 = {(1 + error) * c_model / airy - 1:+.5f}, "
          f"H/H_target = {2 * abs(incident) / height:.4f}, Kr = {abs(reflected) / abs(incident):.4f}")
    assert abs(error) <= tol.PHASE_SPEED_VS_MODEL_REL
    assert 2.0 * abs(incident) == pytest.approx(height, rel=tol.SOURCE_HEIGHT_REL)
    assert abs(reflected) / abs(incident) <= tol.SPONGE_REFLECTION

@pytest.mark.slow
def test_irregular_sea_has_the_target_significant_height():
    """A seeded JONSWAP sea (H_m0 = 1 cm, T_p = 1.9 s, 200 components): H_m0 = 4σ of the gauge records over
    540 s (about three repeat periods 1/Δf of the component comb) vs the target."""
    scene = load_named_scene("regular_waves_flat", [
        'wave_maker[0]={kind = "irregular", x = 16.0, significant_height = 0.01, peak_period = 1.9, seed = 3}',
        "time.stop=600.0"])
    solver = wave_model(scene)
    gauges = [p.x for p in scene.probe]
    records = []
    while solver.time < scene.time.stop:
        solver.step()
        if solver.time > 60.0:
            records.append([solver.elevation_at(x) for x in gauges])
    hm0 = 4.0 * np.std(np.array(records), axis=0)
    print(f"H_m0 / target at the gauges: {hm0 / 0.01}")
    np.testing.assert_allclose(hm0, 0.01, rtol=tol.SOURCE_HEIGHT_REL)


def test_sponge_absorbs_and_a_bare_wall_reflects():
    """The same two-gauge separation sees the sponge absorb (Kr < 3 %) and a bare wall reflect (Kr ≈ 1)."""
    x, amplitudes, k, _ = flat_wave_run(0.82)
    absorbed = abs(np.divide(*incident_reflected(x, amplitudes, k)[::-1]))
    x, amplitudes, k, _ = flat_wave_run(0.82, sponge_right=False)
    walled = abs(np.divide(*incident_reflected(x, amplitudes, k)[::-1]))
    print(f"Kr sponge {absorbed:.4f}, Kr wall {walled:.4f}")
    assert absorbed <= tol.SPONGE_REFLECTION
    assert walled >= tol.WALL_REFLECTION_MIN


def test_phase_error_converges_at_second_order():
    errors = []
    for cells in (10, 20, 40):
        x, amplitudes, k, _ = flat_wave_run(1.0, cells)
        errors.append(abs(k / measured_wavenumber(x, amplitudes, k) - 1.0))
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    print(f"phase errors L/10, L/20, L/40: {errors}; observed orders {orders}")
    assert all(tol.PHASE_ERROR_ORDER[0] <= p <= tol.PHASE_ERROR_ORDER[1] for p in orders)


@pytest.mark.parametrize("options", [[], ["boussinesq.breaking=true", "boussinesq.friction=0.01",
                                          "boussinesq.filter_interval=10", "boussinesq.sponge_right=5.0"]],
                         ids=["plain", "breaking-friction-filter-sponge"])
def test_mass_is_conserved_in_a_closed_basin(options):
    """A solitary wave runs into the right wall and back: ∫η dx stays put whatever acts on the momentum."""
    scene = load_named_scene("solitary_wave", ["time.stop=8.0", *options])
    solver = wave_model(scene)
    volume = solver.volume
    drift = 0.0
    while solver.time < scene.time.stop:
        solver.step()
        drift = max(drift, abs(solver.volume - volume))
    assert drift <= tol.MASS_ROUNDOFF_REL * volume


def test_source_volume_is_all_the_mass_there_is():
    """With a source, the volume on the grid equals the volume injected, to round-off."""
    scene = load_named_scene("regular_waves_flat", ["time.stop=10.0"])
    solver = wave_model(scene)
    scale = 0.5 * scene.wave_maker[0].height * 3.8  # a × L: the volume of half a wave crest
    worst = 0.0
    while solver.time < scene.time.stop:
        solver.step()
        worst = max(worst, abs(solver.volume - solver.injected_volume))
    assert worst <= tol.MASS_ROUNDOFF_REL * scale


def test_solitary_wave_keeps_height_and_celerity(reference_data):
    columns, rows = read_reference(reference_data / "solitary_wave_analytic.csv")
    scene = load_named_scene("solitary_wave")
    h, height = scene.boussinesq.depth, scene.wave_maker[0].height
    row = rows[np.argmin(np.abs(rows[:, 0] - height / h))]
    assert row[0] == pytest.approx(0.1)
    simulation, recorder = run_in_memory(scene)
    t, eta = recorder.wave_series()
    x = simulation.stage("waves").grid.x
    crests = np.array([crest(x, e) for e in eta])
    travelled = (crests[-1, 0] - crests[0, 0]) / h
    heights = crests[:, 1] / height
    celerity = np.polyfit(t, crests[:, 0], 1)[0] / math.sqrt(GRAVITY * h)
    print(f"travelled {travelled:.1f} h; height {heights.min():.4f}-{heights.max():.4f} H; "
          f"c/sqrt(gh) = {celerity:.4f} vs {row[1]:.4f}")
    assert travelled >= 20.0
    assert np.abs(heights - 1.0).max() <= tol.SOLITARY_HEIGHT_REL
    assert celerity == pytest.approx(row[1], rel=tol.SOLITARY_CELERITY_REL)
    assert solitary_celerity(height, h, 1.0) == pytest.approx(row[1] * math.sqrt(h), rel=1e-4)


def wave_energy(solver) -> float:
    """½ g ∫ η² dx + ½ ∫ P²/D dx per unit density and width [m³/s²] (P averaged to the cells)."""
    eta, p = solver.eta, 0.5 * (solver.discharge[:-1] + solver.discharge[1:])
    g = solver.settings.gravity
    return float(0.5 * np.sum(g * eta**2 + p**2 / (solver.grid.depth + eta)) * solver.grid.cell_size)


def shoaling_run(breaking: bool):
    """solitary_wave made steep (H/h = 0.3) running up a 1:20 slope onto a 0.15 m shelf."""
    scene = load_named_scene("solitary_wave", [
        "wave_maker[0].height=0.15", "boussinesq.bathymetry=[[8.0, 0.5], [15.0, 0.15]]", "boussinesq.x_max=30.0",
        f"boussinesq.breaking={str(breaking).lower()}", "time.stop=8.0"])
    solver = wave_model(scene)
    breaking_cells = 0
    while solver.time < scene.time.stop:
        solver.step()
        breaking_cells = max(breaking_cells, int(np.count_nonzero(solver.eddy_viscosity)))
    return wave_energy(solver), breaking_cells


def test_breaking_dissipates_a_steep_wave_and_leaves_a_gentle_one_alone():
    gentle = load_named_scene("solitary_wave", ["boussinesq.breaking=true"])
    solver = wave_model(gentle)
    while solver.time < gentle.time.stop:
        solver.step()
        assert not np.any(solver.eddy_viscosity), f"breaking triggered at t = {solver.time:.3g} s"
    energy_plain, cells_plain = shoaling_run(False)
    energy_breaking, cells_breaking = shoaling_run(True)
    print(f"steep wave: energy with breaking / without = {energy_breaking / energy_plain:.3f}, "
          f"{cells_breaking} cells breaking at most")
    assert cells_plain == 0 and cells_breaking > 0
    assert energy_breaking <= (1.0 - tol.BREAKING_ENERGY_LOSS_MIN) * energy_plain


@pytest.fixture(scope="module")
def bar_run():
    return run_in_memory(load_named_scene("submerged_bar", ["time.stop=39.5"]))


def test_submerged_bar_gauges(bar_run, reference_data):
    """Per-gauge nRMS after one common shift (fitted at gauge 4), shape error after each gauge's own best
    shift, and the phase error (own − common shift); gauges 4–7 bounded."""
    simulation, recorder = bar_run
    _, rows = read_reference(reference_data / "beji_battjes_1993_bar_caseA_gauges.csv")
    period = 2.02
    series = {}
    for g in range(4, 12):
        t, v = recorder.probe_series(f"gauge{g}")
        mine = rows[rows[:, 0] == g]
        series[g] = (t, v[:, 0], mine[:, 2], mine[:, 3] / 100.0)
    common = best_shift(*series[4], window=period)
    report = []
    for g, (t, v, t_ref, v_ref) in series.items():
        own = best_shift(t, v, t_ref, v_ref, window=period)
        report.append((g, gauge_error(t, v, t_ref, v_ref, common), gauge_error(t, v, t_ref, v_ref, own),
                       (own - common) / period))
    print(f"common shift {common:+.3f} s")
    for g, nrms, shape, phase in report:
        print(f"gauge {g}: nRMS {nrms:.3f}, shape nRMS {shape:.3f}, phase error {phase:+.3f} T")
    for g, _, shape, phase in report[:4]:
        assert shape <= tol.BAR_SHAPE_NRMS, g
        assert abs(phase) <= tol.BAR_PHASE_ERROR_PERIODS, g
