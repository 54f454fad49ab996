"""Sequential convex programming (SCP, SCvx-type) for the pumping-cycle problem; its QP to Clarabel directly
(:mod:`optim.direct_qp`) or through cvxpy (DPP, :mod:`optim.subproblem`, the readable reference).

Entry points: :func:`solve_scp` (front end: one local run from a start; the globalised plan of many
starts is :mod:`optim.globalise`), :class:`SCPSolver` (one local run: ``SCPSolver(problem, options).run(X, U)``),
:class:`SCPOptions`, :func:`project_controls`; its result is :class:`optim.result.SCPResult`.

One solver for every pattern: the constraints of a pattern (the planar pumping cycle of SPEC §7 below; the
3-D crosswind cycle adds elevation and height rows and a third input) are data of the problem
(:class:`optim.pattern.Pattern`), from which the QP (:mod:`optim.subproblem`), the merit, the curvature and
the second-order correction are formed. Written here for the planar cycle.

One iteration, about the current controls U whose states X = X(U) solve the Radau collocation of
:mod:`optim.problem` (every iterate is re-solved, so it is a trajectory: defect <= 1e-10)::

    minimise   -(E + dE)/E_s + 1/2 du' H du + prox + mu (sum s_alpha + s_y + s_z)
    over       dx[P, 4], du[N+1, 2] (deviations, scaled), buffers s >= 0
    s.t.       linearised collocation equations in (dx, du)                   (hard)
               |alpha_p + dalpha_p| <= alpha_max + eps_alpha s_alpha,p       (every collocation point)
               |y_T + dy_T - y0| <= dy + s_y,  |z_T + dz_T - z0| <= dz + s_z  (terminal box)
               input bounds, |theta(0)| <= alpha_max, cyclic inputs            (linear: exact, hard)
               |du| <= r,  |dx| <= r                                          (box trust region, scaled)

- Scaling: du in half input ranges (0.70 rad, 250 N), dx in (10 m, 10 m, 2 m/s, 2 m/s). The radius
  may grow to 8 (80 m of state change per iteration): a random start that ends hundreds of metres
  outside the terminal box walks back in a few iterations instead of 20 m at a time (measured on 16
  starts at 5 segments: 332 iterations in all at radius_max 8, 457 at 2).
- Virtual controls: the linearised dynamics are hard equalities. They are always feasible (du = 0,
  dx = 0 satisfies them, since the linearisation point is a trajectory), so a virtual control on them
  would stay zero; the SCvx buffers sit where artificial infeasibility can arise: on the nonconvex
  alpha and terminal-box constraints (s above). They are penalised by mu and driven to zero
  (``virtual_control_norm`` = sum of the buffers, per iteration and in the result).
- Curvature H: the exact reduced Hessian of the Lagrangian
  L = -E/E_s + y . G(X, U) + lambda_alpha . alpha with the subproblem's multipliers (G the collocation
  equations): each law (accelerations, alpha, power) is pointwise in (x_p, u_p), so its Hessian is a
  6 x 6 block per collocation point (central differences, :meth:`PointMassModel.hessian`); the blocks
  are mapped to the controls by the sensitivities Z_p = d(x_p, u_p)/dU
  (:meth:`PumpingCycleProblem.linearise`), H = sum_p Z_p' H_p Z_p, and H is projected to PSD
  (negative eigenvalues set to 0): the subproblem is a convex QP (Clarabel by default). Measured on
  the default problem from the 16 s switch guess: 37 iterations to 31.23 kJ, against 104 for a
  Hessian of the power's bilinear part only and a crawl for BFGS or a block-wise PSD projection
  (which over-estimates the reduced curvature by large, cancelling dynamics terms).
- Merit: phi(U) = -E(U)/E_s + mu V(U), V = sum_p max(0, |alpha_p| - alpha_max)/eps_alpha + the
  terminal-box excess (m). Predicted reduction pred = phi(U) - m(d); ratio rho = (phi(U) - phi(U+))/pred.
- Second-order correction (Maratos effect: full steps along the active terminal box and alpha
  bounds are rejected by the L1 merit): when rho < eta1, the QP is solved once more with its alpha
  and terminal rows shifted by the nonlinear residuals of the trial point; the better of the two
  trials is judged.

Trust-region rule: accept if rho > eta0; r <- r/2 if rho < eta1 (or the trial has no trajectory);
r <- min(2 r, radius_max) if rho > eta2 and the step reached the boundary (scaled infinity norm of
(du, dx) >= 0.9 r); otherwise unchanged.

Stopping test, after every iteration (``SCPResult.stop`` names the condition that ended the run):

1. ``'converged'``: the trajectory meets every constraint group within its tolerance
   (:meth:`PumpingCycleProblem.evaluate` ``max_violation <= 1``), the buffers are below
   ``buffer_tol``, and the predicted merit reduction is below ``pred_tol (1 + |phi|)`` (first-order
   stationarity of the merit) or the last accepted step is below ``step_tol``;
2. ``'trust_region'``: the radius fell below ``radius_min``;
3. ``'iteration_limit'``: ``max_iterations`` subproblems were solved;
4. ``'solver_error'``: the QP solver failed three times in a row.

A stop at 1. or 2. at an infeasible point raises mu (x10, up to ``mu_max``) and continues; with mu
at ``mu_max`` the run ends ``infeasible``, naming the violated constraint group. Result status:
``'optimal'`` (stopped at 1. or 2., feasible), ``'max_iterations'`` (feasible at the limit),
``'infeasible'`` or ``'solver_error'``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .pattern import planar_pattern
from .problem import PumpingCycleProblem
from .result import SCPResult
from .direct_qp import DirectSubproblem, supports as direct_supports
from .subproblem import Subproblem

__all__ = ["SCPOptions", "SCPSolver", "solve_scp", "project_controls"]


@dataclass
class SCPOptions:
    """Options of one local SCP run (all have defaults; units in names).

    solver: cvxpy solver of the subproblems (CLARABEL; ECOS or SCS if installed).
    qp: 'direct' (the subproblem handed to Clarabel without cvxpy, :mod:`optim.direct_qp`; with solver CLARABEL,
        not the periodic variant) or 'cvxpy' (the readable reference path, :mod:`optim.subproblem`).
    max_iterations: bound on the number of subproblems of one run.
    mu, mu_max: initial and largest exact-penalty weight (merit units per unit of scaled violation).
    energy_scale_J: E_s, the energy unit of the merit.
    alpha_scale_rad: eps_alpha, the unit of one alpha buffer (and of its merit term).
    radius0, radius_min, radius_max: trust radius (scaled box, see the module docstring).
    eta0, eta1, eta2: acceptance, shrink and grow thresholds of the ratio rho.
    prox_weight: weight of the proximal term (per scaled variable squared, merit units).
    second_order_correction: re-solve with shifted constraint rows when rho < eta1.
    pred_tol, step_tol, buffer_tol: stopping test (module docstring).
    verbose: one line per iteration on stderr.

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel, PumpingCycleProblem, solve_scp
    >>> pr = PumpingCycleProblem(PointMassModel.from_model(load_model()), segments=3)
    >>> res = solve_scp(pr, SCPOptions(max_iterations=3))     # capped before it converges
    >>> res.status, res.stop, res.iterations
    ('max_iterations', 'iteration_limit', 3)
    """

    solver: str = "CLARABEL"
    qp: str = "direct"
    max_iterations: int = 100
    mu: float = 10.0
    mu_max: float = 1e4
    energy_scale_J: float = 1000.0
    alpha_scale_rad: float = 0.01
    radius0: float = 0.5
    radius_min: float = 1e-6
    radius_max: float = 8.0
    eta0: float = 1e-4
    eta1: float = 0.25
    eta2: float = 0.5
    prox_weight: float = 1e-4
    second_order_correction: bool = True
    pred_tol: float = 1e-5
    step_tol: float = 1e-6
    buffer_tol: float = 1e-6
    verbose: bool = False


_UNITS = {"dynamics": "m or m/s defect", "alpha": "rad over alpha_max", "terminal_y": "m outside the box",
          "terminal_z": "m outside the box", "cyclic_theta": "rad over the tolerance",
          "cyclic_tension": "N over the tolerance", "theta_bounds": "rad", "tension_bounds": "N",
          "pitch_rate": "rad/s over the pitch-rate bound",
          "terminal_x": "m outside the box", "height": "m below the lowest height",
          "elevation": "rad outside the elevation range", "cyclic_bank": "rad over the tolerance",
          "bank_bounds": "rad", "periodic": "m or m/s of x(t1) - x(t0)"}


def project_controls(pm, U, periodic: bool = False) -> np.ndarray:
    """project_controls(pm, U[N+1, 2], periodic=False) -> U meeting every linear input constraint of SPEC §7.

    Clips to the input bounds, |theta(0)| to alpha_max (at rest alpha = theta) and the last node
    into the cyclic tolerance around the first; ``periodic``: the last node equal to the first (the start is
    not at rest, so no bound on theta(0)). The planar pattern's :meth:`~optim.pattern.Pattern.project`.
    """
    return planar_pattern(pm).project(U, pm.duration_s, periodic=periodic)


def _laws(pr):
    """Pointwise laws whose curvature enters the Lagrangian: (accelerations, the curved path laws, power)."""
    dyn, npos, curved = pr.dyn, pr.nx // 2, pr.pattern.curved

    def f(x, u):
        a = dyn.rhs(x, u)
        return np.stack([a[..., m] for m in range(npos, 2 * npos)] + [c.law(x, u) for c in curved]
                        + [dyn.radial_power(x, u)], axis=-1)
    return f


class SCPSolver:
    """SCPSolver(problem, options=None): SCP runs on one discretised problem (module docstring), of any pattern.

    The pattern's constraints (:class:`~optim.pattern.Pattern`: the planar pumping cycle's alpha row, the 3-D
    crosswind cycle's alpha, elevation and height rows, terminal boxes, bounds) are data of the problem;
    :meth:`run` iterates from given controls; the QP is built once per problem and re-solved with new values:
    :class:`~optim.direct_qp.DirectSubproblem` (Clarabel directly, ``SCPOptions.qp='direct'``, the default) or the
    cvxpy problem :class:`~optim.subproblem.Subproblem` (DPP; ``qp='cvxpy'`` and the periodic variant).

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel, PumpingCycleProblem
    >>> pr = PumpingCycleProblem(PointMassModel.from_model(load_model()), segments=3)
    >>> res = SCPSolver(pr).run(*pr.equilibrium_guess())      # what solve_scp(pr) does
    >>> print(res.status, f"{res.energy_J / 1e3:.2f} kJ")
    optimal 4.36 kJ
    """

    def __init__(self, problem: PumpingCycleProblem, options: SCPOptions | None = None):
        self.pr = problem
        self.opt = options or SCPOptions()
        pat = problem.pattern
        self.n = problem.nu * (problem.N + 1)
        self.us2 = np.asarray(pat.input_scale, dtype=float)       # a unit of du per input
        self.us = np.tile(self.us2, problem.N + 1)
        self._sub: Subproblem | None = None
        self._laws = _laws(problem)
        self._x_scale = np.asarray(pat.state_scale, dtype=float)
        if self.periodic:                 # the SOC shifts the terminal-box rows of the paper's problem only
            self.opt = replace(self.opt, second_order_correction=False)
        self._pending_x0 = None           # (X, x0) of the last trial of a periodic run
        self._jac_cache = None            # (X, U, f, df/dx, df/du) of the last iterate

    @property
    def periodic(self) -> bool:
        """The problem is the periodic variant (its ``periodic`` flag)."""
        return bool(self.pr.periodic)

    @property
    def direct(self) -> bool:
        """The subproblem goes to Clarabel directly (``SCPOptions.qp``; not for the periodic variant)."""
        return self.opt.qp == "direct" and self.opt.solver.upper() == "CLARABEL" and direct_supports(self.pr)

    @property
    def sub(self) -> Subproblem:
        if self._sub is None:
            self._sub = (DirectSubproblem(self.pr, self.opt, self.us2) if self.direct
                         else Subproblem(self.pr, self.opt, self.us2))
        return self._sub

    def _rhs_jacobian(self, X, U):
        """(f, df/dx, df/du) at the collocation points of the iterate (X, U), computed once per iterate (the
        linearisation and the reduced Hessian both need it)."""
        c = self._jac_cache
        if c is None or c[0] is not X or c[1] is not U:
            dyn = self.pr.dyn
            c = self._jac_cache = (X, U, *dyn.jacobian(dyn.rhs, X, self.pr.point_controls(U)))
        return c[2:]

    def _buffer_unit(self, c) -> float:
        return self.opt.alpha_scale_rad if c.buffer_unit is None else c.buffer_unit

    def _path_values(self, X, Up):
        """[g_c(X, Up)] of every path row of the pattern."""
        return [X[:, c.state] if c.linear else c.law(X, Up) for c in self.pr.pattern.path]

    # ------------------------------------------------------------------ nonlinear merit
    def violation(self, X, U) -> float:
        """V(U): L1 sum of the scaled nonlinear-constraint excesses (path rows, terminal box)."""
        pr, pat = self.pr, self.pr.pattern
        v = 0.0
        for c, g in zip(pat.path, self._path_values(X, pr.point_controls(U))):
            v = v + np.sum(c.excess(g) / self._buffer_unit(c))
        if self.periodic:
            return float(v + np.sum(np.abs(X[-1] - pr.x0)))
        npos = pr.nx // 2
        centre = pr.dyn.x0[:npos]
        vt = 0.0
        for i in range(npos):
            vt = vt + max(0.0, abs(X[-1, i] - centre[i]) - pat.terminal_tol[i])
        return float(v + vt)

    def merit(self, X, U, mu) -> float:
        """phi = -E/E_s + mu V (exact L1 penalty, module docstring)."""
        return -self.pr.energy(X, U) / self.opt.energy_scale_J + mu * self.violation(X, U)

    # ------------------------------------------------------------------ model
    def _set_linearisation(self, X, U):
        pr, pat, par, xs, us = self.pr, self.pr.pattern, self.sub.par, self._x_scale, self.us2
        dyn, nx, nu = pr.dyn, pr.nx, pr.nu
        npos = nx // 2
        pending = getattr(self, "_pending_x0", None)
        if self.periodic and pending is not None and pending[0] is X:
            pr.x0 = pending[1]                     # the accepted trial's initial state becomes the iterate's
        self._pending_x0 = None
        Up = pr.point_controls(U)
        F, Jx, Ju = self._rhs_jacobian(X, U)
        jac = np.empty((pr.P, npos * (nx + nu)))
        for i, rr in enumerate(range(npos, nx)):
            c0 = i * (nx + nu)
            jac[:, c0:c0 + nx] = Jx[:, rr, :] * xs[None, :] / xs[rr]
            jac[:, c0 + nx:c0 + nx + nu] = Ju[:, rr, :] * us[None, :] / xs[rr]
        par["jac"].value = jac
        d = X - pr.starts(X) - pr.times_h(pr.D @ F)
        par["defect"].value = -d / xs[None, :]
        for c in pat.path:
            if c.linear:
                par[c.name].value = X[:, c.state].copy()
                continue
            g, gx, gu = dyn.jacobian(c.law, X, Up)
            par[c.name].value = g[:, 0]
            st = list(c.states)
            cols = [gx[:, 0, st] * xs[None, st]] + ([gu[:, 0, c.input] * us[c.input]] if c.input is not None else [])
            par[f"g_{c.name}"].value = np.column_stack(cols)
        _, px, pu = dyn.jacobian(dyn.radial_power, X, Up)
        w, Es, ti = pr.weights, self.opt.energy_scale_J, nu - 1
        par["g_energy"].value = np.column_stack([w[:, None] * px[:, 0, :] * xs[None, :], w * pu[:, 0, ti] * us[ti]]) / Es
        par["scalars"].value = np.concatenate([[U[0, 0]], U[-1] - U[0], X[-1, :npos] - pr.dyn.x0[:npos]])
        if "theta_steps" in par:
            par["theta_steps"].value = np.diff(U[:, 0])
        if self.periodic:
            par["periodic"].value = X[-1] - pr.x0
            par["x0_box"].value = pr.x0[:npos] - pr.dyn.x0[:npos]
        par["lo"].value = np.minimum((pat.input_lo - U) / us, 0.0)
        par["hi"].value = np.maximum((pat.input_hi - U) / us, 0.0)
        return float(np.max(np.abs(d)))

    def _project(self, U):
        return self.pr.project(U)

    def _buffers(self) -> float:
        s = self.sub
        return float(sum(np.sum(v.value) for v in s.buffers + [s.st]))

    def _duals(self):
        """(y_dyn[P, nx], lambda of every curved path row [P]) of the last QP."""
        sub, pat = self.sub, self.pr.pattern
        lams = [np.asarray(hi.dual_value) - np.asarray(lo.dual_value)
                for c, (hi, lo) in zip(pat.path, sub.c_path) if not c.linear]
        return (np.stack([np.asarray(c.dual_value) for c in sub.c_dyn], axis=1), *lams)

    def reduced_hessian(self, X, U, duals) -> np.ndarray:
        """R[n, n] with R'R = the reduced Hessian of the Lagrangian in scaled controls, projected to PSD.

        ``duals`` = (y_dyn[P, nx], lambda[P] per curved path row): the multipliers of the (scaled) collocation
        rows and of the path laws (module docstring); None for zero multipliers (the first iteration).
        """
        pr = self.pr
        nx, nu, npos, curved = pr.nx, pr.nu, pr.nx // 2, pr.pattern.curved
        if duals is None:
            duals = (np.zeros((pr.P, nx)),) + tuple(np.zeros(pr.P) for _ in curved)
        y_dyn, lams = duals[0], duals[1:]
        Up = pr.point_controls(U)
        Hl = pr.dyn.hessian(self._laws, X, Up)                        # (P, laws, nx + nu, nx + nu)
        c = np.empty((pr.P, npos + len(curved) + 1))
        for i, m in enumerate(range(npos, nx)):
            c[:, i] = (-(pr.h / self._x_scale[m]) * (pr.D.T @ y_dyn[:, m]) if pr.uniform else
                       -(pr.D.T @ (pr.hp * y_dyn[:, m])) / self._x_scale[m])
        for j, lam in enumerate(lams):
            c[:, npos + j] = lam
        c[:, -1] = -pr.weights / self.opt.energy_scale_J
        Hq = np.einsum("pk,pkij->pij", c, Hl)
        _, Jx, Ju = self._rhs_jacobian(X, U)
        Z = np.zeros((pr.P, nx + nu, self.n))
        Z[:, :nx, :] = pr.sensitivities(Jx, Ju)
        Ld = pr._Ld
        for k in range(nu):
            Z[:, nx + k, k::nu] = Ld
        Z *= self.us[None, None, :]
        Y = np.matmul(Hq, Z)
        H = Z.reshape(-1, self.n).T @ Y.reshape(-1, self.n)
        w, V = np.linalg.eigh(0.5 * (H + H.T))
        return np.sqrt(np.maximum(w, 0.0))[:, None] * V.T

    def _set_hessian(self, R):
        self.sub.par["R"].value = R

    def _solve(self):
        import warnings
        import cvxpy as cp
        sub = self.sub
        if self.direct:
            try:
                sub.solve()
            except Exception as exc:                    # a failed solve is judged like cvxpy's SolverError
                sub.prob.status = f"solver_error ({type(exc).__name__})"
                return False
            return sub.prob.status in ("optimal", "optimal_inaccurate") and sub.du.value is not None
        try:
            with warnings.catch_warnings():
                # 'optimal_inaccurate' QPs are accepted and then judged by the merit like any step
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                sub.prob.solve(solver=self.opt.solver, warm_start=True)
        except cp.error.SolverError:
            return False
        return sub.prob.status in ("optimal", "optimal_inaccurate") and sub.du.value is not None

    def _trial(self, X, U, mu):
        sub = self.sub
        Un = self._project(U + np.asarray(sub.du.value) * self.us2)
        if not self.periodic:
            Xn = self._states(Un, X + np.asarray(sub.dx.value) * self._x_scale)
            return Un, Xn, (self.merit(Xn, Un, mu) if Xn is not None else math.inf)
        pr = self.pr
        x_old = pr.x0
        x0n = x_old + np.asarray(sub.dx0.value) * self._x_scale
        # the initial position inside the pattern's box about its centre ((y0, z0) planar, (0, y0, z0) crosswind)
        npos = pr.nx // 2
        centre, tol = pr.dyn.x0[:npos], pr.pattern.terminal_tol
        x0n[:npos] = np.clip(x0n[:npos], centre - tol, centre + tol)
        pr.x0 = x0n                                # the trial's states and merit from its own initial state
        try:
            Xn = self._states(Un, X + np.asarray(sub.dx.value) * self._x_scale)
            phin = self.merit(Xn, Un, mu) if Xn is not None else math.inf
        finally:
            pr.x0 = x_old
        self._pending_x0 = (Xn, x0n)
        return Un, Xn, phin

    # ------------------------------------------------------------------ iterations
    def run(self, X, U, on_iteration: Callable[[dict], None] | None = None, label: str = "",
            final: bool = True, info_extra: dict | None = None) -> SCPResult:
        """run(X, U[N+1, 2]) -> SCPResult: SCP iterations from the given controls.

        ``U`` is first projected onto the linear input constraints (:func:`project_controls`); ``X``
        serves only as a Newton guess (the states are always X(U)). ``info_extra`` is merged into
        every ``on_iteration`` dict (e.g. stage and start index).
        """
        opt, pr, pm = self.opt, self.pr, self.pr.pm
        t_start = time.perf_counter()
        U = self._project(U)
        X = self._states(U, X)
        if X is None:
            raise FloatingPointError("the starting controls give no collocation solution")
        sub = self.sub
        radius, mu = opt.radius0, opt.mu
        phi = self.merit(X, U, mu)
        H = self.reduced_hessian(X, U, None)
        defect = self._set_linearisation(X, U)
        history, sub_times = [], []
        status, stop, message = "max_iterations", "iteration_limit", "iteration limit reached"
        it, fails, last_step, buffers = 0, 0, math.inf, 0.0
        while it < opt.max_iterations:
            it += 1
            self._set_hessian(H)
            sub.par["radius"].value = radius
            sub.par["mu"].value = mu
            t0 = time.perf_counter()
            ok = self._solve()
            sub_s = time.perf_counter() - t0
            sub_times.append(sub_s)
            if not ok:
                fails += 1
                if fails >= 3:
                    status, stop = "solver_error", "solver_error"
                    message = f"subproblem solver {opt.solver} failed 3 times in a row ({sub.prob.status})"
                    break
                radius *= 0.5
                continue
            fails = 0
            buffers = self._buffers()
            pred = phi - (float(sub.prob.value) - pr.energy(X, U) / opt.energy_scale_J)
            duals = self._duals()
            step = max(float(np.max(np.abs(sub.du.value))), float(np.max(np.abs(sub.dx.value))))
            Un, Xn, phin = self._trial(X, U, mu)
            ratio = (phi - phin) / pred if pred > 0 else (1.0 if phin <= phi else -1.0)
            soc = False
            if ratio < opt.eta1 and Xn is not None and opt.second_order_correction and pred > 0:
                Us, Xs, phis = self._second_order_correction(X, U, Xn, Un, mu)
                if Xs is not None and phis < phin:
                    Un, Xn, phin, soc = Us, Xs, phis, True
                    ratio = (phi - phin) / pred
            accepted = bool(ratio > opt.eta0 and Xn is not None and phin < phi + 1e-12)
            old_radius = radius
            if accepted:
                last_step = float(np.max(np.abs((Un - U) / self.us2)))
                X, U, phi = Xn, Un, phin
                H = self.reduced_hessian(X, U, duals)
                defect = self._set_linearisation(X, U)
            if ratio < opt.eta1 or Xn is None:
                radius *= 0.5
            elif ratio > opt.eta2 and step >= 0.9 * radius:
                radius = min(2.0 * radius, opt.radius_max)
            ev = pr.evaluate(X, U)
            info = self._info(it, X, U, ev, old_radius, sub_s, accepted, ratio, mu, label, buffers, defect, soc)
            history.append(self._report(info, info_extra, on_iteration, ev, old_radius, sub_s, soc))
            stop_now = self._stop_test(pred, phi, accepted, last_step, buffers, mu, radius)
            if stop_now is None:
                continue
            if ev.max_violation <= 1.0:
                status, stop = "optimal", stop_now
                message = (f"converged: predicted merit reduction {max(pred, 0.0):.2g} <= {opt.pred_tol:g} (1 + |phi|) "
                           f"or step {last_step:.2g} <= {opt.step_tol:g}; buffers {buffers:.2g}"
                           if stop_now == "converged" else
                           f"trust radius {radius:.2g} below {opt.radius_min:g} at a feasible point")
                break
            if mu < opt.mu_max:
                mu = min(mu * 10.0, opt.mu_max)
                radius = max(radius, opt.radius0)
                phi = self.merit(X, U, mu)
                continue
            status, stop = "infeasible", "infeasible"
            message = (f"constraint '{ev.worst}' cannot be met: violation {ev.violations[ev.worst]:.4g} "
                       f"({_UNITS[ev.worst]}) after {it} iterations")
            break
        ev = pr.evaluate(X, U)
        if status == "max_iterations" and ev.max_violation > 1.0:
            status, stop = "infeasible", "iteration_limit"
            message = (f"constraint '{ev.worst}' not met within {opt.max_iterations} iterations: violation "
                       f"{ev.violations[ev.worst]:.4g} ({_UNITS[ev.worst]})")
        return SCPResult(X=X, U=U, energy_J=ev.energy_J, max_violation=ev.max_violation,
                         violations=ev.violations, status=status, message=message, iterations=it,
                         wall_s=time.perf_counter() - t_start, history=history, start=label, stop=stop,
                         subproblem_s=sub_times, virtual_control_norm=buffers)

    def _report(self, info, info_extra, on_iteration, ev, radius, sub_s, soc) -> dict:
        """One iteration's record: merged with ``info_extra``, printed (``verbose``), sent to ``on_iteration``;
        returns its history entry (the scalars)."""
        label = info["start"]
        if info_extra:
            info.update(info_extra)
        if self.opt.verbose:
            sys.stderr.write(
                f"scp{label} it {info['iteration']:3d}  E {ev.energy_J:10.1f} J  viol {ev.max_violation:9.3g} "
                f"({ev.worst})  r {radius:8.2e}  ratio {info['ratio']:7.3f} {'acc' if info['accepted'] else 'rej'}"
                f"{' soc' if soc else '    '}  buffers {info['virtual_control_norm']:8.2e}  mu {info['mu']:g}  "
                f"sub {sub_s * 1e3:6.1f} ms\n")
        if on_iteration is not None:
            on_iteration(info)
        return {k: v for k, v in info.items() if not isinstance(v, np.ndarray)}

    def _stop_test(self, pred, phi, accepted, last_step, buffers, mu, radius) -> str | None:
        """'converged' (predicted merit reduction or accepted step below tolerance, virtual controls negligible),
        'trust_region' (radius below its minimum) or None (go on)."""
        opt = self.opt
        stationary = pred <= opt.pred_tol * (1 + abs(phi))
        small = accepted and last_step < opt.step_tol
        if (stationary or small) and buffers <= opt.buffer_tol * max(1.0, mu):
            return "converged"
        if radius < opt.radius_min:
            return "trust_region"
        return None

    def _second_order_correction(self, X, U, Xn, Un, mu):
        """Re-solve with the curved path rows and the terminal rows shifted by the trial's nonlinear residuals."""
        pr, sub = self.pr, self.sub
        par, pat = sub.par, pr.pattern
        npos, nu = pr.nx // 2, pr.nu
        Upn = pr.point_controls(Un)
        saved = {c.name: par[c.name].value.copy() for c in pat.curved}
        for c, g_lin in zip(pat.path, sub.path_lin):
            if not c.linear:
                par[c.name].value = saved[c.name] + (c.law(Xn, Upn) - np.asarray(g_lin.value))
        v0 = par["scalars"].value.copy()
        v = v0.copy()
        v[1 + nu:] += (Xn[-1, :npos] - pr.dyn.x0[:npos]) - np.asarray(sub.terminal_lin.value)
        par["scalars"].value = v
        ok = self._solve()
        for name, val in saved.items():
            par[name].value = val
        par["scalars"].value = v0
        if not ok:
            return None, None, math.inf
        return self._trial(X, U, mu)

    def _states(self, U, X_guess=None):
        """X(U) by the collocation solve (global Newton from the guess, else interval by interval)."""
        try:
            if X_guess is not None and np.all(np.isfinite(X_guess)):
                X = self.pr.simulate_from(U, X_guess)
            else:
                X = self.pr.simulate(U)
        except (FloatingPointError, np.linalg.LinAlgError, RuntimeError, ValueError):
            return None
        if not np.all(np.isfinite(X)) or np.max(np.abs(self.pr.defects(X, U))) > 1e-8:
            return None
        return X

    def _info(self, it, X, U, ev, radius, sub_s, accepted, ratio, mu, label, buffers, defect, soc):
        pr, pat = self.pr, self.pr.pattern
        nodes = pr.node_states(X)
        info = {"iteration": it, "t_s": pr.t_nodes.copy()}
        info.update({name: nodes[:, i] for i, name in enumerate(pat.position_names)})
        info.update({name: U[:, k].copy() for k, name in enumerate(pat.input_names)})
        info.update({"energy_J": ev.energy_J, "violation": ev.max_violation, "worst_constraint": ev.worst,
                     "trust_radius": radius, "subproblem_s": sub_s, "accepted": bool(accepted), "ratio": float(ratio),
                     "mu": mu, "start": label, "virtual_control_norm": buffers, "dynamics_defect": defect,
                     "second_order_correction": bool(soc), "segments": pr.N})
        if pat.name != "planar":
            info["pattern"] = pat.name
        return info


def solve_scp(problem: PumpingCycleProblem, options: SCPOptions | None = None, warm_start=None,
              on_iteration: Callable[[dict], None] | None = None, start: str = "equilibrium") -> SCPResult:
    """solve_scp(problem, options=None, warm_start=None, on_iteration=None, start='equilibrium') -> SCPResult

    One local SCP run: from ``warm_start=(X, U)`` (X may be None; ``start`` = 'warm start'), or from the paper's
    equilibrium guess (trim inputs held). The globalised plan from many starts is
    :func:`optim.globalise.plan_global` (what :func:`optim.plan` uses).

    A 3-segment plan from the equilibrium guess: feasible, and the cycle produces energy (the paper's 40
    segments give 19.6 kJ; three piecewise-linear segments cannot follow its reel-out and reel-in as closely):

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel, PumpingCycleProblem
    >>> res = solve_scp(PumpingCycleProblem(PointMassModel.from_model(load_model()), segments=3))
    >>> print(res.status, res.stop, f"{res.energy_J / 1e3:.2f} kJ", res.energy_J > 0)
    optimal converged 4.36 kJ True
    """
    opt = options or SCPOptions()
    t0 = time.perf_counter()
    if warm_start is not None:
        X, U = warm_start
        U = np.asarray(U, dtype=float)
        res = SCPSolver(problem, opt).run(X, U, on_iteration, label="[warm]")
        res.start = "warm start"
        res.wall_s = time.perf_counter() - t0
        return res
    if start == "equilibrium":
        X, U = problem.equilibrium_guess()
        res = SCPSolver(problem, opt).run(X, U, on_iteration, label="[equilibrium]")
        res.start = "equilibrium"
        return res
    raise ValueError(f"start: expected 'equilibrium' or a warm_start (the globalised plan is "
                     f"optim.globalise.plan_global), got {start!r}")
