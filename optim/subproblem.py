"""The SCP subproblem of :mod:`optim.scp`: one DPP cvxpy QP per discretised problem, built once from the
problem's :class:`~optim.pattern.Pattern` (the planar pumping cycle and the 3-D crosswind cycle alike).

Variables (scaled: du in input units ``Pattern.input_scale``, dx in ``Pattern.state_scale``)::

    minimise   -dE/E_s + 1/2 |R du|^2 + prox (|du|^2 + |dx|^2) + mu (sum of the buffers)
    over       dx[P, nx], du[N+1, nu], one buffer per collocation point and path row, s_terminal >= 0
    s.t.       linearised collocation equations (hard; accelerations from the stacked Jacobian rows)
               lo - b s <= g_p + dg_p <= hi + b s        (every path row, e.g. alpha, elevation, height)
               |x_T + dx_T - x0| <= box + s_terminal      (terminal box on the positions)
               |theta(0)| <= alpha_max, input bounds, cyclic inputs, pitch rate   (linear: exact, hard)
               |du| <= r, |dx| <= r                       (box trust region)

The periodic variant (the planar problem's ``periodic``) adds dx0 (the free initial state's deviation): the
terminal rows become x(t1) - x(t0) with buffers, the initial position stays in the box (hard), the inputs are
exactly cyclic. Parameters are few stacked arrays (each assignment is validated by cvxpy); their column
layouts are written beside them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Subproblem"]


class Subproblem:
    """Subproblem(problem, options, input_scale): the QP of the module docstring, compiled on first solve.

    Attributes used by the solver: ``par`` (the cvxpy Parameters by name), ``dx``, ``du``, ``dx0``,
    ``buffers`` (one Variable per path row, in the pattern's order), ``st`` (terminal buffers), ``c_dyn``
    (the collocation rows), ``c_path`` ((hi row or None, lo row or None) per path row), ``path_lin`` (the
    linearised path laws), ``terminal_lin``, ``prob``.
    """

    def __init__(self, pr, opt, us):
        import cvxpy as cp

        pat = pr.pattern
        P, N, nx, nu = pr.P, pr.N, pr.nx, pr.nu
        npos = nx // 2
        n = nu * (N + 1)
        xs = pat.state_scale
        self.par = par = {}

        def p(name, shape=(), **kw):
            par[name] = cp.Parameter(shape, name=name, **kw)
            return par[name]

        self.dx = dx = cp.Variable((P, nx), name="dx")
        self.du = du = cp.Variable((N + 1, nu), name="du")
        self.buffers = [cp.Variable(P, nonneg=True, name=f"s_{c.name}") for c in pat.path]
        periodic = bool(pr.periodic)
        self.st = st = cp.Variable(nx if periodic else npos, nonneg=True, name="s_terminal")
        # periodic: the initial state's deviation dx0 (scaled like dx) enters the first interval's rows
        self.dx0 = dx0 = cp.Variable(nx, name="dx0") if periodic else None
        r, mu = p("radius", nonneg=True), p("mu", nonneg=True)
        jac = p("jac", (P, npos * (nx + nu)))   # per acceleration row: [d/dx (nx), d/du (nu)], scaled
        dfc = p("defect", (P, nx))               # -(collocation defects) / x_scale
        gen = p("g_energy", (P, nx + 1))         # [w dP/dx (nx), w dP/dT] / E_s, scaled
        vec = p("scalars", 1 + nu + npos)        # [theta(0), u(t1) - u(0) (nu), x_T - x0 (positions)]
        dup = pr.L @ du                                         # scaled point-control deviations
        dF = [dx[:, npos + m] * (xs[npos + m] / xs[m]) for m in range(npos)]
        for i in range(npos):
            c0 = i * (nx + nu)
            e = 0
            for m in range(nx):
                e = e + cp.multiply(jac[:, c0 + m], dx[:, m])
            for k in range(nu):
                e = e + cp.multiply(jac[:, c0 + nx + k], dup[:, k])
            dF.append(e)
        def step(e):                                            # h (A (x) I) dF, per interval
            return pr.h * e if pr.uniform else cp.multiply(pr.hp, e)

        if periodic:
            first = pr.first.astype(float)
            self.c_dyn = [dx[:, m] - pr.S @ dx[:, m] - first * dx0[m] - step(pr.D @ dF[m]) == dfc[:, m]
                          for m in range(nx)]
        else:
            self.c_dyn = [dx[:, m] - pr.S @ dx[:, m] - step(pr.D @ dF[m]) == dfc[:, m] for m in range(nx)]
        cons = list(self.c_dyn)
        self.path_lin, self.c_path = [], []
        for c, s in zip(pat.path, self.buffers):
            if c.linear:
                g = p(c.name, P) + xs[c.state] * dx[:, c.state]
            else:
                grad = p(f"g_{c.name}", (P, len(c.states) + (c.input is not None)))   # [d/dx (states), d/du]
                g = p(c.name, P)
                for j, m in enumerate(c.states):
                    g = g + cp.multiply(grad[:, j], dx[:, m])
                if c.input is not None:
                    g = g + cp.multiply(grad[:, -1], dup[:, c.input])
            b = opt.alpha_scale_rad if c.buffer_unit is None else c.buffer_unit
            hi = g <= c.hi + b * s if np.isfinite(c.hi) else None
            lo = -g <= -c.lo + b * s if np.isfinite(c.lo) else None
            cons += [row for row in (hi, lo) if row is not None]
            self.path_lin.append(g)
            self.c_path.append((hi, lo))
        am = pat.alpha_max_rad
        if periodic:
            # x(t1) - x(t0) (m, m/s) linearised, with buffers; the initial position in the box (hard);
            # the inputs exactly cyclic (the iterate's are: Pattern.project)
            e = p("periodic", nx) + cp.multiply(xs, dx[-1, :] - dx0)
            self.terminal_lin = e
            b0 = p("x0_box", npos) + cp.multiply(xs[:npos], dx0[:npos])
            cons += [e <= st, -e <= st, cp.abs(b0) <= pat.terminal_tol]
        else:
            e = vec[1 + nu:] + cp.multiply(xs[:npos], dx[-1, :npos])
            self.terminal_lin = e
            cons += [e <= pat.terminal_tol + st, -e <= pat.terminal_tol + st,
                     cp.abs(vec[0] + us[0] * du[0, 0]) <= am]
        cons += [du >= p("lo", (N + 1, nu)), du <= p("hi", (N + 1, nu))]
        if periodic:
            cons.append(du[-1, :] == du[0, :])
        else:
            cons += [cp.abs(vec[1 + k] + us[k] * (du[-1, k] - du[0, k])) <= pat.cyclic_tol[k] for k in range(nu)]
        cons += [cp.abs(du) <= r, cp.abs(dx) <= r]
        if periodic:
            cons.append(cp.abs(dx0) <= r)
        if pat.pitch_rate_max_rad_s is not None:     # linear in the controls: exact, hard
            dth = p("theta_steps", N)                  # theta_k+1 - theta_k at the current controls
            cons.append(cp.abs(dth + us[0] * (du[1:, 0] - du[:-1, 0]))
                        <= pat.pitch_rate_max_rad_s * pr.pm.duration_s / N)
        E = gen[:, nx] @ dup[:, nu - 1]
        for m in range(nx):
            E = E + gen[:, m] @ dx[:, m]
        prox = cp.sum_squares(du) + cp.sum_squares(dx) + (cp.sum_squares(dx0) if periodic else 0)
        penalty = cp.sum(self.buffers[0]) if self.buffers else 0
        for s in self.buffers[1:] + [st]:
            penalty = penalty + cp.sum(s)
        obj = (-E + 0.5 * cp.sum_squares(p("R", (n, n)) @ cp.vec(du, order="C"))
               + opt.prox_weight * prox + mu * penalty)
        self.prob = cp.Problem(cp.Minimize(obj), cons)
        assert self.prob.is_dcp(dpp=True)
