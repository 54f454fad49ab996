"""Checkpoints of a flight: the whole state at a chunk boundary, written atomically beside its channels.

Entry points: :class:`Checkpoint` (``meta`` JSON-able dict, ``arrays`` {name: ndarray}); :func:`write_checkpoint`
and :func:`read_checkpoint` (``<run_dir>/checkpoint.npz``); :class:`CheckpointError` (bad or mismatching
checkpoint: one line naming what does not match).

A checkpoint holds everything a flight needs to go on as if it had not stopped (:mod:`kite_exudyn.flight` writes
and reads it): Exudyn's system state (ODE2 coordinates and velocities, the ODE1 states: the 30 aerodynamic lag
states and the controller's integral; algebraic and data coordinates), the step counter and time, the running
totals of the summary (:class:`kite_exudyn.totals.FlightTotals`), the flush and recording counters, the wind's
place in its gust sequence, the wall time spent so far, and ``extra`` ({name: JSON-able}) for states other
features add (tracking, servos: :attr:`kite_exudyn.flight.flight.Flight.extra_states`). ``identity`` is what the flight is
(model hash, trajectory hash, seed, gusts, duration, step, cycles, chunk length): a resume checks it field by field.

The file is ``numpy.savez`` (a zip with CRC-32 per member) written to a temporary file, flushed to disk and renamed
over the previous checkpoint, so a kill at any moment leaves either the old or the new checkpoint, whole.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import RunFolderError

__all__ = ["CHECKPOINT_NAME", "FORMAT", "Checkpoint", "CheckpointError", "write_checkpoint", "read_checkpoint",
           "check_identity", "RunningState"]


class RunningState:
    """Base of the running reductions a checkpoint saves: ``STATE`` names their attributes, the first one the
    constructor's argument; :meth:`state` gives them as a dict, :meth:`from_state` rebuilds the object from it."""

    STATE: tuple[str, ...] = ()

    def state(self) -> dict:
        return {k: getattr(self, k) for k in self.STATE}

    @classmethod
    def from_state(cls, state: dict):
        out = cls(state[cls.STATE[0]])
        for k, v in state.items():
            setattr(out, k, v)
        return out

CHECKPOINT_NAME = "checkpoint.npz"
FORMAT = "kite_exudyn.checkpoint/1"


class CheckpointError(RunFolderError):
    """A checkpoint that is missing, unreadable or does not match the flight asked for (one-line message; exit
    status 2 at the command line)."""


@dataclass
class Checkpoint:
    """``meta``: JSON-able (``format``, ``identity``, ``step``, ``time_s``, ...); ``arrays``: named float arrays."""

    meta: dict
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


def write_checkpoint(run_dir: str | Path, ck: Checkpoint) -> Path:
    """Write ``<run_dir>/checkpoint.npz`` atomically (temporary file, fsync, rename)."""
    path = Path(run_dir) / CHECKPOINT_NAME
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    meta = dict(ck.meta, format=FORMAT)
    blob = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    with open(tmp, "wb") as f:
        np.savez(f, meta=blob, **{f"a_{k}": np.asarray(v) for k, v in ck.arrays.items()})
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_checkpoint(run_dir: str | Path) -> Checkpoint:
    """Read ``<run_dir>/checkpoint.npz``; :class:`CheckpointError` when it is missing or corrupt."""
    path = Path(run_dir) / CHECKPOINT_NAME
    if not path.is_file():
        raise CheckpointError(f"{run_dir}: no checkpoint ({CHECKPOINT_NAME}) in the folder")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}            # reading every member checks its CRC-32
        meta = json.loads(bytes(data.pop("meta")).decode())
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, UnicodeDecodeError) as exc:
        raise CheckpointError(f"{path}: corrupt checkpoint ({type(exc).__name__}: {exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CheckpointError(f"{path}: corrupt checkpoint (format {meta.get('format') if isinstance(meta, dict) else None!r}, "
                              f"expected {FORMAT!r})")
    return Checkpoint(meta, {k[2:]: v for k, v in data.items()})


def check_identity(ck: Checkpoint, identity: dict, where: str) -> None:
    """Raise :class:`CheckpointError` naming the first field of ``identity`` that differs from the checkpoint's."""
    saved = ck.meta.get("identity", {})
    for key, value in identity.items():
        if saved.get(key) != value:
            raise CheckpointError(f"{where}: {key} {value!r} does not match the checkpoint's {saved.get(key)!r}")
