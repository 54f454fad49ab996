"""Named layouts of the flat buffers that compiled (``jit``) kernels read and write.

Entry point: :class:`Layout` ``(name, *fields)``, each field ``(name, shape)`` in buffer order. A shape is a
tuple of sizes; its last entry may be a dimension name (a ``str``, e.g. ``"N"``) whose size is given when a
buffer is packed. From the one declaration the layout gives

- ``layout.start`` / ``layout.shape``: namedtuples of the offsets and shapes of the fields before the first
  sized field. numba freezes module-level tuples into the machine code, so a kernel that indexes
  ``buf[START.name + k]`` compiles to a constant offset, as a hand-written number did;
- ``layout.sized``: the names of the fields at run-time offsets (a sized field and everything after it);
  :meth:`Layout.offsets` gives their offsets for given dimensions, which the caller hands to the kernel
  (e.g. in an index array whose own layout lists them);
- :meth:`Layout.pack` (a dict of arrays -> one float buffer, every shape checked) and :meth:`Layout.views`
  (a buffer, or a stack of buffers with leading axes -> a dict of views), the Python side of the same
  layout.

A new quantity is one new field: its offset, its place in the packing and its view follow.
"""

from __future__ import annotations

from collections import namedtuple
from math import prod

import numpy as np

__all__ = ["Layout"]


class Layout:
    """A flat buffer's fields ``(name, shape)`` in order (module docstring)."""

    def __init__(self, name: str, *fields: tuple[str, tuple]):
        self.name = name
        self.fields = tuple((f, tuple(shape)) for f, shape in fields)
        names = [f for f, _ in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"Layout {name}: field names must be unique, got {names}")
        for f, shape in self.fields:
            if any(isinstance(d, str) for d in shape[:-1]):
                raise ValueError(f"Layout {name}.{f}: only the last size may be a dimension name, got {shape}")
        first = next((k for k, (_, s) in enumerate(self.fields) if s and isinstance(s[-1], str)), len(self.fields))
        fixed = self.fields[:first]
        starts, o = [], 0
        for _, shape in fixed:
            starts.append(o)
            o += prod(shape)
        #: offsets of the fields before the first sized one (compile-time constants in a kernel)
        self.start = namedtuple(f"{name}_start", [f for f, _ in fixed])(*starts)
        #: shapes of every field; a sized field's shape without its last (named) size
        self.shape = namedtuple(f"{name}_shape", names)(*(s[:-1] if s and isinstance(s[-1], str) else s
                                                           for _, s in self.fields))
        #: names of the fields at run-time offsets
        self.sized = tuple(f for f, _ in self.fields[first:])
        #: the size of the fixed part (the whole buffer when no field is sized)
        self.fixed_size = o

    def _resolve(self, dims: dict) -> list[tuple[str, int, tuple]]:
        rows, o = [], 0
        for f, shape in self.fields:
            if shape and isinstance(shape[-1], str):
                if shape[-1] not in dims:
                    raise ValueError(f"Layout {self.name}.{f}: dimension {shape[-1]!r} not given")
                shape = shape[:-1] + (int(dims[shape[-1]]),)
            rows.append((f, o, shape))
            o += prod(shape)
        return rows

    def size(self, **dims) -> int:
        """Number of entries of the buffer for these dimensions."""
        return sum(prod(s) for _, _, s in self._resolve(dims))

    def offsets(self, **dims) -> dict[str, int]:
        """Offset of every field for these dimensions."""
        return {f: o for f, o, _ in self._resolve(dims)}

    def pack(self, values: dict, dtype=float, **dims) -> np.ndarray:
        """One buffer holding ``values[name]`` of every field (each of the field's shape; a missing field is
        zero)."""
        unknown = set(values) - {f for f, _ in self.fields}
        if unknown:
            raise ValueError(f"Layout {self.name}: no field named {sorted(unknown)}")
        rows = self._resolve(dims)
        buf = np.zeros(sum(prod(s) for _, _, s in rows), dtype=dtype)
        for f, o, shape in rows:
            if f in values:
                a = np.asarray(values[f], dtype=dtype)
                if a.shape != shape:
                    raise ValueError(f"Layout {self.name}.{f}: shape must be {shape}, got {a.shape}")
                buf[o:o + prod(shape)] = a.ravel()
        return buf

    def views(self, buf, **dims) -> dict[str, np.ndarray]:
        """Views of every field into ``buf`` (its last axis the layout, leading axes kept: a stack of buffers
        gives stacks of fields); a field of shape () is a view of shape ``lead`` (use ``[()]`` for the value)."""
        lead = buf.shape[:-1]
        return {f: buf[..., o:o + prod(shape)].reshape(lead + shape) for f, o, shape in self._resolve(dims)}
