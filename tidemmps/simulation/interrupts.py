"""Ctrl-C and SIGTERM during a run: the first one asks the loop to stop after the current step (so that the run can
write a checkpoint and close its files), a second one stops at once (``KeyboardInterrupt``; the files are still
closed by whoever opened them). Once the run has begun closing its files (``closing``), signals are ignored until
that is done.

Handlers are installed only in the main thread (a Dask worker runs runs in threads, where Python allows none) and
the previous ones are put back on exit.
"""

from __future__ import annotations

import signal
import threading

SIGNALS = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}
EXIT_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}  # 128 + the signal number, the shells' convention


class Interrupts:
    """``with Interrupts(sim) as interrupts:`` … ``interrupts.received`` is the first signal's number, or ``None``."""

    def __init__(self, sim):
        self.sim = sim
        self.received: int | None = None
        self.closing = False  # set while the run closes its files: further signals are ignored until they are closed
        self._previous: dict[int, object] = {}

    @property
    def name(self) -> str:
        return SIGNALS.get(self.received, "")

    def _handle(self, signum, frame) -> None:
        if self.closing:
            return
        if self.received is not None:
            raise KeyboardInterrupt(f"second {SIGNALS.get(signum, signum)}: stopping at once")
        self.received = signum
        self.sim.request_stop(f"interrupted by {SIGNALS.get(signum, signum)}")

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        self._previous.clear()
