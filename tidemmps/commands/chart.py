"""``tidemmps chart SWEEP.csv --error METRIC[=TARGET] ...``: the charts of a sweep (``tidemmps sweep``).

An error is a metric's distance from its target, |value − target| (``still_pressure_mid=1``: the mid-depth
pressure's relative error; without ``=TARGET`` the metric is an error already, e.g. ``dam_break_front_error``).
For each error, into the sweep's folder unless told otherwise:

- ``frontier_<error>.png``: the error against the cost (``--cost``, default ``wall_time_s``) of every completed
  point, the Pareto front (no other point is both cheaper and more accurate) joined and labelled: the
  speed–accuracy frontier;
- ``convergence_<error>.png``: the error against each numeric grid key (l0, Δt, tolerance, ...) on log–log axes,
  one line per combination of the other grid keys that varies it, with the observed order (the least-squares slope of
  log error against log key) in the legend;
- ``orders.csv``: those orders, one row per error, key and line.

The grid keys are the columns between ``point`` and ``status`` of ``sweep.csv``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from tidemmps.commands.tables import write_csv
from tidemmps.errors import SceneError


def read_sweep(path: Path) -> tuple[list[str], list[str], list[dict]]:
    """(grid keys, columns, rows) of a ``sweep.csv``; SceneError if it is missing or not one."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(str(path), "", "file not found (expected the sweep.csv of tidemmps sweep)")
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        columns = reader.fieldnames or []
        rows = list(reader)
    if "point" not in columns or "status" not in columns:
        raise SceneError(str(path), "", "not a sweep.csv (no point and status columns)")
    return columns[columns.index("point") + 1: columns.index("status")], columns, rows


def parse_error(spec: str, columns: list[str], source: str) -> tuple[str, str, float | None]:
    """(label, metric, target) of ``METRIC[=TARGET]``."""
    metric, separator, target = spec.partition("=")
    if metric not in columns:
        raise SceneError(source, metric, f"no such column; the metrics are among {', '.join(columns)}")
    if not separator:
        return metric, metric, None
    try:
        value = float(target)
    except ValueError:
        raise SceneError("--error", spec, "the target after '=' must be a number") from None
    return f"{metric}_error", metric, value


def _number(text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """Indices of the points no other point beats on both (cheaper and at least as accurate, or as cheap and more
    accurate), by increasing cost."""
    order = np.lexsort((error, cost))
    front, best = [], math.inf
    for i in order:
        if error[i] < best:
            front.append(i)
            best = error[i]
    return np.array(front, dtype=int)


def observed_order(x: np.ndarray, error: np.ndarray) -> float:
    """Least-squares slope of log(error) against log(x); NaN with fewer than two usable points."""
    keep = (x > 0) & (error > 0) & np.isfinite(x) & np.isfinite(error)
    if np.count_nonzero(keep) < 2 or np.unique(x[keep]).size < 2:
        return math.nan
    return float(np.polyfit(np.log(x[keep]), np.log(error[keep]), 1)[0])


def chart(sweep_csv: Path, errors: list[str], cost: str = "wall_time_s", out_dir: Path | None = None) -> list[Path]:
    """Write the charts and ``orders.csv``; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    keys, columns, rows = read_sweep(sweep_csv)
    if cost not in columns:
        raise SceneError(str(sweep_csv), cost, "no such column for --cost")
    if not errors:
        raise SceneError("--error", "", "give at least one --error METRIC[=TARGET]")
    rows = [r for r in rows if r["status"] == "completed"]
    if not rows:
        raise SceneError(str(sweep_csv), "status", "no completed point to chart")
    out_dir = Path(out_dir) if out_dir else Path(sweep_csv).parent
    out_dir.mkdir(parents=True, exist_ok=True)
    numeric = [k for k in keys if all(math.isfinite(_number(r[k])) for r in rows)]
    costs = np.array([_number(r[cost]) for r in rows])
    files, orders = [], []
    for spec in errors:
        label, metric, target = parse_error(spec, columns, str(sweep_csv))
        values = np.array([_number(r[metric]) for r in rows])
        error = np.abs(values - target) if target is not None else np.abs(values)
        files.append(_frontier_chart(out_dir / f"frontier_{label}.png", rows, keys, costs, cost, error, label))
        if numeric:
            path = out_dir / f"convergence_{label}.png"
            files.append(_convergence_chart(path, rows, keys, numeric, error, label, orders))
    files.append(write_csv(out_dir / "orders.csv", orders, ["error", "key", "line", "points", "observed_order"]))
    return files


def _frontier_chart(path: Path, rows, keys, costs, cost: str, error, label: str) -> Path:
    """Error against cost, every point grey, the Pareto front joined in red and labelled with its grid values."""
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(10, 6))
    axes.scatter(costs, error, color="tab:gray", label="points")
    front = pareto_front(costs, error)
    axes.plot(costs[front], error[front], "o-", color="tab:red", label="Pareto front")
    for i in front:
        text = ", ".join(f"{k.split('.')[-1]}={rows[i][k]}" for k in keys)
        note = axes.annotate(text, (costs[i], error[i]), fontsize=7, xytext=(4, 4), textcoords="offset points")
        note.set_in_layout(False)  # a long label must not shrink the axes
    _log_axes(axes)
    axes.margins(x=0.35)  # room for the labels of the front's cheapest and dearest points
    axes.set_xlabel(cost)
    axes.set_ylabel(label)
    axes.set_title(f"{label} against {cost}")
    axes.legend()
    return _save(figure, path)


def _convergence_chart(path: Path, rows, keys, numeric, error, label: str, orders: list[dict]) -> Path:
    """One panel per numeric key: the error against it, a line (and an observed order, added to ``orders``) per
    combination of the other keys under which it varies."""
    import matplotlib.pyplot as plt

    figure, panels = plt.subplots(1, len(numeric), figsize=(6 * len(numeric), 5), squeeze=False)
    for panel, key in zip(panels[0], numeric):
        others = [k for k in keys if k != key]
        groups: dict[tuple, list[int]] = {}
        for i, r in enumerate(rows):
            groups.setdefault(tuple(r[k] for k in others), []).append(i)
        for group, members in groups.items():
            x = np.array([_number(rows[i][key]) for i in members])
            y = error[members]
            if np.unique(x).size < 2:  # a single value of this key: no line, no order
                continue
            order = np.argsort(x)
            p = observed_order(x, y)
            name = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(others, group)) or "all"
            orders.append({"error": label, "key": key, "line": name, "points": len(members), "observed_order": p})
            panel.plot(x[order], y[order], "o-", label=f"{name}: order {p:.2f}")
        _log_axes(panel)
        panel.set_xlabel(key)
        panel.set_ylabel(label)
        panel.legend(fontsize=7)
    figure.suptitle(f"{label}: convergence")
    return _save(figure, path)


def _log_axes(axes) -> None:
    """Log–log axes; past a decade of x, no labels on the minor ticks (they overlap), within one they are all."""
    from matplotlib.ticker import NullFormatter

    axes.set_xscale("log")
    axes.set_yscale("log")
    low, high = axes.get_xlim()
    if high > 10.0 * low:
        axes.xaxis.set_minor_formatter(NullFormatter())


def _save(figure, path: Path) -> Path:
    import matplotlib.pyplot as plt

    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def command(args) -> int:
    files = chart(args.sweep, args.error, args.cost, args.out)
    for path in files:
        print(path)
    return 0
