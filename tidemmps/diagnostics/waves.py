"""Wave analysis for validation: harmonic fits, incident/reflected separation, crest tracking, gauge errors.

Used by the tests and the bench; plain NumPy on recorded series.
"""

from __future__ import annotations

import numpy as np


def harmonic_amplitude(t: np.ndarray, v: np.ndarray, omega: float) -> complex:
    """Complex amplitude A of the least-squares fit v ≈ Re(A e^{iωt}) + mean, |A| the amplitude [units of v]."""
    design = np.column_stack([np.cos(omega * t), -np.sin(omega * t), np.ones_like(t)])
    c = np.linalg.lstsq(design, v, rcond=None)[0]
    return complex(c[0], c[1])


def incident_reflected(x: np.ndarray, amplitudes: np.ndarray, k: float) -> tuple[complex, complex]:
    """(A_I, A_R) of η(x) = Re((A_I e^{−ikx} + A_R e^{ikx}) e^{iωt}) fitted to the complex amplitudes at gauges
    ``x`` (least squares over ≥ 2 gauges; Goda & Suzuki 1976 generalised). A_I runs towards +x."""
    x = np.asarray(x, dtype=np.float64)
    design = np.column_stack([np.exp(-1j * k * x), np.exp(1j * k * x)])
    incident, reflected = np.linalg.lstsq(design, np.asarray(amplitudes, dtype=np.complex128), rcond=None)[0]
    return complex(incident), complex(reflected)


def measured_wavenumber(x: np.ndarray, amplitudes: np.ndarray, k_guess: float) -> float:
    """k [1/m] from the phase fall of a progressive wave between the first and last gauge, the whole number of
    wavelengths in between taken from ``k_guess``."""
    distance = float(x[-1] - x[0])
    phase = float(np.angle(amplitudes[-1] / amplitudes[0]))  # −k d modulo 2π
    turns = np.round((-k_guess * distance - phase) / (2.0 * np.pi))
    return -(phase + 2.0 * np.pi * turns) / distance


def crest(x: np.ndarray, eta: np.ndarray) -> tuple[float, float]:
    """(x, η) of the highest point, refined by the parabola through the top cell and its neighbours."""
    i = int(np.clip(np.argmax(eta), 1, len(eta) - 2))
    left, top, right = eta[i - 1], eta[i], eta[i + 1]
    curvature = left - 2.0 * top + right
    shift = 0.5 * (left - right) / curvature if curvature < 0.0 else 0.0
    dx = float(x[1] - x[0])
    return float(x[i] + shift * dx), float(top - 0.25 * (left - right) * shift)


def normalised_rms(model: np.ndarray, reference: np.ndarray) -> float:
    """‖model − reference‖_rms / ‖reference‖_rms [-]."""
    return float(np.sqrt(np.mean((model - reference) ** 2)) / np.sqrt(np.mean(reference**2)))


def gauge_error(t_model, v_model, t_ref, v_ref, shift: float) -> float:
    """Normalised RMS error of the model record, time-shifted by ``shift`` (model time + shift = reference
    time), sampled at the reference times."""
    return normalised_rms(np.interp(np.asarray(t_ref) - shift, t_model, v_model), np.asarray(v_ref))


def best_shift(t_model, v_model, t_ref, v_ref, window: float, samples: int = 801) -> float:
    """The shift in [−window/2, window/2] [s] that minimises :func:`gauge_error`."""
    shifts = np.linspace(-0.5 * window, 0.5 * window, samples)
    errors = [gauge_error(t_model, v_model, t_ref, v_ref, s) for s in shifts]
    return float(shifts[int(np.argmin(errors))])


def period_heights(t: np.ndarray, v: np.ndarray, period: float, start: float) -> np.ndarray:
    """The height max − min of ``v`` over each whole period from ``start`` on [units of v], shape [periods]."""
    t, v = np.asarray(t, dtype=np.float64), np.asarray(v, dtype=np.float64)
    count = int(np.floor((t[-1] - start) / period + 1e-9))
    heights = []
    for k in range(count):
        inside = (t >= start + k * period) & (t < start + (k + 1) * period)
        heights.append(v[inside].max() - v[inside].min())
    return np.array(heights)
