"""Compilation of the plain-number laws with numba (``jit``), shared by every law module.

Each physical law (strip aerodynamics, wind, tether, DCM PID, Euler-parameter kinematics) is written once
as a function of plain floats and tuples, decorated with :data:`jit`. The flight-load kernel
(:mod:`kite_exudyn.flight.loads`) composes the compiled laws in one machine-code pass; the readable numpy front
ends of the law modules call the very same functions (compiled dispatchers accept Python floats), so there
is no second implementation to keep in step. ``cache=True`` stores the machine code beside the sources
(``__pycache__/numba-<key>``, the key a hash of the law modules' text, :func:`law_sources_key`): about 20 s
to compile once per version of the laws, well under a second to load afterwards.

Without numba (it is a declared dependency; this is only a fallback) ``jit`` is the identity and the
same code runs as plain Python, about 50x slower.
"""

from __future__ import annotations

__all__ = ["jit", "COMPILED", "law_sources_key"]

import hashlib
import os
from pathlib import Path

try:
    import numba as _numba
except ImportError:              # pragma: no cover - numba is a dependency
    _numba = None

COMPILED = _numba is not None

_PACKAGE = Path(__file__).resolve().parent


def law_sources_key(package: Path = _PACKAGE) -> str:
    """Hash (12 hex digits) of every module of ``package`` that compiles a law (its text holds ``jit``).

    numba's cache checks only the time stamp of the file that defines a function, not of the files whose
    functions it inlined: ``loads.load_pass`` inlines ``aero.point_load``, so after an edit of ``aero.py``
    alone (a ``git pull``, a merge) numba would load the old machine code of the load pass. Keying the cache
    folder on the text of all law modules makes any such edit compile afresh.
    """
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        text = path.read_bytes()
        if b"jit" in text:
            digest.update(path.relative_to(package).as_posix().encode() + b"\0" + text + b"\0")
    return digest.hexdigest()[:12]


def _cache_dir(key: str) -> Path:
    """``kite_exudyn/__pycache__/numba-<key>`` where writable (a checkout), else the user's cache folder."""
    for base in (_PACKAGE / "__pycache__", Path.home() / ".cache" / "kite_exudyn"):
        folder = base / f"numba-{key}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return folder
    return Path(os.environ.get("TMPDIR", "/tmp")) / f"kite_exudyn-numba-{key}"


if COMPILED:
    if not os.environ.get("NUMBA_CACHE_DIR"):      # a folder the user chose is theirs to manage
        _numba.config.CACHE_DIR = str(_cache_dir(law_sources_key()))
    jit = _numba.njit(cache=True)
else:                            # pragma: no cover
    def jit(function):
        return function
