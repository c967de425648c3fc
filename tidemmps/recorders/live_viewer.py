"""A rerun viewer for ``tidemmps run --live`` and ``tidemmps view``: is there a display, is a viewer listening, and
starting one (a ``python -m rerun`` process bound to loopback) when none is.

The viewer is started as a process, not with ``rr.spawn``: spawning binds every interface and, on a machine
without a display, costs ~18 s before it fails (docs/output.md). Nothing here imports ``rerun``.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

DEFAULT_PORT = 9876
VIEWER_START_TIMEOUT_S = 20.0  # a cold viewer start (shader compile) takes a few seconds
NO_DISPLAY = ("there is no display here (DISPLAY and WAYLAND_DISPLAY are unset): render a picture with "
              "'rerun --headless --bind 127.0.0.1 --screenshot-to OUT.png RUN.rrd', copy run.rrd to a machine with a "
              "display and open it there with 'tidemmps view', or watch a run as it goes there with "
              "'tidemmps run --live'")


def display_available() -> bool:
    """Whether a window can open: always on macOS and Windows; on other systems when DISPLAY or WAYLAND_DISPLAY is
    set."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def listening(port: int = DEFAULT_PORT, host: str = "127.0.0.1", timeout: float = 0.2) -> bool:
    """Whether something accepts TCP connections on host:port within ``timeout`` seconds."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def viewer_command(port: int | None = None, path: Path | None = None) -> list[str]:
    """The rerun viewer of this Python environment, bound to loopback; on ``port`` (a viewer to stream to) or
    opening ``path``."""
    command = [sys.executable, "-m", "rerun", "--bind", "127.0.0.1"]
    if port is not None:
        command += ["--port", str(port)]
    if path is not None:
        command.append(str(path))
    return command


def start_viewer(port: int = DEFAULT_PORT, timeout: float = VIEWER_START_TIMEOUT_S) -> str | None:
    """Make sure a viewer listens on 127.0.0.1:``port``: none is needed if one does; else start one when there is a
    display and wait for it. Returns ``None`` when a viewer listens, else why not (one line)."""
    if listening(port):
        return None
    if not display_available():
        return NO_DISPLAY
    try:
        process = subprocess.Popen(viewer_command(port), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                   start_new_session=True)
    except OSError as exc:
        return f"could not start the rerun viewer ({exc})"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if listening(port):
            return None
        if process.poll() is not None:
            return f"the rerun viewer exited at once (status {process.returncode})"
        time.sleep(0.2)
    return f"the rerun viewer did not listen on port {port} within {timeout:g} s"
