"""Sequential convex programming (SCP) for the pumping-cycle problem, in cvxpy (DPP).

Entry points: :func:`solve_scp` (plain front end, starts from the paper's equilibrium guess and
runs the deterministic multistart from the equilibrium documented there), :class:`SCPSolver` (one SCP run
from a given trajectory: ``SCPSolver(problem, options).run(X, U)``), :class:`SCPOptions`,
:class:`SCPResult`.

Method (one iteration, about the current iterate z = (X, U) of the Radau collocation of
:mod:`optim.problem`):

- the dynamics f and the angle of attack alpha are linearised at every collocation point (central
  differences of :mod:`optim.pointmass`); the collocation defects get virtual controls ``nu`` and the
  alpha / terminal / cyclic constraints slacks, so a linearisation is never infeasible;
- the energy (SPEC §7, J) is linearised, and the convex model gets curvature from the PSD part of
  the Hessian of the bilinear integrand ``T v_r`` (``-dT dv_r = 1/4[(dT/a - a dv_r)^2 - (dT/a + a
  dv_r)^2]``, the first square is kept) plus a small proximal term in scaled variables;
- a box trust region ``|dz_i| <= r s_i`` in scaled variables (s = typical ranges) bounds the step;
- the subproblem minimises ``m(z) = -E_lin/E_s + mu (sum|nu| + slacks) + curvature + proximal``,
  a QP solved by cvxpy (Clarabel by default). The problem is built once with cvxpy Parameters
  (DPP) and re-solved each iteration;
- the step is judged with the exact-penalty merit ``phi(z) = -E/E_s + mu * V(z)`` (V = L1 sum of
  scaled nonlinear constraint violations): ratio = actual / predicted reduction; accept if
  ratio > eta0; the radius shrinks (x0.5) if ratio < eta1, grows (x2) if ratio > eta2 and the
  step reached the box.

Stop criterion (documented, :class:`SCPOptions`): the predicted merit reduction of a subproblem
with trust radius >= ``radius0`` is below ``pred_tol (1 + |phi|)`` (the convex model sees no gain:
first-order stationarity of the merit), or the trust radius falls below ``radius_min``. When an
accepted step is small (scaled size below ``step_tol`` or merit change below
``merit_tol (1 + |phi|)``) the radius is reset to ``radius0`` to test stationarity; after
``max_confirmations`` such resets without meeting the test the method stops as converged. The result is
``optimal`` if every constraint group meets its tolerance (:meth:`PumpingCycleProblem.evaluate`
``max_violation <= 1``); otherwise the penalty ``mu`` is raised (x10, up to ``mu_max``) and the
method continues; if it still cannot meet them, ``infeasible`` naming the constraint group that
is violated. ``max_iterations`` bounds the total number of subproblems (status
``max_iterations`` if feasible, ``infeasible`` if not).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, asdict
from typing import Callable

import numpy as np

from .problem import PumpingCycleProblem

__all__ = ["SCPOptions", "SCPResult", "SCPSolver", "solve_scp", "DEFAULT_BOX_CONTINUATION_M", "DEFAULT_SWITCH_FRACTIONS"]

#: terminal-box half-widths (m) of the homotopy stages of :func:`solve_scp`
DEFAULT_BOX_CONTINUATION_M = (1000.0, 100.0, 30.0)
#: switch times (fractions of t1) of the multistart guesses of :func:`solve_scp`
DEFAULT_SWITCH_FRACTIONS = (0.3, 0.4, 0.5)


@dataclass
class SCPOptions:
    """Options of the SCP method (all have defaults; units in names).

    solver: cvxpy solver name of the subproblems (CLARABEL, ECOS, SCS, ...).
    max_iterations: bound on the number of subproblems of one run.
    mu: initial exact-penalty weight (merit units per unit of scaled violation); mu_max: its cap.
    energy_scale_J: E_s, energy unit of the merit.
    radius0, radius_min, radius_max: trust-region radius (scaled box) start, floor, cap.
    eta0, eta1, eta2: acceptance, shrink and grow thresholds of the actual/predicted ratio.
    prox_weight: weight of the proximal term (per scaled variable squared, merit units).
    project: after each subproblem, re-solve the collocation equations for the new controls
        (states = :meth:`PumpingCycleProblem.simulate`), so every iterate satisfies the dynamics
        and the merit is not dominated by second-order defects (Maratos effect); falls back to the
        subproblem's states if the Newton solve fails.
    curvature: keep the PSD part of the energy Hessian (True) or use a linear objective (False).
    pred_tol, step_tol, merit_tol, max_confirmations: stop criterion (see module docstring).
    verbose: per-iteration progress line on stderr.
    """

    solver: str = "CLARABEL"
    max_iterations: int = 150
    mu: float = 10.0
    mu_max: float = 1e4
    energy_scale_J: float = 1000.0
    radius0: float = 0.5
    radius_min: float = 1e-6
    radius_max: float = 4.0
    eta0: float = 1e-4
    eta1: float = 0.25
    eta2: float = 0.5
    prox_weight: float = 1e-3
    curvature: bool = True
    project: bool = True
    pred_tol: float = 2e-5
    step_tol: float = 1e-5
    merit_tol: float = 5e-5
    max_confirmations: int = 10
    verbose: bool = True


@dataclass
class SCPResult:
    """Result of an SCP run: states X[P, 4] at the collocation points, nodal controls U[N+1, 2].

    status: 'optimal' | 'infeasible' | 'max_iterations' | 'solver_error'; message names the
    violated constraint for 'infeasible'. energy_J (J), max_violation (tolerance units, <= 1 is
    feasible), violations (per group, own units), iterations (subproblems solved), wall_s (s),
    history (one dict per iteration).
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


# the nonlinear constraint groups of the merit and their scales (unit of one scaled violation)
_DEFECT_SCALE = np.array([1.0, 1.0, 1.0, 1.0])     # m, m, m/s, m/s
_ALPHA_SCALE = 0.01                                 # rad
_TERM_SCALE = np.array([1.0, 1.0, 0.01, 1.0])       # m, m, rad, N


class SCPSolver:
    """SCPSolver(problem, options=None): the DPP cvxpy subproblem, built once; :meth:`run` iterates."""

    def __init__(self, problem: PumpingCycleProblem, options: SCPOptions | None = None):
        import cvxpy as cp

        self.pr = problem
        self.opt = options or SCPOptions()
        pm = problem.pm
        P, N = problem.P, problem.N
        self.xs = np.array([10.0, 10.0, 2.0, 2.0])
        self.us = np.array([max(pm.theta_max_rad - pm.theta_min_rad, 1e-3) / 2,
                            max(pm.tension_max_N - pm.tension_min_N, 1.0) / 2])
        X = cp.Variable((P, 4), name="X")
        U = cp.Variable((N + 1, 2), name="U")
        nu = cp.Variable((P, 4), name="nu")
        sa = cp.Variable(P, nonneg=True, name="s_alpha")
        st = cp.Variable(4, nonneg=True, name="s_term")
        self.v = dict(X=X, U=U, nu=nu, sa=sa, st=st)
        par = {}

        def p(name, shape, **kw):
            par[name] = cp.Parameter(shape, name=name, **kw)
            return par[name]

        Xb, Ub = p("Xbar", (P, 4)), p("Ubar", (N + 1, 2))
        r = p("radius", (), nonneg=True)
        mu = p("mu", (), nonneg=True)
        Up = problem.L @ U                                   # (P, 2) point controls, affine
        cons = []
        # linearised accelerations: F_r = c_r + sum_m Jx[r, m] X_m + sum_m Ju[r, m] u_m
        Frows = [X[:, 2], X[:, 3]]
        for rr in (2, 3):
            e = p(f"c{rr}", P)
            for m in range(4):
                e = e + cp.multiply(p(f"Jx{rr}{m}", P), X[:, m])
            for m in range(2):
                e = e + cp.multiply(p(f"Ju{rr}{m}", P), Up[:, m])
            Frows.append(e)
        x0 = problem.x0
        first = problem.first.astype(float)
        for m in range(4):
            d = X[:, m] - problem.S @ X[:, m] - x0[m] * first - problem.h * (problem.D @ Frows[m])
            cons.append(d == _DEFECT_SCALE[m] * nu[:, m])
        # angle of attack, linearised, at every collocation point; exact at t = 0 (at rest)
        a = p("ca", P)
        for m in range(4):
            a = a + cp.multiply(p(f"ga{m}", P), X[:, m])
        a = a + cp.multiply(p("gth", P), Up[:, 0])
        am = pm.alpha_max_rad
        cons += [a <= am + _ALPHA_SCALE * sa, -a <= am + _ALPHA_SCALE * sa, cp.abs(U[0, 0]) <= am]
        # inputs (hard), terminal box and cyclic inputs (slacked)
        cons += [U[:, 0] >= pm.theta_min_rad, U[:, 0] <= pm.theta_max_rad,
                 U[:, 1] >= pm.tension_min_N, U[:, 1] <= pm.tension_max_N]
        self.box = [pm.terminal_y_tol_m, pm.terminal_z_tol_m]
        tol_y, tol_z = p("tol_y", (), nonneg=True), p("tol_z", (), nonneg=True)
        tol_y.value, tol_z.value = self.box
        cons += [cp.abs(X[-1, 0] - pm.y0_m) <= tol_y + _TERM_SCALE[0] * st[0],
                 cp.abs(X[-1, 1] - pm.z0_m) <= tol_z + _TERM_SCALE[1] * st[1],
                 cp.abs(U[-1, 0] - U[0, 0]) <= pm.cyclic_theta_tol_rad + _TERM_SCALE[2] * st[2],
                 cp.abs(U[-1, 1] - U[0, 1]) <= pm.cyclic_tension_tol_N + _TERM_SCALE[3] * st[3]]
        # trust region (scaled box)
        cons += [cp.abs(U - Ub) <= r * np.tile(self.us, (N + 1, 1)),
                 cp.abs(X - Xb) <= r * np.tile(self.xs, (P, 1))]
        # linearised energy (J): sum_p w_p (gx_p . X_p + gT_p T_p) + const
        E = p("cE", ())
        for m in range(4):
            E = E + cp.sum(cp.multiply(p(f"gE{m}", P), X[:, m]))
        E = E + cp.sum(cp.multiply(p("gET", P), Up[:, 1]))
        obj = -E / self.opt.energy_scale_J
        obj = obj + mu * (cp.sum(cp.abs(nu)) + cp.sum(sa) + cp.sum(st))
        self.E_lin = E
        if self.opt.curvature:
            # PSD part of the Hessian of -w T v_r: 1/4 w (dT/a - a dv_r)^2, in units of E_s
            self.a_bal = math.sqrt(self.us[1] / 10.0)
            dv = p("cv", P)
            for m in range(4):
                dv = dv + cp.multiply(p(f"gv{m}", P), X[:, m])
            sw = np.sqrt(problem.weights / self.opt.energy_scale_J) / 2
            dT = Up[:, 1] - problem.L @ Ub[:, 1]
            obj = obj + cp.sum_squares(cp.multiply(sw, dT / self.a_bal - self.a_bal * dv))
        if self.opt.prox_weight > 0:
            w = self.opt.prox_weight
            obj = obj + w * (cp.sum_squares(cp.multiply(1 / np.tile(self.us, (N + 1, 1)), U - Ub))
                             + cp.sum_squares(cp.multiply(1 / np.tile(self.xs, (P, 1)), X - Xb)))
        self.par = par
        self.prob = cp.Problem(cp.Minimize(obj), cons)
        assert self.prob.is_dcp(dpp=True)

    def set_terminal_box(self, tol_y_m: float, tol_z_m: float) -> None:
        """Terminal box half-widths used by the subproblem and the merit (continuation)."""
        self.box = [float(tol_y_m), float(tol_z_m)]
        self.par["tol_y"].value, self.par["tol_z"].value = self.box

    # ------------------------------------------------------------------ nonlinear merit
    def _violation_terms(self, X, U):
        pr, pm = self.pr, self.pr.pm
        d = pr.defects(X, U)
        Up = pr.point_controls(U)
        al = pm.alpha(X, Up)
        sa = np.maximum(0.0, np.abs(al) - pm.alpha_max_rad) / _ALPHA_SCALE
        st = np.array([max(0.0, abs(X[-1, 0] - pm.y0_m) - self.box[0]),
                       max(0.0, abs(X[-1, 1] - pm.z0_m) - self.box[1]),
                       max(0.0, abs(U[-1, 0] - U[0, 0]) - pm.cyclic_theta_tol_rad),
                       max(0.0, abs(U[-1, 1] - U[0, 1]) - pm.cyclic_tension_tol_N)]) / _TERM_SCALE
        return float(np.sum(np.abs(d) / _DEFECT_SCALE) + np.sum(sa) + np.sum(st))

    def merit(self, X, U, mu):
        """phi = -E/E_s + mu V (exact L1 penalty, see module docstring)."""
        return -self.pr.energy(X, U) / self.opt.energy_scale_J + mu * self._violation_terms(X, U)

    # ------------------------------------------------------------------ linearisation
    def _linearise(self, X, U):
        pr, pm, par = self.pr, self.pr.pm, self.par
        Up = pr.point_controls(U)
        F, Jx, Ju = pm.jacobian(pm.rhs, X, Up)
        for rr in (2, 3):
            c = F[:, rr] - np.einsum("pm,pm->p", Jx[:, rr, :], X) - np.einsum("pm,pm->p", Ju[:, rr, :], Up)
            par[f"c{rr}"].value = c
            for m in range(4):
                par[f"Jx{rr}{m}"].value = Jx[:, rr, m]
            for m in range(2):
                par[f"Ju{rr}{m}"].value = Ju[:, rr, m]
        al, gx, gu = pm.jacobian(pm.alpha, X, Up)
        gx, gu = gx[:, 0, :], gu[:, 0, :]
        par["ca"].value = al[:, 0] - np.einsum("pm,pm->p", gx, X) - gu[:, 0] * Up[:, 0]
        for m in range(4):
            par[f"ga{m}"].value = gx[:, m]
        par["gth"].value = gu[:, 0]
        Pw, px, pu = pm.jacobian(pm.radial_power, X, Up)
        w = pr.weights
        gE = w[:, None] * px[:, 0, :]
        gT = w * pu[:, 0, 1]
        par["cE"].value = float(w @ Pw[:, 0] - np.sum(gE * X) - gT @ Up[:, 1])
        for m in range(4):
            par[f"gE{m}"].value = gE[:, m]
        par["gET"].value = gT
        if self.opt.curvature:
            _, vx, _ = pm.jacobian(lambda x, u: pm.radial_speed(x), X, Up)
            vx = vx[:, 0, :] / 10.0 * 10.0   # dv_r/dx (1/s, unitless)
            par["cv"].value = -np.einsum("pm,pm->p", vx, X)
            for m in range(4):
                par[f"gv{m}"].value = vx[:, m]
        par["Xbar"].value = X
        par["Ubar"].value = U

    # ------------------------------------------------------------------ iterations
    def run(self, X, U, on_iteration: Callable[[dict], None] | None = None, label: str = "",
            final: bool = True) -> SCPResult:
        """run(X[P, 4], U[N+1, 2]) -> SCPResult: SCP iterations from the given trajectory."""
        import cvxpy as cp

        opt, pr, pm = self.opt, self.pr, self.pr.pm
        t_start = time.perf_counter()
        X = np.array(X, dtype=float)
        U = np.array(U, dtype=float)
        U[:, 0] = np.clip(U[:, 0], pm.theta_min_rad, pm.theta_max_rad)
        U[:, 1] = np.clip(U[:, 1], pm.tension_min_N, pm.tension_max_N)
        if opt.project:
            try:
                X = pr.simulate(U)
            except (FloatingPointError, np.linalg.LinAlgError):
                pass
        radius, mu = opt.radius0, opt.mu
        radius_cap = opt.radius0
        confirms = 0
        phi = self.merit(X, U, mu)
        history = []
        status, message = "max_iterations", "iteration limit reached"
        it = 0
        need_lin = True
        while it < opt.max_iterations:
            it += 1
            if need_lin:
                self._linearise(X, U)
            self.par["radius"].value = radius
            self.par["mu"].value = mu
            t0 = time.perf_counter()
            try:
                self.prob.solve(solver=opt.solver, warm_start=True)
            except cp.error.SolverError as exc:
                status, message = "solver_error", f"subproblem solver {opt.solver} failed: {exc}"
                break
            sub_s = time.perf_counter() - t0
            if self.prob.status not in ("optimal", "optimal_inaccurate"):
                status, message = "solver_error", f"subproblem status {self.prob.status}"
                break
            Xn = np.asarray(self.v["X"].value)
            Un = np.asarray(self.v["U"].value).copy()
            Un[:, 0] = np.clip(Un[:, 0], pm.theta_min_rad, pm.theta_max_rad)
            Un[:, 1] = np.clip(Un[:, 1], pm.tension_min_N, pm.tension_max_N)
            if opt.project:
                try:
                    Xn = pr.simulate_from(Un, Xn)
                except (FloatingPointError, np.linalg.LinAlgError):
                    pass
            pred = phi - float(self.prob.value)
            phin = self.merit(Xn, Un, mu)
            actual = phi - phin
            ratio = actual / pred if pred > 0 else (1.0 if actual >= 0 else -1.0)
            step = max(float(np.max(np.abs(Xn - X) / self.xs)), float(np.max(np.abs(Un - U) / self.us)))
            accepted = ratio > opt.eta0 and actual > -1e-12
            # stationarity: the convex model sees (almost) no gain in a trust region at least radius0
            converged = pred <= opt.pred_tol * (1 + abs(phi)) and radius >= min(opt.radius0, radius_cap)
            small = False
            if accepted:
                X, U = Xn, Un
                merit_change = actual
                phi = phin
                need_lin = True
                small = step < opt.step_tol or abs(merit_change) < opt.merit_tol * (1 + abs(phi))
            else:
                need_lin = False
            old_radius = radius
            if ratio < opt.eta1:
                radius = max(radius * 0.5, 0.0)
            elif ratio > opt.eta2 and step >= 0.99 * radius:
                radius = min(radius * 2.0, opt.radius_max)
            if small and not converged:
                # small progress: confirm stationarity with a full-size trust region next time
                confirms += 1
                if confirms > opt.max_confirmations:
                    converged = True
                else:
                    radius = max(radius, opt.radius0)
            ev = pr.evaluate(X, U)
            info = self._info(it, X, U, ev, old_radius, sub_s, accepted, ratio, mu, label)
            history.append({k: v for k, v in info.items() if not isinstance(v, np.ndarray)})
            if opt.verbose:
                sys.stderr.write(
                    f"scp{label} it {it:3d}  E {ev.energy_J:10.1f} J  viol {ev.max_violation:9.3g} ({ev.worst})  "
                    f"r {old_radius:8.2e}  ratio {ratio:7.3f} {'acc' if accepted else 'rej'}  "
                    f"mu {mu:g}  sub {sub_s * 1e3:6.1f} ms\n")
            if on_iteration is not None:
                on_iteration(info)
            if (converged or radius < opt.radius_min) and not final:
                status, message = "stage", "continuation stage converged"
                break
            if converged or radius < opt.radius_min:
                if ev.max_violation <= 1.0:
                    status, message = "optimal", "converged"
                    break
                if mu < opt.mu_max:
                    mu = min(mu * 10, opt.mu_max)
                    radius = max(radius, opt.radius0)
                    phi = self.merit(X, U, mu)
                    need_lin = True
                    continue
                status = "infeasible"
                message = (f"constraint '{ev.worst}' cannot be met: violation {ev.violations[ev.worst]:.4g} "
                           f"({_UNITS[ev.worst]}) after {it} iterations")
                break
        ev = pr.evaluate(X, U)
        if status == "max_iterations" and ev.max_violation > 1.0:
            status = "infeasible"
            message = (f"constraint '{ev.worst}' not met within {opt.max_iterations} iterations: violation "
                       f"{ev.violations[ev.worst]:.4g} ({_UNITS[ev.worst]})")
        return SCPResult(X=X, U=U, energy_J=ev.energy_J, max_violation=ev.max_violation,
                         violations=ev.violations, status=status, message=message, iterations=it,
                         wall_s=time.perf_counter() - t_start, history=history, start=label)

    def _info(self, it, X, U, ev, radius, sub_s, accepted, ratio, mu, label):
        nodes = self.pr.node_states(X)
        return {"iteration": it, "t_s": self.pr.t_nodes.copy(), "y_m": nodes[:, 0], "z_m": nodes[:, 1],
                "theta_rad": U[:, 0].copy(), "tension_N": U[:, 1].copy(), "energy_J": ev.energy_J,
                "violation": ev.max_violation, "worst_constraint": ev.worst, "trust_radius": radius,
                "subproblem_s": sub_s, "accepted": bool(accepted), "ratio": float(ratio), "mu": mu,
                "start": label}


_UNITS = {"dynamics": "m or m/s defect", "alpha": "rad over alpha_max", "terminal_y": "m outside the box",
          "terminal_z": "m outside the box", "cyclic_theta": "rad over the tolerance",
          "cyclic_tension": "N over the tolerance", "theta_bounds": "rad", "tension_bounds": "N"}


def solve_scp(problem: PumpingCycleProblem, options: SCPOptions | None = None, warm_start=None,
              on_iteration: Callable[[dict], None] | None = None, start: str = "multistart",
              switch_fractions=DEFAULT_SWITCH_FRACTIONS, equilibrium_iterations: int = 10,
              box_continuation_m=DEFAULT_BOX_CONTINUATION_M, stage_iterations: int = 40) -> SCPResult:
    """solve_scp(problem, options=None, warm_start=None, on_iteration=None, start='multistart') -> SCPResult

    With ``warm_start=(X, U)`` (X may be None: states simulated): one SCP run from it. Otherwise a
    deterministic start that begins at the paper's equilibrium guess (theta_eq, T_eq, kite at rest).
    Plain SCP from the equilibrium alone stops near the trivial stationary point where the kite
    drifts to the edge of the terminal box (< 1 kJ; the linearised energy there is T_eq times the
    terminal reel-out), so:

    - ``start='multistart'`` (default): SCP from the equilibrium guess (at most
      ``equilibrium_iterations``), then from each reel-out/reel-in perturbation of it
      (:meth:`PumpingCycleProblem.switch_guess`: trim inputs at t = 0 and t1, at rest at (y0, z0),
      tension and pitch switched at t_s = f t1 for f in ``switch_fractions``); the feasible result
      with the largest energy wins (``start`` names it). ``options.max_iterations`` bounds each run;
      ``iterations`` and ``wall_s`` are totals.
    - ``start='homotopy'``: from the equilibrium guess, SCP with the terminal box widened to each
      half-width of ``box_continuation_m`` (default 1000, 100, 30 m; at most ``stage_iterations``
      each), then with the model file's box. Converges, but to a poorer local optimum (11.6 kJ in
      198 iterations on the default problem, against 31.2 kJ for the multistart).
    - ``start='equilibrium'``: SCP from the equilibrium guess only (496 J after 150 iterations on
      the default problem: the trap).
    """
    opt = options or SCPOptions()
    solver = SCPSolver(problem, opt)
    pm = problem.pm
    t0 = time.perf_counter()
    if warm_start is not None:
        X, U = warm_start
        U = np.asarray(U, dtype=float)
        if X is None:
            X = problem.simulate(U)
        res = solver.run(X, U, on_iteration, label="[warm]")
        res.start = "warm start"
        return res
    if start == "homotopy":
        return _homotopy(solver, problem, opt, on_iteration, box_continuation_m, stage_iterations, t0)
    if start not in ("multistart", "equilibrium"):
        raise ValueError(f"start: expected 'multistart', 'homotopy' or 'equilibrium', got {start!r}")
    runs = [("equilibrium", problem.equilibrium_guess(),
             opt.max_iterations if start == "equilibrium" else min(equilibrium_iterations, opt.max_iterations))]
    if start == "multistart":
        for f in switch_fractions:
            runs.append((f"equilibrium + switch {f * problem.duration_s:g} s",
                         problem.switch_guess(f * problem.duration_s), opt.max_iterations))
    results = []
    for name, (X, U), cap in runs:
        solver.opt = SCPOptions(**{**asdict(opt), "max_iterations": cap})
        r = solver.run(X, U, on_iteration, label=f"[{name}]")
        r.start = name
        results.append(r)
    solver.opt = opt
    feas = [r for r in results if r.max_violation <= 1.0]
    best = max(feas, key=lambda r: r.energy_J) if feas else min(results, key=lambda r: r.max_violation)
    if best.status == "max_iterations" and best.start == "equilibrium" and start == "multistart":
        best.status = "optimal" if best.max_violation <= 1.0 else best.status
    best.starts = [{"start": r.start, "energy_J": r.energy_J, "violation": r.max_violation, "status": r.status,
                    "iterations": r.iterations, "wall_s": r.wall_s} for r in results]
    best.iterations = sum(r.iterations for r in results)
    best.wall_s = time.perf_counter() - t0
    best.history = [h for r in results for h in r.history]
    return best


def _homotopy(solver, problem, opt, on_iteration, box_continuation_m, stage_iterations, t0):
    pm = problem.pm
    X, U = problem.equilibrium_guess()
    history, total = [], 0
    for b in box_continuation_m:
        budget = min(stage_iterations, opt.max_iterations - total - 1)
        if budget <= 0:
            break
        solver.opt = SCPOptions(**{**asdict(opt), "max_iterations": budget})
        solver.set_terminal_box(max(b, pm.terminal_y_tol_m), max(b, pm.terminal_z_tol_m))
        r = solver.run(X, U, on_iteration, label=f"[box {b:g} m]", final=False)
        X, U = r.X, r.U
        total += r.iterations
        history += r.history
    solver.opt = SCPOptions(**{**asdict(opt), "max_iterations": max(1, opt.max_iterations - total)})
    solver.set_terminal_box(pm.terminal_y_tol_m, pm.terminal_z_tol_m)
    res = solver.run(X, U, on_iteration, label="[final]")
    solver.opt = opt
    res.iterations += total
    res.history = history + res.history
    res.wall_s = time.perf_counter() - t0
    res.start = "equilibrium + terminal-box homotopy " + ", ".join(f"{b:g}" for b in box_continuation_m) + " m"
    return res
