"""Run folders: ``logs/<run-id>/`` with a time-sortable unique id, input copies and provenance.

Entry points: :class:`RunResult` (what every run returns: ``status``, ``message``, ``to_json``,
``raise_for_status``); :func:`new_run` -> :class:`RunDir` (``copy_model``, ``write_summary``); :func:`provenance`;
:func:`dumps` and :func:`write_json_atomic`, the project's one JSON writer and one atomic writer (the planner's
trajectory files use them too).
Every command that runs something (validate, optimize, simulate, run) makes one run folder,
copies its inputs into it, and writes ``summary.json`` atomically (write to a temporary file,
then rename), so a reader never sees a half-written summary.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import secrets
import shutil
import subprocess
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from .errors import RunFailed, RunFolderError, raise_for_status
from .params import model_to_dict

__all__ = ["RunResult", "RunDir", "new_run", "provenance", "dumps", "write_json_atomic", "package_versions", "git_revision",
           "check_logs_writable"]

_PACKAGES = ("kite-exudyn", "exudyn", "numpy", "scipy", "numba", "cvxpy", "clarabel", "rerun-sdk", "pyarrow", "dask",
             "distributed")



class RunResult:
    """What every run's result shares (a flight, a campaign, a validation, the main and crosswind jobs).

    A subclass holds ``summary`` (what its run folder's ``summary.json`` says, with ``status`` and ``message``)
    and may set :attr:`FAILURE`, the error :meth:`raise_for_status` raises for a status other than ``completed``
    or ``interrupted``.
    """

    #: the error of a run that ended neither completed nor interrupted
    FAILURE: type = RunFailed

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def message(self) -> str:
        return self.summary.get("message", "") or ""

    def to_json(self) -> dict:
        """The summary as a JSON-able dict (what ``--json`` prints)."""
        to_json = getattr(self.summary, "to_json", None)
        return to_json() if to_json is not None else dict(self.summary)

    def raise_for_status(self):
        """Self when the run completed; else raise :class:`~kite_exudyn.errors.Interrupted` or :attr:`FAILURE`,
        each carrying this result."""
        return raise_for_status(self, self.status, self.message, self.FAILURE)

def package_versions() -> dict[str, str]:
    """Installed versions of the packages a result depends on (``None`` if absent)."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_revision() -> str | None:
    """``git describe``-like revision of the source tree (with ``-dirty``), or None outside git."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                             timeout=5)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def provenance(model=None, seed: int | None = None) -> dict:
    """The reproducibility record every summary carries: seed, model hash, versions, git revision."""
    return {
        "seed": seed,
        "model_file": getattr(model, "source", None),
        "model_sha256": getattr(model, "sha256", None),
        "model_bases": [list(b) for b in getattr(model, "bases", ())],
        "package_versions": package_versions(),
        "git_revision": git_revision(),
    }


def _json_default(obj):
    import numpy as np
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "to_json"):
        return obj.to_json()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _clean(obj):
    """Non-finite floats -> None, so the output is strict JSON."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def dumps(obj, indent: int | None = 2) -> str:
    """The project's one JSON writer: strict JSON (numpy scalars and arrays allowed, NaN/inf -> null)."""
    return json.dumps(_clean(json.loads(json.dumps(obj, default=_json_default))), indent=indent, allow_nan=False)


def write_json_atomic(path: str | Path, obj, indent: int | None = 2) -> Path:
    """The project's one atomic writer: ``obj`` as JSON (:func:`dumps`) to a temporary file beside ``path``,
    then renamed over it, so a reader never sees a half-written file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(dumps(obj, indent) + "\n")
    os.replace(tmp, path)
    return path


@dataclass
class RunDir:
    """One run folder. ``path / 'summary.json'`` is the run's result; inputs are copied beside it."""

    run_id: str
    path: Path

    def file(self, name: str) -> Path:
        return self.path / name

    def copy_input(self, src: str | Path, name: str | None = None) -> Path:
        dst = self.path / (name or Path(src).name)
        shutil.copyfile(src, dst)
        return dst

    def copy_model(self, model) -> Path:
        """The run's model, beside its results: ``model.toml`` (a copy of the model file it was loaded from);
        for a file that inherits, also its bases (``model.base1.toml``, ...) and the merged parameters
        (``model.json``); for a model changed in code, ``model.json`` only. Returns the main file."""
        if not Path(model.source).is_file():
            return write_json_atomic(self.path / "model.json", model_to_dict(model), indent=1)
        main = self.copy_input(model.source, "model.toml")
        for k, (base, _) in enumerate(getattr(model, "bases", ()), start=1):
            self.copy_input(base, f"model.base{k}.toml")
        if getattr(model, "bases", ()):
            write_json_atomic(self.path / "model.json", model_to_dict(model), indent=1)
        return main

    def write_summary(self, summary: dict, name: str = "summary.json") -> Path:
        p = self.path / name
        write_json_atomic(p, summary)
        return p

    def read_summary(self, name: str = "summary.json") -> dict:
        return json.loads((self.path / name).read_text())


def check_logs_writable(logs_dir: str | Path) -> Path:
    """Create ``logs_dir`` if needed and prove it is writable, else raise :class:`RunFolderError`."""
    logs = Path(logs_dir)
    try:
        logs.mkdir(parents=True, exist_ok=True)
        probe = logs / f".write-test-{os.getpid()}"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise RunFolderError(f"--logs {str(logs)!r}: folder cannot be written ({exc.strerror or exc})") from None
    return logs


def new_run(logs_dir: str | Path = "logs", kind: str = "run", parent: RunDir | None = None) -> RunDir:
    """Make ``<logs_dir>/<run-id>/`` (or ``<parent>/<kind>/`` for a stage of a parent run).

    The run id is ``YYYYMMDDTHHMMSSZ-<kind>-<6 hex>``: sortable by start time, unique.
    """
    if parent is not None:
        path = parent.path / kind
        path.mkdir(parents=True, exist_ok=False)
        return RunDir(run_id=f"{parent.run_id}/{kind}", path=path)
    logs = check_logs_writable(logs_dir)
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    run_id = f"{stamp}-{kind}-{secrets.token_hex(3)}"
    path = logs / run_id
    path.mkdir(parents=False, exist_ok=False)
    return RunDir(run_id=run_id, path=path)
