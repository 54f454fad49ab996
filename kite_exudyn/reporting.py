"""How a caller follows and stops a long run: progress reporters on stderr and Ctrl-C as a stop request.

Entry points: :class:`ProgressBar` (one rewritten stderr line, once a second), :class:`ProgressLines` (one
labelled line every 10 s, for flights side by side in worker processes), :class:`StopOnSigint` (Ctrl-C sets a
flag the run polls, so it ends ``interrupted`` at the next sample with its files closed), :func:`warn`, :func:`progress` (one line).

The library's runs never print or install signal handlers themselves; the command layer (and any script)
builds these and passes them in, e.g. ``simulate(..., callbacks=FlightCallbacks(progress=ProgressBar(),
stop=stop))`` inside ``with StopOnSigint() as stop:``. All write to stderr only: stdout belongs to ``--json``.
"""

from __future__ import annotations

import signal
import sys
import threading

__all__ = ["ProgressBar", "ProgressLines", "StopOnSigint", "warn", "progress"]


def progress(message: str) -> None:
    """A progress line on stderr (never stdout)."""
    sys.stderr.write(message + "\n")
    sys.stderr.flush()


def warn(message: str, label: str | None = None) -> None:
    """One warning line on stderr (``label: message``)."""
    sys.stderr.write((f"{label}: " if label else "") + message + "\n")
    sys.stderr.flush()


def _rate_and_eta(t_s: float, duration_s: float, wall_s: float) -> tuple[float, float]:
    """(real-time factor, seconds of wall time left at that rate) of a flight at ``t_s`` of ``duration_s``."""
    rtf = t_s / max(wall_s, 1e-9)
    return rtf, (duration_s - t_s) / max(rtf, 1e-9)


class ProgressBar:
    """``progress(t_s, duration_s, wall_s)``: a ``[####----] t = 12.3/40 s  9.8x real time  ETA 3 s`` line on
    stderr, rewritten at most once per ``every_s`` of wall time; :meth:`close` ends the line."""

    def __init__(self, every_s: float = 1.0):
        self.every_s, self._next, self._open = every_s, 0.0, False

    def __call__(self, t_s: float, duration_s: float, wall_s: float) -> None:
        if wall_s < self._next:
            return
        self._next = wall_s + self.every_s
        rtf, eta = _rate_and_eta(t_s, duration_s, wall_s)
        n = int(30 * min(1.0, t_s / duration_s))
        sys.stderr.write(f"\r[{'#' * n}{'-' * (30 - n)}] t = {t_s:6.1f}/{duration_s:.0f} s  {rtf:5.2f}x real time  "
                         f"ETA {eta:5.0f} s")
        sys.stderr.flush()
        self._open = True

    def warning(self, message: str) -> None:
        """A warning on its own line, below the bar."""
        warn(("\n" if self._open else "") + message)
        self._open = False

    def close(self) -> None:
        if self._open:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self._open = False


class ProgressLines:
    """``progress(t_s, duration_s, wall_s)``: ``<label>: t = 12.3/40 s, 9.80x real time, ETA 3 s`` on stderr
    every ``every_s`` of wall time. Picklable: build it in the parent and send it to a worker process."""

    def __init__(self, label: str, every_s: float = 10.0):
        self.label, self.every_s, self._next = label, every_s, 0.0

    def __call__(self, t_s: float, duration_s: float, wall_s: float) -> None:
        if wall_s < self._next:
            return
        self._next = wall_s + self.every_s
        rtf, eta = _rate_and_eta(t_s, duration_s, wall_s)
        warn(f"t = {t_s:6.1f}/{duration_s:.0f} s, {rtf:4.2f}x real time, ETA {eta:4.0f} s", self.label)

    def warning(self, message: str) -> None:
        warn(message, self.label)


class StopOnSigint:
    """Context manager turning Ctrl-C (SIGINT) into a stop request: ``stop(t_s)`` is True once it was pressed.

    Installed only in the main thread (signal handlers cannot be set elsewhere; there ``stop`` stays False and
    Ctrl-C raises ``KeyboardInterrupt`` as usual). The previous handler is restored on exit. A second Ctrl-C
    while a run is stopping raises ``KeyboardInterrupt`` at once.
    """

    def __init__(self):
        self.requested = False
        self._old = None

    def __call__(self, t_s: float = 0.0) -> bool:
        return self.requested

    def _handler(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> "StopOnSigint":
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc) -> bool:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None
        return False
