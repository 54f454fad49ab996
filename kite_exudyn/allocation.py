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

Inside the bounds the solution is the weighted pseudo-inverse (:func:`weighted_pseudo_inverse`): each call first
solves H delta = -f by a compiled Cholesky factorisation (5 x 5) and, when that minimiser lies in the step's box
(the optimal active set is empty: the QP's solution, by convexity), returns it without calling the QP solver, so
the common unsaturated step costs one compiled call. Otherwise the QP is solved by DAQP (Arnström, Bemporad, Axehill
2022: a dual active-set solver written for embedded MPC) through its ``daqp.Model`` workspace (set up once, updated
with the new H, f and bounds; warm-started from the previous step's active set, passed explicitly as DAQP's
constraint flags: the bounds active at the last DAQP solution, none after an unconstrained step). That active set is
the allocator's whole state between steps (:meth:`ControlAllocator.state`, saved in a flight's checkpoints so that
a resumed flight makes the same calls). ``fast_path=False`` sends every call to DAQP (the tests compare both).
Should DAQP fail (it should not: H is positive definite, the box is never empty because delta_prev lies in it),
the allocation falls back to the closed form clipped to the bounds and says so (``Allocation.fallback``; the
flight counts them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .compiled import jit

__all__ = ["Allocation", "ControlAllocator", "weighted_pseudo_inverse"]


def weighted_pseudo_inverse(B, tau_c, W, eps, delta_pref=None) -> np.ndarray:
    """The unconstrained minimiser (B^T W^2 B + eps I)^-1 (B^T W^2 tau_c + eps delta_pref) of the allocation cost."""
    B = np.asarray(B, dtype=float)
    W2 = np.diag(np.asarray(W, dtype=float) ** 2)
    pref = np.zeros(B.shape[1]) if delta_pref is None else np.asarray(delta_pref, dtype=float)
    return np.linalg.solve(B.T @ W2 @ B + eps * np.eye(B.shape[1]), B.T @ W2 @ np.asarray(tau_c, float) + eps * pref)


@jit
def _qp_data(B, tau, W2, eps, d_prev, travel_lo, travel_hi, reach, H, f, lo, hi):
    """H = 2 (B^T W^2 B + eps I), f = -2 B^T W^2 tau_c and the step's bounds, into the given arrays (compiled:
    numpy's per-call overhead on 3 x 5 arrays is several times DAQP's own solve)."""
    n = B.shape[1]
    for i in range(n):
        for j in range(i, n):
            a = 0.0
            for k in range(B.shape[0]):
                a += B[k, i] * W2[k] * B[k, j]
            H[i, j] = 2.0 * a
            H[j, i] = 2.0 * a
        H[i, i] += 2.0 * eps
        b = 0.0
        for k in range(B.shape[0]):
            b += B[k, i] * W2[k] * tau[k]
        f[i] = -2.0 * b
        lo[i] = max(travel_lo[i], d_prev[i] - reach)
        hi[i] = min(travel_hi[i], d_prev[i] + reach)


@jit
def _unconstrained(B, tau, d_prev, c, H, f, L, x, res):
    """The step's QP data (:func:`_qp_data`; ``c`` packs W^2 (m), eps, r_max T, travel lower (n) and upper (n)),
    its unconstrained minimiser x = -H^-1 f by Cholesky (H = L L^T, positive definite: eps > 0) and, when x lies in
    the box, the residual B x - tau_c. Bounds into ``c``'s tail (lower, upper). Returns whether x is feasible."""
    m, n = B.shape
    W2, eps, reach = c[:m], c[m], c[m + 1]
    t_lo, t_hi = c[m + 2:m + 2 + n], c[m + 2 + n:m + 2 + 2 * n]
    lo, hi = c[m + 2 + 2 * n:m + 2 + 3 * n], c[m + 2 + 3 * n:m + 2 + 4 * n]
    _qp_data(B, tau, W2, eps, d_prev, t_lo, t_hi, reach, H, f, lo, hi)
    for j in range(n):                                   # H = L L^T
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = H[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    for i in range(n):                                   # L y = -f
        s = -f[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):                       # L^T x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    for i in range(n):
        if not lo[i] <= x[i] <= hi[i]:                  # (a NaN is not feasible: DAQP, then the counted fallback)
            return False
    for k in range(m):
        a = -tau[k]
        for j in range(n):
            a += B[k, j] * x[j]
        res[k] = a
    return True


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
    it keeps the active set for the next call's warm start. ``fast_path``: return the unconstrained minimiser when
    it is feasible (the default); False: every call through DAQP."""

    def __init__(self, W, eps: float, lower, upper, rate_max: float, step_s: float, *, fast_path: bool = True):
        import daqp                                   # the solver (a declared dependency; loaded on first use)
        self._daqp = daqp
        self.W = np.asarray(W, dtype=float)
        self.W2 = self.W ** 2
        self.eps = float(eps)
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.rate_max, self.step_s = float(rate_max), float(step_s)
        self.fast_path = bool(fast_path)
        n, m = self.lower.size, self.W.size
        self._A = np.zeros((0, n))
        self._sense = np.zeros(n, dtype=np.int32)
        self._H, self._f, self._L = np.zeros((n, n)), np.zeros(n), np.zeros((n, n))
        # the compiled call's constants and the step's bounds, one array (fewer arguments to unbox per call)
        self._c = np.concatenate([self.W2, [self.eps, self.rate_max * self.step_s], self.lower, self.upper,
                                  np.zeros(2 * n)])
        self._lo, self._hi = self._c[m + 2 + 2 * n:m + 2 + 3 * n], self._c[m + 2 + 3 * n:]
        self._model = None
        # the warm start: DAQP's flags of the bounds active at the last step's solution (ACTIVE = 1, | LOWER = 2)
        self._warm = np.zeros(n, dtype=np.int32)
        self._no_active = np.zeros(n, dtype=bool)
        self.fallbacks = 0
        self.qp_solves = 0                            # calls that needed the QP (a bound active at the optimum)

    def state(self) -> dict:
        """JSON-able state between steps: the warm start's active set and the counters."""
        return {"warm": self._warm.tolist(), "fallbacks": self.fallbacks, "qp_solves": self.qp_solves}

    def restore(self, state: dict) -> None:
        """Restore :meth:`state`'s state (the next call warm-starts from the same active set)."""
        self._warm[:] = state["warm"]
        self.fallbacks, self.qp_solves = int(state["fallbacks"]), int(state["qp_solves"])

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
        """allocate(B (3, 5), tau_c (3,), delta_prev (5,)) -> Allocation (module docstring); float64 C-ordered
        arrays expected (the load pass's)."""
        n = self.lower.size
        x, res = np.empty(n), np.empty(B.shape[0])
        free = _unconstrained(B, tau_c, delta_prev, self._c, self._H, self._f, self._L, x, res)
        lo, hi = self._lo.copy(), self._hi.copy()
        if free and self.fast_path:                   # inside the box: the QP's solution, no active bound
            self._warm[:] = 0
            return Allocation(x, lo, hi, res, self._no_active.copy(), False, False, 0)
        self.qp_solves += 1
        self._sense[:] = self._warm                   # DAQP reads the flags as the starting working set
        if self._model is None:                      # DAQP's workspace, allocated once (no heap work per call)
            self._model = self._daqp.Model()
            self._model.setup(self._H, self._f, self._A, hi, lo, self._sense)
        else:                                        # new data and the warm start into the same workspace
            self._model.update(H=self._H, f=self._f, bupper=hi, blower=lo, sense=self._sense)
        x, _, flag, info = self._model.solve()
        fallback = flag != 1 or not np.isfinite(x).all()    # (non-finite data: a diverged flight; counted)
        if fallback:
            self.fallbacks += 1
            x = np.clip(weighted_pseudo_inverse(B, tau_c, self.W, self.eps), lo, hi)
            lam = ((x <= lo) | (x >= hi)).astype(float)
            iterations = 0
        else:
            np.clip(x, lo, hi, out=x)                # DAQP meets the bounds to its primal tolerance (1e-6): exactly
            lam = info["lam"]
            iterations = int(info["iterations"])
        saturated = _post(B, x, tau_c, lam, res, self._warm)
        at_limit = self._warm != 0
        if fallback:
            self._warm[:] = 0                         # no solver active set to start from
        return Allocation(x, lo, hi, res, at_limit, saturated, fallback, iterations)


@jit
def _post(B, x, tau, lam, res, sense):
    """residual B x - tau into ``res``, the active bounds as DAQP's flags into ``sense`` (1 upper: lam > 0, 3 lower:
    lam < 0, 0 inactive); returns whether any is active."""
    for k in range(B.shape[0]):
        a = -tau[k]
        for j in range(B.shape[1]):
            a += B[k, j] * x[j]
        res[k] = a
    any_active = False
    for j in range(B.shape[1]):
        sense[j] = 1 if lam[j] > 0.0 else 3 if lam[j] < 0.0 else 0
        any_active = any_active or lam[j] != 0.0
    return any_active
