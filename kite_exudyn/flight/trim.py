"""Trim of the full (high-fidelity) kiteplane: the steady state that holds it at rest.

Entry points: :func:`trim_full_model` (model, y_m=None, z_m=None) -> :class:`FullTrim` (:meth:`FullTrim.state`:
the :class:`~kite_exudyn.flight.assembly.BuildState` a flight is built at); :func:`build_at_trim` (model, trim, ...)
-> KiteSystem built in that steady state;
:func:`trim_load_breakdown` (the force budget by surface group, for the comparison with the point mass).

The kite is held at rest with the fuselage centre at (0, y, z) (default: the model's initial position),
roll = yaw = 0, no gusts, sheared wind, gravity, tether, all ten aerodynamic surfaces and both flexible
wings. Unknowns: pitch theta, winch force T and the 18 elastic coordinates. Equations (20):

- net force on the kite in y and z = 0: aerodynamic point forces + weight + tether pull T along -r_com/|r_com|
  (the tether spring is at rest with tension T = winch force, stretch T/k_t);
- each wing: K_e q = Q_aero(q) + Q_grav(q), the generalised elastic forces of the load-point forces at the
  deformed points and of the wing's weight (transverse-only mode basis: Q = sum_k Phi_k^T (n_w . F_k),
  n_w the wing frame's normal; weight on the mass nodes: Q_g = sum_j m_j Phi_j (n_w . g)).

x-force, rolling and yawing moments vanish by mirror symmetry (checked: reported in ``residual_all``). The
pitching moment is held by the controller: at trim C_fd = 1, omega = 0, so tau_c = K_i xi and
xi = tau_required / K_i (the steady integral state). Aerodynamic states are at their steady values for the
local angle of attack (:meth:`kite_exudyn.aero.AeroSurfaces.initial_state`): C_L = C2 alpha, no rate term.

The loads are evaluated by :meth:`kite_exudyn.flight.loads.FlightLoads.evaluate`, the same compiled pass the
simulation integrates, so the trim is an equilibrium of exactly the simulated equations; tests/test_trim.py checks
it against Exudyn's own residual and by flying from it. No Exudyn system is built for it: the pass runs on the
kite's geometry (:class:`kite_exudyn.flight.geometry.KiteGeometry`) and the flight coordinates alone
(:meth:`kite_exudyn.flight.coordinates.FlightCoordinates.local`, referred to the kite level at (0, y, z)), each
trial state written as a coordinate vector (:meth:`~kite_exudyn.flight.coordinates.FlightCoordinates.state_vectors`);
the flight itself is built once, at the trim (:meth:`FullTrim.state`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .assembly import BuildOptions, BuildState, build
from .coordinates import FlightCoordinates
from .geometry import KiteGeometry
from .loads import FlightLoads
from ..frames import dcm_from_euler
from ..params import Model
from ..schedule import Schedule
from ..wind import Wind
from ..energy import KiteState, WingState

__all__ = ["FullTrim", "trim_full_model", "build_at_trim", "trim_load_breakdown", "StaticLoad", "RestLoads"]


@dataclass
class FullTrim:
    """The full model's steady state at rest (SI units; vectors in F_a unless named _f = fuselage frame)."""

    theta_rad: float                  # pitch (= desired pitch of the controller)
    tension_N: float                  # winch force = tether tension
    q_right: np.ndarray               # 9 elastic coordinates of the right wing
    q_left: np.ndarray
    residual: np.ndarray              # the 20 equations at the solution (N; generalised forces)
    position_m: np.ndarray            # fuselage centre
    control_torque_f_N_m: np.ndarray  # steady tau_c the controller must supply (F_f)
    integral_state: np.ndarray        # xi with K_i xi = tau_c
    aero_state: np.ndarray            # (10, 3) steady Jones / filter states
    alpha_rad: np.ndarray             # (10,) angles of attack
    tip_deflection_m: float           # right wing, leading-edge tip (the paper's w(c, l)), upward (+f3) deflection
    left_tip_deflection_m: float      # left wing tip (WingBody.tip_node: the trailing-edge tip under the paper's clamp)
    residual_all: dict = field(default_factory=dict)   # also x-force and the moments not used as equations
    success: bool = True
    message: str = ""
    nfev: int = 0

    @property
    def theta_deg(self) -> float:
        return float(np.degrees(self.theta_rad))

    def state(self) -> BuildState:
        """The trim as the state a system is built at: at rest at :attr:`position_m`, pitch theta, wings deflected,
        tether stretched by T/k_t, aerodynamic states steady, controller integral xi."""
        return BuildState(position_m=tuple(float(v) for v in self.position_m), pitch_rad=float(self.theta_rad),
                          wing_q={"right": np.asarray(self.q_right, float), "left": np.asarray(self.q_left, float)},
                          tether_tension_N=float(self.tension_N), aero_state=np.asarray(self.aero_state, float),
                          integral=tuple(float(v) for v in self.integral_state))


def _rest_options(model: Model, theta: float, T: float, *, duration_s: float = 10.0, wind=None, **options):
    """The full model's build options for the kite held at pitch theta with winch force T (``wind`` default:
    shear, no gusts): what the trim's loads are and what :func:`build_at_trim` builds."""
    if wind is None:
        wind = Wind.from_model(model, gusts=False, duration_s=duration_s)
    return BuildOptions(aero=True, control=True, tether=True, gravity=True, wind=wind,
                        schedule=Schedule.constant(float(theta), float(T)), **options)


class _Evaluator:
    """Loads of the kite at rest at (0, y, z), pitch theta, wing deflections (q_r, q_l), from FlightLoads.evaluate on
    the kite's geometry and the flight coordinates alone (no Exudyn system: the trial states are only read)."""

    def __init__(self, model: Model, y: float, z: float):
        self.model = model
        self.kite = kite = KiteGeometry.of(model)
        self.r_f = np.array([0.0, float(y), float(z)])
        # the coordinates referred to the kite level at (0, y, z), as a system built there would refer them
        self.layout = FlightCoordinates.local(kite, self.r_f, dcm_from_euler(0.0, 0.0, 0.0).T, tether=True)
        self.fl = FlightLoads.of_options(kite, _rest_options(model, 0.0, 0.0), coordinates=self.layout)
        self.g = model.environment.gravity_m_s2
        self.geom = {s: (wg.C_fw, wg.r_fw_f) for s, wg in kite.wings.items()}
        self.K = {s: wg.plate.K_e for s, wg in kite.wings.items()}
        self.Phi_load = {s: wg.plate.basis.values(*wg.mesh_xy[wg.load_nodes].T) for s, wg in kite.wings.items()}
        self.Phi_mass = {s: wg.plate.basis.values(*wg.mesh_xy[wg.mass_nodes].T) for s, wg in kite.wings.items()}
        self.tip = {s: wg.tip_shape for s, wg in kite.wings.items()}      # upward deflection at the tip node
        self.m_tot = model.kiteplane.total_mass_kg
        self.idx = {"right": slice(0, 3), "left": slice(3, 6)}

    def coordinates(self, theta, T, q):
        """(q, C_af): the flight coordinate vector of the kite at rest (pitch theta, tether at tension T, wing
        coordinates q[side]), relative to the layout's reference coordinates."""
        z3 = np.zeros(3)
        C_af = dcm_from_euler(0.0, theta, 0.0).T
        wings = {}
        for side in self.kite.wings:
            C_fw, r_fw = self.geom[side]
            qs = np.asarray(q[side], float).copy()
            wings[side] = WingState(self.r_f + C_af @ r_fw, C_af @ C_fw, z3, z3, qs, np.zeros(len(qs)))
        r_com = self.r_f + C_af @ self.kite.r_com_f
        drum = (float(np.linalg.norm(r_com)) - T / self.model.tether.stiffness_N_m, 0.0)
        qv, _ = self.layout.state_vectors(KiteState(self.r_f.copy(), C_af, z3, z3, wings, drum))
        return qv, C_af

    def evaluate(self, theta, T, q):
        fl = self.fl
        qv, C_af = self.coordinates(theta, T, q)
        qt = np.zeros_like(qv)
        x = np.zeros(fl.n_ode1)
        out0 = fl.evaluate(0.0, qv, qt, x)
        alpha = np.asarray(out0.aero.alpha_qc_rad, float)
        x[:30] = fl.surfaces.initial_state(alpha).ravel()
        out = fl.evaluate(0.0, qv, qt, x)
        F = np.asarray(out.point_forces, float)
        P = np.asarray(out.points, float)
        g_vec = np.array([0.0, 0.0, -self.g])
        r_com = self.r_f + C_af @ self.kite.r_com_f
        f_T = -T * r_com / np.linalg.norm(r_com)
        force = F.sum(axis=0) + self.m_tot * g_vec + f_T
        moment = np.cross(P - self.r_f, F).sum(axis=0) + np.cross(r_com - self.r_f, f_T)
        # (the fuselage's weight acts at the fuselage centre: no moment)
        gen = {}
        for side, wb in self.kite.wings.items():
            C_fw, r_fw = self.geom[side]
            A_w = C_af @ C_fw
            n = A_w[:, 2]
            qs = np.asarray(q[side], float)
            Q_aero = self.Phi_load[side].T @ (F[self.idx[side]] @ n)
            Q_grav = self.Phi_mass[side].T @ wb.node_masses * (n @ g_vec)
            gen[side] = self.K[side] @ qs - Q_aero - Q_grav
            # weight of the wing at its deformed centre of mass: moment about the fuselage centre
            xy = wb.mesh_xy[wb.mass_nodes]
            local = np.column_stack([xy, self.Phi_mass[side] @ qs])
            com = A_w @ (wb.node_masses @ local / wb.node_masses.sum()) + self.r_f + C_af @ r_fw
            moment += np.cross(com - self.r_f, wb.plate.mass_kg * g_vec)
        return dict(force=force, moment=moment, gen=gen, alpha=alpha, x=x[:30].reshape(10, 3), out=out,
                    C_af=C_af, f_T=f_T)


@dataclass
class StaticLoad:
    """The aerodynamic load on the kite held at rest at one pitch, wings at their static deflection (SI, F_a)."""

    theta_rad: float
    force_N: np.ndarray               # sum of the ten load points' aerodynamic forces
    q_right: np.ndarray
    q_left: np.ndarray
    alpha_rad: np.ndarray             # (10,) angles of attack at the load points
    tip_deflection_m: float
    residual: float                   # largest |K q - Q| of the wing equations (N)
    success: bool
    message: str = ""


class RestLoads:
    """RestLoads(model, y_m=None, z_m=None): the kite held at rest in the model's sheared wind (no gusts), one load
    evaluator (no Exudyn system) for many pitches: :meth:`static` solves the wings' static deflection K_e q =
    Q_aero(q) + Q_grav(q) at a pitch (the attitude the controller holds) and returns the aerodynamic load. The
    virtual wind tunnel of :mod:`kite_exudyn.plan.identification`; the same equations as :func:`trim_full_model`
    without the force balance.
    """

    def __init__(self, model: Model, y_m: float | None = None, z_m: float | None = None):
        y = float(model.initial.position_m[1] if y_m is None else y_m)
        z = float(model.initial.position_m[2] if z_m is None else z_m)
        self.ev = _Evaluator(model, y, z)
        wings = self.ev.kite.wings
        self.N = wings["right"].plate.basis.size
        self.k_scale = {s: np.sqrt(np.diag(self.ev.K[s])) for s in wings}

    @property
    def mass_kg(self) -> float:
        """The kiteplane's mass as assembled (fuselage with tail + both wing plates), kg."""
        return float(self.ev.model.fuselage_mass_kg + sum(wg.plate.mass_kg for wg in self.ev.kite.wings.values()))

    def static(self, theta_rad: float, q0=None) -> StaticLoad:
        """static(theta_rad, q0=None) -> StaticLoad: Levenberg-Marquardt on the 18 wing equations from q0."""
        from scipy.optimize import least_squares
        ev, N, ks_ = self.ev, self.N, self.k_scale

        def unpack(u):
            return {"right": u[:N] / ks_["right"], "left": u[N:] / ks_["left"]}

        def fun(u):
            r = ev.evaluate(theta_rad, 0.0, unpack(u))
            return np.concatenate([r["gen"]["right"] / ks_["right"], r["gen"]["left"] / ks_["left"]])

        u0 = np.zeros(2 * N) if q0 is None else np.concatenate([q0["right"] * ks_["right"], q0["left"] * ks_["left"]])
        try:
            sol = least_squares(fun, u0, method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=400)
            x, msg = sol.x, str(sol.message)
        except (ValueError, FloatingPointError) as exc:     # a law outside its range (NaN loads)
            x, msg = u0, f"{type(exc).__name__}: {exc}"
        q = unpack(x)
        r = ev.evaluate(theta_rad, 0.0, q)
        res = float(max(np.max(np.abs(r["gen"]["right"])), np.max(np.abs(r["gen"]["left"]))))
        F = np.asarray(r["out"].point_forces, float).sum(axis=0)
        ok = bool(np.all(np.isfinite(F)) and res < 1e-6)
        return StaticLoad(theta_rad=float(theta_rad), force_N=F, q_right=q["right"], q_left=q["left"],
                          alpha_rad=np.asarray(r["alpha"], float), tip_deflection_m=float(ev.tip["right"] @ q["right"]),
                          residual=res, success=ok, message=msg)


def trim_full_model(model: Model, y_m: float | None = None, z_m: float | None = None, *,
                    theta0_rad: float = 0.0113, tension0_N: float = 70.0, rigid_wings: bool = False) -> FullTrim:
    """trim_full_model(model, y_m=None, z_m=None, *, rigid_wings=False) -> FullTrim

    Solve the 20 steady-state equations (module docstring) for theta, T, q_right, q_left with
    scipy.optimize.least_squares (Levenberg-Marquardt, tolerances at machine level) from theta0, T0, q = 0.
    Default (y, z): the model's initial fuselage position. ``rigid_wings=True``: q held at 0 and only the
    two force equations solved (the wings' equations are then not satisfied: a rigid-wing reference,
    e.g. for :func:`kite_exudyn.flight.system_state.freeze_wings`). Raises RuntimeError if it does not converge.
    """
    from scipy.optimize import least_squares
    y = float(model.initial.position_m[1] if y_m is None else y_m)
    z = float(model.initial.position_m[2] if z_m is None else z_m)
    ev = _Evaluator(model, y, z)
    N = ev.kite.wings["right"].plate.basis.size
    # scales: forces in N; generalised forces relative to the stiffness (K q ~ Q), unknowns ~ O(1)
    k_scale = {s: np.sqrt(np.diag(ev.K[s])) for s in ev.kite.wings}

    def unpack(u):
        if rigid_wings:
            return float(u[0]) * 0.01, float(u[1]) * 100.0, {"right": np.zeros(N), "left": np.zeros(N)}
        return float(u[0]) * 0.01, float(u[1]) * 100.0, {"right": u[2:2 + N] / k_scale["right"],
                                                         "left": u[2 + N:2 + 2 * N] / k_scale["left"]}

    def fun(u):
        th, T, q = unpack(u)
        r = ev.evaluate(th, T, q)
        if rigid_wings:
            return r["force"][1:]
        return np.concatenate([r["force"][1:], r["gen"]["right"] / k_scale["right"],
                               r["gen"]["left"] / k_scale["left"]])

    u0 = np.zeros(2 if rigid_wings else 2 + 2 * N)
    u0[0], u0[1] = theta0_rad / 0.01, tension0_N / 100.0
    sol = least_squares(fun, u0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    th, T, q = unpack(sol.x)
    r = ev.evaluate(th, T, q)
    residual = (r["force"][1:] if rigid_wings else
                np.concatenate([r["force"][1:], r["gen"]["right"], r["gen"]["left"]]))
    pid = ev.fl.pid
    tau_a = -r["moment"]                       # the controller supplies what the loads do not balance
    tau_f = r["C_af"].T @ tau_a
    xi = tau_f / np.asarray(pid.ki_N_m_per_s, float)
    ok = bool(np.max(np.abs(residual)) < 1e-6)
    tr = FullTrim(theta_rad=th, tension_N=T, q_right=q["right"], q_left=q["left"], residual=residual,
                  position_m=np.array([0.0, y, z]), control_torque_f_N_m=tau_f, integral_state=xi,
                  aero_state=r["x"], alpha_rad=r["alpha"], tip_deflection_m=float(ev.tip["right"] @ q["right"]),
                  left_tip_deflection_m=float(ev.tip["left"] @ q["left"]),
                  residual_all={"force_N": r["force"], "moment_about_fuselage_centre_N_m": r["moment"],
                                "rolling_yawing_moment_N_m": np.array([tau_f[1], tau_f[2]])},
                  success=ok, message=str(sol.message), nfev=int(sol.nfev))
    if not ok:
        raise RuntimeError(f"trim_full_model: no steady state found at (y, z) = ({y}, {z}): max residual "
                           f"{np.max(np.abs(residual)):.3g} ({sol.message})")
    return tr


def build_at_trim(model: Model, trim: FullTrim, *, duration_s: float = 10.0, wind=None, **options):
    """build_at_trim(model, trim, duration_s=10, wind=None, **BuildOptions fields) -> KiteSystem

    The full model (aero, control, tether, gravity; ``wind`` default: shear, no gusts) built at the trim state
    (:meth:`FullTrim.state`): pitch and desired pitch theta, winch force T, tether stretched by T/k_t, wings
    deflected, aero states steady, integral xi. ``options``: further BuildOptions fields (``step_s``).
    """
    ks = build(model, _rest_options(model, trim.theta_rad, trim.tension_N, duration_s=duration_s, wind=wind,
                                    **options), trim.state())
    ks.flight.apply(0.0)                  # the loads of the trim state
    return ks


def trim_load_breakdown(model: Model, trim: FullTrim) -> dict:
    """Forces at the trim by surface group (N, F_a): lift and drag of wings, tail, fin, fuselage; weight; tether."""
    ev = _Evaluator(model, trim.position_m[1], trim.position_m[2])
    r = ev.evaluate(trim.theta_rad, trim.tension_N, {"right": trim.q_right, "left": trim.q_left})
    res = r["out"].aero
    groups = {"wings": slice(0, 6), "htail": slice(6, 8), "fin": slice(8, 9), "fuselage": slice(9, 10)}
    out = {}
    for name, sl in groups.items():
        out[f"{name}_lift_N"] = np.asarray(res.lift_N)[sl].sum(axis=0)
        out[f"{name}_drag_N"] = np.asarray(res.drag_N)[sl].sum(axis=0)
    out["weight_N"] = np.array([0.0, 0.0, -model.kiteplane.total_mass_kg * model.environment.gravity_m_s2])
    out["tether_N"] = r["f_T"]
    out["net_N"] = r["force"]
    return out
