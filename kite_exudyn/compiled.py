"""Compilation of the plain-number laws with numba (``jit``), shared by every law module.

Each physical law (strip aerodynamics, wind, tether, DCM PID, Euler-parameter kinematics) is written once
as a function of plain floats and tuples, decorated with :data:`jit`. The flight-load kernel
(:mod:`kite_exudyn.loads`) composes the compiled laws in one machine-code pass; the readable numpy front
ends of the law modules call the very same functions (compiled dispatchers accept Python floats), so there
is no second implementation to keep in step. ``cache=True`` stores the machine code beside the sources:
about 20 s to compile once per installation, well under a second to load afterwards.

Without numba (it is a declared dependency; this is only a fallback) ``jit`` is the identity and the
same code runs as plain Python, about 50x slower.
"""

from __future__ import annotations

__all__ = ["jit", "COMPILED"]

try:
    import numba as _numba
except ImportError:              # pragma: no cover - numba is a dependency
    _numba = None

COMPILED = _numba is not None

if COMPILED:
    jit = _numba.njit(cache=True)
else:                            # pragma: no cover
    def jit(function):
        return function
