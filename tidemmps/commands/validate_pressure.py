"""``tidemmps validate RUN`` on a MARIN dam break: the pressure on the far wall against Buchner (2002).

The run's scene must be the MARIN tank (one column 2H long and H high at one end of a tank 5.366H long; checked
to 1 %) with a ``wall_pressure`` probe at sensor P1 (0.16 m above the floor for H = 0.6 m, scaled with H) and
optionally at P2 (0.584 m). The probes' records (one value per output frame) are compared in t* = t √(g/H) and
p* = p/(ρ g H), the model's after a centred running mean over 0.1 t* (the MPS pressure of a few wall particles
is noisy from step to step, and a frame's value is by default already its mean over the frame interval; the
measured curve is that of a transducer), on three features of P1 (issue 15):

- **impact**: the first time p* reaches 0.1 — bound: 0.05 t*;
- **plateau**: the mean p* over 3.3 < t* < 4.6 — bound: 10 %;
- **secondary peak** (the run-up falling back onto the water at the wall): the time of the largest p* in
  5.0 ≤ t* ≤ 6.6 — bound: 0.1 t*.

Writes into ``RUN/validation/`` unless told otherwise: ``points.csv`` (every reference point with the model's
smoothed p* there), ``marin_pressure.png`` (P1 and P2, model raw and smoothed, experiment, the features) and
``summary.json`` (what the command prints, as data).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from tidemmps.commands.tables import write_csv
from tidemmps.diagnostics import marin
from tidemmps.diagnostics.validation import (
    PLATEAU_T,
    PRESSURE_SMOOTHING_T,
    SECONDARY_T,
    running_mean,
    wall_pressure_errors,
)
from tidemmps.errors import SceneError
from tidemmps.recorders.hdf5_reader import RunFile
from tidemmps.scene.layouts import wall_pressure_layout

IMPACT_BOUND = 0.05  # [t*]
PLATEAU_BOUND = 0.10  # relative
SECONDARY_BOUND = 0.1  # [t*]
SHAPE_TOLERANCE = 0.01
REFERENCE = {"P1": marin.P1, "P2": marin.P2}


def layout_of(scene):
    return wall_pressure_layout(scene, marin.COLUMN_LENGTH_OVER_H, marin.TANK_LENGTH_OVER_H, marin.SENSOR_HEIGHTS,
                                marin.HEIGHT, SHAPE_TOLERANCE)


def read_sensors(run_dir: Path, layout) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{sensor: (t*, p*)} of the run's wall-pressure probes; :class:`SceneError` if P1 never saw a wall."""
    H, g = layout.column_height, layout.gravity
    records = {}
    with RunFile(run_dir) as run:
        for sensor, probe in layout.sensors.items():
            t, p = run.probe(probe)
            keep = np.isfinite(p[:, 0])
            records[sensor] = (t[keep] * math.sqrt(g / H), p[keep, 0] / (layout.density * g * H))
    t1 = records["P1"][0]
    if len(t1) < 2:
        raise SceneError(str(run_dir / "run.h5"), f"/probes/{layout.sensors['P1']}", "no wall particle near the "
                         "sensor in the record; put the probe on the wall's surface")
    if t1[-1] < SECONDARY_T[1]:
        raise SceneError(str(run_dir / "run.h5"), f"/probes/{layout.sensors['P1']}", f"the record ends at t* = "
                         f"{t1[-1]:.3g}, before the secondary peak's window (t* <= {SECONDARY_T[1]:g}); run longer "
                         f"(time.stop >= {SECONDARY_T[1] * math.sqrt(H / g):.3g} s)")
    return records


def compare(run_dir: Path, scene) -> tuple:
    """(layout, {sensor: (t*, p*)}, P1's comparison with Buchner (2002): ``wall_pressure_errors``)."""
    layout = layout_of(scene)
    records = read_sensors(Path(run_dir), layout)
    return layout, records, wall_pressure_errors(*records["P1"], marin.P1)


def validate_wall_pressure(run_dir: Path, scene, out_dir: Path | None = None) -> dict:
    """Compare a MARIN run with the measurement; write the CSV, the chart and the summary; return the summary."""
    run_dir = Path(run_dir)
    layout, records, e = compare(run_dir, scene)
    summary = {"column_height_m": layout.column_height, "sensors": layout.sensors,
               "smoothing_t_star": PRESSURE_SMOOTHING_T, "model": e["model"], "reference": e["reference"],
               "impact_dt": e["impact_dt"], "plateau_error": e["plateau_error"], "secondary_dt": e["secondary_dt"],
               "bounds": {"impact_dt": IMPACT_BOUND, "plateau_error": PLATEAU_BOUND, "secondary_dt": SECONDARY_BOUND}}
    summary["within"] = {key: bool(abs(summary[key]) <= bound) for key, bound in summary["bounds"].items()}
    out_dir = Path(out_dir) if out_dir else run_dir / "validation"
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError(str(out_dir), "", f"cannot create the output folder ({exc.strerror or exc})") from None
    files = [write_csv(out_dir / "points.csv", _point_rows(records)),
             _chart(out_dir / "marin_pressure.png", records, e), out_dir / "summary.json"]
    files[-1].write_text(json.dumps({**summary, "run": str(run_dir), "files": [str(f) for f in files]}, indent=2)
                         + "\n")
    return {**summary, "files": files}


def _point_rows(records: dict) -> list[dict]:
    rows = []
    for sensor, (t, p) in records.items():
        smooth = running_mean(t, p, PRESSURE_SMOOTHING_T)
        for t_ref, p_ref in REFERENCE[sensor]:
            inside = t[0] <= t_ref <= t[-1]
            model = float(np.interp(t_ref, t, smooth)) if inside else math.nan
            rows.append({"sensor": sensor, "t_star": f"{t_ref:g}", "p_star_reference": f"{p_ref:g}",
                         "p_star_model_smoothed": f"{model:.5g}" if inside else "",
                         "difference": f"{model - p_ref:.5g}" if inside else ""})
    return rows


def _chart(path: Path, records: dict, e: dict) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(records), 1, figsize=(11, 3.6 * len(records)), squeeze=False)
    for ax, (sensor, (t, p)) in zip(axes[:, 0], records.items()):
        ax.plot(t, p, color="0.75", lw=0.7, label="model, every frame")
        ax.plot(t, running_mean(t, p, PRESSURE_SMOOTHING_T), "C0", label=f"model, mean over {PRESSURE_SMOOTHING_T:g} t*")
        ax.plot(*REFERENCE[sensor].T, "ks", mfc="none", ms=3, label="Buchner (2002)")
        if sensor == "P1":
            ax.axvspan(*PLATEAU_T, color="C2", alpha=0.08, label="plateau window")
            ax.axvspan(*SECONDARY_T, color="C3", alpha=0.05, label="secondary-peak window")
            for f, c in ((e["model"], "C0"), (e["reference"], "k")):
                ax.axvline(f["impact_t"], color=c, ls=":", lw=0.8)
                ax.axvline(f["secondary_t"], color=c, ls="--", lw=0.8)
                ax.hlines(f["plateau"], *PLATEAU_T, color=c, lw=1.5)
        ax.set(xlabel="t* = t √(g/H)", ylabel="p* = p / (ρ g H)", title=f"sensor {sensor}", xlim=(0, t[-1]))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def print_summary(r: dict) -> None:
    m, ref = r["model"], r["reference"]
    ok = {True: "within", False: "outside"}
    print(f"MARIN dam break (Buchner 2002), H = {r['column_height_m']:g} m, sensor P1 ({r['sensors']['P1']}); model "
          f"p* averaged over {r['smoothing_t_star']:g} t*")
    print(f"  impact (p* = 0.1):   t* {m['impact_t']:.3f} against {ref['impact_t']:.3f}: {r['impact_dt']:+.3f} "
          f"({ok[r['within']['impact_dt']]} {IMPACT_BOUND:g})")
    print(f"  plateau {PLATEAU_T[0]:g}-{PLATEAU_T[1]:g}:    p* {m['plateau']:.3f} against {ref['plateau']:.3f}: "
          f"{100 * r['plateau_error']:+.1f} % ({ok[r['within']['plateau_error']]} {100 * PLATEAU_BOUND:g} %)")
    print(f"  secondary peak:      t* {m['secondary_t']:.3f} against {ref['secondary_t']:.3f}: {r['secondary_dt']:+.3f} "
          f"(p* {m['secondary_peak']:.2f} against {ref['secondary_peak']:.2f}; {ok[r['within']['secondary_dt']]} "
          f"{SECONDARY_BOUND:g})")
    for path in r["files"]:
        print(f"wrote {path}")
