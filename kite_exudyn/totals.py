"""Running totals of a flight: what its summary needs, kept batch by batch instead of the channels.

Entry point: :class:`FlightTotals` (``add(columns)`` per channel batch; ``per_cycle_J(t_end)``; ``state()`` /
``from_state()`` for a checkpoint). A flight of any length keeps these few numbers plus one record per cycle, so
its memory does not grow with its duration; the channels themselves stream to ``channels.parquet``.

Every total equals what the same reduction over the whole channel record gives: maxima and minima are exact;
the energy at a cycle boundary is ``numpy.interp`` between the two samples around it (the same two samples as an
interpolation over the whole record, so the same number); the last row continues the running energy integrals
across batches (:data:`kite_exudyn.flight.sampler.ENERGIES`).
"""

from __future__ import annotations

import math

import numpy as np

from .attached_flow import attached_flow_keys, group_alpha_magnitude, time_beyond_s
from .checkpoint import RunningState
from .validity import LINEAR_DEFLECTION_RATIO, ValidityTotals

__all__ = ["FlightTotals", "AttachedFlowTotals", "WING_ALPHA"]

#: the wing load points whose angle of attack makes the summary's alpha_wing_range_rad
WING_ALPHA = ("alpha_wing_r1_rad", "alpha_wing_r2_rad", "alpha_wing_r3_rad")


class AttachedFlowTotals(RunningState):
    """Running reductions of the angle-of-attack monitor (:mod:`kite_exudyn.attached_flow`) batch by batch:
    per surface group the largest |alpha| and the time beyond ``limit_rad`` (each batch's intervals start at the
    previous batch's last sample, so every interval is counted once), the time any surface is beyond, the first
    sample beyond. :meth:`summary` gives :func:`kite_exudyn.attached_flow.attached_flow_summary`'s keys."""

    STATE = ("limit_rad", "peak", "by_group", "beyond_s", "first", "last")

    def __init__(self, limit_rad: float):
        self.limit_rad = float(limit_rad)
        self.peak: dict[str, float] = {}
        self.by_group: dict[str, float] = {}
        self.beyond_s = 0.0
        self.first: list | None = None
        self.last: dict[str, float] | None = None          # the last sample: time_s and each group's |alpha|

    def add(self, cols) -> None:
        t = np.asarray(cols["time_s"], float)
        mags = group_alpha_magnitude(cols) if len(t) else {}
        if not mags:
            return
        lim = self.limit_rad
        worst = np.max(list(mags.values()), axis=0)
        if self.first is None and worst.max() > lim:
            k = int(np.flatnonzero(worst > lim)[0])
            self.first = [float(t[k]), next(g for g, m in mags.items() if m[k] > lim)]
        prev = self.last
        tt = t if prev is None else np.r_[prev["time_s"], t]
        for g, m in mags.items():
            mm = m if prev is None else np.r_[prev[g], m]
            self.peak[g] = max(self.peak.get(g, -math.inf), float(m.max()))
            self.by_group[g] = self.by_group.get(g, 0.0) + time_beyond_s(tt, mm, lim)
        ww = worst if prev is None else np.r_[max(prev[g] for g in mags), worst]
        self.beyond_s += time_beyond_s(tt, ww, lim)
        self.last = {"time_s": float(t[-1]), **{g: float(m[-1]) for g, m in mags.items()}}

    def summary(self, model) -> dict:
        if not self.peak:
            return attached_flow_keys(model, None, None, None, None)
        return attached_flow_keys(model, dict(self.peak), dict(self.by_group), self.beyond_s,
                                  tuple(self.first) if self.first else None)


class FlightTotals:
    """Running reductions of a flight's channels (``cycle_s``: the period the net energy is split at, s).

    Attributes: ``samples``; ``last`` (the last row, {channel: float}, or None); ``peak_tension_N``;
    ``tip_range_m`` and ``alpha_range_rad`` ([min, max]); ``boundary_e_J`` (e_net_J at t = c x cycle_s for every
    boundary reached); ``validity`` (:class:`kite_exudyn.validity.ValidityTotals`); ``attached_flow``
    (:class:`AttachedFlowTotals`, with the model's ``alpha_limit_rad``).
    """

    def __init__(self, cycle_s: float, threshold: float = LINEAR_DEFLECTION_RATIO, alpha_limit_rad: float = math.inf):
        self.cycle_s = float(cycle_s)
        self.attached_flow = AttachedFlowTotals(alpha_limit_rad)
        self.samples = 0
        self.last: dict[str, float] | None = None
        self.peak_tension_N = -math.inf
        self.tip_range_m = [math.inf, -math.inf]
        self.alpha_range_rad = [math.inf, -math.inf]
        self.boundary_e_J: list[float] = []
        self.validity = ValidityTotals(threshold)
        self.attitude_error_sq_rad2 = 0.0            # sum of attitude_error_rad^2 over the samples

    @property
    def t_s(self) -> float:
        """Simulated time of the last sample (0 before any)."""
        return self.last["time_s"] if self.last else 0.0

    def add(self, cols) -> None:
        """Take one batch of channel columns (``time_s`` ascending, continuing the previous batch)."""
        t = np.asarray(cols["time_s"], float)
        if not len(t):
            return
        e = np.asarray(cols["e_net_J"], float)
        tt, ee = (t, e) if self.last is None else (np.r_[self.last["time_s"], t], np.r_[self.last["e_net_J"], e])
        c = len(self.boundary_e_J)
        while c * self.cycle_s <= tt[-1]:
            self.boundary_e_J.append(float(np.interp(c * self.cycle_s, tt, ee)))
            c += 1
        self.samples += len(t)
        self.peak_tension_N = max(self.peak_tension_N, float(np.max(cols["tension_N"])))
        tip = np.asarray(cols["wingtip_deflection_m"])
        self.tip_range_m = [min(self.tip_range_m[0], float(tip.min())), max(self.tip_range_m[1], float(tip.max()))]
        self.alpha_range_rad = [min(self.alpha_range_rad[0], min(float(np.min(cols[a])) for a in WING_ALPHA)),
                                max(self.alpha_range_rad[1], max(float(np.max(cols[a])) for a in WING_ALPHA))]
        self.validity.add(cols)
        self.attached_flow.add(cols)
        if "attitude_error_rad" in cols:
            self.attitude_error_sq_rad2 += float(np.sum(np.square(cols["attitude_error_rad"])))
        self.last = {k: float(v[-1]) for k, v in cols.items()}

    def per_cycle_J(self) -> list[float]:
        """Net energy of every cycle begun (J): e_net_J at the end of the cycle (or of the flight) minus at its
        start; the flight's last cycle may be partial."""
        if self.last is None:
            return []
        t_end = self.last["time_s"]
        n = int(math.ceil(t_end / self.cycle_s - 1e-9))
        ends = [self.boundary_e_J[c] for c in range(1, n) if c < len(self.boundary_e_J)] + [self.last["e_net_J"]]
        return [float(b - a) for a, b in zip(self.boundary_e_J[:n], ends)]

    def state(self) -> dict:
        """JSON-able state (for a checkpoint)."""
        return {"cycle_s": self.cycle_s, "samples": self.samples, "last": self.last,
                "peak_tension_N": self.peak_tension_N, "tip_range_m": self.tip_range_m,
                "alpha_range_rad": self.alpha_range_rad, "boundary_e_J": self.boundary_e_J,
                "validity": self.validity.state(), "attached_flow": self.attached_flow.state(),
                "attitude_error_sq_rad2": self.attitude_error_sq_rad2}

    @classmethod
    def from_state(cls, state: dict) -> "FlightTotals":
        out = cls(state["cycle_s"])
        for k in ("samples", "last", "peak_tension_N", "tip_range_m", "alpha_range_rad", "boundary_e_J"):
            setattr(out, k, state[k])
        out.validity = ValidityTotals.from_state(state["validity"])
        out.attached_flow = AttachedFlowTotals.from_state(state["attached_flow"])
        out.attitude_error_sq_rad2 = float(state.get("attitude_error_sq_rad2", 0.0))
        return out

    @property
    def attitude_error_rms_rad(self) -> float:
        """rms of the attitude_error_rad channel over the samples (0 before any)."""
        return math.sqrt(self.attitude_error_sq_rad2 / self.samples) if self.samples else 0.0
