"""Tracking the plan in flight: a time-varying LQR on the planner's own linearisation along the plan.

Entry points: :class:`LQRTracker` (``LQRTracker.from_trajectory(traj)``; ``update(t, x)`` -> the corrections of
pitch and winch force; ``state()``/``restore()`` for checkpoints), :class:`TrackingOptions`, :func:`reference`
(the plan's states on the control grid), :func:`zoh` (exact zero-order-hold discretisation), :func:`periodic_lqr`
(the periodic discrete Riccati recursion), :func:`fly_point_mass` (the planner's point mass flown under the
tracker: the tests' plant), :class:`TrackingError`, :data:`TRACKING_MODES`.

Design. The planner's model is the point mass x' = f(x, u), x = (y, z, y', z'), u = (theta, T) (SPEC §7). Along the
plan (x_r(t), u_r(t)) its linearisation A(t) = df/dx, B(t) = df/du (the planner's own central differences,
:meth:`optim.PointMassModel.jacobian`) is discretised exactly for a zero-order hold of the correction over one
control period dt (matrix exponential), and the LQR cost sum e' Q e + du' R du (Bryson scaling: Q = diag(1/e_max^2),
R = diag(1/du_max^2)) gives time-varying gains K_k by the backward discrete Riccati recursion. The plan repeats
every cycle (the flight plays it back periodically), so the recursion is run backward over whole cycles until the
gains of one cycle stop changing: the periodic Riccati solution (Bittanti, Colaneri, De Nicolao 1991); for a
non-periodic plan flown repeatedly it is the same recursion through the reference's jump at the wrap. In flight,
every dt (``rate_hz``, default 50 Hz: every 10th integrator step of 2 ms, with the output samples) the tracker reads the
fuselage's position and velocity, forms e = x - x_r(t), and commands du = -K_k e, saturated so that u_r + du stays
in the plan's bounds (theta_min..theta_max, 0 <= T_min <= T <= T_max): the corrections go to the compiled load
pass (:meth:`kite_exudyn.flight.loads.FlightLoads.set_corrections`), which adds them to the played-back schedule and
saturates the sums again, so nothing new runs in the Newton residual. The corrected pitch is the *desired*
attitude of the DCM PID (the attitude loop stays the paper's).

Tether length: the point mass's tether is its radius |r|; the full kite's paid-out length s differs from it by
the tether's stretch (T/k_t <= 1.4 m at 500 N). The tracker feeds back position (which carries the radial, i.e.
tether-length, error) and velocity; the flight reports the tether length at every cycle end
(:mod:`kite_exudyn.closure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from optim import PointMassModel, PumpingCycleProblem
from optim.pointmass3d import PointMass3D
from ..trajectory import planned_path
from optim.problem import RADAU_A, RADAU_C

from ..errors import InputError

__all__ = ["TRACKING_MODES", "TrackingError", "TrackingOptions", "LQRTracker", "reference", "zoh", "periodic_lqr",
           "fly_point_mass", "check_trackable"]

#: the ``tracking`` choices: none = the paper's open-loop protocol (the default), lqr = this module
TRACKING_MODES = ("none", "lqr")


class TrackingError(InputError):
    """Tracking cannot be set up on this input (no trajectory, a plan without its point-mass model)."""


@dataclass(frozen=True)
class TrackingOptions:
    """TrackingOptions(rate_hz=50, position_m=1, velocity_m_s=1, pitch_rad=5 deg, tension_N=50)

    ``rate_hz``: the tracker's update rate (its corrections are held between updates); the LQR weights by
    Bryson's rule, the largest acceptable error or correction per channel: ``position_m`` (y, z),
    ``velocity_m_s`` (y', z'), ``pitch_rad`` and ``tension_N`` (the corrections). ``lateral`` (default): the
    planar plan is tracked in 3-D on the crosswind planner's point mass (:class:`optim.pointmass3d.PointMass3D`,
    which reduces to the planar one in the y-z plane): the crosswind drift x that the lateral gusts drive is fed
    back through a bank correction (the commanded roll, weight ``roll_rad``, saturated at +-``roll_max_rad``,
    a [gap] bound: the planar plan has none).
    """

    rate_hz: float = 50.0
    position_m: float = 1.0
    velocity_m_s: float = 1.0
    pitch_rad: float = math.radians(5.0)
    tension_N: float = 50.0
    lateral: bool = True
    roll_rad: float = math.radians(5.0)
    roll_max_rad: float = math.radians(30.0)
    max_periods: int = 60
    tolerance: float = 1e-9

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(Q, R): planar (y, z, y', z'; theta, T) or, with ``lateral``, 3-D (x, y, z, x', y', z'; theta, phi, T)."""
        if self.lateral:
            Q = np.diag([self.position_m ** -2] * 3 + [self.velocity_m_s ** -2] * 3)
            R = np.diag([self.pitch_rad ** -2, self.roll_rad ** -2, self.tension_N ** -2])
        else:
            Q = np.diag([self.position_m ** -2] * 2 + [self.velocity_m_s ** -2] * 2)
            R = np.diag([self.pitch_rad ** -2, self.tension_N ** -2])
        return Q, R


def _radau_step(pm, x, ua, ub, dt, tol=1e-11, max_newton=30):
    """One 3-stage Radau IIA step (order 5, L-stable: the point mass's -400 1/s modes) from x with the input linear
    from ua to ub over dt; returns the end state (the planner's discretisation, optim.problem)."""
    A, c = RADAU_A, RADAU_C
    nx = x.size
    u = ua[None, :] + (ub - ua)[None, :] * c[:, None]
    Z = np.repeat(x[None, :], 3, axis=0)
    for _ in range(max_newton):
        F, Jx, _ = pm.jacobian(pm.rhs, Z, u)
        G = (Z - x[None, :] - dt * A @ F).ravel()
        if np.max(np.abs(G)) < tol:
            break
        Jg = np.eye(3 * nx)
        for i in range(3):
            for k in range(3):
                Jg[nx * i:nx * i + nx, nx * k:nx * k + nx] -= dt * A[i, k] * Jx[k]
        Z = Z - np.linalg.solve(Jg, G).reshape(3, nx)
    return Z[-1]


def reference(traj, pm: PointMassModel, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """reference(traj, pm, dt) -> (t[n+1], X[n+1, 4], U[n+1, 2]): the plan on the control grid t_k = k dt over one
    cycle: its controls (piecewise linear between the nodes, as the flight plays them) and the states re-integrated
    from the plan's first node with the planner's own Radau IIA collocation on intervals of dt
    (:class:`optim.PumpingCycleProblem`, Newton on all intervals from the plan's cubic path), so that (X, U) is a
    trajectory of the planner's model."""
    T = float(traj.t_s[-1] - traj.t_s[0])
    n = int(round(T / dt))
    if abs(n * dt - T) > 1e-9 * T:
        raise TrackingError(f"tracking: the cycle {T:g} s is not a whole number of control periods {dt:g} s")
    t = traj.t_s[0] + dt * np.arange(n + 1)
    U = np.column_stack([np.interp(t, traj.t_s, traj.theta_rad), np.interp(t, traj.t_s, traj.tension_N)])
    x0 = np.array([traj.y_m[0], traj.z_m[0], traj.ydot_m_s[0], traj.zdot_m_s[0]])
    N = len(traj.t_s) - 1
    K = n // N if n % N == 0 else 0
    uniform = np.allclose(np.diff(traj.t_s), T / N, rtol=1e-9, atol=0.0)
    if K >= 1 and uniform:
        pr = PumpingCycleProblem(pm, segments=N, intervals_per_segment=K, duration_s=T)
        pr.x0 = x0
        Un = np.column_stack([traj.theta_rad, traj.tension_N])
        guess = planned_path(traj, traj.t_s[0] + pr.t_points, periodic=False)
        vel = np.gradient(guess, pr.t_points, axis=0)
        Xg = np.column_stack([guess[:, 1], guess[:, 2], vel[:, 1], vel[:, 2]])
        X = pr.mesh_states(pr.simulate_from(Un, Xg))
        return t, X, U
    X = np.empty((n + 1, 4))
    X[0] = x0
    for k in range(n):
        X[k + 1] = _radau_step(pm, X[k], U[k], U[k + 1], dt)
    return t, X, U


def _expm(M):
    """exp(M) of a stack of square matrices [.., k, k] by scaling and squaring with an order-16 Taylor series
    (||M / 2^s|| <= 1/2: truncation 0.5^17/17! ~ 5e-20 relative), vectorised over the stack."""
    M = np.asarray(M, float)
    nrm = np.max(np.sum(np.abs(M), axis=-1), axis=-1)
    s = int(max(0, math.ceil(math.log2(max(float(np.max(nrm)), 1e-300) / 0.5)))) if np.max(nrm) > 0.5 else 0
    X = M / 2.0 ** s
    eye = np.broadcast_to(np.eye(M.shape[-1]), M.shape)
    E = eye.copy()
    term = eye.copy()
    for j in range(1, 17):
        term = term @ X / j
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def zoh(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """zoh(A[.., n, n], B[.., n, m], dt) -> (Ad, Bd): exact discretisation for an input held over dt,
    expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, 1]] (:func:`_expm`; tests compare with scipy.linalg.expm)."""
    A = np.asarray(A, float)
    B = np.asarray(B, float)
    n, m = A.shape[-1], B.shape[-1]
    lead = A.shape[:-2]
    M = np.zeros(lead + (n + m, n + m))
    M[..., :n, :n] = A * dt
    M[..., :n, n:] = B * dt
    E = _expm(M)
    return E[..., :n, :n], E[..., :n, n:]


def periodic_lqr(Ad, Bd, Q, R, max_periods: int = 60, tol: float = 1e-9):
    """periodic_lqr(Ad[n, nx, nx], Bd[n, nx, nu], Q, R) -> (K[n, nu, nx], P[n + 1, nx, nx], periods)

    The gains of du_k = -K_k e_k minimising sum_k e_k' Q e_k + du_k' R du_k for e_{k+1} = Ad_k e_k + Bd_k du_k with
    (Ad, Bd) repeating every n steps: the backward Riccati recursion
    P_k = Q + A' P_{k+1} A - A' P_{k+1} B (R + B' P_{k+1} B)^-1 B' P_{k+1} A, run over whole periods from P = Q
    until P_0 changes by less than ``tol`` (relative, max norm) over one period: the periodic solution. For a
    constant (A, B) this is the discrete algebraic Riccati equation's solution (scipy.linalg.solve_discrete_are).
    Raises ValueError when it has not converged in ``max_periods``.
    """
    Ad = np.asarray(Ad, float)
    Bd = np.asarray(Bd, float)
    n, nx, nu = Bd.shape
    P_next = np.array(Q, float)
    K = np.empty((n, nu, nx))
    P = np.empty((n + 1, nx, nx))
    for period in range(1, max_periods + 1):
        P[n] = P_next
        for k in range(n - 1, -1, -1):
            A, B, Pn = Ad[k], Bd[k], P[k + 1]
            BtP = B.T @ Pn
            K[k] = np.linalg.solve(R + BtP @ B, BtP @ A)
            Pk = Q + A.T @ Pn @ A - A.T @ Pn @ B @ K[k]
            P[k] = 0.5 * (Pk + Pk.T)
        change = float(np.max(np.abs(P[0] - P_next)) / max(np.max(np.abs(P[0])), 1e-300))
        P_next = P[0].copy()
        if change < tol:
            return K, P, period
    raise ValueError(f"periodic_lqr: the Riccati recursion did not converge in {max_periods} periods "
                     f"(last change {change:.2g})")


def _point_mass_of(traj) -> PointMassModel:
    d = getattr(traj, "point_mass_model", None)
    if getattr(traj, "pattern", "planar") != "planar":
        raise TrackingError(f"--tracking lqr: the {traj.pattern} plan is not tracked yet (planar plans only)")
    try:
        return PointMassModel(**d)
    except TypeError as exc:
        raise TrackingError(f"--tracking lqr: the trajectory's point_mass_model cannot be linearised ({exc}); "
                            f"plan it again with kite-exudyn optimize") from None


def check_trackable(traj) -> None:
    """Raise :class:`TrackingError` (one line) when ``traj`` cannot be tracked: none given, not planar, or its
    point-mass model (the linearisation's source) missing or incomplete."""
    if traj is None:
        raise TrackingError("--tracking lqr: needs a trajectory to track (--trajectory FILE)")
    _point_mass_of(traj)


class LQRTracker:
    """LQRTracker(traj, options=None): the time-varying LQR of the module docstring for one planned cycle.

    Attributes: ``dt`` (s, 1/rate), ``t``, ``X_ref``, ``U_ref`` (the plan on the control grid), ``K`` (gains),
    ``bounds`` (theta_min, theta_max, T_min, T_max), ``periods`` (Riccati periods to converge), ``wall_s`` (time
    spent in :meth:`update`), ``updates``. :meth:`update` is the per-period call; :meth:`state`/:meth:`restore`
    save and restore what a checkpoint needs (the held corrections and counters).
    """

    def __init__(self, traj, options: TrackingOptions | None = None):
        import time
        t0 = time.perf_counter()
        self.options = opt = options or TrackingOptions()
        if not opt.rate_hz > 0:
            raise TrackingError(f"tracking rate_hz: expected a value > 0, got {opt.rate_hz!r}")
        self.pm = pm = _point_mass_of(traj)
        self.dt = 1.0 / opt.rate_hz
        self.cycle_s = float(traj.t_s[-1] - traj.t_s[0])
        self.t, X, U = reference(traj, pm, self.dt)
        self.bounds = np.array([pm.theta_min_rad, pm.theta_max_rad, max(0.0, pm.tension_min_N), pm.tension_max_N])
        if opt.lateral:            # the planar reference in 3-D: x = x' = 0, bank 0
            z = np.zeros(len(X))
            X = np.column_stack([z, X[:, 0], X[:, 1], z, X[:, 2], X[:, 3]])
            U = np.column_stack([U[:, 0], z, U[:, 1]])
            self.model = PointMass3D(pm)
            self.lo = np.array([pm.theta_min_rad, -opt.roll_max_rad, self.bounds[2]])
            self.hi = np.array([pm.theta_max_rad, opt.roll_max_rad, self.bounds[3]])
        else:
            self.model = pm
            self.lo, self.hi = self.bounds[[0, 2]], self.bounds[[1, 3]]
        self.X_ref, self.U_ref = X, U
        m = self.model
        _, Jx, Ju = m.jacobian(m.rhs, self.X_ref[:-1], self.U_ref[:-1])
        self.Ad, self.Bd = zoh(Jx, Ju, self.dt)
        Q, R = opt.weights()
        self.K, self.P, self.periods = periodic_lqr(self.Ad, self.Bd, Q, R, opt.max_periods, opt.tolerance)
        self.nx, self.nu = self.X_ref.shape[1], self.U_ref.shape[1]
        self.n = len(self.K)
        self.correction = np.zeros(self.nu)
        self.updates = 0
        self.wall_s = 0.0
        self.design_s = time.perf_counter() - t0

    @classmethod
    def from_trajectory(cls, traj, options: TrackingOptions | None = None) -> "LQRTracker":
        check_trackable(traj)
        return cls(traj, options)

    def index(self, t: float) -> int:
        """The control-grid index of time t (s) within its cycle."""
        tau = (t - self.t[0]) % self.cycle_s
        return int(round(tau / self.dt)) % self.n

    def update(self, t: float, x) -> np.ndarray:
        """update(t, x = (y, z, y', z') or, lateral, (x, y, z, x', y', z')) -> (dtheta_rad, dT_N) or (dtheta_rad,
        dphi_rad, dT_N): the saturated correction to hold until the next update (u_r(t) + du in the bounds)."""
        import time
        w0 = time.perf_counter()
        k = self.index(t)
        e = np.asarray(x, float) - self.X_ref[k]
        du = -self.K[k] @ e
        u = self.U_ref[k] + du
        self.correction = np.minimum(np.maximum(u, self.lo), self.hi) - self.U_ref[k]
        self.updates += 1
        self.wall_s += time.perf_counter() - w0
        return self.correction

    def state(self) -> dict:
        """What a checkpoint must keep to resume: the held correction and the counters (the gains are rebuilt
        from the trajectory)."""
        return {"correction": self.correction.tolist(), "updates": self.updates, "wall_s": self.wall_s}

    def restore(self, state: dict) -> None:
        self.correction = np.asarray(state["correction"], float).copy()
        self.updates = int(state["updates"])
        self.wall_s = float(state["wall_s"])

    def corrections(self) -> tuple[float, float, float]:
        """The held correction as (droll_rad, dpitch_rad, dT_N) (the bank correction commands the roll: at the
        planar reference the nose is along the apparent wind, so a roll about it banks the lift)."""
        c = self.correction
        return (float(c[1]), float(c[0]), float(c[2])) if self.nu == 3 else (0.0, float(c[0]), float(c[1]))

    def measure(self, r, v) -> np.ndarray:
        """The tracker's state from the fuselage's position and velocity in F_a."""
        return (np.array([r[0], r[1], r[2], v[0], v[1], v[2]]) if self.nx == 6 else
                np.array([r[1], r[2], v[1], v[2]]))

    def summary(self) -> dict:
        return {"tracking": "lqr", "tracking_rate_hz": self.options.rate_hz, "tracking_updates": self.updates,
                "tracking_wall_s": self.wall_s, "tracking_design_s": self.design_s,
                "tracking_riccati_periods": self.periods}


def fly_point_mass(tracker: LQRTracker, x0, duration_s: float, closed_loop: bool = True, gust=None) -> dict:
    """fly_point_mass(tracker, x0, duration_s, closed_loop=True, gust=None) -> {t, X, U}: the planner's point mass
    (the tracker's own model, planar or 3-D) flown under the tracker, or open loop (the plan's controls played
    back), one Radau IIA step per control period, the correction held over the period. ``gust(t) -> (m/s, m/s)``:
    the wind along +y (added to the shear speed) and, for the 3-D model, a crosswind along +x, piecewise constant
    over each period (the wind the plant sees, unknown to the tracker)."""
    from dataclasses import replace
    ref = tracker
    dt = ref.dt
    n = int(round(duration_s / dt))
    X = np.empty((n + 1, ref.nx))
    Uc = np.empty((n + 1, ref.nu))
    X[0] = x0
    pm = ref.pm
    for k in range(n):
        t = k * dt
        kk = ref.index(t)
        du = tracker.update(t, X[k]) if closed_loop else np.zeros(ref.nu)
        ua = np.clip(ref.U_ref[kk] + du, ref.lo, ref.hi)
        ub = np.clip(ref.U_ref[kk + 1] + du, ref.lo, ref.hi)
        if gust is None:
            plant = ref.model
        else:
            g_y, g_x = gust(t)
            zk = X[k, 2] if ref.nx == 6 else X[k, 1]
            pm_g = replace(pm, wind_reference_m_s=pm.wind_reference_m_s * (1.0 + g_y / float(pm.wind_speed(zk))))
            plant = PointMass3D(pm_g) if ref.nx == 6 else pm_g
        xk = X[k].copy()
        if gust is not None and ref.nx == 6:
            # a crosswind gust w_x: the air moves with w_x, so the kite's velocity relative to it is x' - w_x; the
            # 3-D law takes the kite's ground velocity, so step in the frame moving with the gust and come back
            xk[3] -= g_x
            X[k + 1] = _radau_step(plant, xk, ua, ub, dt)
            X[k + 1, 0] += g_x * dt
            X[k + 1, 3] += g_x
        else:
            X[k + 1] = _radau_step(plant, xk, ua, ub, dt)
        Uc[k] = ua
    Uc[n] = Uc[n - 1]
    return {"t": dt * np.arange(n + 1), "X": X, "U": Uc}
