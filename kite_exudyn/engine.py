"""The Exudyn engine, loaded where a flight is built (never at ``import kite_exudyn`` or ``import optim``).

Entry points: :func:`load_exudyn` (the ``exudyn`` module, its build chosen on first use), :func:`load_item_interface`
(``exudyn.itemInterface``), :class:`exudyn_quiet` (Exudyn's console output muted inside it).

Exudyn's build without range checks (``exudynCPPfast``, shipped in the wheel) runs the 40 s pumping flight 8-10 %
faster and gives the same trajectory to 4e-12 m (measured with ``EXUDYN_MODULE=fast`` against the regular build),
so it is the one loaded, unless the user chose (``sys.exudynFast``, or ``EXUDYN_MODULE`` in the environment) or
imported exudyn already. Exudyn announces the fast build with a print on stdout, which would break ``--json`` (one
JSON object on stdout), so that line is swallowed here.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys

__all__ = ["load_exudyn", "load_item_interface", "load_rigid_body_utilities", "exudyn_quiet"]


def load_exudyn():
    """The ``exudyn`` module; on the first call the fast build is chosen (module docstring), its note muted."""
    module = sys.modules.get("exudyn")
    if module is not None:
        return module
    if not hasattr(sys, "exudynFast") and not os.environ.get("EXUDYN_MODULE"):
        sys.exudynFast = True
    with contextlib.redirect_stdout(io.StringIO()):
        import exudyn
    return exudyn


def load_item_interface():
    """``exudyn.itemInterface`` (the item classes), with the build chosen by :func:`load_exudyn`."""
    load_exudyn()
    import exudyn.itemInterface as eii
    return eii


def load_rigid_body_utilities():
    """``exudyn.rigidBodyUtilities`` (Euler parameters of rotation matrices, ...), with the build chosen by
    :func:`load_exudyn` (importing it directly before that would load Exudyn's other build)."""
    load_exudyn()
    import exudyn.rigidBodyUtilities as rbu
    return rbu


class exudyn_quiet:
    """Context manager: Exudyn's console messages are muted (``exu.config.printToConsole`` off) inside it.

    Commands promise exactly one JSON object on stdout with ``--json``, and Exudyn prints solver banners and
    warnings to the console, so every solve runs inside this; the previous setting is restored on exit (nesting
    is fine).
    """

    def __enter__(self):
        exu = load_exudyn()
        self._saved = exu.config.printToConsole
        exu.config.printToConsole = False
        return self

    def __exit__(self, *exc):
        load_exudyn().config.printToConsole = self._saved
        return False
