"""Run folders: ``logs/<run-id>/`` with a time-sortable unique id, input copies and provenance.

Entry points: :func:`new_run` -> :class:`RunDir`; :func:`provenance`; :func:`write_json_atomic`.
Every command that runs something (validate, optimize, simulate, run) makes one run folder,
copies its inputs into it, and writes ``summary.json`` atomically (write to a temporary file,
then rename), so a reader never sees a half-written summary.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import secrets
import shutil
import subprocess
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

__all__ = ["RunDir", "new_run", "provenance", "write_json_atomic", "package_versions", "git_revision"]

_PACKAGES = ("kite-exudyn", "exudyn", "numpy", "scipy", "cvxpy", "clarabel", "rerun-sdk", "pyarrow")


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
        "package_versions": package_versions(),
        "git_revision": git_revision(),
    }


def write_json_atomic(path: Path, obj: dict) -> None:
    """Write ``obj`` as JSON to ``path`` via a temporary file and an atomic rename."""
    from .cli import dumps
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(dumps(obj) + "\n")
    os.replace(tmp, path)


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

    def write_summary(self, summary: dict, name: str = "summary.json") -> Path:
        p = self.path / name
        write_json_atomic(p, summary)
        return p

    def read_summary(self, name: str = "summary.json") -> dict:
        return json.loads((self.path / name).read_text())


def check_logs_writable(logs_dir: str | Path) -> Path:
    """Create ``logs_dir`` if needed and prove it is writable, else raise UsageError (exit 2)."""
    from .cli import UsageError
    logs = Path(logs_dir)
    try:
        logs.mkdir(parents=True, exist_ok=True)
        probe = logs / f".write-test-{os.getpid()}"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise UsageError(f"--logs {str(logs)!r}: folder cannot be written ({exc.strerror or exc})") from None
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
