"""``tidemmps view RUN``: open a run folder (or a ``.rrd``) in the rerun viewer; without a display, one line naming
the alternatives, exit 2."""

from __future__ import annotations

import subprocess

from tidemmps.errors import SceneError
from tidemmps.recorders.live_viewer import NO_DISPLAY, display_available, viewer_command


def command(args) -> int:
    path = args.run / "run.rrd" if args.run.is_dir() else args.run
    if not path.is_file():
        raise SceneError(str(path), "", "no recording here (expected a run folder or a .rrd file)")
    if not display_available():
        raise SceneError(str(path), "", f"cannot open a viewer: {NO_DISPLAY}")
    return subprocess.call(viewer_command(path=path))
