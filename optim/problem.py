"""The pumping-cycle optimal-control problem of SPEC §7 and its Radau IIA collocation.

Entry points: :class:`PumpingCycleProblem` (``PumpingCycleProblem(pm, segments=40,
intervals_per_segment=2)``) with :meth:`~PumpingCycleProblem.simulate` (collocation solve of the
states for given nodal controls), :meth:`~PumpingCycleProblem.evaluate` (energy and every
constraint residual, named), :meth:`~PumpingCycleProblem.equilibrium_guess`,
:meth:`~PumpingCycleProblem.switch_guess`, and :func:`reintegrate` (independent check with
``scipy.integrate.solve_ivp``, Radau).

Problem (SPEC §7)::

    maximise  E = int_0^t1 T (y ydot + z zdot)/sqrt(y^2 + z^2) dt        (J)
    s.t.      x' = f(x, u),  x(0) = (y0, z0, 0, 0)                        (point mass, at rest)
              theta_min <= theta <= theta_max,  T_min <= T <= T_max        (inputs)
              |alpha(t)| <= alpha_max  along the trajectory                (at every collocation point and t = 0)
              |y(t1) - y0| <= dy,  |z(t1) - z0| <= dz                      (terminal box)
              |theta(t1) - theta(0)| <= dtheta,  |T(t1) - T(0)| <= dT      (cyclic inputs)
              |theta_k+1 - theta_k| <= r_max (t_k+1 - t_k)                   (surfaces mode: pitch rate)

Controls are piecewise linear on N equal segments (N + 1 nodal values). Each segment is split
into K collocation intervals with 3-stage Radau IIA collocation (order 5, L-stable: the point mass
has modes near -400 1/s, PLANNER_NOTES); the controls are smooth inside every interval. The energy
is the Radau quadrature of the power (exactly the collocation solution of E' = P).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .pattern import Pattern, planar_pattern
from .pointmass import PointMassModel, trim

__all__ = ["PumpingCycleProblem", "graded_intervals", "initial_layer_s", "radau_interval", "Evaluation",
           "Linearisation", "reintegrate", "RADAU_A", "RADAU_C"]

_S6 = np.sqrt(6.0)
RADAU_C = np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0])
RADAU_A = np.array([
    [(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
    [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
    [(16 - _S6) / 36, (16 + _S6) / 36, 1 / 9],
])
RADAU_B = RADAU_A[-1]

#: names of the constraint groups reported by :meth:`PumpingCycleProblem.evaluate`
CONSTRAINTS = ("dynamics", "alpha", "terminal_y", "terminal_z", "cyclic_theta", "cyclic_tension",
               "theta_bounds", "tension_bounds", "pitch_rate")


@dataclass
class Evaluation:
    """Energy and constraint residuals of one discrete trajectory (units: J, m, rad, N).

    ``violations`` maps each name of :data:`CONSTRAINTS` to its largest violation in its own unit
    (dynamics defect in m or m/s); ``max_violation`` is the largest of them after dividing each by
    its tolerance scale (so 1.0 means 'one tolerance unit'), ``worst`` names it.
    """

    energy_J: float
    violations: dict
    max_violation: float
    worst: str


@dataclass
class Linearisation:
    """First-order model of the discrete problem in the nodal controls U (n = 2 (N+1) entries, theta/T
    interleaved as in ``U.ravel()``), about a trajectory that satisfies the collocation equations.

    ``dX_dU[P, 4, n]``: state sensitivities (implicit-function theorem on the collocation equations);
    ``alpha[P]`` (rad) and ``G_alpha[P, n]``; ``energy_J`` and ``g_energy[n]`` (J per unit of U);
    ``terminal[2]`` = (y, z) at t1 (m) and ``G_terminal[2, n]``; ``defect`` = largest collocation
    defect of the trajectory (m, m/s).
    """

    alpha: np.ndarray
    G_alpha: np.ndarray
    energy_J: float
    g_energy: np.ndarray
    terminal: np.ndarray
    G_terminal: np.ndarray
    dX_dU: np.ndarray
    defect: float


def radau_interval(laws, x, u, h: float, tol: float = 1e-11, max_newton: int = 30) -> np.ndarray:
    """radau_interval(laws, x[nx], u[3, nu], h) -> Z[3, nx]: the stage states of one 3-stage Radau IIA interval of
    step h (s) from x, the inputs ``u`` at its stages, by Newton's method (defects below ``tol``; the last stage is
    the end state). ``laws``: ``rhs`` and ``jacobian`` (:class:`~optim.pointmass.PointMassModel` style). Raises
    FloatingPointError if Newton diverges."""
    A = RADAU_A
    nx = x.size
    Z = np.repeat(x[None, :], 3, axis=0)
    for _ in range(max_newton):
        F, Jx, _ = laws.jacobian(laws.rhs, Z, u)
        G = (Z - x[None, :] - h * A @ F).ravel()
        if np.max(np.abs(G)) < tol:
            break
        Jg = np.eye(3 * nx)
        for i in range(3):
            for k in range(3):
                Jg[nx * i:nx * i + nx, nx * k:nx * k + nx] -= h * A[i, k] * Jx[k]
        Z = Z - np.linalg.solve(Jg, G).reshape(3, nx)
        if not np.all(np.isfinite(Z)):
            raise FloatingPointError("collocation Newton diverged")
    return Z


def graded_intervals(segment_s: float, first_s: float, K: int = 2) -> np.ndarray:
    """graded_intervals(segment_s, first_s, K=2) -> the steps (s) of a first control segment graded for the
    initial layer: n intervals h_i = h0 2^i, i = 0..n-1, summing to ``segment_s``, n the least with
    h0 = segment_s / (2^n - 1) <= ``first_s`` (and at least K), so the last is about half the segment (the
    uniform mesh's h at K = 2). Released at rest far from trim the point mass's fastest mode (~ -400 1/s,
    PLANNER_NOTES) makes a layer of a few ms that equal intervals of T/(N K) do not resolve."""
    n = max(int(K), int(np.ceil(np.log2(segment_s / first_s + 1.0))))
    h0 = segment_s / (2.0 ** n - 1.0)
    return h0 * 2.0 ** np.arange(n)


def initial_layer_s(pm: PointMassModel) -> float:
    """initial_layer_s(pm) -> s: the time constant of the point mass's fastest mode at rest at (y0, z0),
    1/max|eig(df/dx)| over pitches -alpha_max..alpha_max at the trim tension (4.4 ms on the default model:
    -230 1/s). The first interval of the planner's graded mesh (:func:`graded_intervals`)."""
    tr = trim(pm)
    lam = 0.0
    for th in np.linspace(-pm.alpha_max_rad, pm.alpha_max_rad, 5):
        _, J, _ = pm.jacobian(pm.rhs, pm.x0[None], np.array([[th, tr.tension_N]]))
        lam = max(lam, float(np.max(np.abs(np.linalg.eigvals(J[0])))))
    return 1.0 / lam


class PumpingCycleProblem:
    """PumpingCycleProblem(pm, segments=None, intervals_per_segment=2, duration_s=None, periodic=False,
    pattern=None)

    The discretised SPEC §7 problem. ``segments`` (N) and ``duration_s`` default to the model
    file's ``optimisation`` table. ``pattern``: the constraints (:class:`Pattern`; default the paper's planar
    cycle, :func:`planar_pattern`; the 3-D crosswind cycle is :func:`optim.crosswind.crosswind_pattern`).
    Attributes: ``pm`` (the point mass's parameters and bounds), ``dyn`` (the pattern's laws),
    ``t_nodes`` (N+1 control nodes, s), ``t_points`` (collocation points, s), ``L`` (sparse map nodal
    controls -> point controls), ``weights`` (quadrature weight of each point, s).

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> pr = PumpingCycleProblem(PointMassModel.from_model(load_model()), segments=4)
    >>> pr.t_nodes.tolist()                      # the paper's 40 s cycle, 4 equal segments
    [0.0, 10.0, 20.0, 30.0, 40.0]
    >>> print(f"{pr.weights.sum():.6f} s")       # the quadrature weights integrate over the whole cycle
    40.000000 s
    >>> PumpingCycleProblem(pr.pm, segments=0)
    Traceback (most recent call last):
    ...
    ValueError: segments: expected an integer >= 1, got 0
    """

    def __init__(self, pm: PointMassModel, segments: int | None = None, intervals_per_segment: int = 2,
                 duration_s: float | None = None, periodic: bool = False, pattern: Pattern | None = None,
                 first_interval_s: float | None = None):
        self.pm = pm
        self.pattern = pattern if pattern is not None else planar_pattern(pm)
        self.dyn = self.pattern.dynamics
        #: the periodic variant: x(t1) = x(t0) with x(t0) = ``x0`` free inside the paper's box around (y0, z0)
        #: (the SCP moves ``x0``), inputs exactly cyclic; the paper's problem (at rest at (y0, z0)) otherwise
        self.periodic = bool(periodic)
        self.N = int(pm.segments if segments is None else segments)
        if self.N < 1:
            raise ValueError(f"segments: expected an integer >= 1, got {self.N}")
        self.K = int(intervals_per_segment)
        if self.K < 1:
            raise ValueError(f"intervals_per_segment: expected >= 1, got {self.K}")
        self.duration_s = float(pm.duration_s if duration_s is None else duration_s)
        self.t_nodes = np.linspace(0.0, self.duration_s, self.N + 1)
        #: the initial layer's mesh: None, K equal intervals per segment (h scalar); else the first segment's
        #: intervals grow geometrically (ratio 2) from at most ``first_interval_s`` (:func:`graded_intervals`)
        self.first_interval_s = None if first_interval_s is None else float(first_interval_s)
        if self.first_interval_s is None:
            self.M = self.N * self.K                      # collocation intervals
            self.h = self.duration_s / self.M
            self.h_intervals = np.full(self.M, self.h)
            self.t_mesh = np.linspace(0.0, self.duration_s, self.M + 1)
            self.t_points = (self.t_mesh[:-1, None] + self.h * RADAU_C[None, :]).ravel()
            self.weights = np.tile(self.h * RADAU_B, self.M)
            self.node_mesh = np.arange(self.N + 1) * self.K
        else:
            seg_s = self.duration_s / self.N
            first = graded_intervals(seg_s, self.first_interval_s, self.K)
            mesh = np.concatenate([[0.0], np.cumsum(first)[:-1], np.linspace(seg_s, self.duration_s, self.K * (self.N - 1) + 1)])
            self.t_mesh = mesh
            self.h_intervals = np.diff(mesh)
            self.M = len(self.h_intervals)
            self.h = None
            self.t_points = (mesh[:-1, None] + self.h_intervals[:, None] * RADAU_C[None, :]).ravel()
            self.weights = (self.h_intervals[:, None] * RADAU_B[None, :]).ravel()
            self.node_mesh = np.concatenate([[0], len(first) + np.arange(self.N) * self.K])
        self.P = 3 * self.M                           # collocation points
        #: the step of each collocation point's interval (s)
        self.hp = np.repeat(self.h_intervals, 3)
        # piecewise-linear interpolation of the nodal controls at the collocation points
        seg = np.minimum(np.floor(self.t_points / self.duration_s * self.N + 1e-12).astype(int), self.N - 1)
        # a point at the right end of an interval that ends on a node belongs to the segment before
        frac = self.t_points / self.duration_s * self.N - seg
        fix = frac < 1e-9
        seg[fix] -= 1
        frac = self.t_points / self.duration_s * self.N - seg
        rows = np.repeat(np.arange(self.P), 2)
        cols = np.stack([seg, seg + 1], axis=1).ravel()
        vals = np.stack([1 - frac, frac], axis=1).ravel()
        self.L = sp.csr_matrix((vals, (rows, cols)), shape=(self.P, self.N + 1))
        # start state of each point's interval: x0 for interval 0, else the last stage of the previous one
        start_rows = np.repeat(np.arange(self.M) * 3 - 1, 3)
        r = np.arange(self.P)
        mask = start_rows >= 0
        self.S = sp.csr_matrix((np.ones(mask.sum()), (r[mask], start_rows[mask])), shape=(self.P, self.P))
        self.first = ~mask                            # points whose interval starts at x0
        self.D = sp.kron(sp.identity(self.M), sp.csr_matrix(RADAU_A)).tocsr()
        self._Ld = self.L.toarray()
        self.x0 = self.dyn.x0
        self.nx = int(getattr(self.dyn, "nx", 4))     # state and input sizes (4, 2 planar; 6, 3 in 3-D)
        self.nu = int(getattr(self.dyn, "nu", 2))

    # ------------------------------------------------------------------ helpers
    def point_controls(self, U):
        """U[N+1, 2] nodal (theta, T) -> controls at the collocation points [P, 2]."""
        return self.L @ np.asarray(U, dtype=float)

    def mesh_states(self, X):
        """Collocation-point states X[P, 4] -> states at the mesh points [M+1, 4] (x0 first)."""
        return np.vstack([self.x0[None, :], X[2::3]])

    def node_states(self, X):
        """States at the N+1 control nodes (every K-th mesh point; the graded first segment's end)."""
        return self.mesh_states(X)[self.node_mesh]

    @property
    def uniform(self) -> bool:
        """Every collocation interval has the same step ``h``."""
        return self.h is not None

    def times_h(self, A):
        """The rows of A[P, ...] (one per collocation point) times their interval's step (s)."""
        if self.h is not None:
            return self.h * A
        return self.hp.reshape((-1,) + (1,) * (np.ndim(A) - 1)) * A

    def starts(self, X):
        """Start state of each point's collocation interval [P, 4]."""
        out = self.S @ X
        out[self.first] += self.x0
        return out

    def defects(self, X, U):
        """Collocation defects X - x_start - h (A (x) I) f(X, u) [P, 4] (m, m/s)."""
        F = self.dyn.rhs(X, self.point_controls(U))
        return X - self.starts(X) - self.times_h(self.D @ F)

    def energy(self, X, U):
        """Net energy E (J), Radau quadrature of T d|r|/dt (SPEC §7)."""
        return float(self.weights @ self.dyn.radial_power(X, self.point_controls(U)))

    def _stage_blocks(self, Jx):
        """Per collocation interval, B_j = I - h (A (x) I) blockdiag(df/dx at its 3 stages): (M, 12, 12)."""
        M = self.M
        nx = self.nx
        J = Jx.reshape(M, 3, nx, nx)
        B = np.zeros((M, 3, nx, 3, nx))
        h = self.h if self.h is not None else self.h_intervals[:, None, None]
        for i in range(3):
            for k in range(3):
                B[:, i, :, k, :] = -h * RADAU_A[i, k] * J[:, k]
        B = B.reshape(M, 3 * nx, 3 * nx)
        B += np.eye(3 * nx)[None]
        return B

    def _forward(self, Binv, R):
        """Solve the block-bidiagonal collocation system: dZ_j = B_j^-1 (R_j + E dZ_{j-1}[last stage]).

        ``R`` is (M, 3 nx) or (M, 3 nx, n); returns the solution with the same shape. E repeats the
        previous interval's end state at the three stages (the coupling of the Radau intervals).
        """
        out = np.empty_like(R)
        prev = np.zeros(R.shape[2:]) if R.ndim == 3 else np.zeros(())
        for j in range(self.M):
            r = R[j]
            if j > 0:
                r = r + np.concatenate([prev, prev, prev], axis=0) if R.ndim == 3 else r + np.tile(prev, 3)
            out[j] = Binv[j] @ r
            prev = out[j][2 * self.nx:3 * self.nx]
        return out

    def sensitivities(self, Jx, Ju) -> np.ndarray:
        """sensitivities(Jx[P, nx, nx], Ju[P, nx, nu]) -> dX/dU[P, nx, n]: the states' sensitivities to the nodal
        controls (implicit-function theorem on the collocation equations) from df/dx, df/du at the points."""
        Ld = self._Ld
        nx, nu = self.nx, self.nu
        n = nu * (self.N + 1)
        # dF/dU at each point (P, nx, n): Ju (P, nx, nu) times the interpolation rows
        dFdU = np.zeros((self.P, nx, n))
        for k in range(nu):
            dFdU[:, :, k::nu] = Ju[:, :, k, None] * Ld[:, None, :]
        h = self.h if self.h is not None else self.h_intervals[:, None, None]
        R = h * np.einsum("ik,jkmn->jimn", RADAU_A, dFdU.reshape(self.M, 3, nx, n)).reshape(self.M, 3 * nx, n)
        Binv = np.linalg.inv(self._stage_blocks(Jx))
        return self._forward(Binv, R).reshape(self.P, nx, n)

    def linearise(self, X, U) -> Linearisation:
        """linearise(X[P, 4], U[N+1, 2]) -> Linearisation (the first-order model in U).

        With G(X, U) = 0 the collocation equations, dX/dU = -G_X^-1 G_U; G_X is block-bidiagonal
        over the collocation intervals, so this is one forward substitution with n right-hand sides.
        alpha, the energy and the terminal position are then differentiated through X(U) (chain
        rule, central differences of the pointwise laws).
        """
        pm = self.dyn
        Up = self.point_controls(U)
        F, Jx, Ju = pm.jacobian(pm.rhs, X, Up)
        Ld = self._Ld
        nx, nu = self.nx, self.nu
        dX = self.sensitivities(Jx, Ju)
        al, ax, au = pm.jacobian(pm.alpha, X, Up)
        G_alpha = np.einsum("pm,pmn->pn", ax[:, 0, :], dX)
        for k in range(nu):
            G_alpha[:, k::nu] += au[:, 0, k][:, None] * Ld
        Pw, px, pu = pm.jacobian(pm.radial_power, X, Up)
        w = self.weights
        g = np.einsum("p,pm,pmn->n", w, px[:, 0, :], dX)
        for k in range(nu):
            g[k::nu] += (w * pu[:, 0, k]) @ Ld
        defect = X - self.starts(X) - self.times_h(self.D @ F)
        npos = nx // 2
        return Linearisation(alpha=al[:, 0], G_alpha=G_alpha, energy_J=float(w @ Pw[:, 0]), g_energy=g,
                             terminal=X[-1, :npos].copy(), G_terminal=dX[-1, :npos, :].copy(), dX_dU=dX,
                             defect=float(np.max(np.abs(defect))))

    # ------------------------------------------------------------------ evaluation
    def tolerance_scales(self) -> dict:
        """Unit in which each constraint group's violation is measured for ``max_violation``."""
        pat = self.pattern
        sc = {"dynamics": 1e-3}
        sc.update({c.name: c.tolerance for c in pat.path})
        sc.update({f"terminal_{p[:-2]}": 1e-2 for p in pat.position_names})
        sc.update({f"cyclic_{u.split('_')[0]}": t for u, t in zip(pat.input_names, pat.input_tolerance)})
        sc.update({f"{u.split('_')[0]}_bounds": t for u, t in zip(pat.input_names, pat.bound_tolerance)})
        if pat.reports_pitch_rate:
            sc["pitch_rate"] = 1e-6
        if self.periodic:
            sc["periodic"] = 1e-2                   # 1 cm, 1 cm/s of x(t1) - x(t0): the terminal box's unit
        return sc

    def violations(self, X, U) -> dict:
        """Largest violation of each constraint group in its own unit (0 if satisfied).

        The paper's problem: the path rows at every collocation point and at t = 0 (at rest, alpha = theta(0));
        the terminal box about the initial position; the cyclic inputs within their tolerances. The periodic
        variant: x(t0) = x0 is the start of the first interval and alpha(t0) = alpha(t1) a collocation point; the
        terminal box becomes the box on the free initial position; the inputs exactly cyclic.
        """
        pat, dyn = self.pattern, self.dyn
        U = np.asarray(U, dtype=float)
        Up = self.point_controls(U)
        out = {"dynamics": float(np.max(np.abs(self.defects(X, U))))}
        for c in pat.path:
            g = X[:, c.state] if c.linear else c.law(X, Up)
            if c.rest_input is not None and not self.periodic:
                g = np.concatenate([[U[0, c.rest_input]], g])
            out[c.name] = c.violation(g)
        npos = self.nx // 2
        end = self.x0[:npos] if self.periodic else X[-1, :npos]
        centre = self.dyn.x0[:npos]                  # the paper's initial position (the box's centre)
        for i, p in enumerate(pat.position_names):
            out[f"terminal_{p[:-2]}"] = float(max(0.0, abs(end[i] - centre[i]) - pat.terminal_tol[i]))
        for k, u in enumerate(pat.input_names):
            d = abs(U[-1, k] - U[0, k])
            out[f"cyclic_{u.split('_')[0]}"] = float(d) if self.periodic else float(max(0.0, d - pat.cyclic_tol[k]))
        for k, u in enumerate(pat.input_names):
            out[f"{u.split('_')[0]}_bounds"] = float(max(0.0, np.max(U[:, k] - pat.input_hi[k]),
                                                         np.max(pat.input_lo[k] - U[:, k])))
        if self.periodic:
            out["periodic"] = float(np.max(np.abs(X[-1] - self.x0)))
        elif pat.reports_pitch_rate:
            rate = pat.pitch_rate_max_rad_s
            out["pitch_rate"] = (0.0 if rate is None else
                                 float(max(0.0, np.max(np.abs(np.diff(U[:, 0]))) / (self.pm.duration_s / self.N)
                                           - rate)))
        return out

    def evaluate(self, X, U) -> Evaluation:
        """evaluate(X[P, 4], U[N+1, 2]) -> Evaluation (energy J, named violations)."""
        v = self.violations(X, U)
        sc = self.tolerance_scales()
        scaled = {k: v[k] / sc[k] for k in v}
        worst = max(scaled, key=scaled.get)
        return Evaluation(energy_J=self.energy(X, U), violations=v, max_violation=scaled[worst], worst=worst)

    # ------------------------------------------------------------------ forward solve
    def simulate(self, U, tol: float = 1e-11, max_newton: int = 30):
        """simulate(U[N+1, 2]) -> X[P, 4]: states at the collocation points for given controls.

        Solves the collocation equations interval by interval with Newton's method (start at rest
        at (y0, z0)); defects below ``tol``. Raises FloatingPointError if Newton fails.
        """
        Up = self.point_controls(U)
        X = np.empty((self.P, self.nx))
        x = self.x0.copy()
        for j in range(self.M):
            h = self.h if self.h is not None else self.h_intervals[j]
            try:
                Z = radau_interval(self.dyn, x, Up[3 * j: 3 * j + 3], h, tol, max_newton)
            except FloatingPointError as exc:
                raise FloatingPointError(f"{exc} in interval {j}") from None
            X[3 * j: 3 * j + 3] = Z
            x = Z[-1]
        return X

    def simulate_from(self, U, X_guess, tol: float = 1e-11, max_newton: int = 8):
        """simulate_from(U, X_guess) -> X: :meth:`simulate` by Newton on all intervals at once.

        Starts from ``X_guess`` (e.g. the SCP subproblem's predicted states); each Newton step is
        one forward substitution through the block-bidiagonal collocation Jacobian. Falls back to
        :meth:`simulate` if Newton does not reach ``tol`` in ``max_newton`` iterations.
        """
        pm = self.dyn
        Up = self.point_controls(U)
        X = np.array(X_guess, dtype=float)
        for _ in range(max_newton):
            F, Jx, _ = pm.jacobian(pm.rhs, X, Up)
            G = X - self.starts(X) - self.times_h(self.D @ F)
            if not np.all(np.isfinite(G)):
                break
            if np.max(np.abs(G)) < tol:
                return X
            Binv = np.linalg.inv(self._stage_blocks(Jx))
            X = X - self._forward(Binv, G.reshape(self.M, 3 * self.nx)).reshape(self.P, self.nx)
        return self.simulate(U, tol=tol)

    # ------------------------------------------------------------------ guesses
    def equilibrium_guess(self):
        """(X, U): the paper's initial guess, trim inputs (theta_eq, T_eq; wings level in 3-D) held, kite at rest."""
        U = np.tile(self.pattern.rest_inputs, (self.N + 1, 1))
        X = np.tile(self.x0, (self.P, 1))
        return X, U

    def project(self, U) -> np.ndarray:
        """U meeting every linear input constraint of the pattern (:meth:`Pattern.project`)."""
        return self.pattern.project(U, self.pm.duration_s, periodic=self.periodic)

    def switch_guess(self, switch_s: float, reel_in_theta_rad: float | None = None,
                     reel_out_tension_N: float | None = None, reel_in_tension_N: float = 0.0):
        """(X, U): a structured planar pumping guess grown out of the equilibrium.

        theta = alpha_max-limited high pitch and T = T_out before ``switch_s``; after it, theta
        = ``reel_in_theta_rad`` (default 0) and T = ``reel_in_tension_N``; the first and last node
        return to the trim values (cyclic). States by :meth:`simulate`.
        """
        pm = self.pm
        tr = trim(pm)
        t = self.t_nodes
        th_out = min(pm.theta_max_rad, 0.8 * pm.alpha_max_rad)
        th_in = 0.0 if reel_in_theta_rad is None else reel_in_theta_rad
        t_out = min(pm.tension_max_N, 0.5 * pm.tension_max_N if reel_out_tension_N is None else reel_out_tension_N)
        t_in = min(max(reel_in_tension_N, pm.tension_min_N), pm.tension_max_N)
        U = np.empty((self.N + 1, 2))
        U[:, 0] = np.where(t < switch_s, th_out, th_in)
        U[:, 1] = np.where(t < switch_s, t_out, t_in)
        U[0] = U[-1] = [tr.theta_rad, np.clip(tr.tension_N, pm.tension_min_N, pm.tension_max_N)]
        U[:, 0] = np.clip(U[:, 0], pm.theta_min_rad, pm.theta_max_rad)
        U[:, 1] = np.clip(U[:, 1], pm.tension_min_N, pm.tension_max_N)
        try:
            X = self.simulate(U)
        except FloatingPointError:
            X = np.tile(self.x0, (self.P, 1))
        return X, U


def reintegrate(pm: PointMassModel, t_nodes, U, rtol: float = 1e-10, atol: float = 1e-10, samples: int = 20,
                x0=None):
    """reintegrate(pm, t_nodes, U, x0=None) -> dict: independent check of nodal controls with solve_ivp.

    Integrates x' = f(x, u(t)), E' = T d|r|/dt with ``scipy.integrate.solve_ivp`` (Radau) segment by
    segment (piecewise-linear u(t) from the nodal values), from rest at (y0, z0) or from ``x0`` (a periodic
    plan's initial state). Returns the
    energy (J), the node states, the final state, and the largest |alpha| on a fine grid
    (``samples`` per segment, plus t = 0).

    The energy of a 3-segment SCP plan, integrated again by ``solve_ivp`` with the same nodal controls, agrees
    with the collocation's to 0.1 % (the Radau collocation's discretisation error on 13 s segments):

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel, solve_scp
    >>> pm = PointMassModel.from_model(load_model())
    >>> pr = PumpingCycleProblem(pm, segments=3)
    >>> res = solve_scp(pr)
    >>> check = reintegrate(pm, pr.t_nodes, res.U)
    >>> print(abs(check["energy_J"] / res.energy_J - 1) < 1e-3, check["node_states"].shape)
    True (4, 4)
    """
    from scipy.integrate import solve_ivp

    t_nodes = np.asarray(t_nodes, dtype=float)
    U = np.asarray(U, dtype=float)
    s = np.concatenate([pm.x0 if x0 is None else np.asarray(x0, dtype=float), [0.0]])
    nodes = [s[:4].copy()]
    alpha_max = abs(U[0, 0]) if x0 is None else abs(float(pm.alpha(s[:4], U[0])))
    for k in range(len(t_nodes) - 1):
        ta, tb = t_nodes[k], t_nodes[k + 1]
        ua, ub = U[k], U[k + 1]

        def uf(t):
            w = (t - ta) / (tb - ta)
            return (1 - w) * ua + w * ub

        def f(t, s_):
            u = uf(t)
            return np.concatenate([pm.rhs(s_[:4], u), [pm.radial_power(s_[:4], u)]])

        def jac(t, s_):
            u = uf(t)
            _, jx, _ = pm.jacobian(lambda x, uu: np.concatenate(
                [pm.rhs(x, uu), pm.radial_power(x, uu)[..., None]], axis=-1), s_[None, :4], u[None])
            J = np.zeros((5, 5))
            J[:, :4] = jx[0]
            return J

        ts = np.linspace(ta, tb, samples + 1)
        sol = solve_ivp(f, (ta, tb), s, method="Radau", rtol=rtol, atol=atol, t_eval=ts, jac=jac)
        if not sol.success:
            raise FloatingPointError(f"solve_ivp failed in segment {k}: {sol.message}")
        uu = np.array([uf(t) for t in ts])
        alpha_max = max(alpha_max, float(np.max(np.abs(pm.alpha(sol.y[:4].T, uu)))))
        s = sol.y[:, -1]
        nodes.append(s[:4].copy())
    return {"energy_J": float(s[4]), "node_states": np.array(nodes), "final_state": s[:4],
            "max_abs_alpha_rad": alpha_max}
