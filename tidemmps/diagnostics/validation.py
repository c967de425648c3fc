"""Comparison of probe records with reference data sets (``tests/data/*.csv``).

Reference files start with ``#`` lines (source, setup), then a header row with units, then numbers.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

FRONT_MAX_T = 3.0  # the compared ranges of issue 2: front for T = t√(2g/L) ≤ 3, height for τ = t√(g/L) ≤ 3
HEIGHT_MAX_TAU = 3.0


def read_reference(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(column names, rows [n, columns]) of a reference CSV; numeric columns only."""
    lines = [line for line in Path(path).read_text().splitlines() if line.strip() and not line.startswith("#")]
    rows = list(csv.reader(lines))
    return rows[0], np.array([[float(v) for v in row] for row in rows[1:]])


def dam_break_errors(time: np.ndarray, front: np.ndarray, height: np.ndarray, column_width: float,
                     gravity: float, shift: float, front_ref: np.ndarray, height_ref: np.ndarray,
                     front_max_T: float = FRONT_MAX_T, height_max_tau: float = HEIGHT_MAX_TAU) -> dict:
    """Relative errors against Martin & Moyce (1952), n² = 2, after one common time shift.

    ``time`` [s], ``front`` (distance of the leading edge from the wall behind the column) and ``height`` (column
    height at that wall) [m]; ``shift`` [s] is added to the model time (the experiment's release starts late).
    References: rows of (T = t√(2g/L), Z = x/L) and (τ = t√(g/L), h/2L). Compared are the reference points up to
    ``front_max_T`` and ``height_max_tau`` that lie inside the shifted model record. Returns the points, the
    model's values there, the relative errors and their maxima (NaN where no point is in range).
    """
    L, g = column_width, gravity
    t_shifted = np.asarray(time, float) + shift
    T_model = t_shifted * math.sqrt(2 * g / L)
    tau_model = t_shifted * math.sqrt(g / L)
    fr = front_ref[(front_ref[:, 0] <= front_max_T) & (front_ref[:, 0] >= T_model[0])
                   & (front_ref[:, 0] <= T_model[-1])]
    hr = height_ref[(height_ref[:, 0] <= height_max_tau) & (height_ref[:, 0] >= tau_model[0])
                    & (height_ref[:, 0] <= tau_model[-1])]
    z_model = np.interp(fr[:, 0], T_model, front / L)
    h_model = np.interp(hr[:, 0], tau_model, height / (2 * L))
    front_err = np.abs(z_model - fr[:, 1]) / fr[:, 1]
    height_err = np.abs(h_model - hr[:, 1]) / hr[:, 1]
    return {"front_T": fr[:, 0], "front_reference": fr[:, 1], "front_model": z_model, "front_error": front_err,
            "height_tau": hr[:, 0], "height_reference": hr[:, 1], "height_model": h_model,
            "height_error": height_err,
            "front_max_error": float(front_err.max()) if len(front_err) else math.nan,
            "height_max_error": float(height_err.max()) if len(height_err) else math.nan}


def shift_scan(time: np.ndarray, front: np.ndarray, height: np.ndarray, column_width: float, gravity: float,
               shifts_T: np.ndarray, front_ref: np.ndarray, height_ref: np.ndarray) -> list[dict]:
    """:func:`dam_break_errors` for each common shift in ``shifts_T`` (in T = t√(2g/L) units); one row per shift."""
    T_per_s = math.sqrt(2 * gravity / column_width)
    rows = []
    for shift_T in shifts_T:
        e = dam_break_errors(time, front, height, column_width, gravity, shift_T / T_per_s, front_ref, height_ref)
        rows.append({"shift_T": float(shift_T), "shift_s": float(shift_T / T_per_s), **error_maxima(e)})
    return rows


def error_maxima(errors: dict) -> dict:
    """The largest front and height errors of a :func:`dam_break_errors` result and how many points each has."""
    return {"front_max_error": errors["front_max_error"], "height_max_error": errors["height_max_error"],
            "front_points": len(errors["front_error"]), "height_points": len(errors["height_error"])}


def best_shift(scan: list[dict], front_bound: float, height_bound: float) -> dict:
    """The row of ``scan`` whose worse error, each taken relative to its bound, is smallest (the first if tied);
    rows without points of either kind (NaN errors) are skipped. ValueError if no row has both."""
    rows = [r for r in scan if not (math.isnan(r["front_max_error"]) or math.isnan(r["height_max_error"]))]
    if not rows:
        raise ValueError("no shift compares both the front and the height")
    return min(rows, key=lambda r: max(r["front_max_error"] / front_bound, r["height_max_error"] / height_bound))


# The MARIN wall-pressure comparison (issue 15), in t* = t √(g/H) and p* = p/(ρ g H):
PRESSURE_SMOOTHING_T = 0.1  # the model's pressure is a centred running mean over this window [t*]
IMPACT_LEVEL = 0.1  # the impact time is the first time p* reaches this [-]
PLATEAU_T = (3.3, 4.6)  # the window of the plateau after the impact [t*]
SECONDARY_T = (5.0, 6.6)  # the window searched for the secondary peak (the run-up falling back) [t*]


def running_mean(t: np.ndarray, v: np.ndarray, window: float) -> np.ndarray:
    """The centred mean of ``v`` over the samples within ±window/2 of each time (fewer at the ends)."""
    lo = np.searchsorted(t, t - window / 2, side="left")
    hi = np.searchsorted(t, t + window / 2, side="right")
    c = np.concatenate([[0.0], np.cumsum(v)])
    return (c[hi] - c[lo]) / (hi - lo)


def first_crossing(t: np.ndarray, v: np.ndarray, level: float) -> float:
    """The first time ``v`` reaches ``level``, linearly interpolated; NaN if it never does."""
    above = np.flatnonzero(v >= level)
    if not len(above):
        return math.nan
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - v[k - 1]) / (v[k] - v[k - 1]) * (t[k] - t[k - 1]))


def window_mean(t: np.ndarray, v: np.ndarray, window: tuple[float, float]) -> float:
    """The time mean of the piecewise-linear record (t, v) over ``window`` (the samples need not be even)."""
    grid = np.linspace(*window, 2001)
    return float(np.interp(grid, t, v).mean())


def wall_pressure_features(t_star: np.ndarray, p_star: np.ndarray) -> dict:
    """Impact time, plateau mean and the secondary peak (time and value) of a wall-pressure record."""
    window = (t_star >= SECONDARY_T[0]) & (t_star <= SECONDARY_T[1])
    peak = int(np.argmax(np.where(window, p_star, -np.inf))) if window.any() else None
    return {"impact_t": first_crossing(t_star, p_star, IMPACT_LEVEL),
            "plateau": window_mean(t_star, p_star, PLATEAU_T) if t_star[-1] >= PLATEAU_T[1] else math.nan,
            "secondary_t": float(t_star[peak]) if peak is not None else math.nan,
            "secondary_peak": float(p_star[peak]) if peak is not None else math.nan}


def wall_pressure_errors(t_star: np.ndarray, p_star: np.ndarray, reference: np.ndarray) -> dict:
    """The model's record (t*, p* at every output frame) against a measured one (rows of t*, p*): the features
    of each (the model's after a :func:`running_mean` over ``PRESSURE_SMOOTHING_T``), the impact and secondary-peak
    time differences [t*] and the plateau's relative error."""
    smooth = running_mean(t_star, p_star, PRESSURE_SMOOTHING_T)
    model, ref = wall_pressure_features(t_star, smooth), wall_pressure_features(*reference.T)
    return {"model": model, "reference": ref, "smoothed": smooth,
            "impact_dt": model["impact_t"] - ref["impact_t"],
            "plateau_error": (model["plateau"] - ref["plateau"]) / ref["plateau"],
            "secondary_dt": model["secondary_t"] - ref["secondary_t"]}
