"""Sequential convex programming (SCP, SCvx-type) for the pumping-cycle problem, in cvxpy (DPP).

Entry points: :func:`solve_scp` (front end: one local run from a start; the globalised plan of many
starts is :mod:`optim.globalise`), :class:`SCPSolver` (one local run: ``SCPSolver(problem, options).run(X, U)``),
:class:`SCPOptions`, :class:`SCPResult`, :func:`project_controls`.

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
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from optim.problem import PumpingCycleProblem

__all__ = ["SCPOptions", "SCPResult", "SCPSolver", "solve_scp", "project_controls"]


@dataclass
class SCPOptions:
    """Options of one local SCP run (all have defaults; units in names).

    solver: cvxpy solver of the subproblems (CLARABEL; ECOS or SCS if installed).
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
    """

    solver: str = "CLARABEL"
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


@dataclass
class SCPResult:
    """Result of an SCP run: states X[P, 4] at the collocation points, nodal controls U[N+1, 2].

    status: 'optimal' | 'infeasible' | 'max_iterations' | 'solver_error'; stop: the condition that
    ended the run ('converged', 'trust_region', 'iteration_limit', 'solver_error', 'infeasible');
    message in words. energy_J (J), max_violation (tolerance units, <= 1 is feasible), violations
    (per group, own units), iterations (subproblems solved), wall_s (s), subproblem_s (s per
    iteration), virtual_control_norm (sum of the last subproblem's buffers, scaled units), history
    (one dict per iteration), start (name of the start), starts (records of every start of a
    globalised plan).
    """

    X: np.ndarray
    U: np.ndarray
    energy_J: float
    max_violation: float
    violations: dict
    status: str
    message: str
    iterations: int
    wall_s: float
    history: list = field(default_factory=list)
    start: str = ""
    starts: list = field(default_factory=list)
    stop: str = ""
    subproblem_s: list = field(default_factory=list)
    virtual_control_norm: float = 0.0


_UNITS = {"dynamics": "m or m/s defect", "alpha": "rad over alpha_max", "terminal_y": "m outside the box",
          "terminal_z": "m outside the box", "cyclic_theta": "rad over the tolerance",
          "cyclic_tension": "N over the tolerance", "theta_bounds": "rad", "tension_bounds": "N",
          "pitch_rate": "rad/s over the pitch-rate bound",
          "terminal_x": "m outside the box", "height": "m below the lowest height",
          "elevation": "rad outside the elevation range", "cyclic_bank": "rad over the tolerance",
          "bank_bounds": "rad", "periodic": "m or m/s of x(t1) - x(t0)"}

_X_SCALE = np.array([10.0, 10.0, 2.0, 2.0])       # m, m, m/s, m/s per unit of dx


def project_controls(pm, U, periodic: bool = False) -> np.ndarray:
    """project_controls(pm, U[N+1, 2], periodic=False) -> U meeting every linear input constraint of SPEC §7.

    Clips to the input bounds, |theta(0)| to alpha_max (at rest alpha = theta) and the last node
    into the cyclic tolerance around the first; ``periodic``: the last node equal to the first (the start is
    not at rest, so no bound on theta(0)).
    """
    U = np.array(U, dtype=float)
    U[:, 0] = np.clip(U[:, 0], pm.theta_min_rad, pm.theta_max_rad)
    U[:, 1] = np.clip(U[:, 1], pm.tension_min_N, pm.tension_max_N)
    if periodic:
        U[-1] = U[0]
        return U
    U[0, 0] = np.clip(U[0, 0], -pm.alpha_max_rad, pm.alpha_max_rad)
    U[-1, 0] = np.clip(U[-1, 0], U[0, 0] - pm.cyclic_theta_tol_rad, U[0, 0] + pm.cyclic_theta_tol_rad)
    U[-1, 1] = np.clip(U[-1, 1], U[0, 1] - pm.cyclic_tension_tol_N, U[0, 1] + pm.cyclic_tension_tol_N)
    rate = getattr(pm, "pitch_rate_max_rad_s", None)
    if rate is not None:
        # the pitch-rate bound: clip each step forward from theta(0), the last node into the cyclic tolerance, then
        # backward from it (the two chains meet: the box is convex and theta(0) itself is feasible)
        d = rate * pm.duration_s / (len(U) - 1)
        for k in range(1, len(U)):
            U[k, 0] = np.clip(U[k, 0], U[k - 1, 0] - d, U[k - 1, 0] + d)
        U[-1, 0] = np.clip(U[-1, 0], U[0, 0] - pm.cyclic_theta_tol_rad, U[0, 0] + pm.cyclic_theta_tol_rad)
        for k in range(len(U) - 2, 0, -1):
            U[k, 0] = np.clip(U[k, 0], U[k + 1, 0] - d, U[k + 1, 0] + d)
    return U


class _Subproblem:
    """The DPP cvxpy QP of the module docstring for one discretised problem, built once."""

    def __init__(self, pr: PumpingCycleProblem, opt: SCPOptions, us2):
        import cvxpy as cp

        pm = pr.pm
        P, N = pr.P, pr.N
        n = 2 * (N + 1)
        xs = _X_SCALE
        self.par = par = {}

        def p(name, shape=(), **kw):
            par[name] = cp.Parameter(shape, name=name, **kw)
            return par[name]

        self.dx = dx = cp.Variable((P, 4), name="dx")
        self.du = du = cp.Variable((N + 1, 2), name="du")
        self.sa = sa = cp.Variable(P, nonneg=True, name="s_alpha")
        periodic = bool(getattr(pr, "periodic", False))
        self.st = st = cp.Variable(4 if periodic else 2, nonneg=True, name="s_terminal")
        # periodic: the initial state's deviation dx0 (scaled like dx) enters the first interval's rows
        self.dx0 = dx0 = cp.Variable(4, name="dx0") if periodic else None
        r, mu = p("radius", nonneg=True), p("mu", nonneg=True)
        # few stacked parameters (each assignment is validated by cvxpy): columns documented inline
        jac = p("jac", (P, 12))          # [d a_y/dx (4), d a_y/du (2), d a_z/dx (4), d a_z/du (2)], scaled
        dfc = p("defect", (P, 4))        # -(collocation defects) / x_scale
        gal = p("g_alpha", (P, 5))       # [d alpha/dx (4), d alpha/dtheta], scaled
        gen = p("g_energy", (P, 5))      # [w dP/dx (4), w dP/dT] / E_s, scaled
        vec = p("scalars", 5)            # [theta(0), theta(t1) - theta(0), T(t1) - T(0), y_T - y0, z_T - z0]
        dup = pr.L @ du                                         # scaled point-control deviations
        dF = [dx[:, 2] * (xs[2] / xs[0]), dx[:, 3] * (xs[3] / xs[1])]
        for c0 in (0, 6):
            e = 0
            for m in range(4):
                e = e + cp.multiply(jac[:, c0 + m], dx[:, m])
            for k in range(2):
                e = e + cp.multiply(jac[:, c0 + 4 + k], dup[:, k])
            dF.append(e)
        if periodic:
            first = pr.first.astype(float)
            self.c_dyn = [dx[:, m] - pr.S @ dx[:, m] - first * dx0[m] - pr.h * (pr.D @ dF[m]) == dfc[:, m]
                          for m in range(4)]
        else:
            self.c_dyn = [dx[:, m] - pr.S @ dx[:, m] - pr.h * (pr.D @ dF[m]) == dfc[:, m] for m in range(4)]
        a = p("alpha", P)
        for m in range(4):
            a = a + cp.multiply(gal[:, m], dx[:, m])
        a = a + cp.multiply(gal[:, 4], dup[:, 0])
        self.alpha_lin = a
        am, ea = pm.alpha_max_rad, opt.alpha_scale_rad
        self.c_alpha_hi = a <= am + ea * sa
        self.c_alpha_lo = -a <= am + ea * sa
        tol = np.array([pm.terminal_y_tol_m, pm.terminal_z_tol_m])
        if periodic:
            # x(t1) - x(t0) (m, m, m/s, m/s) linearised, with buffers; the initial position in the box (hard);
            # the inputs exactly cyclic (the iterate's are: project_controls)
            e = p("periodic", 4) + cp.multiply(xs, dx[-1, :] - dx0)
            self.terminal_lin = e
            self.c_term_hi = e <= st
            self.c_term_lo = -e <= st
            b0 = p("x0_box", 2) + cp.multiply(xs[:2], dx0[:2])
            cons = self.c_dyn + [self.c_alpha_hi, self.c_alpha_lo, self.c_term_hi, self.c_term_lo,
                                 cp.abs(b0) <= tol, du >= p("lo", (N + 1, 2)), du <= p("hi", (N + 1, 2)),
                                 du[-1, :] == du[0, :], cp.abs(du) <= r, cp.abs(dx) <= r, cp.abs(dx0) <= r]
        else:
            e = vec[3:5] + cp.multiply(xs[:2], dx[-1, :2])
            self.terminal_lin = e
            self.c_term_hi = e <= tol + st
            self.c_term_lo = -e <= tol + st
            cons = self.c_dyn + [self.c_alpha_hi, self.c_alpha_lo, self.c_term_hi, self.c_term_lo,
                                 cp.abs(vec[0] + us2[0] * du[0, 0]) <= am,
                                 du >= p("lo", (N + 1, 2)), du <= p("hi", (N + 1, 2)),
                                 cp.abs(vec[1] + us2[0] * (du[-1, 0] - du[0, 0])) <= pm.cyclic_theta_tol_rad,
                                 cp.abs(vec[2] + us2[1] * (du[-1, 1] - du[0, 1])) <= pm.cyclic_tension_tol_N,
                                 cp.abs(du) <= r, cp.abs(dx) <= r]
        if pm.pitch_rate_max_rad_s is not None:     # linear in the controls: exact, hard
            dth = p("theta_steps", N)                 # theta_k+1 - theta_k at the current controls
            cons.append(cp.abs(dth + us2[0] * (du[1:, 0] - du[:-1, 0]))
                        <= pm.pitch_rate_max_rad_s * pm.duration_s / N)
        E = gen[:, 4] @ dup[:, 1]
        for m in range(4):
            E = E + gen[:, m] @ dx[:, m]
        prox = cp.sum_squares(du) + cp.sum_squares(dx) + (cp.sum_squares(dx0) if periodic else 0)
        obj = (-E + 0.5 * cp.sum_squares(p("R", (n, n)) @ cp.vec(du, order="C"))
               + opt.prox_weight * prox + mu * (cp.sum(sa) + cp.sum(st)))
        self.prob = cp.Problem(cp.Minimize(obj), cons)
        assert self.prob.is_dcp(dpp=True)


def _laws(pm):
    """Pointwise laws whose curvature enters the Lagrangian: (a_y, a_z, alpha, power)."""
    def f(x, u):
        a = pm.rhs(x, u)
        return np.stack([a[..., 2], a[..., 3], pm.alpha(x, u), pm.radial_power(x, u)], axis=-1)
    return f


class SCPSolver:
    """SCPSolver(problem, options=None): SCP runs on one discretised problem (module docstring).

    :meth:`run` iterates from given controls; the QP is a cvxpy problem built once and re-solved
    with new parameter values (DPP).
    """

    def __init__(self, problem: PumpingCycleProblem, options: SCPOptions | None = None):
        self.pr = problem
        self.opt = options or SCPOptions()
        pm = problem.pm
        self.n = 2 * (problem.N + 1)
        self.us2 = np.array([max(pm.theta_max_rad - pm.theta_min_rad, 1e-3) / 2,
                             max(pm.tension_max_N - pm.tension_min_N, 1.0) / 2])
        self.us = np.tile(self.us2, problem.N + 1)
        self._sub: _Subproblem | None = None
        self._laws = _laws(pm)
        self._x_scale = _X_SCALE
        if self.periodic:                 # the SOC shifts the terminal-box rows of the paper's problem only
            self.opt = replace(self.opt, second_order_correction=False)
        self._pending_x0 = None           # (X, x0) of the last trial of a periodic run

    @property
    def periodic(self) -> bool:
        """The problem is the periodic variant (its ``periodic`` flag; subclasses' problems have none)."""
        return bool(getattr(self.pr, "periodic", False))

    @property
    def sub(self) -> _Subproblem:
        if self._sub is None:
            self._sub = _Subproblem(self.pr, self.opt, self.us2)
        return self._sub

    # ------------------------------------------------------------------ nonlinear merit
    def violation(self, X, U) -> float:
        """V(U): L1 sum of the scaled nonlinear-constraint excesses (alpha, terminal box)."""
        pr, pm = self.pr, self.pr.pm
        al = pm.alpha(X, pr.point_controls(U))
        va = np.maximum(0.0, np.abs(al) - pm.alpha_max_rad) / self.opt.alpha_scale_rad
        if self.periodic:
            return float(np.sum(va) + np.sum(np.abs(X[-1] - pr.x0)))
        vt = (max(0.0, abs(X[-1, 0] - pm.y0_m) - pm.terminal_y_tol_m)
              + max(0.0, abs(X[-1, 1] - pm.z0_m) - pm.terminal_z_tol_m))
        return float(np.sum(va) + vt)

    def merit(self, X, U, mu) -> float:
        """phi = -E/E_s + mu V (exact L1 penalty, module docstring)."""
        return -self.pr.energy(X, U) / self.opt.energy_scale_J + mu * self.violation(X, U)

    # ------------------------------------------------------------------ model
    def _set_linearisation(self, X, U):
        pr, pm, par, xs, us2 = self.pr, self.pr.pm, self.sub.par, _X_SCALE, self.us2
        pending = getattr(self, "_pending_x0", None)
        if self.periodic and pending is not None and pending[0] is X:
            pr.x0 = pending[1]                     # the accepted trial's initial state becomes the iterate's
        self._pending_x0 = None
        Up = pr.point_controls(U)
        F, Jx, Ju = pm.jacobian(pm.rhs, X, Up)
        jac = np.empty((pr.P, 12))
        for c0, rr in ((0, 2), (6, 3)):
            jac[:, c0:c0 + 4] = Jx[:, rr, :] * xs[None, :] / xs[rr]
            jac[:, c0 + 4:c0 + 6] = Ju[:, rr, :] * us2[None, :] / xs[rr]
        par["jac"].value = jac
        d = X - pr.starts(X) - pr.h * (pr.D @ F)
        par["defect"].value = -d / xs[None, :]
        al, gx, gu = pm.jacobian(pm.alpha, X, Up)
        par["alpha"].value = al[:, 0]
        par["g_alpha"].value = np.column_stack([gx[:, 0, :] * xs[None, :], gu[:, 0, 0] * us2[0]])
        _, px, pu = pm.jacobian(pm.radial_power, X, Up)
        w, Es = pr.weights, self.opt.energy_scale_J
        par["g_energy"].value = np.column_stack([w[:, None] * px[:, 0, :] * xs[None, :], w * pu[:, 0, 1] * us2[1]]) / Es
        par["scalars"].value = np.array([U[0, 0], U[-1, 0] - U[0, 0], U[-1, 1] - U[0, 1],
                                         X[-1, 0] - pm.y0_m, X[-1, 1] - pm.z0_m])
        if "theta_steps" in par:
            par["theta_steps"].value = np.diff(U[:, 0])
        if self.periodic:
            par["periodic"].value = X[-1] - pr.x0
            par["x0_box"].value = pr.x0[:2] - np.array([pm.y0_m, pm.z0_m])
        lo = np.array([pm.theta_min_rad, pm.tension_min_N])
        hi = np.array([pm.theta_max_rad, pm.tension_max_N])
        par["lo"].value = np.minimum((lo - U) / us2, 0.0)
        par["hi"].value = np.maximum((hi - U) / us2, 0.0)
        return float(np.max(np.abs(d)))

    def _project(self, U):
        return project_controls(self.pr.pm, U, periodic=self.periodic)

    def _buffers(self) -> float:
        return float(np.sum(self.sub.sa.value) + np.sum(self.sub.st.value))

    def _duals(self):
        sub = self.sub
        return (np.stack([np.asarray(c.dual_value) for c in sub.c_dyn], axis=1),
                np.asarray(sub.c_alpha_hi.dual_value) - np.asarray(sub.c_alpha_lo.dual_value))

    def reduced_hessian(self, X, U, duals) -> np.ndarray:
        """R[n, n] with R'R = the reduced Hessian of the Lagrangian in scaled controls, projected to PSD.

        ``duals`` = (y_dyn[P, 4], lam_alpha[P]): the multipliers of the (scaled) collocation rows and
        of alpha (module docstring); None for zero multipliers (the first iteration).
        """
        pr, pm = self.pr, self.pr.pm
        y_dyn, lam_alpha = duals if duals is not None else (np.zeros((pr.P, 4)), np.zeros(pr.P))
        Up = pr.point_controls(U)
        Hl = pm.hessian(self._laws, X, Up)                            # (P, 4, 6, 6)
        c = np.empty((pr.P, 4))
        for i, m in enumerate((2, 3)):
            c[:, i] = -(pr.h / _X_SCALE[m]) * (pr.D.T @ y_dyn[:, m])
        c[:, 2] = lam_alpha
        c[:, 3] = -pr.weights / self.opt.energy_scale_J
        Hq = np.einsum("pk,pkij->pij", c, Hl)
        lin = pr.linearise(X, U)
        Z = np.empty((pr.P, 6, self.n))
        Z[:, :4, :] = lin.dX_dU
        Z[:, 4:, :] = 0.0
        Ld = pr._Ld
        Z[:, 4, 0::2] = Ld
        Z[:, 5, 1::2] = Ld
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
        pr, pm = self.pr, self.pr.pm
        x_old = pr.x0
        x0n = x_old + np.asarray(sub.dx0.value) * self._x_scale
        x0n[0] = np.clip(x0n[0], pm.y0_m - pm.terminal_y_tol_m, pm.y0_m + pm.terminal_y_tol_m)
        x0n[1] = np.clip(x0n[1], pm.z0_m - pm.terminal_z_tol_m, pm.z0_m + pm.terminal_z_tol_m)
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
        """Re-solve with the alpha and terminal rows shifted by the trial's nonlinear residuals."""
        pr, pm, sub = self.pr, self.pr.pm, self.sub
        par = sub.par
        a_lin = np.asarray(sub.alpha_lin.value)
        e_lin = np.asarray(sub.terminal_lin.value)
        a_n = pm.alpha(Xn, pr.point_controls(Un))
        e_n = Xn[-1, :2] - np.array([pm.y0_m, pm.z0_m])
        a0, v0 = par["alpha"].value.copy(), par["scalars"].value.copy()
        v = v0.copy()
        v[3:5] += e_n - e_lin
        par["alpha"].value = a0 + (a_n - a_lin)
        par["scalars"].value = v
        ok = self._solve()
        par["alpha"].value, par["scalars"].value = a0, v0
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
        nodes = self.pr.node_states(X)
        return {"iteration": it, "t_s": self.pr.t_nodes.copy(), "y_m": nodes[:, 0], "z_m": nodes[:, 1],
                "theta_rad": U[:, 0].copy(), "tension_N": U[:, 1].copy(), "energy_J": ev.energy_J,
                "violation": ev.max_violation, "worst_constraint": ev.worst, "trust_radius": radius,
                "subproblem_s": sub_s, "accepted": bool(accepted), "ratio": float(ratio), "mu": mu,
                "start": label, "virtual_control_norm": buffers, "dynamics_defect": defect,
                "second_order_correction": bool(soc), "segments": self.pr.N}


def solve_scp(problem: PumpingCycleProblem, options: SCPOptions | None = None, warm_start=None,
              on_iteration: Callable[[dict], None] | None = None, start: str = "equilibrium") -> SCPResult:
    """solve_scp(problem, options=None, warm_start=None, on_iteration=None, start='equilibrium') -> SCPResult

    One local SCP run: from ``warm_start=(X, U)`` (X may be None; ``start`` = 'warm start'), or from the paper's
    equilibrium guess (trim inputs held). The globalised plan from many starts is
    :func:`optim.globalise.plan_global` (what :func:`optim.plan` uses).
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
