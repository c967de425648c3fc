"""``tidemmps view RUN``: open a run folder (or a ``.rrd``) in the rerun viewer."""

from __future__ import annotations

import subprocess
import sys

from tidemmps.errors import SceneError


def command(args) -> int:
    path = args.run / "run.rrd" if args.run.is_dir() else args.run
    if not path.is_file():
        raise SceneError(str(path), "", "no recording here (expected a run folder or a .rrd file)")
    return subprocess.call([sys.executable, "-m", "rerun", "--bind", "127.0.0.1", str(path)])
