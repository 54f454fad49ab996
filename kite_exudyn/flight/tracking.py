"""Tracking the plan in flight: a time-varying LQR on the planner's own linearisation along the plan.

Entry points: :class:`LQRTracker` (``LQRTracker.from_trajectory(traj)``; ``update(t, x)`` -> the corrections of
pitch, roll, yaw and winch force; ``state()``/``restore()`` for checkpoints), :class:`TrackingOptions`,
:class:`Sideslip3D` (the lateral design model), :func:`reference`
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

Lateral (the default, ``TrackingOptions.lateral``): the planar plan is tracked in 3-D, x = (x, y, z, x', y', z'),
u = (theta, phi, psi, T): the crosswind drift x that the lateral gusts drive is corrected by a bank phi of the lift
(the commanded roll) and a yaw psi of the commanded attitude (its sideslip side force, :class:`Sideslip3D`). The bank
has authority only where the kite carries lift: in reel-out (~480 N) it does the work; the plan's reel-in glides at
zero lift on the pitch bound, where only the yaw moves the kite across the wind. The yaw correction reaches the load
pass through the schedule's yaw column (the flight writes the held yaw correction into its load pass's copy of the
schedule table, in place: the compiled pass binds the table once; the planar plan's yaw is 0).

Inputs the plan holds on a bound (reel-out at theta_max and T_max, reel-in at theta_min) can be corrected one way
only; a symmetric LQR's corrections there are clipped to one side, and their mean is a systematic loss (reel-out
tension below T_max is energy not harvested). ``TrackingOptions.bound_weight`` divides their Bryson limits on those
steps (per-step R in :func:`periodic_lqr`), which hands the correction to the free inputs and phases.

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
from optim._fd import fd_jacobian
from optim.crosswind import CrosswindLimits, crosswind_pattern, planned_theta
from optim.pointmass3d import PointMass3D
from ..trajectory import planned_path
from optim.problem import RADAU_C, radau_interval

from ..errors import InputError
from ..frames import euler_from_dcm

__all__ = ["TRACKING_MODES", "TrackingError", "TrackingOptions", "LQRTracker", "reference", "zoh", "periodic_lqr",
           "fly_point_mass", "check_trackable", "Sideslip3D"]

#: the ``tracking`` choices: none = the paper's open-loop protocol (the default), lqr = this module
TRACKING_MODES = ("none", "lqr")


class TrackingError(InputError):
    """Tracking cannot be set up on this input (no trajectory, a plan without its point-mass model)."""


@dataclass(frozen=True)
class TrackingOptions:
    """TrackingOptions(rate_hz=50, position_m=1, velocity_m_s=1, pitch_rad=5 deg, tension_N=50, lateral=True, ...)

    ``rate_hz``: the tracker's update rate (its corrections are held between updates); the LQR weights by
    Bryson's rule, the largest acceptable error or correction per channel: ``position_m`` (y, z; ``lateral_m``
    for the crosswind x), ``velocity_m_s`` (y', z', x'), ``pitch_rad`` and ``tension_N`` (the corrections).
    ``lateral`` (default): the planar plan is tracked in 3-D (the crosswind planner's point mass,
    :class:`optim.pointmass3d.PointMass3D`, which reduces to the planar one in the y-z plane), the crosswind drift x
    that the lateral gusts drive fed back through a bank of the lift (the commanded roll, weight ``roll_rad``,
    saturated at +-``roll_max_rad``, a [gap] bound: the planar plan has none) and, with ``yaw``, a yaw of the
    commanded attitude (weight ``yaw_rad``, saturated at +-``yaw_max_rad``, [gap]) whose sideslip side force
    (``side_force_per_rad``, measured: :class:`Sideslip3D`) works where the bank cannot, in the zero-lift reel-in.
    ``lateral_filter_s``: the time constant of a first-order low pass on the bank and yaw corrections (0: none). ``bound_weight``: where the plan holds an input on one of its bounds
    (reel-out at theta_max and T_max, reel-in at theta_min) that input's Bryson limit is divided by it: there the
    input can move one way only, so the symmetric LQR's corrections are clipped to one side and their mean is a
    systematic loss (reel-out tension below T_max is energy lost); a heavy weight leaves the input on its bound and
    hands the correction to the free channels and phases. ``theta_limits_rad`` (lo, hi): the pitch limits the tracker
    saturates at, when the plan was made with a margin inside them (None: the plan's own bounds). Measured (planar,
    10 cycles, seeds 0-4): a plan with theta_min = -38 deg tracked with (-40, 40) deg closes 50/50 cycle ends within
    8.3 m (the plan on -40 deg: 47/50, 12.4 m: with the reel-in's pitch on the bound nothing pushes the kite down)
    for 3.3 % less plan energy and the same fractions of it; not the default.
    """

    rate_hz: float = 50.0
    position_m: float = 1.0
    velocity_m_s: float = 1.0
    pitch_rad: float = math.radians(5.0)
    tension_N: float = 50.0
    lateral: bool = True
    lateral_m: float = 1.0
    roll_rad: float = math.radians(5.0)
    roll_max_rad: float = math.radians(30.0)
    yaw: bool = True
    yaw_rad: float = math.radians(5.0)
    yaw_max_rad: float = math.radians(10.0)
    side_force_per_rad: float = 0.068
    lateral_filter_s: float = 0.25
    bound_weight: float = 100.0
    theta_limits_rad: tuple[float, float] | None = None
    max_periods: int = 60
    tolerance: float = 1e-9

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(Q, R): planar (y, z, y', z'; theta, T) or, with ``lateral``, 3-D (x, y, z, x', y', z'; theta, phi, T),
        with ``yaw`` too (...; theta, phi, psi, T)."""
        if self.lateral:
            Q = np.diag([self.lateral_m ** -2] + [self.position_m ** -2] * 2 + [self.velocity_m_s ** -2] * 3)
            r = [self.pitch_rad, self.roll_rad] + ([self.yaw_rad] if self.yaw else []) + [self.tension_N]
            R = np.diag(np.array(r) ** -2.0)
        else:
            Q = np.diag([self.position_m ** -2] * 2 + [self.velocity_m_s ** -2] * 2)
            R = np.diag([self.pitch_rad ** -2, self.tension_N ** -2])
        return Q, R


@dataclass(frozen=True)
class Sideslip3D:
    """Sideslip3D(pm3, side_force_per_rad): the tracker's design model, the 3-D point mass
    (:class:`optim.pointmass3d.PointMass3D`) with a commanded yaw: u = (theta, phi, psi, T) (rad, rad, rad, N),
    m r'' = (PointMass3D's forces at theta, phi, T) - C_Y,psi q |v|^2 psi s0, s0 = (v x a3)/|v x a3| the horizontal
    normal to the apparent velocity v, q = rho S / 2 (the point mass's ``q_m2_kg_m3``).

    Why: a bank phi of a lift L pushes sideways by L sin(phi); in quasi-static balance (a 1 kg kite under ~750 N of
    dynamic pressure times area follows its aerodynamic equilibrium within milliseconds) L cos(phi) carries the
    components of tether force and weight normal to v, which the plan's reel-in makes ~0 (it glides at alpha ~ 0
    on the pitch bound): there the bank has no authority, pitching up does not help (the kite re-trims to the same
    lift), and the lateral gusts carry the kite sideways (flown: its crosswind velocity equals the gust's within
    0.1 m/s). A yaw psi of the commanded attitude sideslips the fuselage and fin: a side force, balanced by the
    drag of a crosswind velocity relative to the air. ``side_force_per_rad`` C_Y,psi is that response measured on
    the full kite: a 5 deg yaw held over the reel-in moved it at 0.158 m/s per degree relative to the air at
    17 m/s (seed 0, the identified periodic plan), which with the point mass's lateral drag derivative
    (5.3-6.0 N s/m) is C_Y,psi = 0.066-0.071 per rad; it costs no energy (31.47 against 31.38 kJ).
    """

    pm3: PointMass3D
    side_force_per_rad: float
    nx: int = 6
    nu: int = 4

    def rhs(self, x, u):
        x = np.asarray(x, float)
        u = np.asarray(u, float)
        u3 = u[..., [0, 1, 3]]
        f = self.pm3.rhs(x, u3)
        v, speed, _, _, _ = self.pm3._air(x, u3)
        nh = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2)
        a = -self.side_force_per_rad * self.pm3.pm.q_m2_kg_m3 * speed ** 2 * u[..., 2] / (self.pm3.pm.mass_kg * nh)
        f[..., 3] += a * v[..., 1]
        f[..., 4] -= a * v[..., 0]
        return f

    def jacobian(self, fun, x, u, eps: float = 1e-6):
        return fd_jacobian(fun, x, u, self.nx, eps)

    def wind_speed(self, z):
        return self.pm3.wind_speed(z)


def _radau_step(pm, x, ua, ub, dt, tol=1e-11, max_newton=30):
    """One 3-stage Radau IIA step (order 5, L-stable: the point mass's -400 1/s modes) from x with the input linear
    from ua to ub over dt; returns the end state (the planner's own interval, :func:`optim.problem.radau_interval`)."""
    u = ua[None, :] + (ub - ua)[None, :] * RADAU_C[:, None]
    return radau_interval(pm, x, u, dt, tol, max_newton)[-1]


def reference(traj, pm: PointMassModel, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """reference(traj, pm, dt) -> (t[n+1], X[n+1, nx], U[n+1, nu]): the plan on the control grid t_k = k dt over one
    cycle: its controls (piecewise linear between the nodes, as the flight plays them) and the states re-integrated
    from the plan's first node with the planner's own Radau IIA collocation on intervals of dt
    (:class:`optim.PumpingCycleProblem`, Newton on all intervals from the plan's cubic path), so that (X, U) is a
    trajectory of the planner's model. Planar: X = (y, z, y', z'), U = (theta, T); crosswind (``traj.pattern``):
    X = (x, y, z, x', y', z'), U = (theta, phi, T) on the 3-D point mass (theta the planner's pitch input,
    :func:`optim.crosswind.planned_theta`, phi the bank)."""
    T = float(traj.t_s[-1] - traj.t_s[0])
    n = int(round(T / dt))
    if abs(n * dt - T) > 1e-9 * T:
        raise TrackingError(f"tracking: the cycle {T:g} s is not a whole number of control periods {dt:g} s")
    t = traj.t_s[0] + dt * np.arange(n + 1)
    cross = getattr(traj, "pattern", "planar") == "crosswind"
    if cross:
        Un = np.column_stack([planned_theta(traj, pm), traj.bank_rad, traj.tension_N])
        x0 = np.array([traj.x_m[0], traj.y_m[0], traj.z_m[0], traj.xdot_m_s[0], traj.ydot_m_s[0], traj.zdot_m_s[0]])
        dyn, pattern = PointMass3D(pm), crosswind_pattern(pm)
    else:
        Un = np.column_stack([traj.theta_rad, traj.tension_N])
        x0 = np.array([traj.y_m[0], traj.z_m[0], traj.ydot_m_s[0], traj.zdot_m_s[0]])
        dyn, pattern = pm, None
    U = np.column_stack([np.interp(t, traj.t_s, Un[:, j]) for j in range(Un.shape[1])])
    N = len(traj.t_s) - 1
    K = n // N if n % N == 0 else 0
    uniform = np.allclose(np.diff(traj.t_s), T / N, rtol=1e-9, atol=0.0)
    if K >= 1 and uniform:
        pr = PumpingCycleProblem(pm, segments=N, intervals_per_segment=K, duration_s=T, pattern=pattern)
        pr.x0 = x0
        guess = planned_path(traj, traj.t_s[0] + pr.t_points, periodic=False)
        vel = np.gradient(guess, pr.t_points, axis=0)
        Xg = np.column_stack([guess, vel]) if cross else np.column_stack([guess[:, 1], guess[:, 2], vel[:, 1],
                                                                          vel[:, 2]])
        # Newton on all intervals from the plan's path: 30 steps (the default 8 are too few for a crosswind plan's
        # path, and the fallback, interval by interval, cost 5.6 of the design's 7.5 s; measured)
        X = pr.mesh_states(pr.simulate_from(Un, Xg, max_newton=30))
        return t, X, U
    X = np.empty((n + 1, len(x0)))
    X[0] = x0
    for k in range(n):
        X[k + 1] = _radau_step(dyn, X[k], U[k], U[k + 1], dt)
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

    ``Q`` [nx, nx] or per step [n, nx, nx], ``R`` [nu, nu] or per step [n, nu, nu] (periodic weights).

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
    Qk = np.broadcast_to(np.asarray(Q, float), (n, nx, nx))
    Rk = np.broadcast_to(np.asarray(R, float), (n, nu, nu))
    Q = Qk[0]
    P_next = np.array(Q, float)
    K = np.empty((n, nu, nx))
    P = np.empty((n + 1, nx, nx))
    for period in range(1, max_periods + 1):
        P[n] = P_next
        for k in range(n - 1, -1, -1):
            A, B, Pn = Ad[k], Bd[k], P[k + 1]
            BtP = B.T @ Pn
            K[k] = np.linalg.solve(Rk[k] + BtP @ B, BtP @ A)
            Pk = Qk[k] + A.T @ Pn @ A - A.T @ Pn @ B @ K[k]
            P[k] = 0.5 * (Pk + Pk.T)
        change = float(np.max(np.abs(P[0] - P_next)) / max(np.max(np.abs(P[0])), 1e-300))
        P_next = P[0].copy()
        if change < tol:
            return K, P, period
    raise ValueError(f"periodic_lqr: the Riccati recursion did not converge in {max_periods} periods "
                     f"(last change {change:.2g})")


def _point_mass_of(traj) -> PointMassModel:
    d = getattr(traj, "point_mass_model", None)
    if getattr(traj, "pattern", "planar") not in ("planar", "crosswind"):
        raise TrackingError(f"--tracking lqr: the {traj.pattern} plan is not tracked (planar and crosswind plans)")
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
        th_lo, th_hi = opt.theta_limits_rad if opt.theta_limits_rad is not None else (pm.theta_min_rad, pm.theta_max_rad)
        self.bounds = np.array([th_lo, th_hi, max(0.0, pm.tension_min_N), pm.tension_max_N])
        self.crosswind = getattr(traj, "pattern", "planar") == "crosswind"
        #: the saturation the load pass applies to the corrected schedule (pitch_min, pitch_max, T_min, T_max):
        #: planar, the plan's bounds (the schedule's pitch is theta); crosswind, the schedule's pitch is the body's
        #: Euler pitch, not theta (saturated here, in :meth:`update`), so only the winch force's bounds
        self.load_bounds = (np.array([-0.5 * math.pi, 0.5 * math.pi, *self.bounds[2:]]) if self.crosswind else
                            self.bounds)
        n1 = len(X)
        if self.crosswind:         # the 3-D plan: x, u = (theta, phi, [psi,] T) about its bank
            self.pm3 = PointMass3D(pm)
            bank_max = CrosswindLimits().bank_max_rad
            b = U[:, 1]
            lo = [np.full(n1, th_lo), np.maximum(b - opt.roll_max_rad, -bank_max)]
            hi = [np.full(n1, th_hi), np.minimum(b + opt.roll_max_rad, bank_max)]
            if opt.yaw:
                U = np.column_stack([U[:, 0], U[:, 1], np.zeros(n1), U[:, 2]])
                self.model = Sideslip3D(self.pm3, opt.side_force_per_rad)
                lo, hi = lo + [np.full(n1, -opt.yaw_max_rad)], hi + [np.full(n1, opt.yaw_max_rad)]
            else:
                self.model = self.pm3
            self.lo = np.column_stack(lo + [np.full(n1, self.bounds[2])])
            self.hi = np.column_stack(hi + [np.full(n1, self.bounds[3])])
        elif opt.lateral:            # the planar reference in 3-D: x = x' = 0, bank (and yaw) 0
            z = np.zeros(n1)
            X = np.column_stack([z, X[:, 0], X[:, 1], z, X[:, 2], X[:, 3]])
            self.pm3 = PointMass3D(pm)
            lo, hi = [th_lo, -opt.roll_max_rad], [th_hi, opt.roll_max_rad]
            if opt.yaw:
                U = np.column_stack([U[:, 0], z, z, U[:, 1]])
                self.model = Sideslip3D(self.pm3, opt.side_force_per_rad)
                lo, hi = lo + [-opt.yaw_max_rad], hi + [opt.yaw_max_rad]
            else:
                U = np.column_stack([U[:, 0], z, U[:, 1]])
                self.model = self.pm3
            self.lo = np.tile(np.array(lo + [self.bounds[2]]), (n1, 1))
            self.hi = np.tile(np.array(hi + [self.bounds[3]]), (n1, 1))
        else:
            self.model = pm
            self.lo = np.tile(self.bounds[[0, 2]], (n1, 1))
            self.hi = np.tile(self.bounds[[1, 3]], (n1, 1))
        self.X_ref, self.U_ref = X, U
        m = self.model
        _, Jx, Ju = m.jacobian(m.rhs, self.X_ref[:-1], self.U_ref[:-1])
        self.Ad, self.Bd = zoh(Jx, Ju, self.dt)
        Q, R = opt.weights()
        if opt.bound_weight != 1.0:         # inputs the plan holds on a bound: heavier (module docstring)
            Ur, lo, hi = self.U_ref[:-1], self.lo[:-1], self.hi[:-1]
            span = hi - lo
            on = (np.abs(Ur - lo) < 1e-6 * span) | (np.abs(Ur - hi) < 1e-6 * span)
            if Ur.shape[1] > 2:
                on[:, 1:-1] = False          # bank, yaw: the plan's are 0, not on a bound
            R = np.repeat(R[None], len(Ur), axis=0)
            for j in range(Ur.shape[1]):
                R[on[:, j], j, j] *= opt.bound_weight ** 2
        self.K, self.P, self.periods = periodic_lqr(self.Ad, self.Bd, Q, R, opt.max_periods, opt.tolerance)
        self.nx, self.nu = self.X_ref.shape[1], self.U_ref.shape[1]
        self.n = len(self.K)
        self.correction = np.zeros(self.nu)
        # crosswind: the attitude corrections (dtheta, dphi[, dpsi]) as corrections of the schedule's Euler angles
        # (roll, pitch, yaw), linearised about the plan's attitude at each step (:meth:`_euler_map`)
        self.euler_map = self._euler_map() if self.crosswind else None
        self._euler = np.zeros(3)
        self._lateral_pole = math.exp(-self.dt / opt.lateral_filter_s) if opt.lateral_filter_s > 0.0 else 0.0
        self.history: list | None = None     # set to [] to keep (t, e, correction) of every update (diagnostics)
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
        dphi_rad, [dpsi_rad,] dT_N): the saturated correction to hold until the next update (u_r(t) + du in the
        bounds)."""
        import time
        w0 = time.perf_counter()
        k = self.index(t)
        x = np.asarray(x, float)
        e = x - self.X_ref[k]
        du = -self.K[k] @ e
        u = np.minimum(np.maximum(self.U_ref[k] + du, self.lo[k]), self.hi[k])
        c = u - self.U_ref[k]
        if self.nu >= 3 and self.options.lateral_filter_s > 0.0:
            # bank and yaw through a first-order low pass (exact for a held input): the lateral drift evolves over
            # seconds; at the phase changes (pitch 40 -> -40 deg in 1 s) the fuselage's measured velocity spikes,
            # and fed straight to the yaw it chattered between its bounds at 50 Hz (seed 1, t = 219 s)
            a = self._lateral_pole
            c[1:-1] = a * self.correction[1:-1] + (1.0 - a) * c[1:-1]
        self.correction = c
        if self.euler_map is not None:
            self._euler = self.euler_map[k] @ c[:-1]
        if self.history is not None:
            self.history.append((t, *e, *self.correction))
        self.updates += 1
        self.wall_s += time.perf_counter() - w0
        return self.correction

    def state(self) -> dict:
        """What a checkpoint must keep to resume: the held correction and the counters (the gains are rebuilt
        from the trajectory)."""
        return {"correction": self.correction.tolist(), "updates": self.updates, "wall_s": self.wall_s,
                "euler": self._euler.tolist()}

    def restore(self, state: dict) -> None:
        self.correction = np.asarray(state["correction"], float).copy()
        if self.euler_map is not None:
            self._euler = np.asarray(state.get("euler", (0.0, 0.0, 0.0)), float).copy()
        self.updates = int(state["updates"])
        self.wall_s = float(state["wall_s"])

    def corrections(self) -> tuple[float, float, float]:
        """The held correction as (droll_rad, dpitch_rad, dT_N) of the schedule's Euler angles (planar: the bank
        correction commands the roll, since at the planar reference the nose is along the apparent wind and a roll
        about it banks the lift; crosswind: :attr:`euler_map` of the attitude corrections)."""
        c = self.correction
        if self.euler_map is not None:
            return float(self._euler[0]), float(self._euler[1]), float(c[-1])
        return (float(c[1]), float(c[0]), float(c[-1])) if self.nu >= 3 else (0.0, float(c[0]), float(c[1]))

    @property
    def corrects_yaw(self) -> bool:
        """The tracker corrects the schedule's yaw (:meth:`yaw_correction`): the yaw channel, or any crosswind tracker (a
        bank correction at a banked attitude moves all three Euler angles)."""
        return self.nu == 4 or self.euler_map is not None

    def yaw_correction(self) -> float:
        """The held correction of the schedule's yaw (rad; 0 without the yaw channel on a planar plan)."""
        if self.euler_map is not None:
            return float(self._euler[2])
        return float(self.correction[2]) if self.nu == 4 else 0.0

    def _euler_map(self) -> np.ndarray:
        """M[n, 3, na]: d(roll, pitch, yaw)/d(theta, phi[, psi]) of the commanded attitude along the crosswind
        plan, C_fa = body_dcm(x_ref, u_ref) (:meth:`optim.pointmass3d.PointMass3D.body_dcm`, the attitude the plan
        flies) then yawed by psi about a3 (C_fa C_3(psi): psi adds to the Euler yaw, the first rotation of
        C_2(roll) C_1(pitch) C_3(yaw)); central differences of 1e-4 rad (truncation ~1e-8 of the map)."""
        X, U = self.X_ref[:-1], self.U_ref[:-1]
        u3 = U[:, [0, 1, -1]]
        eps = 1e-4
        cols = []
        for j in (0, 1):
            up, um = u3.copy(), u3.copy()
            up[:, j] += eps
            um[:, j] -= eps
            ep = np.stack(euler_from_dcm(self.pm3.body_dcm(X, up)), axis=-1)
            em = np.stack(euler_from_dcm(self.pm3.body_dcm(X, um)), axis=-1)
            d = ep - em
            d = (d + math.pi) % (2 * math.pi) - math.pi          # yaw and roll wrap at +-pi
            cols.append(d / (2 * eps))
        if self.nu == 4:
            cols.append(np.tile([0.0, 0.0, 1.0], (len(X), 1)))
        return np.stack(cols, axis=-1)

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
        ua = np.clip(ref.U_ref[kk] + du, ref.lo[kk], ref.hi[kk])
        ub = np.clip(ref.U_ref[kk + 1] + du, ref.lo[kk + 1], ref.hi[kk + 1])
        if gust is None:
            plant = ref.model
        else:
            g_y, g_x = gust(t)
            zk = X[k, 2] if ref.nx == 6 else X[k, 1]
            pm_g = replace(pm, wind_reference_m_s=pm.wind_reference_m_s * (1.0 + g_y / float(pm.wind_speed(zk))))
            plant = pm_g
            if ref.nx == 6:
                plant = (Sideslip3D(PointMass3D(pm_g), ref.model.side_force_per_rad) if ref.nu == 4 else
                         PointMass3D(pm_g))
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
