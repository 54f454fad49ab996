"""Independent cross-check of the planner: the SPEC §7 problem as an NLP solved by scipy SLSQP.

Entry points: :func:`solve_nlp` (multistart, returns the best :class:`NLPResult`),
:func:`integrate_segments` (the own integrator).

Shares only the model (:class:`optim.pointmass.PointMassModel`) with the SCP: the discretisation is
direct multiple shooting on the N control segments (unknowns: nodal controls and the states at the
nodes 1..N), each segment integrated by its own fixed-step 2-stage Radau IIA scheme (order 3,
L-stable, ``steps`` steps per segment, Newton) with the energy E' = T d|r|/dt as an extra
state; Jacobians by forward differences batched over all segments. |alpha| <= alpha_max is imposed
at both stages of every step and at t = 0. :func:`solve_nlp` is the local solver: from the given
guesses (default the paper's equilibrium guess alone); the globalisation, shared with the SCP, is
:func:`optim.globalise.plan_global` (``optim.plan(model, method='nlp')``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .outcome import Outcome
from .pointmass import PointMassModel, trim

__all__ = ["NLPResult", "solve_nlp", "integrate_segments"]

_C = np.array([1 / 3, 1.0])
_A = np.array([[5 / 12, -1 / 12], [3 / 4, 1 / 4]])


def integrate_segments(pm: PointMassModel, xa, ua, ub, dt: float, steps: int):
    """integrate_segments(pm, xa[B, 4], ua[B, 2], ub[B, 2], dt, steps) -> (xb[B, 4], E[B], alpha[B, 2 steps])

    Integrates B independent segments of length dt (s) with controls linear from ua to ub, using
    2-stage Radau IIA with ``steps`` equal steps. Returns the end states, the segment energies (J)
    and alpha (rad) at every stage point.
    """
    x = np.array(xa, dtype=float)
    B = x.shape[0]
    h = dt / steps
    E = np.zeros(B)
    alphas = np.empty((B, 2 * steps))
    I8 = np.eye(8)
    for k in range(steps):
        us = [ua + (ub - ua) * ((k + c) / steps) for c in _C]
        # stage values K (state derivatives), initial guess f(x)
        Z = np.stack([x, x], axis=1)                       # (B, 2, 4) stage states
        for it in range(10):          # full Newton (simplified Newton stalled on stiff arcs)
            F = np.stack([pm.rhs(Z[:, i], us[i]) for i in range(2)], axis=1)
            G = Z - x[:, None, :] - h * np.einsum("ij,bjk->bik", _A, F)
            if it > 0 and np.max(np.abs(G)) < 1e-11:
                break
            Js = [pm.jacobian(pm.rhs, Z[:, i], us[i])[1] for i in range(2)]
            M = np.tile(I8, (B, 1, 1))
            for i in range(2):
                for j in range(2):
                    M[:, 4 * i:4 * i + 4, 4 * j:4 * j + 4] -= h * _A[i, j] * Js[j]
            Z = Z - np.linalg.solve(M, G.reshape(B, 8, 1)).reshape(B, 2, 4)
        F = np.stack([pm.rhs(Z[:, i], us[i]) for i in range(2)], axis=1)
        Pw = np.stack([pm.radial_power(Z[:, i], us[i]) for i in range(2)], axis=1)
        E = E + h * (Pw @ _A[1])
        for i in range(2):
            alphas[:, 2 * k + i] = pm.alpha(Z[:, i], us[i])
        x = Z[:, 1]
    return x, E, alphas


@dataclass
class NLPResult(Outcome):
    """Best NLP optimum: nodal controls U[N+1, 2] and node states Xn[N+1, 4].

    status 'optimal' | 'infeasible' | 'max_iterations'; energy_J (J, own discretisation);
    max_violation (largest constraint residual, own units: m, rad, N); iterations (SLSQP iterations
    of all starts); wall_s; starts: per start (name, energy_J, violation, success).

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> res = solve_nlp(PointMassModel.from_model(load_model()), segments=2, steps=10)
    >>> res.U.shape, res.Xn.shape, res.t_nodes.tolist()
    ((3, 2), (3, 4), [0.0, 20.0, 40.0])
    """

    U: np.ndarray
    Xn: np.ndarray
    t_nodes: np.ndarray
    max_violation: float


class _MultipleShooting:
    def __init__(self, pm: PointMassModel, N: int, steps: int):
        self.pm, self.N, self.steps = pm, N, steps
        self.dt = pm.duration_s / N
        self.x0 = pm.x0
        self.n = 4 * N + 2 * (N + 1)
        self.us = np.array([0.5, 250.0])            # scaling of the unknowns
        self.xs = np.array([100.0, 100.0, 10.0, 10.0])
        self._cache_key = None

    def unpack(self, z):
        Xn = np.vstack([self.x0, (z[:4 * self.N].reshape(self.N, 4) * self.xs)])
        U = z[4 * self.N:].reshape(self.N + 1, 2) * self.us
        return Xn, U

    def pack(self, Xn, U):
        return np.concatenate([(Xn[1:] / self.xs).ravel(), (U / self.us).ravel()])

    def _segments(self, z):
        if self._cache_key is not None and np.array_equal(z, self._cache_key):
            return self._cache
        Xn, U = self.unpack(z)
        xb, E, al = integrate_segments(self.pm, Xn[:-1], U[:-1], U[1:], self.dt, self.steps)
        self._cache_key, self._cache = z.copy(), (Xn, U, xb, E, al)
        return self._cache

    def _jac_segments(self, z, eps=1e-7):
        """d(xb, E, alpha)/d(x_a, u_a, u_b) per segment, batched forward differences."""
        Xn, U = self.unpack(z)
        N = self.N
        base_in = np.concatenate([Xn[:-1], U[:-1], U[1:]], axis=1)      # (N, 8)
        scale = np.concatenate([self.xs, self.us, self.us])
        pert = np.repeat(base_in[None], 9, axis=0)
        for i in range(8):
            pert[i + 1, :, i] += eps * scale[i]
        pin = pert.reshape(9 * N, 8)
        xb, E, al = integrate_segments(self.pm, pin[:, :4], pin[:, 4:6], pin[:, 6:8], self.dt, self.steps)
        out = np.concatenate([xb, E[:, None], al], axis=1).reshape(9, N, -1)
        d = (out[1:] - out[0][None]) / (eps)                             # d/d(scaled input)
        return out[0], np.transpose(d, (1, 2, 0))                        # (N, k), (N, k, 8)

    def _col_index(self, seg):
        """Columns of z for (x_seg [4 or none], u_seg [2], u_seg+1 [2])."""
        xc = [None] * 4 if seg == 0 else list(range(4 * (seg - 1), 4 * seg))
        ua = list(range(4 * self.N + 2 * seg, 4 * self.N + 2 * seg + 2))
        ub = list(range(4 * self.N + 2 * seg + 2, 4 * self.N + 2 * seg + 4))
        return xc + ua + ub

    def all_jac(self, z):
        if getattr(self, "_jkey", None) is not None and np.array_equal(z, self._jkey):
            return self._jval
        val, d = self._jac_segments(z)
        N, k = val.shape
        J = np.zeros((N, k, self.n))
        for s_ in range(N):
            for j, c in enumerate(self._col_index(s_)):
                if c is not None:
                    J[s_, :, c] += d[s_, :, j]
        self._jkey, self._jval = z.copy(), (val, J)
        return val, J

    # objective: -E / 1000
    def f(self, z):
        return -float(np.sum(self._segments(z)[3])) / 1000.0

    def g(self, z):
        val, J = self.all_jac(z)
        return -np.sum(J[:, 4, :], axis=0) / 1000.0

    # equality: continuity x_{k+1} - phi(x_k) = 0, scaled
    def ceq(self, z):
        Xn, U, xb, E, al = self._segments(z)
        return ((Xn[1:] - xb) / self.xs).ravel()

    def ceq_jac(self, z):
        val, J = self.all_jac(z)
        N = self.N
        Jc = -(J[:, :4, :] / self.xs[None, :, None]).reshape(4 * N, self.n)
        Jc[np.arange(4 * N), np.arange(4 * N)] += 1.0
        return Jc

    # inequalities (>= 0): alpha, terminal box, cyclic inputs; alpha at t = 0 via bounds
    def cin(self, z):
        pm = self.pm
        Xn, U, xb, E, al = self._segments(z)
        a = al.ravel()
        xe = Xn[-1]
        return np.concatenate([
            (pm.alpha_max_rad - a) * 10, (pm.alpha_max_rad + a) * 10,
            [pm.terminal_y_tol_m - (xe[0] - pm.y0_m), pm.terminal_y_tol_m + (xe[0] - pm.y0_m),
             pm.terminal_z_tol_m - (xe[1] - pm.z0_m), pm.terminal_z_tol_m + (xe[1] - pm.z0_m),
             (pm.cyclic_theta_tol_rad - (U[-1, 0] - U[0, 0])) * 10, (pm.cyclic_theta_tol_rad + (U[-1, 0] - U[0, 0])) * 10,
             (pm.cyclic_tension_tol_N - (U[-1, 1] - U[0, 1])) / 10, (pm.cyclic_tension_tol_N + (U[-1, 1] - U[0, 1])) / 10]])

    def cin_jac(self, z):
        val, J = self.all_jac(z)
        N = self.N
        Ja = J[:, 5:, :].reshape(-1, self.n)
        rows = [-10 * Ja, 10 * Ja]
        T = np.zeros((8, self.n))
        iy, iz = 4 * (N - 1), 4 * (N - 1) + 1
        T[0, iy], T[1, iy] = -self.xs[0], self.xs[0]
        T[2, iz], T[3, iz] = -self.xs[1], self.xs[1]
        th0, thN = 4 * N, 4 * N + 2 * N
        T[4, thN], T[4, th0] = -10 * self.us[0], 10 * self.us[0]
        T[5, thN], T[5, th0] = 10 * self.us[0], -10 * self.us[0]
        T[6, thN + 1], T[6, th0 + 1] = -self.us[1] / 10, self.us[1] / 10
        T[7, thN + 1], T[7, th0 + 1] = self.us[1] / 10, -self.us[1] / 10
        return np.vstack(rows + [T])

    def bounds(self):
        pm = self.pm
        lo = np.concatenate([np.full(4 * self.N, -np.inf),
                             np.tile([pm.theta_min_rad / self.us[0], pm.tension_min_N / self.us[1]], self.N + 1)])
        hi = np.concatenate([np.full(4 * self.N, np.inf),
                             np.tile([pm.theta_max_rad / self.us[0], pm.tension_max_N / self.us[1]], self.N + 1)])
        # at rest at t = 0: alpha(0) = theta(0)
        i0 = 4 * self.N
        lo[i0] = max(lo[i0], -pm.alpha_max_rad / self.us[0])
        hi[i0] = min(hi[i0], pm.alpha_max_rad / self.us[0])
        return list(zip(lo, hi))

    def violation(self, z):
        e = np.abs(self.ceq(z) * np.tile(self.xs, self.N))
        c = self.cin(z)
        Xn, U, xb, E, al = self._segments(z)
        return float(max(np.max(e), max(0.0, -np.min(c[:-8]) / 10), max(0.0, -np.min(c[-8:-4])),
                         max(0.0, -np.min(c[-4:-2]) / 10), max(0.0, -np.min(c[-2:]) * 10)))

    def simulate(self, U):
        Xn = [self.x0]
        for k in range(self.N):
            xb, _, _ = integrate_segments(self.pm, Xn[-1][None], U[k][None], U[k + 1][None], self.dt, self.steps)
            Xn.append(xb[0])
        return np.array(Xn)


def _guesses(pm: PointMassModel, N: int, switch_fractions):
    tr = trim(pm)
    t = np.linspace(0, pm.duration_s, N + 1)
    out = [("equilibrium", np.tile([tr.theta_rad, tr.tension_N], (N + 1, 1)))]
    for f in switch_fractions:
        U = np.empty((N + 1, 2))
        U[:, 0] = np.where(t < f * pm.duration_s, 0.8 * min(pm.alpha_max_rad, pm.theta_max_rad), 0.0)
        U[:, 1] = np.where(t < f * pm.duration_s, 0.5 * pm.tension_max_N, pm.tension_min_N)
        U[0] = U[-1] = [tr.theta_rad, tr.tension_N]
        out.append((f"switch {f * pm.duration_s:g} s", U))
    for name, U in out:
        U[:, 0] = np.clip(U[:, 0], pm.theta_min_rad, pm.theta_max_rad)
        U[:, 1] = np.clip(U[:, 1], pm.tension_min_N, pm.tension_max_N)
    return out


def solve_nlp(pm: PointMassModel, segments: int | None = None, steps: int | None = None, max_iterations: int = 300,
              switch_fractions=(), guesses=None, tol: float = 1e-8, verbose: bool = False) -> NLPResult:
    """solve_nlp(pm, segments=None, steps=None, max_iterations=300, guesses=None) -> NLPResult (best of the starts)

    SLSQP on the multiple-shooting NLP (module docstring) from each starting guess: ``guesses`` a
    list of (name, U[N+1, 2]); default the equilibrium guess (plus reel-out/reel-in guesses switched
    at ``switch_fractions`` x t1, none by default). ``steps`` Radau steps per segment (default:
    h <= 0.1 s). The result with the largest energy among those meeting the constraints
    (violation <= 1e-4) is returned; ``max_iterations`` bounds each start.

    A 2-segment cross-check (10 Radau steps of 2 s per segment): feasible, and the cycle produces energy:

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> res = solve_nlp(PointMassModel.from_model(load_model()), segments=2, steps=10)
    >>> print(res.status, res.max_violation < 1e-4, res.energy_J > 0)
    optimal True True
    """
    import sys
    from scipy.optimize import minimize

    N = int(pm.segments if segments is None else segments)
    if steps is None:   # 10 Radau steps per second (h <= 0.1 s) whatever N is
        steps = max(2, int(np.ceil(10.0 * pm.duration_s / N - 1e-9)))
    ms = _MultipleShooting(pm, N, steps)
    t0 = time.perf_counter()
    starts = guesses if guesses is not None else _guesses(pm, N, switch_fractions)
    results = []
    iters = 0
    for name, U0 in starts:
        Xn0 = ms.simulate(np.asarray(U0, dtype=float))
        z0 = ms.pack(Xn0, np.asarray(U0, dtype=float))
        ts = time.perf_counter()
        sol = minimize(ms.f, z0, jac=ms.g, method="SLSQP", bounds=ms.bounds(),
                       constraints=[{"type": "eq", "fun": ms.ceq, "jac": ms.ceq_jac},
                                    {"type": "ineq", "fun": ms.cin, "jac": ms.cin_jac}],
                       options={"maxiter": max_iterations, "ftol": tol})
        iters += int(sol.nit)
        Xn, U = ms.unpack(sol.x)
        E = float(np.sum(ms._segments(sol.x)[3]))
        v = ms.violation(sol.x)
        results.append((name, E, v, bool(sol.success), Xn, U, sol.message))
        if verbose:
            sys.stderr.write(f"nlp [{name}] E {E:10.1f} J  viol {v:.3g}  it {sol.nit}  "
                             f"{time.perf_counter() - ts:.1f} s  {sol.message}\n")
    feas = [r for r in results if r[2] <= 1e-4]
    best = max(feas, key=lambda r: r[1]) if feas else min(results, key=lambda r: r[2])
    status = "optimal" if feas else "infeasible"
    msg = str(best[6]) if feas else f"no start met the constraints (smallest violation {best[2]:.3g})"
    return NLPResult(U=best[5], Xn=best[4], t_nodes=np.linspace(0, pm.duration_s, N + 1), energy_J=best[1],
                     max_violation=best[2], status=status, message=msg, iterations=iters,
                     wall_s=time.perf_counter() - t0,
                     starts=[{"start": r[0], "energy_J": r[1], "violation": r[2], "success": r[3]} for r in results],
                     start=best[0])
