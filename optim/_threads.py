"""Single-threaded BLAS for the planner's small dense algebra (best effort, no dependency).

The planner's matrices are small (at most a few hundred rows); OpenBLAS threads only add contention
on a 2-core machine (measured: eigh of an 82 x 82 matrix 3 ms with one thread, 12 ms with two under
load). :func:`single_threaded_blas` sets numpy's bundled OpenBLAS to one thread for the duration of
a ``with`` block and restores the previous count; where that library cannot be found it does nothing.
Worker processes get ``OPENBLAS_NUM_THREADS=1`` in their environment instead (:data:`WORKER_ENV`).
"""

from __future__ import annotations

import contextlib
import ctypes
import glob
import os

WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

_lib = None
_searched = False


def _openblas():
    global _lib, _searched
    if _searched:
        return _lib
    _searched = True
    try:
        import numpy
        libdir = os.path.join(os.path.dirname(os.path.dirname(numpy.__file__)), "numpy.libs")
        for path in glob.glob(os.path.join(libdir, "libscipy_openblas*")) + glob.glob(os.path.join(libdir, "libopenblas*")):
            lib = ctypes.CDLL(path)
            for get, put in (("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
                             ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
                             ("openblas_get_num_threads", "openblas_set_num_threads")):
                if hasattr(lib, get) and hasattr(lib, put):
                    _lib = (getattr(lib, get), getattr(lib, put))
                    _lib[1].argtypes = [ctypes.c_int]
                    return _lib
    except OSError:
        _lib = None
    return _lib


@contextlib.contextmanager
def single_threaded_blas():
    """with single_threaded_blas(): ... -- numpy's OpenBLAS on one thread inside the block."""
    lib = _openblas()
    if lib is None:
        yield
        return
    before = int(lib[0]())
    lib[1](1)
    try:
        yield
    finally:
        lib[1](max(1, before))
