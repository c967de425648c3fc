"""Errors the command line turns into one-line messages.

``SceneError`` is bad input (exit status 2): it always names the file and the key.
``SimulationError`` is a run that went wrong (unstable, diverged, escaped): it says what, where, and what to change.
"""

from __future__ import annotations


class TidemmpsError(Exception):
    """Base of every error that the command line reports as one line, without a traceback."""

    exit_status = 1


class SceneError(TidemmpsError):
    """A scene file that cannot be run: malformed TOML, unknown key, wrong type, impossible value, missing file."""

    exit_status = 2

    def __init__(self, file: str, key: str, message: str):
        self.file, self.key, self.message = str(file), key, message
        where = f"{self.file}: {key}" if key else self.file
        super().__init__(f"{where}: {message}")


class SimulationError(TidemmpsError):
    """A run that had to stop: NaN, particles escaping, solver divergence, unphysical state."""

    exit_status = 3
