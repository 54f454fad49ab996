"""Benchmark: the SCP subproblem through cvxpy against the same QP handed to Clarabel directly. Not a test.

Entry point: ``python bench/scp_subproblem_speed.py [--segments N] [--repeats R] [--iterations K]``.

The planner's subproblem (:class:`optim.subproblem.Subproblem`) is a DPP cvxpy problem compiled once; each
solve still canonicalises the parameter values (``get_problem_data``: the parameter tensor applied),
unpacks and inverts the solution. This script measures what that costs against Clarabel called on the
same QP written out by hand, and against the planner's own direct path (:mod:`optim.direct_qp`, which the SCP
uses by default; this script's solver keeps ``qp='cvxpy'``) (variables dx[P, 4], du[N+1, 2], s_alpha[P], s_terminal[2], w = R du as cvxpy writes the curvature; the same
rows as the module docstring of :mod:`optim.scp`, sparse, assembled with numpy from the parameter
values each time, as an SCP iteration would): the two are solved alternately (interleaved) on the QP of
a real iteration (the local SCP from the equilibrium, stopped after ``--iterations``), and the
solutions compared (largest |du| difference, objective values).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from kite_exudyn.params import load_model  # noqa: E402
from optim import PointMassModel, PumpingCycleProblem, SCPOptions, SCPSolver  # noqa: E402
from optim.direct_qp import DirectSubproblem  # noqa: E402


def direct_qp(solver: SCPSolver):
    """The subproblem of ``solver`` (its current parameter values) solved by Clarabel directly.
    Returns (du[N+1, 2] scaled, objective, seconds for assembly, seconds for the solve)."""
    import clarabel
    t0 = time.perf_counter()
    pr, pm, opt = solver.pr, solver.pr.pm, solver.opt
    par = {k: v.value for k, v in solver.sub.par.items()}
    P, N = pr.P, pr.N
    n = 2 * (N + 1)
    xs, us2 = solver._x_scale, solver.us2
    nx_, nd, ns = 4 * P, n, P + 2
    nw = n                                                 # w = R du (as cvxpy writes sum_squares(R du))
    nz = nx_ + nd + ns + nw
    ix = lambda m: slice(m * P, (m + 1) * P)                # dx[:, m] columns
    iu0 = nx_                                              # du flattened row-major: du[j, k] -> iu0 + 2 j + k
    L = pr.L.tocsr()
    Lk = [sp.csr_matrix((L.data, L.indices * 2 + k, L.indptr), shape=(P, n)) for k in range(2)]  # L @ du[:, k]
    Ipp = sp.identity(P, format="csr")
    B = Ipp - pr.S                                          # dx_m - S dx_m
    hD = pr.h * pr.D
    jac = par["jac"]
    # equalities: B dx_m - hD dF_m = defect_m
    rows = []
    zero = sp.csr_matrix((P, nz))

    def block(cols):
        """Assemble a (P, nz) row block from {slice or 'u': matrix}."""
        parts = []
        for m in range(4):
            parts.append(cols.get(m, sp.csr_matrix((P, P))))
        parts.append(cols.get("u", sp.csr_matrix((P, nd))))
        parts.append(sp.csr_matrix((P, ns + nw)))
        return sp.hstack(parts, format="csr")

    rows.append(block({0: B, 2: -hD * (xs[2] / xs[0])}))
    rows.append(block({1: B, 3: -hD * (xs[3] / xs[1])}))
    for m_out, c0 in ((2, 0), (3, 6)):
        cols = {m: -hD @ sp.diags(jac[:, c0 + m]) for m in range(4)}
        cols[m_out] = cols[m_out] + B
        cols["u"] = -hD @ (sp.diags(jac[:, c0 + 4]) @ Lk[0] + sp.diags(jac[:, c0 + 5]) @ Lk[1])
        rows.append(block(cols))
    R = par["R"]
    rows.append(sp.hstack([sp.csr_matrix((nw, nx_)), -sp.csr_matrix(R), sp.csr_matrix((nw, ns)), sp.identity(nw)],
                          format="csr"))
    Aeq = sp.vstack(rows, format="csr")
    beq = np.concatenate([par["defect"][:, m] for m in range(4)] + [np.zeros(nw)])
    # alpha rows: alpha + sum gal_m dx_m + gal_4 (L du)_0  <= am + ea sa ; and the negative
    gal = par["g_alpha"]
    Ga = block({**{m: sp.diags(gal[:, m]) for m in range(4)}, "u": sp.diags(gal[:, 4]) @ Lk[0]})
    Sa = sp.hstack([sp.csr_matrix((P, nx_ + nd)), sp.identity(P), sp.csr_matrix((P, 2 + nw))], format="csr")
    am, ea = pm.alpha_max_rad, opt.alpha_scale_rad
    a0 = par["alpha"]
    Ain = [Ga - ea * Sa, -Ga - ea * Sa]
    bin_ = [am - a0, am + a0]
    # terminal: vec[3:5] + xs[:2] dx[-1, :2] <= tol + st, and the negative
    T = sp.lil_matrix((2, nz))
    T[0, 0 * P + P - 1] = xs[0]
    T[1, 1 * P + P - 1] = xs[1]
    St = sp.lil_matrix((2, nz))
    St[0, nx_ + nd + P] = 1.0
    St[1, nx_ + nd + P + 1] = 1.0
    T, St = T.tocsr(), St.tocsr()
    tol = np.array([pm.terminal_y_tol_m, pm.terminal_z_tol_m])
    v = par["scalars"]
    Ain += [T - St, -T - St]
    bin_ += [tol - v[3:5], tol + v[3:5]]
    # linear input rows
    e = lambda i, c=1.0: sp.csr_matrix(([c], ([0], [i])), shape=(1, nz))
    Ain += [e(iu0, us2[0]), e(iu0, -us2[0])]
    bin_ += [np.array([am - v[0]]), np.array([am + v[0]])]
    Iu = sp.hstack([sp.csr_matrix((nd, nx_)), sp.identity(nd), sp.csr_matrix((nd, ns + nw))], format="csr")
    Ain += [-Iu, Iu]
    bin_ += [-par["lo"].ravel(), par["hi"].ravel()]
    cyc_t = (e(iu0 + n - 2) - e(iu0)) * us2[0]
    cyc_T = (e(iu0 + n - 1) - e(iu0 + 1)) * us2[1]
    Ain += [cyc_t, -cyc_t, cyc_T, -cyc_T]
    bin_ += [np.array([pm.cyclic_theta_tol_rad - v[1]]), np.array([pm.cyclic_theta_tol_rad + v[1]]),
             np.array([pm.cyclic_tension_tol_N - v[2]]), np.array([pm.cyclic_tension_tol_N + v[2]])]
    r = float(par["radius"])
    Ixu = sp.hstack([sp.identity(nx_ + nd), sp.csr_matrix((nx_ + nd, ns + nw))], format="csr")
    Ain += [Ixu, -Ixu]
    bin_ += [np.full(nx_ + nd, r), np.full(nx_ + nd, r)]
    Is = sp.hstack([sp.csr_matrix((ns, nx_ + nd)), sp.identity(ns), sp.csr_matrix((ns, nw))], format="csr")
    Ain += [-Is]
    bin_ += [np.zeros(ns)]
    A = sp.vstack([Aeq] + Ain, format="csc")
    b = np.concatenate([beq] + [np.atleast_1d(x) for x in bin_])
    # objective: 1/2 z' Q z + q' z
    Q = sp.block_diag([2 * opt.prox_weight * sp.identity(nx_), 2 * opt.prox_weight * sp.identity(nd),
                       sp.csr_matrix((ns, ns)), sp.identity(nw)], format="csc")
    gen = par["g_energy"]
    q = np.zeros(nz)
    for m in range(4):
        q[ix(m)] = -gen[:, m]
    q[iu0:iu0 + nd] = -(Lk[1].T @ gen[:, 4])
    q[nx_ + nd:nx_ + nd + ns] = float(par["mu"])
    cones = [clarabel.ZeroConeT(Aeq.shape[0]), clarabel.NonnegativeConeT(A.shape[0] - Aeq.shape[0])]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    t1 = time.perf_counter()
    s = clarabel.DefaultSolver(sp.triu(Q, format="csc"), q, A, b, cones, settings)
    sol = s.solve()
    t2 = time.perf_counter()
    z = np.asarray(sol.x)
    du = z[iu0:iu0 + nd].reshape(N + 1, 2)
    return du, float(sol.obj_val), t1 - t0, t2 - t1, str(sol.status)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    arg = lambda f, d: type(d)(argv[argv.index(f) + 1]) if f in argv else d
    segments, repeats, iters = arg("--segments", 40), arg("--repeats", 10), arg("--iterations", 8)
    pm = PointMassModel.from_model(load_model())
    pr = PumpingCycleProblem(pm, segments=segments)
    solver = SCPSolver(pr, SCPOptions(max_iterations=iters, qp="cvxpy"))
    X, U = pr.switch_guess(0.6 * pm.duration_s)
    solver.run(X, U)
    sub = solver.sub
    planner = DirectSubproblem(pr, solver.opt, solver.us2)      # the planner's direct path (optim.direct_qp)
    t_cvx, t_asm, t_dir, t_cvx_solver, t_pl = [], [], [], [], []
    for _ in range(repeats):
        for k, v in sub.par.items():
            planner.par[k].value = None if v.value is None else np.array(v.value, dtype=float)
        t0 = time.perf_counter()
        planner.solve()
        t_pl.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        solver._solve()
        t_cvx.append(time.perf_counter() - t0)
        t_cvx_solver.append(sub.prob.solver_stats.solve_time)
        du_c, obj_c = np.asarray(sub.du.value), float(sub.prob.value)
        du_d, obj_d, ta, ts, status = direct_qp(solver)
        t_asm.append(ta)
        t_dir.append(ts)
    print(f"subproblem of the default problem, {segments} segments (P = {pr.P} collocation points), after {iters} "
          f"SCP iterations from the {0.6 * pm.duration_s:.0f} s switch guess; {repeats} interleaved repeats (median)")
    print(f"  cvxpy + Clarabel:   {1e3 * np.median(t_cvx):7.1f} ms per solve, of which Clarabel reports "
          f"{1e3 * np.median(t_cvx_solver):7.1f} ms")
    print(f"  Clarabel directly:  {1e3 * np.median(t_asm):7.1f} ms assembly (numpy/scipy.sparse) + "
          f"{1e3 * np.median(t_dir):7.1f} ms solve = {1e3 * (np.median(t_asm) + np.median(t_dir)):7.1f} ms ({status})")
    print(f"  ratio cvxpy / direct: {np.median(t_cvx) / (np.median(t_asm) + np.median(t_dir)):.2f}")
    print(f"  the planner's direct path (optim.direct_qp, data update of one Clarabel solver): "
          f"{1e3 * np.median(t_pl):7.1f} ms per solve (ratio cvxpy / it {np.median(t_cvx) / np.median(t_pl):.2f}); "
          f"max |du_cvxpy - du_planner| = {np.max(np.abs(du_c - planner.du.value)):.2e}")
    print(f"  same QP: max |du_cvxpy - du_direct| = {np.max(np.abs(du_c - du_d)):.2e} (scaled units), "
          f"objective {obj_c:.8f} vs {obj_d:.8f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
