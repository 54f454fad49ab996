"""The simplified planar point-mass kite of SPEC §7 (paper §III-F), built from the model file.

Entry points: :class:`PointMassModel` (``PointMassModel.from_model(model)``), its vectorised laws
:meth:`~PointMassModel.rhs` (state derivative), :meth:`~PointMassModel.alpha` (angle of attack),
:meth:`~PointMassModel.radial_power` (tether power T d|r|/dt), :meth:`~PointMassModel.jacobian`,
and :func:`trim` (the pitch and tension that hold the kite still at (y0, z0)).

State ``x = [y, z, ydot, zdot]`` (m, m, m/s, m/s), input ``u = [theta, T]`` (rad, N). SPEC §7::

    m r'' = f_L + f_D + f_T + f_g,   v_f = C_fa (r' + v_aw),   v_aw = +U(z) y_hat
    U(z) = U_ref (z / z_ref)^p                            (air moves toward -y)
    alpha = atan2(-v_f3, v_f2)                            (= theta at rest)
    f_L = 1/2 rho S C_La alpha |v_f| C_fa^T (1_1^x v_f)  = q C_L |v| (-v_z, v_y)
    f_D = -1/2 rho S (a + b C_La^2 alpha^2) |v_f| C_fa^T v_f = -q C_D |v| (v_y, v_z)
    f_T = -T r/|r|,   f_g = (0, -m g)

(``C_fa^T 1_1^x C_fa = 1_1^x`` for a rotation about the span axis 1_1, hence the planar forms.)
Only the product ``q = 1/2 rho S`` enters, with the mass m and the lift and drag laws.
All parameters come from the model file (one source of truth with the high-fidelity model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, asdict

import numpy as np

from ._fd import fd_hessian, fd_jacobian

__all__ = ["PointMassModel", "TrimResult", "trim"]


@dataclass(frozen=True)
class PointMassModel:
    """PointMassModel(mass_kg, area_m2, air_density_kg_m3, lift_slope_per_rad, drag_a, drag_b, ...)

    The planar point-mass model of SPEC §7 plus the optimisation bounds of the model file's
    ``optimisation`` table. Build it with :meth:`from_model`. Units are in the field names.

    >>> import numpy as np
    >>> from kite_exudyn.params import load_model
    >>> pm = PointMassModel.from_model(load_model())
    >>> xdot = pm.rhs(np.array([-800., 400., 0., 0.]), np.array([0.0113, 61.0]))
    >>> print(f"y'' = {xdot[2]:.4f}, z'' = {xdot[3]:.4f} m/s^2")     # at rest, pitch 0.0113 rad, 61 N
    y'' = 0.0129, z'' = -0.1140 m/s^2
    """

    mass_kg: float
    area_m2: float
    air_density_kg_m3: float
    lift_slope_per_rad: float
    drag_a: float
    drag_b: float
    gravity_m_s2: float
    wind_reference_m_s: float
    wind_reference_height_m: float
    wind_exponent: float
    y0_m: float
    z0_m: float
    duration_s: float
    segments: int
    theta_min_rad: float
    theta_max_rad: float
    tension_min_N: float
    tension_max_N: float
    alpha_max_rad: float
    terminal_y_tol_m: float
    terminal_z_tol_m: float
    cyclic_theta_tol_rad: float
    cyclic_tension_tol_N: float
    #: bound on |theta(t_k+1) - theta(t_k)| / (t_k+1 - t_k) between nodes (rad/s): the control surfaces' authority
    #: (model ``control_surfaces.planner_pitch_rate_max_rad_s`` in surfaces mode); None: no bound (the paper's)
    pitch_rate_max_rad_s: float | None = None
    lift_offset: float = 0.0          # C_L0 of C_L = C_L0 + C_La alpha (0: the paper's law)
    drag_linear: float = 0.0          # c of C_D = a + c C_L + b C_L^2 (0: the paper's law)
    source: str = "paper"             # 'paper' | 'identified' (the model file's pointmass.source)

    @classmethod
    def from_model(cls, model) -> "PointMassModel":
        """from_model(model: kite_exudyn.params.Model) -> PointMassModel (SPEC §7, §8). A surfaces-mode model
        (``control.actuation = "surfaces"``) plans flyable cycles: its pitch rate bounded between nodes by
        ``control_surfaces.planner_pitch_rate_max_rad_s`` and the pitch closed at the cycle wrap (theta(t1) =
        theta(0): no step when the schedule repeats)."""
        pm, o = model.pointmass, model.optimisation
        surfaces = model.control.actuation == "surfaces"
        return cls(
            mass_kg=pm.mass_kg or model.kiteplane.total_mass_kg,
            area_m2=pm.area_m2,
            air_density_kg_m3=model.environment.air_density_kg_m3,
            lift_slope_per_rad=pm.lift_slope_per_rad,
            drag_a=pm.drag_a,
            drag_b=pm.drag_b,
            gravity_m_s2=model.environment.gravity_m_s2,
            wind_reference_m_s=model.wind.reference_speed_m_s,
            wind_reference_height_m=model.wind.reference_height_m,
            wind_exponent=model.wind.exponent,
            y0_m=float(model.initial.position_m[1]),
            z0_m=float(model.initial.position_m[2]),
            duration_s=o.duration_s,
            segments=o.segments,
            theta_min_rad=o.theta_min_rad,
            theta_max_rad=o.theta_max_rad,
            tension_min_N=o.tension_min_N,
            tension_max_N=o.tension_max_N,
            alpha_max_rad=o.alpha_max_rad,
            terminal_y_tol_m=o.terminal_y_tol_m,
            terminal_z_tol_m=o.terminal_z_tol_m,
            cyclic_theta_tol_rad=0.0 if surfaces else o.cyclic_theta_tol_rad,
            cyclic_tension_tol_N=o.cyclic_tension_tol_N,
            pitch_rate_max_rad_s=model.control_surfaces.planner_pitch_rate_max_rad_s if surfaces else None,
            lift_offset=pm.lift_offset,
            drag_linear=pm.drag_linear,
            source=pm.source,
        )

    def lift_coefficient(self, alpha):
        """C_L(alpha) = C_L0 + C_La alpha (SPEC §7; C_L0 = 0 for the paper's point mass)."""
        return self.lift_offset + self.lift_slope_per_rad * alpha

    def drag_coefficient(self, cl):
        """C_D(C_L) = a + c C_L + b C_L^2 (SPEC §7; c = 0 for the paper's point mass)."""
        return self.drag_a + self.drag_linear * cl + self.drag_b * cl * cl

    def to_dict(self) -> dict:
        """The parameters as a plain dict (the trajectory file's ``point_mass_model``; the pitch-rate bound only
        when there is one)."""
        d = asdict(self)
        if d["pitch_rate_max_rad_s"] is None:
            del d["pitch_rate_max_rad_s"]
        return d

    @property
    def q_m2_kg_m3(self) -> float:
        """q = 1/2 rho S (kg/m): the only aerodynamic combination that enters."""
        return 0.5 * self.air_density_kg_m3 * self.area_m2

    @property
    def x0(self) -> np.ndarray:
        """Initial state: at rest at (y0, z0)."""
        return np.array([self.y0_m, self.z0_m, 0.0, 0.0])

    def wind_speed(self, z):
        """U(z) = U_ref (z / z_ref)^p in m/s (SPEC §5); z clipped to >= 1 mm."""
        zc = np.maximum(np.asarray(z, dtype=float), 1e-3)
        return self.wind_reference_m_s * (zc / self.wind_reference_height_m) ** self.wind_exponent

    def _air(self, x, u):
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        vy = x[..., 2] + self.wind_speed(x[..., 1])
        vz = x[..., 3]
        th = u[..., 0]
        c, s = np.cos(th), np.sin(th)
        vf2 = c * vy + s * vz
        vf3 = -s * vy + c * vz
        alpha = np.arctan2(-vf3, vf2)
        return vy, vz, alpha

    def alpha(self, x, u):
        """alpha(x, u) -> angle of attack in rad, alpha = atan2(-v_f3, v_f2) (SPEC §7)."""
        return self._air(x, u)[2]

    def rhs(self, x, u):
        """rhs(x[..., 4], u[..., 2]) -> xdot[..., 4]: the SPEC §7 equations of motion (SI)."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        vy, vz, alpha = self._air(x, u)
        speed = np.sqrt(vy * vy + vz * vz)
        cl = self.lift_coefficient(alpha)
        cd = self.drag_coefficient(cl)
        q = self.q_m2_kg_m3
        y, z, tension = x[..., 0], x[..., 1], u[..., 1]
        rn = np.sqrt(y * y + z * z)
        fy = q * speed * (-cl * vz - cd * vy) - tension * y / rn
        fz = q * speed * (cl * vy - cd * vz) - tension * z / rn - self.mass_kg * self.gravity_m_s2
        return np.stack([x[..., 2], x[..., 3], fy / self.mass_kg, fz / self.mass_kg], axis=-1)

    def radial_speed(self, x):
        """d|r|/dt = (y ydot + z zdot)/|r| in m/s (reel-out positive)."""
        x = np.asarray(x, dtype=float)
        return (x[..., 0] * x[..., 2] + x[..., 1] * x[..., 3]) / np.hypot(x[..., 0], x[..., 1])

    def radial_power(self, x, u):
        """P = T (y ydot + z zdot)/sqrt(y^2 + z^2) in W: the integrand of the net energy (SPEC §7)."""
        return np.asarray(u, dtype=float)[..., 1] * self.radial_speed(x)

    def jacobian(self, fun, x, u, eps: float = 1e-6):
        """jacobian(fun, x[P, 4], u[P, 2]) -> (value[P, k], d/dx [P, k, 4], d/du [P, k, 2]).

        Central differences of a pointwise law ``fun(x, u)`` (``rhs``, ``alpha``, ...), vectorised
        over the P points; steps scaled to each variable (relative error ~1e-9).
        """
        return fd_jacobian(fun, x, u, 4, eps)

    def hessian(self, fun, x, u, eps: float = 1e-4):
        """hessian(fun, x[P, 4], u[P, 2]) -> H[P, k, 6, 6]: second derivatives of each output of a
        pointwise law in w = (x, u), by central differences (steps eps * max(1, |w_i|); truncation
        and rounding errors both ~1e-8 relative), vectorised over the P points.
        """
        return fd_hessian(fun, x, u, 4, eps)


@dataclass(frozen=True)
class TrimResult:
    """Trim of the point mass at rest at (y, z): pitch ``theta_rad`` and tension ``tension_N``.

    At the trim the tether's pull balances the weight and the aerodynamic force: the point mass at rest with these
    inputs does not accelerate (``residual_m_s2`` is that acceleration's size).

    >>> import numpy as np
    >>> from kite_exudyn.params import load_model
    >>> pm = PointMassModel.from_model(load_model())
    >>> tr = trim(pm)
    >>> acc = pm.rhs(np.array([tr.y_m, tr.z_m, 0.0, 0.0]), np.array([tr.theta_rad, tr.tension_N]))[2:]
    >>> print((tr.y_m, tr.z_m), bool(np.abs(acc).max() < 1e-9), tr.residual_m_s2 < 1e-9)
    (-800.0, 400.0) True True
    """

    theta_rad: float
    tension_N: float
    y_m: float
    z_m: float
    residual_m_s2: float

    @property
    def theta_deg(self) -> float:
        return math.degrees(self.theta_rad)


def trim(pm: PointMassModel, y_m: float | None = None, z_m: float | None = None) -> TrimResult:
    """trim(pm, y_m=y0, z_m=z0) -> TrimResult: (theta, T) with r'' = 0 at rest (SPEC §7).

    At rest alpha = theta and |v_f| = U(z), so the force balance is
    ``q U^2 C_L(theta) = m g + T z/|r|`` and ``q U^2 C_D(C_L(theta)) = T (-y)/|r|``;
    eliminating T leaves one scalar equation in theta solved by Brent's method.
    Paper: theta_eq = 0.65 deg, T_eq = 61 N.

    >>> import math
    >>> from kite_exudyn.params import load_model
    >>> tr = trim(PointMassModel.from_model(load_model()))
    >>> print(f"{math.degrees(tr.theta_rad):.2f} deg, {tr.tension_N:.1f} N")
    0.65 deg, 61.0 N
    """
    from scipy.optimize import brentq

    y = pm.y0_m if y_m is None else float(y_m)
    z = pm.z0_m if z_m is None else float(z_m)
    if y >= 0:
        raise ValueError(f"trim: the kite must be upwind of the winch (y < 0), got y = {y}")
    r = math.hypot(y, z)
    qu2 = pm.q_m2_kg_m3 * float(pm.wind_speed(z)) ** 2

    def tension(th):
        return qu2 * pm.drag_coefficient(pm.lift_coefficient(th)) * r / (-y)

    def g(th):
        return qu2 * pm.lift_coefficient(th) - pm.mass_kg * pm.gravity_m_s2 - tension(th) * z / r

    theta = brentq(g, -0.5, 0.5, xtol=1e-15, rtol=1e-15)
    tens = tension(theta)
    res = float(np.max(np.abs(pm.rhs(np.array([y, z, 0.0, 0.0]), np.array([theta, tens])))))
    return TrimResult(theta_rad=float(theta), tension_N=float(tens), y_m=y, z_m=z, residual_m_s2=res)
