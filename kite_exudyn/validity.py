"""Where the linear Rayleigh-Ritz wing holds during a flight: the linear-validity monitor.

Entry points: :class:`WingValidityMonitor` (built from an assembled system's wings; vectorised over samples:
:meth:`~WingValidityMonitor.deflection_and_slope`, :meth:`~WingValidityMonitor.wing_load_N`,
:meth:`~WingValidityMonitor.first_exceedance`), :func:`validity_summary` (the summary keys of a flight from its
channels), :func:`linear_limit_loads_N` (cached :func:`kite_exudyn.elastica.linear_limit_load_N` per wing),
:func:`linear_error_at` (how far the linear answer is off at a given deflection ratio),
:data:`LINEAR_DEFLECTION_RATIO`.

What is monitored (SPEC §3 is a linear, small-deflection Kirchhoff plate):

- ``wing_deflection_ratio``: the largest elastic deflection |w| over both wings' plates (a 9 x 9 grid that
  includes the free corners, :class:`kite_exudyn.plate.ValidityProbe`) divided by the clamp-to-free-edge length
  a (0.75 m for the paper's clamp, 3 m for the root clamp);
- ``wing_slope_rad``: the largest elastic slope, arctan |grad w|, over the same grid;
- ``wing_load_N``: the aerodynamic load across the plate (the component along the wing's plate normal, positive
  upward at rest) summed over a wing's three load points, of the wing with the larger |load|.

Threshold: a flight is in the linear range while the deflection ratio stays at or below
:data:`LINEAR_DEFLECTION_RATIO` = 0.1. Why 0.1: for every load pattern of the wing strips (a tip load, the root
clamp's three span-third loads, the paper clamp's quarter-chord line at 0.25 a and 0.75 a from the clamp) a linear
free-edge deflection of 0.1 a is at most ~1 % above the exact elastica (0.6-1.0 %), and the linear answer is 10 %
off only beyond ~0.33 a (tests/test_elastica.py, ``test_a_tenth_of_the_length_keeps_the_linear_answer_within_one_percent``).
The slope is reported, not used for the flag: a deflection of 0.1 a under a tip load is a free-edge slope of
0.15 rad (1.5 delta / a), so the two measures say the same for a cantilever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .checkpoint import RunningState
from .elastica import linear_cantilever_deflection, linear_error, linear_limit_load_N, wing_strip
from .plate import ValidityProbe

__all__ = ["LINEAR_DEFLECTION_RATIO", "WingValidityMonitor", "validity_summary", "ValidityTotals", "linear_limit_loads_N",
           "linear_error_at"]

#: Largest elastic deflection / clamp-to-free-edge length for which the linear wing is trusted (module docstring).
LINEAR_DEFLECTION_RATIO = 0.1


@lru_cache(maxsize=16)
def linear_limit_loads_N(model) -> dict[str, float]:
    """{side: N}: the load per wing at which the linear strip is 10 % off the exact elastica
    (:func:`kite_exudyn.elastica.linear_limit_load_N`, ~0.2 s per side), cached per (frozen, hashable) model."""
    return {side: linear_limit_load_N(model, side) for side in ("right", "left")}


@lru_cache(maxsize=16)
def _strip_patterns(model) -> tuple:
    """((stations, fractions, linear free-edge deflection / L per unit load parameter), ...) of both wings' strips."""
    out = []
    for side in ("right", "left"):
        st = wing_strip(model, side)
        out.append((st.stations, st.fractions,
                    linear_cantilever_deflection(1.0, 1.0, list(zip(st.stations, st.fractions)))))
    return tuple(out)


def linear_error_at(model, ratio: float) -> float:
    """How far the linear wing is off (delta_linear / delta_exact - 1, the larger of the two wings' load patterns)
    when its linear free-edge deflection is ``ratio`` of the clamp-to-free-edge length: the exact elastica of the
    wing's strip (:mod:`kite_exudyn.elastica`) at the load parameter that gives that linear deflection."""
    if not ratio > 0:
        return 0.0
    return max(linear_error(ratio / per, stations, fractions) for stations, fractions, per in _strip_patterns(model))


@dataclass(frozen=True)
class WingValidityMonitor:
    """The monitor of both wings (module docstring). ``WingValidityMonitor.of(ks)`` from a
    :class:`kite_exudyn.flight.assembly.KiteSystem`; ``threshold`` = :data:`LINEAR_DEFLECTION_RATIO`.

    ``probes[side]``: the wing's :class:`~kite_exudyn.plate.ValidityProbe`; ``normal_up[side]``: +1 when the
    wing frame's z is up at rest (root clamp), -1 when it is down (paper's clamp); ``lengths_m[side]``: a.
    """

    probes: dict
    normal_up: dict
    lengths_m: dict
    threshold: float = LINEAR_DEFLECTION_RATIO

    @classmethod
    def of(cls, ks, threshold: float = LINEAR_DEFLECTION_RATIO) -> "WingValidityMonitor":
        probes = {s: ValidityProbe.of(wb.plate) for s, wb in ks.wings.items()}
        return cls(probes, {s: float(wb.layout.normal_up) for s, wb in ks.wings.items()},
                   {s: float(p.length_m) for s, p in probes.items()}, float(threshold))

    def per_wing(self, qe: dict) -> dict:
        """{side: (ratio (T,), slope_rad (T,))} for modal histories ``qe[side]`` (T, N)."""
        return {s: self.probes[s].probe(np.atleast_2d(q)) for s, q in qe.items()}

    def deflection_and_slope(self, qe: dict) -> tuple[np.ndarray, np.ndarray]:
        """(ratio (T,), slope_rad (T,)): the larger of the two wings at each sample."""
        per = self.per_wing(qe)
        return (np.max([r for r, _ in per.values()], axis=0), np.max([s for _, s in per.values()], axis=0))

    def wing_load_N(self, C_aw: dict, forces_N: np.ndarray) -> np.ndarray:
        """(T,) the load across the plate of the wing with the larger |load| (N, positive upward at rest).

        ``C_aw[side]`` (T, 3, 3): wing-frame axes in F_a at each sample; ``forces_N`` (T, 10, 3): the ten load points'
        aerodynamic forces in F_a (points 0-2 the right wing, 3-5 the left, SPEC §5). Per wing:
        sum_k f_k . n_up with n_up = normal_up * (C_aw e_3).
        """
        F = np.asarray(forces_N, float)
        loads = []
        for side, sl in (("right", slice(0, 3)), ("left", slice(3, 6))):
            if side in C_aw:
                n_up = self.normal_up[side] * np.asarray(C_aw[side])[:, :, 2]
                loads.append(np.einsum("tkj,tj->t", F[:, sl, :], n_up))
        L = np.array(loads)
        return L[np.argmax(np.abs(L), axis=0), np.arange(L.shape[1])]

    def first_exceedance(self, t, ratio) -> int | None:
        """Index of the first sample whose deflection ratio exceeds the threshold, or None."""
        bad = np.flatnonzero(np.asarray(ratio) > self.threshold)
        return int(bad[0]) if bad.size else None

    def warning(self, t, ratio, qe: dict) -> str | None:
        """The one-line stderr warning for the first sample out of range in this batch, or None."""
        k = self.first_exceedance(t, ratio)
        if k is None:
            return None
        per = self.per_wing({s: np.atleast_2d(q)[k] for s, q in qe.items()})
        side = max(per, key=lambda s: float(per[s][0][0]))
        r = float(per[side][0][0])
        return (f"warning: the {side} wing's elastic deflection reached {r:.3g} of its {self.lengths_m[side]:g} m "
                f"clamp-to-free-edge length at t = {float(np.asarray(t)[k]):.2f} s, beyond the linear plate's range "
                f"(<= {self.threshold:g}); the flight continues, its wing results are outside linear theory")


def validity_summary(channels: dict, model, threshold: float = LINEAR_DEFLECTION_RATIO) -> dict:
    """The summary keys of a flight: ``max_wing_deflection_ratio``, ``max_wing_slope_rad``,
    ``linear_wing_valid`` (max ratio <= ``threshold``), ``linear_wing_threshold_ratio``, ``linear_wing_note``
    (empty when valid; else when and how far it left the range), ``linear_error_at_peak`` (how far the linear
    answer is off at the peak ratio, :func:`linear_error_at`), ``wing_clamp_to_free_edge_m`` (L),
    ``peak_wing_load_N`` (max |wing_load_N|) and
    ``linear_limit_load_N`` (the smaller of the two wings' 10 %-off loads, :func:`linear_limit_loads_N`).
    The monitor sees the channel samples (50 Hz): a peak between two samples (the wing's 21.6 Hz ringing in a
    start transient) can be higher. The same keys from running reductions: :class:`ValidityTotals`."""
    totals = ValidityTotals(threshold)
    totals.add(channels)
    return totals.summary(model)


class ValidityTotals(RunningState):
    """Running reductions of the monitor's channels, batch by batch (a flight keeps these, not the channels):
    the peak deflection ratio and its time, the first time above ``threshold``, the count above, the peak slope
    and the peak |wing load|. :meth:`summary` gives :func:`validity_summary`'s keys; :meth:`state` /
    :meth:`from_state` carry them through a checkpoint (JSON numbers)."""

    STATE = ("threshold", "n", "above", "r_max", "t_r_max", "t_first_above", "slope_max", "load_max")

    def __init__(self, threshold: float = LINEAR_DEFLECTION_RATIO):
        self.threshold = float(threshold)
        self.n = 0
        self.above = 0
        self.r_max = -math.inf
        self.t_r_max = math.nan
        self.t_first_above = None
        self.slope_max = -math.inf
        self.load_max = -math.inf

    def add(self, channels) -> None:
        t = np.asarray(channels.get("time_s", []), float)
        if not len(t):
            return
        ratio = np.asarray(channels["wing_deflection_ratio"], float)
        k = int(np.argmax(ratio))
        if ratio[k] > self.r_max:                      # the first sample of the peak, as argmax over the whole flight
            self.r_max, self.t_r_max = float(ratio[k]), float(t[k])
        above = ratio > self.threshold
        if self.t_first_above is None and above.any():
            self.t_first_above = float(t[int(np.flatnonzero(above)[0])])
        self.above += int(above.sum())
        self.n += len(t)
        self.slope_max = max(self.slope_max, float(np.max(channels["wing_slope_rad"])))
        self.load_max = max(self.load_max, float(np.max(np.abs(channels["wing_load_N"]))))

    def summary(self, model) -> dict:
        threshold = self.threshold
        common = {"linear_wing_threshold_ratio": threshold,
                  "wing_clamp_to_free_edge_m": float(model.wing.clamp_to_free_edge_m),
                  "linear_limit_load_N": min(linear_limit_loads_N(model).values())}
        if not self.n:
            return {"max_wing_deflection_ratio": None, "max_wing_slope_rad": None, "linear_wing_valid": None,
                    "linear_wing_threshold_ratio": threshold, "linear_wing_note": "no samples",
                    "linear_error_at_peak": None, "wing_clamp_to_free_edge_m": common["wing_clamp_to_free_edge_m"],
                    "peak_wing_load_N": None, "linear_limit_load_N": common["linear_limit_load_N"]}
        r_max = self.r_max
        valid = bool(r_max <= threshold)
        note = ""
        if not valid:
            note = (f"wing deflection exceeded {threshold:g} of the clamp-to-free-edge length from t = "
                    f"{self.t_first_above:.2f} s ({100 * self.above / self.n:.0f} % of the samples; peak {r_max:.3g} at "
                    f"t = {self.t_r_max:.2f} s, where the linear answer is {100 * linear_error_at(model, r_max):.3g} % "
                    "high): outside linear plate theory")
        return {"max_wing_deflection_ratio": r_max, "max_wing_slope_rad": self.slope_max,
                "linear_wing_valid": valid, "linear_wing_threshold_ratio": threshold, "linear_wing_note": note,
                "linear_error_at_peak": linear_error_at(model, r_max),
                "wing_clamp_to_free_edge_m": common["wing_clamp_to_free_edge_m"],
                "peak_wing_load_N": self.load_max, "linear_limit_load_N": common["linear_limit_load_N"]}
