"""The flight's recording written by a process of its own, fed batch by batch: rerun off the solver's path.

Entry points: :class:`RecorderClient` (the flight's side, the interface of
:class:`kite_exudyn.flight.recording.SimRecorder`: ``log_static``, ``log_planned_path``, ``add_samples``,
``flush``, ``pending``, ``close``) and :func:`serve` (the recorder process: ``python -m
kite_exudyn.flight.recorder_process``).

Why: in the flight's process the recording costs its share of a flight's wall time twice over: the rerun
SDK's import (about 0.4 s, more on a loaded host) and the first blueprint sit on the flight's start, and the
SDK's encoder and file-sink threads compete with the solver for the core it runs on. The client starts the
recorder process when the flight starts (its import and the static scene overlap the build and the solve),
pickles every batch that the flight hands over (the same arrays, read at the same flushes as in the flight's
process) into the process's stdin from a writer thread, so the solver never waits on a full pipe, and at the end closes the
pipe and waits for the file to be complete: :func:`kite_exudyn.flight.simulate` returns with
``recording.rrd`` written, as before.

Durability: ``channels.parquet`` (its parts) stays the flight's durable record, written by the flight's
process as before. The recorder process ignores Ctrl-C and ends its file (footer included) when its input
ends, however the flight ended: a flight killed with SIGKILL leaves a recording that holds every batch it
had handed over and passes ``rerun rrd verify`` (in-process, the footer was lost). A recorder process
that fails prints its error on the flight's stderr and leaves the flight (and its channels) alone.
"""

from __future__ import annotations

import math
import pickle
import queue
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Mapping

import numpy as np

from ..channels import CHANNELS, register_channel
from .recording import SimRecorder

__all__ = ["RecorderClient", "serve"]


class RecorderClient:
    """A :class:`kite_exudyn.flight.recording.SimRecorder` in a process of its own (module docstring): the
    constructor takes SimRecorder's arguments and starts the process."""

    def __init__(self, run_dir: str | Path, run_id: str, **recorder_kw):
        e = recorder_kw.get("exaggeration", 1.0)
        if not (math.isfinite(e) and e > 0):      # SimRecorder's own check, here so that it fails in the flight
            raise ValueError(f"SimRecorder exaggeration: expected a finite value > 0, got {e!r}")
        self._proc = subprocess.Popen([sys.executable, "-m", "kite_exudyn.flight.recorder_process"],
                                      stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, start_new_session=True)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._writer = threading.Thread(target=self._write, name="recorder-feed", daemon=True)
        self._writer.start()
        self._pending = 0
        self._buffer: list = []
        self._closed = False
        self.returncode: int | None = None
        # the channels as this process registered them (a script's own, e.g. an extend= probe's, included)
        specs = {n: (s.unit, s.description, s.group) for n, s in CHANNELS.items()}
        self._send("open", str(run_dir), run_id, recorder_kw, specs)

    def _write(self) -> None:
        """The writer thread: pickled messages into the process's stdin (blocks here, not in the flight)."""
        pipe = self._proc.stdin
        try:
            while True:
                blob = self._queue.get()
                if blob is None:
                    break
                pipe.write(blob)
                pipe.flush()
        except (BrokenPipeError, OSError):          # the process ended early: its error is on stderr already
            pass
        finally:
            try:
                pipe.close()
            except OSError:
                pass

    def _send(self, *msg) -> None:
        if not self._closed and self._writer.is_alive():
            self._queue.put(pickle.dumps(msg, protocol=pickle.HIGHEST_PROTOCOL))

    @property
    def pending(self) -> int:
        """Samples handed over since the last :meth:`flush`."""
        return self._pending

    def log_static(self, **kw) -> None:
        self._send("log_static", kw)

    def log_planned_path(self, points_m) -> None:
        self._send("log_planned_path", np.asarray(points_m, dtype=float))

    def add_samples(self, channels: Mapping[str, np.ndarray], scene: Mapping | None = None) -> None:
        """Buffer k samples (SimRecorder.add_samples' arguments, validated there); like SimRecorder, the arrays
        are read when :meth:`flush` hands them over, not here."""
        self._buffer.append((channels, scene))
        self._pending += int(np.asarray(channels["time_s"]).reshape(-1).shape[0])

    def _hand_over(self) -> None:
        for channels, scene in self._buffer:
            self._send("add_samples", dict(channels), dict(scene) if scene else None)
        self._buffer = []

    def flush(self) -> None:
        """Hand the buffered samples to the recorder, which sends them and flushes its file."""
        self._hand_over()
        self._send("flush")
        self._pending = 0

    def close(self, timeout_s: float = 600.0) -> None:
        """End the input and wait for the recording to be complete (idempotent)."""
        if self._closed:
            return
        self._hand_over()
        self._closed = True
        self._queue.put(None)
        self._writer.join()
        try:
            self.returncode = self._proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self.returncode = self._proc.wait()
        if self.returncode != 0:
            print(f"warning: the recorder process ended with status {self.returncode}: the recording may be "
                  f"incomplete (channels.parquet is complete)", file=sys.stderr)


def serve(stream=None) -> int:
    """The recorder process: read pickled messages from ``stream`` (default stdin) until it ends, drive a
    SimRecorder with them, close the recording. Returns the exit status."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the flight ends the recording (its input ends), not Ctrl-C
    stream = stream if stream is not None else sys.stdin.buffer
    rec = None
    try:
        while True:
            try:
                msg = pickle.load(stream)
            except EOFError:
                break
            except pickle.UnpicklingError:             # a flight killed while it wrote: keep what came whole
                break
            kind = msg[0]
            if kind == "open":
                run_dir, run_id, kw, specs = msg[1:]
                for name, spec in specs.items():       # the flight's channels the package does not register
                    if name not in CHANNELS:
                        register_channel(name, *spec)
                rec = SimRecorder(run_dir, run_id, **kw)
            elif kind == "log_static":
                rec.log_static(**msg[1])
            elif kind == "log_planned_path":
                rec.log_planned_path(msg[1])
            elif kind == "add_samples":
                rec.add_samples(msg[1], msg[2])
            elif kind == "flush":
                rec.flush()
    finally:
        if rec is not None:
            rec.close()
    return 0


if __name__ == "__main__":
    sys.exit(serve())
