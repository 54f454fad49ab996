"""Closure of repeated pumping cycles: does the kite come back where it started, with the same energy?

Entry points: :func:`cycle_closure` (channels of a flight -> per-cycle start/end tether length, fuselage position
and energy, and the closure summary), :data:`CLOSURE_TOLERANCE` (the tolerance ``closed_cycles`` counts with).

The paper's claim for its flown cycles is that the kite "does approximately return to its starting location ...
while harvesting roughly the same amount of energy per cycle" (§V-C). A cycle c runs over [c P, (c + 1) P]
(P the cycle period); its boundary values are the channels interpolated linearly at the boundary time, so a
sample that falls on a boundary is counted once, in the energy of both neighbouring cycles' differences
(E_c = e(t_{c+1}) - e(t_c): the per-cycle energies sum to the flight's energy exactly). Per cycle:

- ``cycle_tether_change_m``: tether length at its end minus at its start (m; positive = paid out net);
- ``cycle_end_offset_m``: distance of the fuselage at the cycle's end from the flight's initial position (m);
- ``cycle_end_tether_offset_m``: tether length at the cycle's end minus the flight's initial length (m);
- ``closed_cycles``: how many cycle ends lie within :data:`CLOSURE_TOLERANCE` of the start (tether length within
  5 m of the initial, fuselage within 10 m of its initial position: the issue's closure targets, the size of the
  paper's terminal box).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CLOSURE_TOLERANCE", "cycle_closure", "cycle_bounds", "closure_at_bounds", "energy_trend"]

#: the tolerance of ``closed_cycles``: tether length within 5 m of the initial, fuselage within 10 m of its start
CLOSURE_TOLERANCE = {"tether_length_m": 5.0, "position_m": 10.0}


def energy_trend(energies) -> float | None:
    """energy_trend(E_c) -> slope of a least-squares line through the per-cycle energies, as a fraction of their
    mean per cycle (None for fewer than 2 cycles or a zero mean): 0 means no trend."""
    e = np.asarray(energies, dtype=float)
    if e.size < 2 or not np.all(np.isfinite(e)) or np.mean(e) == 0.0:
        return None
    slope = np.polyfit(np.arange(e.size, dtype=float), e, 1)[0]
    return float(slope / np.mean(e))


def cycle_closure(t, tether_length_m, position_m, e_net_J, cycle_s: float, tolerance: dict | None = None) -> dict:
    """cycle_closure(t[n], tether_length_m[n], position_m[n, 3], e_net_J[n], cycle_s) -> dict (module docstring).

    ``t`` the sample times (s, increasing), ``tether_length_m`` the paid-out tether length, ``position_m`` the
    fuselage position in F_a (m), ``e_net_J`` the running net energy (J), ``cycle_s`` the cycle period (s). A last,
    incomplete cycle is included (ended at the last sample). Keys: ``cycle_energy_J``, ``cycle_tether_change_m``,
    ``cycle_end_offset_m``, ``cycle_end_tether_offset_m``, ``closed_cycles``, ``closure_tolerance``, ``cycles``
    (one dict per cycle: start/end time, tether length, position, energy), ``energy_trend_per_cycle`` (see
    :func:`energy_trend`).
    """
    t = np.asarray(t, dtype=float)
    L = np.asarray(tether_length_m, dtype=float)
    r = np.asarray(position_m, dtype=float).reshape(len(t), -1)
    e = np.asarray(e_net_J, dtype=float)
    if len(t) < 2 or not cycle_s > 0:
        return closure_at_bounds([], [], [], [], tolerance)
    bounds = cycle_bounds(t[0], t[-1], cycle_s)

    def at(tb, v):
        return float(np.interp(tb, t, v))

    return closure_at_bounds(bounds, [at(b, L) for b in bounds],
                             [np.array([at(b, r[:, k]) for k in range(r.shape[1])]) for b in bounds],
                             [at(b, e) for b in bounds], tolerance)


def cycle_bounds(t_start_s: float, t_end_s: float, cycle_s: float) -> list[float]:
    """The cycle boundaries of a flight sampled over [t_start_s, t_end_s] (s): t_start + c P, the last one the
    flight's end (a last, incomplete cycle ends there)."""
    n = max(1, int(math.ceil((t_end_s - t_start_s) / cycle_s - 1e-9)))
    return [min(t_start_s + c * cycle_s, t_end_s) for c in range(n + 1)]


def closure_at_bounds(bounds, tether_length_m, position_m, e_net_J, tolerance: dict | None = None) -> dict:
    """:func:`cycle_closure`'s dict from the values at the cycle boundaries (:func:`cycle_bounds`): tether length,
    fuselage position (3,) and running net energy at each (a flight's running totals keep them,
    :class:`kite_exudyn.totals.FlightTotals`). Fewer than two boundaries: no cycles."""
    tol = dict(CLOSURE_TOLERANCE if tolerance is None else tolerance)
    out = {"cycle_energy_J": [], "cycle_tether_change_m": [], "cycle_end_offset_m": [],
           "cycle_end_tether_offset_m": [], "closed_cycles": 0, "closure_tolerance": tol, "cycles": [],
           "energy_trend_per_cycle": None}
    if len(bounds) < 2:
        return out
    L0, r0 = tether_length_m[0], np.asarray(position_m[0], float)
    closed = 0
    for c in range(len(bounds) - 1):
        a, b = bounds[c], bounds[c + 1]
        ra, rb = np.asarray(position_m[c], float), np.asarray(position_m[c + 1], float)
        rec = {"cycle": c + 1, "start_s": a, "end_s": b, "tether_length_start_m": tether_length_m[c],
               "tether_length_end_m": tether_length_m[c + 1], "position_start_m": ra.tolist(),
               "position_end_m": rb.tolist(), "energy_J": e_net_J[c + 1] - e_net_J[c]}
        off = float(np.linalg.norm(rb - r0))
        dL = rec["tether_length_end_m"] - L0
        ok = abs(dL) <= tol["tether_length_m"] and off <= tol["position_m"]
        rec.update(end_offset_m=off, end_tether_offset_m=dL, closed=bool(ok))
        closed += int(ok)
        out["cycles"].append(rec)
        out["cycle_energy_J"].append(rec["energy_J"])
        out["cycle_tether_change_m"].append(rec["tether_length_end_m"] - rec["tether_length_start_m"])
        out["cycle_end_offset_m"].append(off)
        out["cycle_end_tether_offset_m"].append(dL)
    out["closed_cycles"] = closed
    out["energy_trend_per_cycle"] = energy_trend(out["cycle_energy_J"])
    return out
