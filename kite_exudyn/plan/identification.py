"""The identified planning model: the point mass fitted to the full kiteplane by a virtual wind-tunnel sweep.

Entry points: :func:`identify` (model -> :class:`IdentifiedPointMass`), :func:`fit_polar` (sweep points -> the
polar's coefficients and residuals), :func:`steady_state_check` (trim of the full kite against the point mass's
at several positions and wind speeds), :meth:`IdentifiedPointMass.model_toml` (the model file ``kite-exudyn
identify -o FILE`` writes), :class:`IdentificationError`.

Why: the paper's point mass plans with the wing's law alone (C_L = 6 alpha, C_D = 0.1 + 0.00406 C_L^2 on
S = 4.25 m^2), while the kite that flies also has tail, fin and fuselage lift and drag (SPEC §5): more lift per
radian and 26 % more drag area, so the plan and the flight are two different kites.

The sweep (:class:`kite_exudyn.flight.trim.RestLoads`): the kite held at rest at its initial position, roll = yaw = 0,
pitch theta (the attitude the DCM PID holds; at rest in the horizontal wind alpha = theta, the point mass's
alpha), in the model's sheared wind scaled so that the wind at the fuselage is the airspeed V, the wings at their
static deflection under the load (K_e q = Q_aero(q) + Q_grav(q)), every aerodynamic state at its steady value:
the compiled load law of the flight, summed over the ten load points. With S the model's ``pointmass.area_m2``
and q_dyn = 1/2 rho V^2 (air moving toward -y, so the drag is along -y and the lift along +z)::

    C_L = F_z / (q_dyn S),   C_D = -F_y / (q_dyn S)

Fit (linear least squares): the paper's form C_L = C_L0 + C_La alpha, C_D = a + b C_L^2 when its relative rms
residual (rms of the residual / rms of the coefficient) is at most :data:`PAPER_FORM_RESIDUAL` for both laws;
else the quadratic polar C_D = a + c C_L + b C_L^2 (a smooth richer form the point mass takes). The residuals are
reported either way. The mass is the assembled kiteplane's (fuselage with tail and both wings). The winch drum's
inertia (``tether.mass_kg``), which adds to the kite's mass along the tether in flight, is not in the point mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from optim import PointMassModel, trim as pm_trim

from ..errors import InputError
from ..params import Model
from ..flight.trim import RestLoads, trim_full_model

__all__ = ["IdentifiedPointMass", "IdentificationError", "identify", "fit_polar", "steady_state_check", "write_identified_model",
           "PAPER_FORM_RESIDUAL", "DEFAULT_ALPHAS_DEG", "DEFAULT_AIRSPEEDS_M_S"]

#: the paper's form is kept when both laws' relative rms residual are at most this (0.5 %)
PAPER_FORM_RESIDUAL = 5e-3
#: the sweep's pitch angles (deg): the planner's alpha range |alpha| <= 20 deg where flights go (reel-in near 0,
#: reel-out 2-4 deg, the start at the alpha bound's edge)
DEFAULT_ALPHAS_DEG = (-6.0, -3.0, 0.0, 2.0, 4.0, 6.0, 9.0, 12.0, 16.0)
#: the sweep's airspeeds (m/s): reel-in in the wind along the tether (8-12 m/s) to reel-out arcs (about 30 m/s)
DEFAULT_AIRSPEEDS_M_S = (8.0, 14.5, 20.0, 26.0, 32.0)
#: the fewest usable sweep points (two per parameter of the richer polar plus the lift law)
MIN_POINTS = 8


class IdentificationError(InputError):
    """The sweep left too few points to fit (message names the skipped ones)."""


@dataclass
class IdentifiedPointMass:
    """Identified point-mass parameters (SI; coefficients on ``area_m2``), the fit's residuals and the sweep.

    A sweep of a point-mass plant (the example of :func:`identify`) gives one point per (pitch, airspeed) of the
    default grid, and :meth:`apply` puts the fit in a model's ``[pointmass]`` table:

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> model = load_model()
    >>> plant = PointMassModel.from_model(model)          # the paper's law: C_L = 6 alpha, C_D = 0.1 + 0.00406 C_L^2
    >>> def tunnel(theta_rad, V):                          # at rest in a horizontal wind: alpha = theta
    ...     cl = plant.lift_coefficient(theta_rad)
    ...     return plant.q_m2_kg_m3 * V**2 * cl, plant.q_m2_kg_m3 * V**2 * plant.drag_coefficient(cl), {}
    >>> ident = identify(model, sampler=tunnel, mass_kg=plant.mass_kg, check_steady_states=False)
    >>> len(ident.points), ident.skipped, ident.apply(model).pointmass.source
    (45, [], 'identified')
    """

    mass_kg: float
    area_m2: float
    lift_offset: float
    lift_slope_per_rad: float
    drag_a: float
    drag_linear: float
    drag_b: float
    form: str                                  # 'paper' (C_D = a + b C_L^2) or 'quadratic polar'
    lift_residual_rms: float                   # relative rms residual of each law in the chosen form
    drag_residual_rms: float
    paper_form_residuals: dict                 # {lift, drag}: the paper form's relative rms residuals
    points: list = field(default_factory=list)           # the sweep: one dict per point used
    skipped: list = field(default_factory=list)          # (theta_deg, airspeed_m_s, reason) of points skipped
    steady_states: list = field(default_factory=list)    # steady_state_check rows
    max_tension_error: float | None = None               # relative, over the steady states
    max_theta_error_deg: float | None = None

    def pointmass_table(self) -> dict:
        """The ``[pointmass]`` values of a model file (``source = "identified"``)."""
        return {"area_m2": self.area_m2, "lift_slope_per_rad": self.lift_slope_per_rad, "drag_a": self.drag_a,
                "drag_b": self.drag_b, "lift_offset": self.lift_offset, "drag_linear": self.drag_linear,
                "mass_kg": self.mass_kg, "source": "identified"}

    def apply(self, model: Model) -> Model:
        """The model with these ``[pointmass]`` values (``source = "identified"``)."""
        return model.replace(**{f"pointmass__{k}": v for k, v in self.pointmass_table().items()})

    def to_json(self) -> dict:
        return {"pointmass": self.pointmass_table(), "form": self.form, "lift_residual_rms": self.lift_residual_rms,
                "drag_residual_rms": self.drag_residual_rms, "paper_form_residuals": self.paper_form_residuals,
                "points": self.points, "skipped": [list(s) for s in self.skipped], "steady_states": self.steady_states,
                "max_tension_error": self.max_tension_error, "max_theta_error_deg": self.max_theta_error_deg}

    def model_toml(self, base: str, model_sha256: str = "") -> str:
        """The text of a model file that inherits ``base`` and carries these values with provenance."""
        pm = self.pointmass_table()
        why = (f"virtual wind-tunnel sweep of the full kite ({len(self.points)} points), {self.form} form, "
               f"rms residual lift {self.lift_residual_rms:.2e}, drag {self.drag_residual_rms:.2e}")
        lines = ["# Written by `kite-exudyn identify`: the point mass fitted to the full kiteplane of the base model",
                 "# (kite_exudyn.plan.identification). `kite-exudyn optimize` plans on it; `kite-exudyn simulate` flies the same",
                 "# full kite as the base.", f"base = {_toml_str(base)}", "", "[pointmass]"]
        for k in ("area_m2", "lift_slope_per_rad", "drag_a", "drag_b", "lift_offset", "drag_linear", "mass_kg"):
            tag = "[gap] the base model's reference area (only rho S C enters)" if k == "area_m2" else f"[gap] {why}"
            lines.append(f"{k} = {pm[k]!r}".ljust(40) + f"# {tag}")
        lines.append('source = "identified"'.ljust(40) + "# [gap] identified, not the paper's wing law")
        lines += ["", "[identified]", f"base_model = {_toml_str(base)}", f"base_sha256 = {_toml_str(model_sha256)}",
                  f"form = {_toml_str(self.form)}", f"points = {len(self.points)}",
                  f"skipped = {len(self.skipped)}", f"lift_residual_rms = {self.lift_residual_rms!r}",
                  f"drag_residual_rms = {self.drag_residual_rms!r}",
                  f"paper_form_lift_residual_rms = {self.paper_form_residuals['lift']!r}",
                  f"paper_form_drag_residual_rms = {self.paper_form_residuals['drag']!r}"]
        if self.max_tension_error is not None:
            lines += [f"steady_state_max_tension_error = {self.max_tension_error!r}",
                      f"steady_state_max_theta_error_deg = {self.max_theta_error_deg!r}"]
        return "\n".join(lines) + "\n"


def _toml_str(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _rel_rms(res, values) -> float:
    den = float(np.sqrt(np.mean(np.square(values))))
    return float(np.sqrt(np.mean(np.square(res))) / den) if den > 0 else float("inf")


def fit_polar(alpha_rad, cl, cd, paper_tolerance: float = PAPER_FORM_RESIDUAL) -> dict:
    """fit_polar(alpha_rad[n], C_L[n], C_D[n]) -> dict: least-squares C_L = C_L0 + C_La alpha and either the
    paper's C_D = a + b C_L^2 or, if a paper-form residual exceeds ``paper_tolerance``, C_D = a + c C_L + b C_L^2.
    Keys: lift_offset, lift_slope_per_rad, drag_a, drag_linear, drag_b, form, lift_residual_rms,
    drag_residual_rms, paper_form_residuals (relative rms residuals)."""
    a = np.asarray(alpha_rad, float)
    cl = np.asarray(cl, float)
    cd = np.asarray(cd, float)
    Al = np.column_stack([np.ones_like(a), a])
    (cl0, cla), *_ = np.linalg.lstsq(Al, cl, rcond=None)
    r_l = _rel_rms(cl - Al @ [cl0, cla], cl)
    Ad = np.column_stack([np.ones_like(cl), cl ** 2])
    (da, db), *_ = np.linalg.lstsq(Ad, cd, rcond=None)
    r_d = _rel_rms(cd - Ad @ [da, db], cd)
    out = {"lift_offset": float(cl0), "lift_slope_per_rad": float(cla), "drag_a": float(da), "drag_linear": 0.0,
           "drag_b": float(db), "form": "paper", "lift_residual_rms": r_l, "drag_residual_rms": r_d,
           "paper_form_residuals": {"lift": r_l, "drag": r_d}}
    if max(r_l, r_d) > paper_tolerance:
        Aq = np.column_stack([np.ones_like(cl), cl, cl ** 2])
        (qa, qc, qb), *_ = np.linalg.lstsq(Aq, cd, rcond=None)
        out.update(drag_a=float(qa), drag_linear=float(qc), drag_b=float(qb), form="quadratic polar",
                   drag_residual_rms=_rel_rms(cd - Aq @ [qa, qc, qb], cd))
    return out


def _full_kite_sampler(model: Model, on_progress=None):
    """sample(theta_rad, airspeed_m_s) -> (lift_N, drag_N, info) of the full kite in the virtual wind tunnel."""
    z0 = float(model.initial.position_m[2])
    w = model.wind
    tunnels, last_q = {}, {}

    def sample(theta, V):
        if V not in tunnels:
            scale = (z0 / w.reference_height_m) ** w.exponent
            tunnels[V] = RestLoads(model.replace(wind__reference_speed_m_s=float(V) / scale))
        st = tunnels[V].static(theta, q0=last_q.get(V))
        if not st.success:
            raise ArithmeticError(f"the wings' static deflection did not converge (residual {st.residual:.3g} N; "
                                  f"{st.message})")
        last_q[V] = {"right": st.q_right, "left": st.q_left}
        return float(st.force_N[2]), float(-st.force_N[1]), {"tip_deflection_m": st.tip_deflection_m}

    def mass():
        if not tunnels:
            tunnels[None] = RestLoads(model)
        return next(iter(tunnels.values())).mass_kg

    return sample, mass


def identify(model: Model, *, alphas_deg=DEFAULT_ALPHAS_DEG, airspeeds_m_s=DEFAULT_AIRSPEEDS_M_S,
             sampler: Callable | None = None, mass_kg: float | None = None, check_steady_states: bool = True,
             full_trim: Callable | None = None, on_progress: Callable[[str], None] | None = None,
             on_warning: Callable[[str], None] | None = None) -> IdentifiedPointMass:
    """identify(model, alphas_deg=..., airspeeds_m_s=..., check_steady_states=True) -> IdentifiedPointMass

    The virtual wind-tunnel sweep of the full kite over pitch (= alpha at rest) and airspeed, the fit (module
    docstring) and, with ``check_steady_states``, :func:`steady_state_check`. A point where the wings find no
    static deflection is skipped with a warning naming (pitch, airspeed); fewer than :data:`MIN_POINTS` usable
    points raise :class:`IdentificationError`. ``sampler(theta_rad, V) -> (lift_N, drag_N, info)`` and
    ``mass_kg`` replace the full kite (a point-mass "plant" in the tests); ``full_trim(model, y, z) -> (theta,
    T)`` the full kite's trim in the check.

    The sweep of the full kite solves 45 static wing deflections (``kite-exudyn identify`` runs it), so the example
    sweeps a point-mass plant with the paper's law instead: the fit returns that law, in the paper's form, with
    residuals at rounding level:

    >>> from kite_exudyn.params import load_model
    >>> from optim import PointMassModel
    >>> model = load_model()
    >>> plant = PointMassModel.from_model(model)          # the paper's law: C_L = 6 alpha, C_D = 0.1 + 0.00406 C_L^2
    >>> def tunnel(theta_rad, V):                          # at rest in a horizontal wind: alpha = theta
    ...     cl = plant.lift_coefficient(theta_rad)
    ...     return plant.q_m2_kg_m3 * V**2 * cl, plant.q_m2_kg_m3 * V**2 * plant.drag_coefficient(cl), {}
    >>> ident = identify(model, sampler=tunnel, mass_kg=plant.mass_kg, check_steady_states=False)
    >>> print(ident.form, f"C_La = {ident.lift_slope_per_rad:.4f}, a = {ident.drag_a:.4f}, b = {ident.drag_b:.5f}")
    paper C_La = 6.0000, a = 0.1000, b = 0.00406
    >>> ident.lift_residual_rms < 1e-12 and ident.drag_residual_rms < 1e-12
    True
    """
    say = on_progress or (lambda s: None)
    warn = on_warning or (lambda s: None)
    if sampler is None:
        sampler, mass_fn = _full_kite_sampler(model)
    else:
        def mass_fn():
            return float(mass_kg)
    rho = model.environment.air_density_kg_m3
    S = model.pointmass.area_m2
    pts, skipped = [], []
    for V in airspeeds_m_s:
        for a_deg in alphas_deg:
            th = math.radians(a_deg)
            try:
                L, D, info = sampler(th, float(V))
                if not (math.isfinite(L) and math.isfinite(D)):
                    raise ArithmeticError("non-finite load")
            except (ArithmeticError, ValueError, RuntimeError) as exc:
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                skipped.append((a_deg, float(V), reason))
                warn(f"identify: skipped the sweep point pitch {a_deg:g} deg, airspeed {V:g} m/s: {reason}")
                continue
            qd = 0.5 * rho * V * V * S
            pts.append({"theta_deg": a_deg, "airspeed_m_s": float(V), "lift_N": L, "drag_N": D,
                        "lift_coefficient": L / qd, "drag_coefficient": D / qd, **info})
        say(f"identify: airspeed {V:g} m/s swept ({len(pts)} points)")
    if len(pts) < MIN_POINTS:
        names = "; ".join(f"pitch {a:g} deg, airspeed {v:g} m/s ({r})" for a, v, r in skipped[:4])
        raise IdentificationError(f"identify: only {len(pts)} sweep points trimmed, expected at least {MIN_POINTS} "
                                  f"(skipped {len(skipped)}: {names})")
    fit = fit_polar(np.radians([p["theta_deg"] for p in pts]), [p["lift_coefficient"] for p in pts],
                    [p["drag_coefficient"] for p in pts])
    res = IdentifiedPointMass(mass_kg=float(mass_fn() if mass_kg is None else mass_kg), area_m2=S,
                              lift_offset=fit["lift_offset"], lift_slope_per_rad=fit["lift_slope_per_rad"],
                              drag_a=fit["drag_a"], drag_linear=fit["drag_linear"], drag_b=fit["drag_b"],
                              form=fit["form"], lift_residual_rms=fit["lift_residual_rms"],
                              drag_residual_rms=fit["drag_residual_rms"],
                              paper_form_residuals=fit["paper_form_residuals"], points=pts, skipped=skipped)
    say(f"identify: {fit['form']} form, C_L = {res.lift_offset:.4f} + {res.lift_slope_per_rad:.4f} alpha, "
        f"C_D = {res.drag_a:.4f} + {res.drag_linear:.4f} C_L + {res.drag_b:.5f} C_L^2")
    if check_steady_states:
        rows = steady_state_check(model, res, full_trim=full_trim)
        res.steady_states = rows
        res.max_tension_error = max(abs(r["tension_error"]) for r in rows)
        res.max_theta_error_deg = max(abs(r["theta_error_deg"]) for r in rows)
        say(f"identify: {len(rows)} steady states: tension within {100 * res.max_tension_error:.2f} %, "
            f"pitch within {res.max_theta_error_deg:.3f} deg of the full kite's")
    return res


#: the steady-state check's positions: elevation angles (deg) on the initial tether sphere, and wind scales
CHECK_ELEVATIONS_DEG = (20.0, 26.57, 35.0, 45.0, 55.0)
CHECK_WIND_SCALES = (1.0, 0.7)


def steady_state_check(model: Model, ident: IdentifiedPointMass, full_trim: Callable | None = None,
                       elevations_deg=CHECK_ELEVATIONS_DEG, wind_scales=CHECK_WIND_SCALES) -> list[dict]:
    """steady_state_check(model, ident) -> rows: the full kite's trim (:func:`kite_exudyn.flight.trim.trim_full_model`)
    against the identified point mass's (:func:`optim.trim`) at rest at each elevation on the initial tether
    sphere and each wind scale: theta (= alpha at rest) and tension. ``full_trim(model, y, z) -> (theta_rad,
    tension_N)`` replaces the full kite."""
    r0 = float(np.hypot(model.initial.position_m[1], model.initial.position_m[2]))
    rows = []
    for ws in wind_scales:
        m = model.replace(wind__reference_speed_m_s=model.wind.reference_speed_m_s * ws)
        pm = PointMassModel.from_model(ident.apply(m))
        for el in elevations_deg:
            y, z = -r0 * math.cos(math.radians(el)), r0 * math.sin(math.radians(el))
            if full_trim is None:
                tr = trim_full_model(m, y, z)
                th_f, T_f = tr.theta_rad, tr.tension_N
            else:
                th_f, T_f = full_trim(m, y, z)
            tp = pm_trim(pm, y, z)
            rows.append({"elevation_deg": el, "wind_scale": ws, "y_m": y, "z_m": z,
                         "full_theta_deg": math.degrees(th_f), "full_tension_N": T_f,
                         "pointmass_theta_deg": tp.theta_deg, "pointmass_tension_N": tp.tension_N,
                         "theta_error_deg": tp.theta_deg - math.degrees(th_f),
                         "tension_error": (tp.tension_N - T_f) / T_f})
    return rows


def write_identified_model(ident: IdentifiedPointMass, path: str | Path, base: str, model_sha256: str = "") -> Path:
    """Write :meth:`IdentifiedPointMass.model_toml` to ``path`` (the ``base`` as given: a built-in name or a path
    relative to the new file)."""
    p = Path(path)
    p.write_text(ident.model_toml(base, model_sha256))
    return p
