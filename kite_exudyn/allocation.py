"""Constrained control allocation: the controller's moment demand -> control-surface deflections (Härkegård 2004).

Entry points: :class:`ControlAllocator` (``ControlAllocator.from_model(model)``, then
``allocator.allocate(B, tau_c, delta_prev) -> Allocation``), :class:`Allocation`, :func:`weighted_pseudo_inverse`.

No Exudyn. Each control step (not each residual) the DCM PID's demand tau_c (N m, F_f) is mapped to the five
deflections delta (rad) by the regularised weighted least-squares problem of Härkegård (2004, "Efficient active
set algorithms for solving constrained least squares problems in aircraft control allocation", eq. 3-4):

    min_delta  ||W (B delta - tau_c)||^2 + eps ||delta - delta_pref||^2
    s.t.       max(delta_min, delta_prev - r_max T) <= delta <= min(delta_max, delta_prev + r_max T)

with B (3, 5) the control-effectiveness matrix at the current dynamic pressure (the moment about the centre of
mass per rad of each surface, from the load pass), W diagonal, T the control step, r_max the rate limit, and
delta_pref = 0. As a QP in DAQP's form (min 1/2 x^T H x + f^T x, simple bounds on x):

    H = 2 (B^T W^2 B + eps I),   f = -2 (B^T W^2 tau_c + eps delta_pref)

solved by DAQP (Arnström, Bemporad, Axehill 2022: a dual active-set solver written for embedded MPC), warm-started
with the previous step's active set. Inside the bounds the solution is the weighted pseudo-inverse
(:func:`weighted_pseudo_inverse`). Should DAQP fail (it should not: H is positive definite, the box is never empty
because delta_prev lies in it), the allocation falls back to that closed form clipped to the bounds and says so
(``Allocation.fallback``; the flight counts them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Allocation", "ControlAllocator", "weighted_pseudo_inverse"]


def weighted_pseudo_inverse(B, tau_c, W, eps, delta_pref=None) -> np.ndarray:
    """The unconstrained minimiser (B^T W^2 B + eps I)^-1 (B^T W^2 tau_c + eps delta_pref) of the allocation cost."""
    B = np.asarray(B, dtype=float)
    W2 = np.diag(np.asarray(W, dtype=float) ** 2)
    pref = np.zeros(B.shape[1]) if delta_pref is None else np.asarray(delta_pref, dtype=float)
    return np.linalg.solve(B.T @ W2 @ B + eps * np.eye(B.shape[1]), B.T @ W2 @ np.asarray(tau_c, float) + eps * pref)


@dataclass
class Allocation:
    """One allocation: ``delta`` (5,) commanded deflections (rad), ``lower``/``upper`` (5,) the step's bounds,
    ``residual`` (3,) = B delta - tau_c (N m, F_f), ``at_limit`` (5,) bool (a bound active), ``saturated`` (a bound
    active: the demand is not met exactly), ``fallback`` (DAQP failed, the clipped pseudo-inverse was used),
    ``iterations`` (DAQP's)."""

    delta: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    residual: np.ndarray
    at_limit: np.ndarray
    saturated: bool
    fallback: bool
    iterations: int


class ControlAllocator:
    """The allocation problem of one kite (module docstring): weights ``W`` (3,), ``eps``, travel ``lower``/``upper``
    (5,) and rate limit ``rate_max`` (rad/s) over the control step ``step_s``. :meth:`allocate` once per control step;
    it keeps the active set for the next call's warm start."""

    def __init__(self, W, eps: float, lower, upper, rate_max: float, step_s: float):
        import daqp                                   # the solver (a declared dependency; loaded on first use)
        self._daqp = daqp
        self.W = np.asarray(W, dtype=float)
        self.W2 = self.W ** 2
        self.eps = float(eps)
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.rate_max, self.step_s = float(rate_max), float(step_s)
        n = self.lower.size
        self._A = np.zeros((0, n))
        self._eye = self.eps * np.eye(n)
        self._sense = np.zeros(n, dtype=np.int32)
        self.fallbacks = 0

    @classmethod
    def from_model(cls, model) -> "ControlAllocator":
        """ControlAllocator.from_model(model): the weights, eps, travel, rate limit and control step of
        ``model.control_surfaces``."""
        cs = model.control_surfaces
        lo, hi = cs.limits()
        return cls(cs.allocation_weights, cs.regularisation_N2_m2_per_rad2, lo, hi, cs.rate_max_rad_s,
                   cs.control_step_s)

    def bounds(self, delta_prev) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the step: the travel intersected with delta_prev +- r_max T."""
        d = np.asarray(delta_prev, dtype=float)
        r = self.rate_max * self.step_s
        return np.maximum(self.lower, d - r), np.minimum(self.upper, d + r)

    def allocate(self, B, tau_c, delta_prev) -> Allocation:
        """allocate(B (3, 5), tau_c (3,), delta_prev (5,)) -> Allocation (module docstring)."""
        B = np.asarray(B, dtype=float)
        tau_c = np.asarray(tau_c, dtype=float)
        lo, hi = self.bounds(delta_prev)
        BW = B.T * self.W2
        H = 2.0 * (BW @ B + self._eye)
        f = -2.0 * (BW @ tau_c)
        x, _, flag, info = self._daqp.solve(H, f, self._A, hi, lo, self._sense)
        fallback = flag != 1
        if fallback:
            self.fallbacks += 1
            x = np.clip(weighted_pseudo_inverse(B, tau_c, self.W, self.eps), lo, hi)
            lam = ((x <= lo) | (x >= hi)).astype(float)
            iterations = 0
        else:
            x = np.asarray(x, dtype=float)
            lam = np.asarray(info["lam"], dtype=float)
            iterations = int(info["iterations"])
        active = lam != 0.0
        self._sense = active.astype(np.int32)          # warm start: the active set of this step
        return Allocation(x, lo, hi, B @ x - tau_c, active, bool(active.any()), fallback, iterations)
