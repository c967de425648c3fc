"""Errors the command line turns into one-line messages.

``SceneError`` is bad input (exit status 2): it always names the file and the key.
``SimulationError`` is a run that went wrong (unstable, diverged, escaped): it says what, where, and what to change.
"""

from __future__ import annotations

import unicodedata

# Characters a one-line message must not print raw: controls (newline, carriage return, escape), line and paragraph
# separators, format characters (bidirectional overrides) and lone surrogates (undecodable bytes of an argument).
_UNPRINTABLE = ("Cc", "Cf", "Zl", "Zp", "Cs")


def printable(text: str) -> str:
    """``text`` with every control, separator, format or surrogate character written as its escape (``\\n``,
    ``\\u2028``), so that a message stays one line whatever a scene file or ``--set`` put in a key or name."""
    if text.isprintable():
        return text
    return "".join(char.encode("unicode_escape", "backslashreplace").decode("ascii")
                   if unicodedata.category(char) in _UNPRINTABLE else char for char in text)


class TidemmpsError(Exception):
    """Base of every error that the command line reports as one line, without a traceback."""

    exit_status = 1


class SceneError(TidemmpsError):
    """A scene file that cannot be run: malformed TOML, unknown key, wrong type, impossible value, missing file."""

    exit_status = 2

    def __init__(self, file: str, key: str, message: str):
        self.file, self.key, self.message = str(file), key, message
        where = f"{printable(self.file)}: {printable(key)}" if key else printable(self.file)
        super().__init__(f"{where}: {printable(message)}")


class SimulationError(TidemmpsError):
    """A run that had to stop: NaN, particles escaping, solver divergence, unphysical state."""

    exit_status = 3


class OutputError(TidemmpsError):
    """A run whose files could not be written (disk full, folder gone): stopped, what was written kept."""

    exit_status = 3


class RunInterrupted(TidemmpsError):
    """A run stopped by Ctrl-C or SIGTERM after writing a checkpoint and closing its files; the message says how to
    resume. Exit status 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""

    def __init__(self, message: str, exit_status: int = 130):
        super().__init__(message)
        self.exit_status = exit_status
