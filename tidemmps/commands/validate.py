"""``tidemmps validate RUN``: a recorded dam break against its experiment. A scene with ``wall_pressure`` probes is
the MARIN dam break, compared in ``validate_pressure.py``; any other is compared here with Martin & Moyce (1952),
n² = 2, with a time-shift scan.

The run's scene (``scene.resolved.toml``) must hold one fluid box twice as high as it is wide (L = its width),
a ``front`` probe and a ``column_height`` probe at the wall behind the column; the probes' records are read from
``run.h5``. The experiment's release delays its start, so the model time is compared after one common shift
ΔT (in T = t√(2g/L) units), scanned over 0 ≤ ΔT ≤ 0.3 (the release delay issue 2 allows): front Z = x/L for
T ≤ 3 and column height h/2L for τ = t√(g/L) ≤ 3. Writes, into ``RUN/validation/`` unless told otherwise:

- ``shift_scan.csv``: for each ΔT, the largest relative front and height errors and how many points were compared;
- ``points.csv``: every reference point with the model's value and the relative error, unshifted and at the
  chosen shift (``--shift``, or else the scan's best: the smallest of the two errors' larger ratio to its bound);
- ``martin_moyce.png``: front against T, height against τ (model unshifted and shifted, experiment) and the scan;
- ``summary.json``: what the command prints, as data (maxima unshifted and at the chosen shift, the shifts within
  each bound).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tidemmps.commands.tables import write_csv
from tidemmps.commands.validate_pressure import print_summary, validate_wall_pressure
from tidemmps.diagnostics import martin_moyce
from tidemmps.diagnostics.validation import (
    FRONT_MAX_T,
    HEIGHT_MAX_TAU,
    best_shift,
    dam_break_errors,
    error_maxima,
    shift_scan,
)
from tidemmps.errors import SceneError
from tidemmps.recorders.hdf5_reader import RunFile
from tidemmps.scene import load_scene
from tidemmps.scene.layouts import dam_break_layout

MAX_SHIFT_T = 0.3  # the largest release delay compared, in T units (issue 2)
SHIFT_STEP_T = 0.01
SHIFTS_T = np.round(np.arange(0.0, MAX_SHIFT_T + SHIFT_STEP_T / 2, SHIFT_STEP_T), 10)  # the scan: 0, 0.01, ..., 0.3
FRONT_BOUND = 0.10  # issue 2's acceptance bounds on the largest relative errors (T ≤ 3, τ ≤ 3)
HEIGHT_BOUND = 0.08
ASPECT_TOLERANCE = 0.01  # the column's height/width may differ from n² = 2 by this fraction


@dataclass
class DamBreakRecord:
    """A run's front and column-height records, measured from the column's back wall and floor."""

    column_width: float  # L [m]
    gravity: float  # [m/s²]
    time: np.ndarray  # [s]
    front: np.ndarray  # distance of the leading edge from the back wall [m]
    height: np.ndarray  # column height at the back wall [m]


def run_scene(run_dir: Path):
    """The resolved scene of a run folder; :class:`SceneError` if it has none."""
    scene_file = Path(run_dir) / "scene.resolved.toml"
    if not scene_file.is_file():
        raise SceneError(str(scene_file), "", "file not found (expected a run folder written by tidemmps run)")
    return load_scene(scene_file)


def is_wall_pressure_run(scene) -> bool:
    """Whether the scene is a wall-pressure (MARIN) comparison: it has a ``wall_pressure`` probe."""
    return any(p.kind == "wall_pressure" for p in scene.probe)


def read_dam_break(run_dir: Path) -> DamBreakRecord:
    """The front and column-height records of a run folder; :class:`SceneError` naming what is missing or unfit."""
    layout = dam_break_layout(run_scene(run_dir), martin_moyce.HEIGHT_OVER_WIDTH, ASPECT_TOLERANCE)
    with RunFile(run_dir) as run:
        t_front, front = run.probe(layout.front_probe)
        t_height, height = run.probe(layout.height_probe)
    h5_file = run_dir / "run.h5"
    if not np.array_equal(t_front, t_height):
        raise SceneError(str(h5_file), "/probes", f"probes {layout.front_probe!r} and {layout.height_probe!r} were "
                         "not recorded at the same times")
    front, height = front[:, 0], height[:, 0]
    keep = np.isfinite(front) & np.isfinite(height)
    if keep.sum() < 2:
        raise SceneError(str(h5_file), "/probes", f"{int(keep.sum())} sample(s) where both {layout.front_probe!r} "
                         f"and {layout.height_probe!r} saw water; nothing to compare")
    return DamBreakRecord(layout.column_width, layout.gravity, t_front[keep],
                          np.abs(front[keep] - layout.back_wall), height[keep])


def validate_run(run_dir: Path, out_dir: Path | None = None, shift_T: float | None = None,
                 front_bound: float = FRONT_BOUND, height_bound: float = HEIGHT_BOUND) -> dict:
    """Compare a run with Martin & Moyce; write the CSVs and the chart; return the summary (errors, paths)."""
    run_dir = Path(run_dir)
    if shift_T is not None and not 0 <= shift_T <= MAX_SHIFT_T:
        raise SceneError("--shift", "", f"must lie in [0, {MAX_SHIFT_T:g}] (got {shift_T:g})")
    for name, bound in (("--front-bound", front_bound), ("--height-bound", height_bound)):
        if not bound > 0:
            raise SceneError(name, "", f"must be > 0 (got {bound:g})")
    rec = read_dam_break(run_dir)
    L, g = rec.column_width, rec.gravity
    reference = (martin_moyce.FRONT, martin_moyce.HEIGHT)
    scan = shift_scan(rec.time, rec.front, rec.height, L, g, SHIFTS_T, *reference)
    if any(r["front_points"] == 0 or r["height_points"] == 0 for r in scan):
        raise SceneError(str(run_dir / "run.h5"), "/probes", f"the record ends at t = {rec.time[-1]:.4g} s, before "
                         f"the first reference points (T = {martin_moyce.FRONT[0, 0]:g}, tau = "
                         f"{martin_moyce.HEIGHT[0, 0]:g}); run longer (time.stop)")
    chosen_by = "best" if shift_T is None else "--shift"
    if shift_T is None:
        shift_T = best_shift(scan, front_bound, height_bound)["shift_T"]
    shift_s = shift_T / math.sqrt(2 * g / L)
    unshifted = dam_break_errors(rec.time, rec.front, rec.height, L, g, 0.0, *reference)
    shifted = dam_break_errors(rec.time, rec.front, rec.height, L, g, shift_s, *reference)
    out_dir = Path(out_dir) if out_dir else run_dir / "validation"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError(str(out_dir), "", f"cannot create the output folder ({exc.strerror or exc})") from None
    within = {key: [r["shift_T"] for r in scan if r[f"{key}_max_error"] <= bound]
              for key, bound in (("front", front_bound), ("height", height_bound))}
    summary = {"column_width_m": L, "gravity_m_s2": g, "unshifted": error_maxima(unshifted), "shift_T": shift_T,
               "shift_s": shift_s, "shift_chosen_by": chosen_by, "shifted": error_maxima(shifted),
               "front_bound": front_bound, "height_bound": height_bound,
               "shifts_meeting_both_bounds": [t for t in within["front"] if t in within["height"]],
               "shifts_front_within_bound": within["front"], "shifts_height_within_bound": within["height"],
               "record_ends_early": _ends_early(scan)}
    files = [write_csv(out_dir / "shift_scan.csv", scan),
             write_csv(out_dir / "points.csv", _point_rows(unshifted, shifted, shift_T)),
             _chart(out_dir / "martin_moyce.png", rec, shift_s, scan, front_bound, height_bound),
             out_dir / "summary.json"]
    files[-1].write_text(json.dumps({**summary, "run": str(run_dir), "files": [str(f) for f in files]}, indent=2)
                         + "\n")
    return {**summary, "files": files}


def _ends_early(scan: list[dict]) -> bool:
    """True when the record stops before the last reference point in range, so that larger shifts compare more
    points than smaller ones."""
    return scan[0]["front_points"] != scan[-1]["front_points"] or scan[0]["height_points"] != scan[-1]["height_points"]


def _point_rows(unshifted: dict, shifted: dict, shift_T: float) -> list[dict]:
    """One row per reference point: the model unshifted and shifted (blank where that record does not reach it)."""
    rows = []
    for quantity, prefix, time_key in (("front Z=x/L vs T", "front", "front_T"),
                                       ("height h/2L vs tau", "height", "height_tau")):
        points: dict[tuple[float, float], dict] = {}
        for label, errors in (("unshifted", unshifted), (f"shift_{shift_T:g}", shifted)):
            for t, ref, model, err in zip(errors[time_key], errors[f"{prefix}_reference"], errors[f"{prefix}_model"],
                                          errors[f"{prefix}_error"]):
                row = points.setdefault((float(t), float(ref)), {
                    "quantity": quantity, "reference_time_nd": f"{t:g}", "reference_value_nd": f"{ref:g}",
                    "model_unshifted": "", "error_unshifted": "", f"model_shift_{shift_T:g}": "",
                    f"error_shift_{shift_T:g}": ""})
                row[f"model_{label}"], row[f"error_{label}"] = f"{model:.5g}", f"{err:.5g}"
        rows += [points[k] for k in sorted(points)]
    return rows


def _chart(path: Path, rec: DamBreakRecord, shift_s: float, scan: list[dict], front_bound: float,
           height_bound: float) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    L, g = rec.column_width, rec.gravity
    T_per_s, tau_per_s = math.sqrt(2 * g / L), math.sqrt(g / L)
    shift_T = shift_s * T_per_s
    fig, (a, b, c) = plt.subplots(1, 3, figsize=(15, 4.5))
    a.plot(rec.time * T_per_s, rec.front / L, color="0.6", label="model, unshifted")
    a.plot((rec.time + shift_s) * T_per_s, rec.front / L, "C0", label=f"model, shifted by ΔT = {shift_T:.2f}")
    a.plot(*martin_moyce.FRONT.T, "ks", mfc="none", label="Martin & Moyce (1952)")
    a.axvline(FRONT_MAX_T, color="0.8", ls=":")
    a.set(xlabel="T = t √(2g/L)", ylabel="Z = x/L", title="surge front", xlim=(0, 3.5), ylim=(1, 4.2))
    b.plot(rec.time * tau_per_s, rec.height / (2 * L), color="0.6", label="model, unshifted")
    b.plot((rec.time + shift_s) * tau_per_s, rec.height / (2 * L), "C1",
           label=f"model, shifted by Δτ = {shift_s * tau_per_s:.2f}")
    b.plot(*martin_moyce.HEIGHT.T, "ks", mfc="none", label="Martin & Moyce (1952)")
    b.axvline(HEIGHT_MAX_TAU, color="0.8", ls=":")
    b.set(xlabel="τ = t √(g/L)", ylabel="h / 2L", title="column height at the back wall", xlim=(0, 3.5),
          ylim=(0, 1.05))
    shifts = [r["shift_T"] for r in scan]
    c.plot(shifts, [100 * r["front_max_error"] for r in scan], "C0", label=f"front, T ≤ {FRONT_MAX_T:g}")
    c.plot(shifts, [100 * r["height_max_error"] for r in scan], "C1", label=f"height, τ ≤ {HEIGHT_MAX_TAU:g}")
    c.axhline(100 * front_bound, color="C0", ls="--", lw=0.8)
    c.axhline(100 * height_bound, color="C1", ls="--", lw=0.8)
    c.axvline(shift_T, color="0.5", ls=":")
    c.set(xlabel="common shift ΔT", ylabel="largest relative error [%]", title="errors against the shift",
          ylim=(0, None))
    for ax in (a, b, c):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def command(args) -> int:
    scene = run_scene(args.run)
    if is_wall_pressure_run(scene):
        for flag, value in (("--shift", args.shift), ("--front-bound", args.front_bound),
                            ("--height-bound", args.height_bound)):
            if value is not None:
                raise SceneError(flag, "", "applies to the Martin & Moyce comparison only; this run is a "
                                 "wall-pressure (MARIN) dam break")
        print_summary(validate_wall_pressure(args.run, scene, args.out))
        return 0
    bounds = {k: v for k, v in (("front_bound", args.front_bound), ("height_bound", args.height_bound)) if v is not None}
    r = validate_run(args.run, args.out, args.shift, **bounds)
    u, s = r["unshifted"], r["shifted"]
    print(f"Martin & Moyce (1952), n^2 = 2, L = {r['column_width_m']:.4g} m: largest relative errors, front "
          f"Z = x/L for T <= {FRONT_MAX_T:g} ({u['front_points']} points unshifted), column height h/2L for "
          f"tau <= {HEIGHT_MAX_TAU:g} ({u['height_points']} points)")
    if r["record_ends_early"]:
        print("  warning: the record ends before the last reference point, so larger shifts compare more points")
    label = "best shift" if r["shift_chosen_by"] == "best" else "given shift"
    for name, e, extra in (("unshifted:", u, ""), (f"{label} dT = {r['shift_T']:.2f}:", s,
                                                   f"  ({1e3 * r['shift_s']:.2f} ms)")):
        print(f"  {name:<23}front {100 * e['front_max_error']:5.1f} %, height {100 * e['height_max_error']:5.1f} %"
              + extra)
    print(f"  shifts dT in 0-{MAX_SHIFT_T:g} within the bounds: front ({100 * r['front_bound']:g} %) "
          f"{_span(r['shifts_front_within_bound'])}, height ({100 * r['height_bound']:g} %) "
          f"{_span(r['shifts_height_within_bound'])}, both {_span(r['shifts_meeting_both_bounds'])}")
    for path in r["files"]:
        print(f"wrote {path}")
    return 0


def _span(shifts: list[float]) -> str:
    return "none" if not shifts else f"{shifts[0]:.2f}" if len(shifts) == 1 else f"{shifts[0]:.2f}-{shifts[-1]:.2f}"
