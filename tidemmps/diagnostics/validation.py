"""Comparison of probe records with reference data sets (``../shared/data/*.csv``).

Reference files start with ``#`` lines (source, setup), then a header row with units, then numbers.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np


def read_reference(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(column names, rows [n, columns]) of a reference CSV; numeric columns only."""
    lines = [line for line in Path(path).read_text().splitlines() if line.strip() and not line.startswith("#")]
    rows = list(csv.reader(lines))
    return rows[0], np.array([[float(v) for v in row] for row in rows[1:]])


def dam_break_errors(time: np.ndarray, front: np.ndarray, height: np.ndarray, column_width: float,
                     gravity: float, shift: float, front_ref: np.ndarray, height_ref: np.ndarray,
                     front_max_T: float = 3.0, height_max_tau: float = 3.0) -> dict:
    """Relative errors against Martin & Moyce (1952), n² = 2, after one common time shift.

    ``time`` [s], ``front`` (x of the leading edge) and ``height`` (column height at the wall) [m];
    ``shift`` [s] is added to the model time (the experiment's release starts late). References: rows of
    (T = t√(2g/L), Z = x/L) and (τ = t√(g/L), h/2L). Returns the error at each reference point in range and maxima.
    """
    L, g = column_width, gravity
    t_shifted = time + shift
    T_model = t_shifted * math.sqrt(2 * g / L)
    tau_model = t_shifted * math.sqrt(g / L)
    fr = front_ref[(front_ref[:, 0] <= front_max_T) & (front_ref[:, 0] >= T_model[0])]
    hr = height_ref[(height_ref[:, 0] <= height_max_tau) & (height_ref[:, 0] >= tau_model[0])]
    z_model = np.interp(fr[:, 0], T_model, front / L)
    h_model = np.interp(hr[:, 0], tau_model, height / (2 * L))
    front_err = np.abs(z_model - fr[:, 1]) / fr[:, 1]
    height_err = np.abs(h_model - hr[:, 1]) / hr[:, 1]
    return {"front_T": fr[:, 0], "front_error": front_err, "height_tau": hr[:, 0], "height_error": height_err,
            "front_max_error": float(front_err.max()), "height_max_error": float(height_err.max())}
