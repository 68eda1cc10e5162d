"""A daemon thread that calls a source's ``poll(timeout)`` until it is stopped.

The serial FSR reader and the evdev mice read their devices this way when they are not
polled from a node timer. ``stopping`` is the event the thread waits on, so a poll that
sleeps (waiting to reconnect) wakes up at once when the thread is stopped.
"""

from __future__ import annotations

import threading
from collections.abc import Callable


class PollThread:
    """Runs ``poll(period_s)`` in a daemon thread between :meth:`start` and :meth:`stop`."""

    def __init__(self, poll: Callable[[float], object], name: str, period_s: float = 0.1) -> None:
        self._poll = poll
        self._name = name
        self._period_s = period_s
        self.stopping = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        """Start the thread (no-op when it runs)."""
        if self._thread is None:
            self.stopping.clear()
            self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while not self.stopping.is_set():
            self._poll(self._period_s)

    @property
    def alive(self) -> bool:
        """True while the thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask the thread to stop and wait for it (at most ``timeout_s``)."""
        self.stopping.set()
        if self._thread is not None:
            self._thread.join(timeout=timeout_s)
            self._thread = None
