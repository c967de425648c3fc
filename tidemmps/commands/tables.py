"""Rows of dicts as CSV files: the tables that ``tidemmps bench``, ``validate`` and ``chart`` write."""

from __future__ import annotations

import csv
from pathlib import Path


def write_csv(path: Path, rows: list[dict], columns: list[str] | None = None) -> Path:
    """Write ``rows`` (dicts with the same keys: ``columns``, by default the first row's, in its order) to ``path``
    with a header; return it."""
    with Path(path).open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns or rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return Path(path)
