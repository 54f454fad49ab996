"""The SCP subproblem of :mod:`optim.subproblem` handed to Clarabel directly: the same QP, without cvxpy.

Entry point: :class:`DirectSubproblem` (``DirectSubproblem(problem, options, input_scale)``), a drop-in for
:class:`optim.subproblem.Subproblem` as :class:`optim.scp.SCPSolver` uses it (``par[name].value`` assigned,
``prob.solve()``, ``du.value``, ``dx.value``, the buffers, the duals of the collocation and path rows, the
linearised path and terminal values). The cvxpy subproblem is the readable reference; this one is what the
planner runs (``SCPOptions.qp = 'direct'``), tested against it to the solver's tolerance
(``tests/test_optim_direct_qp.py``).

Why: each cvxpy solve re-applies its parameter tensor (``get_problem_data``), unpacks and inverts the
solution and validates every parameter assignment: about a quarter of the planner's time on the default
problem (cProfile). Here the sparsity of the QP is fixed once per discretised problem and every entry of the
constraint matrix that depends on the linearisation is one term (or a sum of terms) ``w * theta[k]`` of the
flat parameter vector theta (the stacked Jacobian rows and the curved path rows' gradients), so one gather
and one ``bincount`` give the matrix's nonzeros in Clarabel's CSC order; ``DefaultSolver.update`` then
re-uses the factorisation's symbolic analysis.

The QP (scaled deviations z = [dx (state-major: dx[p, m] at m P + p), du (row-major), one buffer per point
and path row, the terminal buffers]; Clarabel's form A z + s = b, s in {0}^(P nx) x R+^m)::

    minimise   1/2 z' P z + q' z      P = R'R on du + 2 prox I on (dx, du);  q = -dE/E_s, mu on the buffers
    s.t.       linearised collocation rows                          (zero cone, the cvxpy rows' order)
               path rows hi / lo with their buffers, terminal box with its buffers, |theta(0)|, cyclic
               inputs, pitch rate, dx in [-r, r], du in [max(lo, -r), min(hi, r)], buffers >= 0

Same feasible set and objective as the cvxpy problem (the input bounds and the trust region on du are one
row each way here, two in cvxpy). The periodic variant is not written here (the solver keeps cvxpy for it).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["DirectSubproblem", "supports"]


def supports(problem) -> bool:
    """Whether the direct QP covers ``problem`` (every pattern except the periodic variant)."""
    return not bool(problem.periodic)


class _Value:
    """A value holder like a cvxpy leaf: ``value`` (and ``dual_value`` for constraint rows)."""

    __slots__ = ("value", "dual_value")

    def __init__(self, value=None):
        self.value = value
        self.dual_value = None


class _Terms:
    """Entries of a sparse matrix, each a sum of terms ``w`` (constant) or ``w * theta[k]``; fixed pattern."""

    def __init__(self):
        self.r, self.c, self.k, self.w = [], [], [], []

    def add(self, rows, cols, w, k=None):
        rows, cols = np.broadcast_arrays(np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64))
        n = rows.size
        self.r.append(rows.ravel())
        self.c.append(cols.ravel())
        self.w.append(np.broadcast_to(np.asarray(w, dtype=float), rows.shape).ravel())
        self.k.append(np.full(n, -1, dtype=np.int64) if k is None else
                      np.broadcast_to(np.asarray(k, dtype=np.int64), rows.shape).ravel())

    def compile(self, shape, ntheta):
        """-> (CSC pattern matrix, callable theta -> CSC data)."""
        r, c = np.concatenate(self.r), np.concatenate(self.c)
        w, k = np.concatenate(self.w), np.concatenate(self.k)
        k = np.where(k < 0, ntheta, k)                      # constants multiply theta_ext[ntheta] = 1
        key = c * shape[0] + r                              # CSC order: by column, then row
        uniq, pos = np.unique(key, return_inverse=True)
        rows, cols = uniq % shape[0], uniq // shape[0]
        indptr = np.searchsorted(cols, np.arange(shape[1] + 1))
        nnz = uniq.size
        pattern = sp.csc_matrix((np.ones(nnz), rows.astype(np.int64), indptr), shape=shape)
        ext = np.empty(ntheta + 1)
        ext[ntheta] = 1.0

        def data(theta):
            ext[:ntheta] = theta
            return np.bincount(pos, weights=w * ext[k], minlength=nnz)
        return pattern, data


class _Prob:
    """The cvxpy-problem-like face of :class:`DirectSubproblem`: ``solve()``, ``status``, ``value``."""

    def __init__(self, owner):
        self._owner = owner
        self.status = None
        self.value = None

    def solve(self, **_ignored):
        self._owner.solve()


class DirectSubproblem:
    """DirectSubproblem(problem, options, input_scale): the subproblem of :mod:`optim.subproblem`, Clarabel direct.

    Attributes as :class:`~optim.subproblem.Subproblem`'s (module docstring): ``par`` (value holders by the
    cvxpy parameters' names and shapes), ``dx``, ``du``, ``dx0`` (None), ``buffers``, ``st``, ``c_dyn``,
    ``c_path``, ``path_lin``, ``terminal_lin``, ``prob``.
    """

    def __init__(self, pr, opt, us, settings: dict | None = None):
        if not supports(pr):
            raise ValueError("DirectSubproblem: the periodic variant is not written here (use the cvxpy subproblem)")
        pat = pr.pattern
        P, N, nx, nu = pr.P, pr.N, pr.nx, pr.nu
        npos = nx // 2
        n = nu * (N + 1)
        xs = np.asarray(pat.state_scale, dtype=float)
        us = np.asarray(us, dtype=float)
        self.pr, self.opt, self._us = pr, opt, us
        self._dims = (P, N, nx, nu, npos, n)
        self._xs = xs
        W = npos * (nx + nu)
        paths = list(pat.path)
        # z layout
        ou = P * nx
        osb = ou + n
        ost = osb + P * len(paths)
        nz = ost + npos
        self._ou, self._osb, self._ost, self._nz = ou, osb, ost, nz
        # theta layout: jac (P, W) row-major, then each curved path row's gradient (P, ncols) row-major
        self._theta_parts = [("jac", P * W)]
        gbase = {}
        off = P * W
        for c in paths:
            if not c.linear:
                ncols = len(c.states) + (c.input is not None)
                gbase[c.name] = (off, ncols)
                self._theta_parts.append((f"g_{c.name}", P * ncols))
                off += P * ncols
        ntheta = off
        self._ntheta = ntheta
        pidx = np.arange(P)
        A = _Terms()
        # --- collocation rows (zero cone): dx_m - S dx_m - Hs D dF_m = defect_m
        S = sp.coo_matrix(pr.S)
        step = np.full(P, pr.h) if pr.uniform else np.asarray(pr.hp, dtype=float)
        HD = sp.coo_matrix(sp.diags(step) @ pr.D)
        L = sp.csr_matrix(pr.L)
        # L row expansion for the HD nonzeros: (r, p, v) x (j, l) over L's row p
        cnt = np.diff(L.indptr)[HD.col]
        r_e = np.repeat(HD.row, cnt)
        p_e = np.repeat(HD.col, cnt)
        v_e = np.repeat(HD.data, cnt)
        starts = L.indptr[HD.col]
        within = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        j_e = L.indices[np.repeat(starts, cnt) + within]
        l_e = L.data[np.repeat(starts, cnt) + within]
        for m in range(nx):
            r0 = m * P
            A.add(r0 + pidx, m * P + pidx, 1.0)
            A.add(r0 + S.row, m * P + S.col, -S.data)
            if m < npos:
                A.add(r0 + HD.row, (npos + m) * P + HD.col, -HD.data * (xs[npos + m] / xs[m]))
            else:
                c0 = (m - npos) * (nx + nu)
                for mm in range(nx):
                    A.add(r0 + HD.row, mm * P + HD.col, -HD.data, k=HD.col * W + c0 + mm)
                for kk in range(nu):
                    A.add(r0 + r_e, ou + j_e * nu + kk, -v_e * l_e, k=p_e * W + c0 + nx + kk)
        row = nx * P
        self._neq = row
        # --- path rows: g = value + G z (G: the linear part), hi: G z - b s <= hi - value, lo: -G z - b s <= value - lo
        Lcoo = L.tocoo()
        self._path = []
        self._G = []
        for ci, c in enumerate(paths):
            G = _Terms()
            if c.linear:
                G.add(pidx, c.state * P + pidx, xs[c.state])
            else:
                base, ncols = gbase[c.name]
                for j, m in enumerate(c.states):
                    G.add(pidx, m * P + pidx, 1.0, k=base + pidx * ncols + j)
                if c.input is not None:
                    G.add(Lcoo.row, ou + Lcoo.col * nu + c.input, Lcoo.data, k=base + Lcoo.row * ncols + ncols - 1)
            bunit = opt.alpha_scale_rad if c.buffer_unit is None else c.buffer_unit
            rows = {}
            for side, sign, bound in (("hi", 1.0, c.hi), ("lo", -1.0, c.lo)):
                if not np.isfinite(bound):
                    rows[side] = None
                    continue
                for rr, cc, ww, kk in zip(G.r, G.c, G.w, G.k):
                    A.add(row + rr, cc, sign * ww, k=kk)          # kk < 0: a constant term
                A.add(row + pidx, osb + ci * P + pidx, -bunit)
                rows[side] = row
                row += P
            self._G.append(G.compile((P, nz), ntheta))
            self._path.append((c, rows["hi"], rows["lo"]))
        # --- terminal box with buffers, |theta(0)|, cyclic inputs
        self._terminal_row = row
        for i in range(npos):
            A.add([row, row + 1], [i * P + P - 1] * 2, [xs[i], -xs[i]])
            A.add([row, row + 1], [ost + i] * 2, -1.0)
            row += 2
        self._theta0_row = row
        A.add([row, row + 1], [ou, ou], [us[0], -us[0]])
        row += 2
        self._cyclic_row = row
        for k in range(nu):
            A.add([row, row, row + 1, row + 1], [ou + N * nu + k, ou + k] * 2,
                  [us[k], -us[k], -us[k], us[k]])
            row += 2
        # --- pitch rate (linear in the controls)
        self._rate_row = None
        if pat.pitch_rate_max_rad_s is not None:
            self._rate_row = row
            i = np.arange(N)
            A.add(row + i, ou + (i + 1) * nu, us[0])
            A.add(row + i, ou + i * nu, -us[0])
            A.add(row + N + i, ou + (i + 1) * nu, -us[0])
            A.add(row + N + i, ou + i * nu, us[0])
            row += 2 * N
        # --- boxes: du (bounds and trust region), dx (trust region), buffers >= 0
        self._du_row = row
        iu = np.arange(n)
        A.add(row + iu, ou + iu, 1.0)
        A.add(row + n + iu, ou + iu, -1.0)
        row += 2 * n
        self._dx_row = row
        ix = np.arange(P * nx)
        A.add(row + ix, ix, 1.0)
        A.add(row + P * nx + ix, ix, -1.0)
        row += 2 * P * nx
        self._s_row = row
        isb = np.arange(nz - osb)
        A.add(row + isb, osb + isb, -1.0)
        row += nz - osb
        self._m = row
        self._A, self._A_data = A.compile((row, nz), ntheta)
        # --- P: dx diagonal, du block dense upper triangle (CSC order)
        jj, ii = np.meshgrid(np.arange(n), np.arange(n))
        up = ii <= jj
        cols_u, rows_u = jj.T[up.T], ii.T[up.T]                 # column-major walk of the upper triangle
        order = np.lexsort((rows_u, cols_u))
        self._Pu_rows, self._Pu_cols = rows_u[order], cols_u[order]
        prow = np.concatenate([np.arange(ou), ou + self._Pu_rows])
        pcol = np.concatenate([np.arange(ou), ou + self._Pu_cols])
        indptr = np.searchsorted(pcol, np.arange(nz + 1))
        self._P = sp.csc_matrix((np.ones(prow.size), prow, indptr), shape=(nz, nz))
        self._Pu_diag = self._Pu_rows == self._Pu_cols
        # --- value holders (the cvxpy parameters' names)
        self.par = {name: _Value() for name in
                    ["radius", "mu", "jac", "defect", "g_energy", "scalars", "lo", "hi", "R"]
                    + [c.name for c in paths] + [f"g_{c.name}" for c in paths if not c.linear]
                    + (["theta_steps"] if pat.pitch_rate_max_rad_s is not None else [])}
        self.dx, self.du, self.dx0 = _Value(), _Value(), None
        self.buffers = [_Value() for _ in paths]
        self.st = _Value()
        self.c_dyn = [_Value() for _ in range(nx)]
        self.c_path = [(_Value() if hi is not None else None, _Value() if lo is not None else None)
                       for (_, hi, lo) in self._path]
        self.path_lin = [_Value() for _ in paths]
        self.terminal_lin = _Value()
        self.prob = _Prob(self)
        self._settings = dict(settings or {})
        self._solver = None
        self.solution = None

    # ------------------------------------------------------------------ assembly
    def _theta(self):
        return np.concatenate([np.asarray(self.par[name].value, dtype=float).ravel() for name, _ in self._theta_parts])

    def _P_data(self):
        P, N, nx, nu, npos, n = self._dims
        R = np.asarray(self.par["R"].value, dtype=float)
        H = R.T @ R
        d = H[self._Pu_rows, self._Pu_cols]
        pw = 2.0 * self.opt.prox_weight
        d = d + pw * self._Pu_diag
        return np.concatenate([np.full(self._ou, pw), d])

    def _q(self):
        P, N, nx, nu, npos, n = self._dims
        gen = np.asarray(self.par["g_energy"].value, dtype=float)
        mu = float(self.par["mu"].value)
        q = np.empty(self._nz)
        q[:self._ou] = -gen[:, :nx].T.ravel()
        qu = np.zeros((N + 1, nu))
        qu[:, nu - 1] = -(self.pr.L.T @ gen[:, nx])
        q[self._ou:self._osb] = qu.ravel()
        q[self._osb:] = mu
        return q

    def _b(self):
        P, N, nx, nu, npos, n = self._dims
        par, pat = self.par, self.pr.pattern
        b = np.empty(self._m)
        b[:self._neq] = np.asarray(par["defect"].value, dtype=float).T.ravel()
        for (c, hi, lo) in self._path:
            v = np.asarray(par[c.name].value, dtype=float)
            if hi is not None:
                b[hi:hi + P] = c.hi - v
            if lo is not None:
                b[lo:lo + P] = v - c.lo
        vec = np.asarray(par["scalars"].value, dtype=float)
        r0 = self._terminal_row
        for i in range(npos):
            e = vec[1 + nu + i]
            b[r0 + 2 * i] = pat.terminal_tol[i] - e
            b[r0 + 2 * i + 1] = pat.terminal_tol[i] + e
        am = pat.alpha_max_rad
        b[self._theta0_row] = am - vec[0]
        b[self._theta0_row + 1] = am + vec[0]
        r0 = self._cyclic_row
        for k in range(nu):
            b[r0 + 2 * k] = pat.cyclic_tol[k] - vec[1 + k]
            b[r0 + 2 * k + 1] = pat.cyclic_tol[k] + vec[1 + k]
        if self._rate_row is not None:
            dth = np.asarray(par["theta_steps"].value, dtype=float)
            lim = pat.pitch_rate_max_rad_s * self.pr.pm.duration_s / N
            b[self._rate_row:self._rate_row + N] = lim - dth
            b[self._rate_row + N:self._rate_row + 2 * N] = lim + dth
        r = float(par["radius"].value)
        lo = np.asarray(par["lo"].value, dtype=float).ravel()
        hi = np.asarray(par["hi"].value, dtype=float).ravel()
        b[self._du_row:self._du_row + n] = np.minimum(hi, r)
        b[self._du_row + n:self._du_row + 2 * n] = np.minimum(-lo, r)
        b[self._dx_row:self._s_row] = r
        b[self._s_row:] = 0.0
        return b

    # ------------------------------------------------------------------ solve
    def solve(self) -> None:
        """Solve with the current values; fills the primal, the duals and ``prob.status`` / ``prob.value``."""
        import clarabel
        theta = self._theta()
        Pd, q, Ad, b = self._P_data(), self._q(), self._A_data(theta), self._b()
        if self._solver is None:
            st = clarabel.DefaultSettings()
            st.verbose = False
            st.presolve_enable = False                 # data updates need the full problem kept
            st.input_sparse_dropzeros = False
            for k, v in self._settings.items():
                setattr(st, k, v)
            Pm = sp.csc_matrix((Pd, self._P.indices, self._P.indptr), shape=self._P.shape)
            Am = sp.csc_matrix((Ad, self._A.indices, self._A.indptr), shape=self._A.shape)
            cones = [clarabel.ZeroConeT(self._neq), clarabel.NonnegativeConeT(self._m - self._neq)]
            self._solver = clarabel.DefaultSolver(Pm, q, Am, b, cones, st)
        else:
            self._solver.update(P=Pd, q=q, A=Ad, b=b)
        sol = self._solver.solve()
        self.solution = sol
        status = str(sol.status)
        self.prob.status = {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate"}.get(status, status)
        if self.prob.status not in ("optimal", "optimal_inaccurate"):
            self.du.value = None
            return
        x, zd = np.asarray(sol.x), np.asarray(sol.z)
        self._unpack(x, zd, theta)
        self.prob.value = float(sol.obj_val)

    def _unpack(self, x, zd, theta):
        P, N, nx, nu, npos, n = self._dims
        ou, osb, ost = self._ou, self._osb, self._ost
        self.dx.value = x[:ou].reshape(nx, P).T.copy()
        self.du.value = x[ou:osb].reshape(N + 1, nu).copy()
        for ci, s in enumerate(self.buffers):
            s.value = x[osb + ci * P: osb + (ci + 1) * P].copy()
        self.st.value = x[ost:].copy()
        # the duals in cvxpy's convention (checked against it in the tests)
        for m, c in enumerate(self.c_dyn):
            c.dual_value = zd[m * P:(m + 1) * P].copy()
        for (c, hi, lo), (vh, vl), (G, Gdata), gl in zip(self._path, self.c_path, self._G, self.path_lin):
            if vh is not None:
                vh.dual_value = zd[hi:hi + P].copy()
            if vl is not None:
                vl.dual_value = zd[lo:lo + P].copy()
            Gm = sp.csc_matrix((Gdata(theta), G.indices, G.indptr), shape=G.shape)
            gl.value = np.asarray(self.par[c.name].value, dtype=float) + Gm @ x
        vec = np.asarray(self.par["scalars"].value, dtype=float)
        self.terminal_lin.value = vec[1 + nu:] + self._xs[:npos] * self.dx.value[-1, :npos]
