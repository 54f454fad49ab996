"""Where the attached-flow lift model holds during a flight: the angle-of-attack monitor.

Entry points: :data:`SURFACE_GROUPS` (surface group -> its load points), :func:`time_beyond_s` (how long a sampled
magnitude stays above a limit), :func:`attached_flow_summary` (the summary keys of a flight from its channels),
:func:`alpha_warning` (the one-line stderr warning of the first sample beyond the range).

What is monitored: the geometric angle of attack alpha at the quarter chord of every load point (SPEC §5; the
channels ``alpha_<point>_rad``, in (-pi, pi]), grouped by surface: the wings (six strips), the stabilisers (two
tail halves), the fin and the fuselage. The paper's lift C_L = C_La alpha with Theodorsen's lag is attached,
unseparated flow; its planner trusts it for |alpha| <= 20 deg (``optimisation.alpha_max_rad``). A flight is in
that range while every surface's |alpha| stays at or below ``aerodynamics.alpha_attached_max_rad`` (default the
paper's 20 deg). Beyond it the linear law keeps growing (``stall = "none"``) or the Kirchhoff stall law takes over
(``stall = "kirchhoff"``, :func:`kite_exudyn.aero.stall_law`); either way the result is flagged: lift beyond the
attached range is a model, not the paper's.

The monitor sees the channel samples (50 Hz) and interpolates linearly between them for the time beyond the range.
"""

from __future__ import annotations

import math

import numpy as np

from .aero import LOAD_POINT_NAMES

__all__ = ["SURFACE_GROUPS", "time_beyond_s", "group_alpha_magnitude", "attached_flow_summary", "attached_flow_keys",
           "alpha_warning"]

#: The surface groups of the monitor and their load points (kite_exudyn.aero.LOAD_POINT_NAMES).
SURFACE_GROUPS: dict[str, tuple[str, ...]] = {
    "wings": LOAD_POINT_NAMES[:6],
    "stabilisers": ("htail_r", "htail_l"),
    "fin": ("fin",),
    "fuselage": ("fuselage",),
}


def group_alpha_magnitude(channels: dict) -> dict[str, np.ndarray]:
    """{group: (T,) largest |alpha| (rad) over the group's load points at each sample} from the
    ``alpha_<point>_rad`` channels (groups whose channels are absent are left out)."""
    out = {}
    for group, points in SURFACE_GROUPS.items():
        cols = [np.abs(np.asarray(channels[f"alpha_{p}_rad"], float)) for p in points if f"alpha_{p}_rad" in channels]
        if cols:
            out[group] = np.max(cols, axis=0)
    return out


def time_beyond_s(t, magnitude, limit: float) -> float:
    """Time (s) during which ``magnitude`` (sampled at ``t``, linear between samples) is above ``limit``.

    Per interval [t_k, t_k+1] with g = magnitude - limit linear in between: the whole interval when g > 0 at both
    ends, none when g <= 0 at both, else the part on the positive side of the crossing, g+ / (g+ - g-) of it.
    Exact for a piecewise-linear magnitude with its corners at the samples."""
    t = np.asarray(t, float)
    g = np.asarray(magnitude, float) - float(limit)
    if t.size < 2:
        return 0.0
    dt = np.diff(t)
    g0, g1 = g[:-1], g[1:]
    both = (g0 > 0) & (g1 > 0)
    cross = (g0 > 0) != (g1 > 0)
    gp, gn = np.maximum(g0, g1), np.minimum(g0, g1)
    frac = np.where(cross, gp / np.where(cross, gp - gn, 1.0), 0.0)
    return float(np.sum(dt[both]) + np.sum(dt * frac))


def attached_flow_summary(channels: dict, model) -> dict:
    """The summary keys of a flight: ``max_alpha_rad`` ({group: largest |alpha|, rad}), ``alpha_beyond_range_s``
    (time any surface spends beyond the range), ``alpha_beyond_range_by_group_s`` ({group: s}),
    ``attached_flow_valid`` (no sample beyond), ``alpha_attached_max_rad`` (the limit), ``attached_flow_note``
    (empty when valid; else which surface left the range, when, and its peak) and ``stall`` (the stall model).
    The same keys from running reductions batch by batch: :class:`kite_exudyn.totals.AttachedFlowTotals`."""
    limit = float(model.aerodynamics.alpha_attached_max_rad)
    t = np.asarray(channels.get("time_s", []), float)
    mags = group_alpha_magnitude(channels) if len(t) else {}
    if not mags:
        return attached_flow_keys(model, None, None, None, None)
    worst = np.max(list(mags.values()), axis=0)
    first = None
    if worst.max() > limit:
        k = int(np.flatnonzero(worst > limit)[0])
        first = (float(t[k]), next(g for g, m in mags.items() if m[k] > limit))
    return attached_flow_keys(model, {g: float(m.max()) for g, m in mags.items()},
                              {g: time_beyond_s(t, m, limit) for g, m in mags.items()}, time_beyond_s(t, worst, limit),
                              first)


def attached_flow_keys(model, peak: dict | None, by_group: dict | None, beyond_s: float | None,
                       first: tuple[float, str] | None) -> dict:
    """:func:`attached_flow_summary`'s keys from its reductions: ``peak`` and ``by_group`` ({group: largest |alpha|
    rad, time beyond s}; None: no samples), ``beyond_s`` (time any surface is beyond), ``first`` ((t, group) of the
    first sample beyond, or None)."""
    a = model.aerodynamics
    limit = float(a.alpha_attached_max_rad)
    base = {"alpha_attached_max_rad": limit, "stall": a.stall}
    if not peak:
        return {"max_alpha_rad": None, "alpha_beyond_range_s": None, "alpha_beyond_range_by_group_s": None,
                "attached_flow_valid": None, "attached_flow_note": "no samples", **base}
    valid = bool(max(peak.values()) <= limit)
    note = ""
    if not valid:
        top = max(peak, key=peak.get)
        note = (f"{first[1]} beyond |alpha| = {math.degrees(limit):.4g} deg from t = {first[0]:.2f} s; "
                f"{beyond_s:.3g} s beyond in all, peak {math.degrees(peak[top]):.1f} deg "
                f"({top}): " + ("outside the attached-flow (linear lift) model" if a.stall == "none" else
                                f"lift from the {a.stall} stall model there"))
    return {"max_alpha_rad": peak, "alpha_beyond_range_s": beyond_s, "alpha_beyond_range_by_group_s": by_group,
            "attached_flow_valid": valid, "attached_flow_note": note, **base}


def alpha_warning(t, channels: dict, limit: float, stall: str = "none") -> str | None:
    """The one-line stderr warning for the first sample of this batch with a surface beyond ``limit``, or None."""
    mags = group_alpha_magnitude(channels)
    if not mags or not len(np.asarray(t)):
        return None
    worst = np.max(list(mags.values()), axis=0)
    bad = np.flatnonzero(worst > limit)
    if not bad.size:
        return None
    k = int(bad[0])
    g = max(mags, key=lambda name: mags[name][k])
    then = ("its lift is outside the linear attached-flow model (aerodynamics.stall = \"none\")"
            if stall == "none" else f"its lift comes from the {stall} stall model")
    return (f"warning: the angle of attack of the {g} reached {math.degrees(float(mags[g][k])):.1f} deg at "
            f"t = {float(np.asarray(t)[k]):.2f} s, beyond the attached-flow range (|alpha| <= {math.degrees(limit):.4g} "
            f"deg, aerodynamics.alpha_attached_max_rad); the flight continues, {then}")
