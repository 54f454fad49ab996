"""Three-dimensional crosswind pumping cycles on the 3-D point mass.

STATUS: works; the power target set for it (3x the planar optimum, >= 2.4 kW) is out of this point mass's
reach, and the plan is near what steady flight allows. Measured on the default model (``python
bench/crosswind.py``): 78.12 kJ, 1953 W = 2.42x the planar 32.26 kJ; 26.3 % of the physical bound
T_max U(z_max) = 7.44 kW and 94.6 % of the steady two-phase cycle estimate 2.06 kW
(:func:`steady_cycle_estimate`); re-integrated by solve_ivp (Radau, rtol 1e-10) within +0.020 %, every
constraint met (the end point 0.02 m outside the y box: discretisation), |alpha| <= 19.0 deg, height
>= 348 m, elevation 25.4..27.9 deg; planning 26.5 s with a planar plan given (``planar_plan=``), 32.6 to
39.3 s when it plans the planar cycle too (2 cores shared, load 3 to 5).

Why not 2.4 kW: the net energy of a cycle is the length L paid out times (T_out - T_in). Reel-out
speed is limited by the wind along the tether, u_r = U cos(el) = 12.9 m/s at the start (12.4 m/s at
500 N after the aerodynamic slip), and the reel-in pays at least q a (u_r + v_in)^2: the parasitic drag
C_D >= a = 0.1 of the whole 4.25 m^2 kite in the radial wind plus the reel-in speed (168 N at the best
v_in = 12.5 m/s). Over 40 s that is 82.6 kJ = 2.06 kW at most in steady flight
(:func:`steady_cycle_estimate`, derived from the point mass's exact energy balance and checked against
its steady states in tests/test_optim_crosswind.py). Lower u_r for the reel-in (high elevation, far
to the side) is out of reach within one 40 s cycle: along the ~0.9 km tether sphere the kite moves at
10 to 20 m/s, 25 to 50 deg in a whole cycle, and climbing costs reel-out power.

Entry points: :func:`plan_crosswind` (``optim.plan(model, pattern='crosswind')`` calls it),
:class:`CrosswindLimits`, :func:`crosswind_pattern` (the constraints, as data),
:func:`crosswind_problem` (the discretised problem), :func:`figure_eight_guess`, :func:`guess_family`,
:func:`power_bound_W`, :func:`steady_cycle_estimate`, :func:`from_planar`.

Problem (same Radau IIA collocation, 40 segments over t1 = 40 s, controls piecewise linear)::

    maximise  E = int_0^t1 T d|r|/dt dt                          (J, net tether energy)
    s.t.      x' = f(x, u) (optim.pointmass3d),  x(0) = (0, y0, z0, 0, 0, 0)  (at rest, the paper's start)
              -40 deg <= theta <= 40 deg,  |phi| <= phi_max,  0 <= T <= T_max       (inputs)
              |alpha| <= 20 deg,  z >= z_min,  el_min <= asin(z/|r|) <= el_max      (every collocation point)
              |x(t1)| <= dx,  |y(t1) - y0| <= dy,  |z(t1) - z0| <= dz               (terminal box)
              |u(t1) - u(0)| <= (5.7 deg, 5.7 deg, 10 N)                            (cyclic inputs)

End condition: the terminal box of the planar problem generalised to 3-D (x tolerance = the y one,
5 m), not full state periodicity: the cycle starts at rest at the paper's initial state as the
high-fidelity flight does, and the planar optimum stays a feasible point (a planar trajectory has
x = 0 and meets the box), so the 3-D answer can never be worse than the planar one (a test checks
it). The price: the first cycle's start from rest is planned (the kite reels in for its first 7 s while
it gathers speed), and a multi-cycle flight repeats a cycle whose end velocity is not its start's.

Limits (:class:`CrosswindLimits`, each with its reason there): bank |phi| <= 85 deg from wings level
(crosswind flight on a 26.6 deg tether needs ~63 deg); height >= 100 m; tether elevation 10..80 deg;
cyclic bank within the planar pitch tolerance, 5.7 deg. None of them is active at the plan (bank
-60..61 deg, height >= 348 m, elevation 25.4..27.9 deg); the 500 N tension limit is, over the reel-out
arcs, where alpha stays at 10 to 12 deg (19 deg in the turn), not at the estimate's 20 deg.

Local solver: the one SCP of :mod:`optim.scp` (:class:`~optim.scp.SCPSolver`: QP, exact reduced curvature,
second-order correction, stopping test and statuses), given the pattern's rows as data: buffers on alpha,
height, elevation and the terminal box (:func:`crosswind_pattern`).

Starts: the planar plan's coarse-to-fine refinement (10, 20, 40 segments) from one generic
figure-eight guess built from the model alone (:func:`figure_eight_guess`: reel-out at a moderate
tension while the bank swings the kite across the wind, reel-in at low tension), and the planar
optimum lifted to 3-D (:func:`from_planar`; ``planar_plan=`` reuses one); the better is the plan.
A structured family (:func:`guess_family`: 24 figure eights over loop period 8..24 s, swing 50..70 deg
and reel-out fraction 60/70 %) was measured (``python bench/crosswind_guesses.py``,
bench/results_planner.md) and is not the default: 17 of the 24 guesses have a collocation solution,
15 end feasible on 10 segments at 13.0..71.2 kJ, the default member best (71.2 kJ, refined to 78.1 kJ);
the next two (69.1, 68.7 kJ) leave the terminal box when refined to 20 or 40 segments (the open-loop
trajectory of a resampled plan diverges); short runs (10, 20, 30 iterations) rank the members
differently from their converged optima (after 10 iterations the 24 s member leads), so no cheap
criterion picked better than the default; and the family took 664 s, not the 60 s budget.
``guesses=guess_family(...)`` runs it.

Bound (:func:`power_bound_W`): average power <= T_max x the largest wind speed the cycle meets
(the shear law at its highest point), because the reel-out speed cannot exceed the wind speed
along the tether. The plan is reported as a fraction of it (above 1 is a defect: a test) and of the
steady-cycle estimate (an estimate, not a bound: transitions cost, a far reel-in could save).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from kite_exudyn.frames import euler_from_dcm
from kite_exudyn.trajectory import planned_path, trajectory_from_dict

from .pointmass import PointMassModel, trim
from .pointmass3d import PointMass3D
from .pattern import PathConstraint, Pattern
from .problem import PumpingCycleProblem, initial_layer_s
from .planar import plan_planar
from .result import PlanResult
from .result import SCPResult
from .scp import SCPOptions, SCPSolver

__all__ = ["CrosswindLimits", "crosswind_pattern", "crosswind_problem", "plan_crosswind", "figure_eight_guess",
           "guess_family", "GUESS_FAMILY", "power_bound_W", "steady_cycle_estimate", "SteadyCycleEstimate",
           "from_planar", "full_model_drag_point_mass", "CROSSWIND_CONSTRAINTS", "planned_theta"]

CROSSWIND_CONSTRAINTS = ("dynamics", "alpha", "height", "elevation", "terminal_x", "terminal_y", "terminal_z",
                         "cyclic_theta", "cyclic_bank", "cyclic_tension", "theta_bounds", "bank_bounds",
                         "tension_bounds")


@dataclass(frozen=True)
class CrosswindLimits:
    """Limits of the crosswind problem beyond the model file's optimisation table (units in names).

    bank_max_rad: |phi| bound, 85 deg. phi is measured from wings level (span horizontal): flying
        crosswind on a tether at elevation el, the lift points along the tether only at a bank of
        about 90 deg - el (63 deg at the start's 26.6 deg), so a glider-like 60 deg would forbid it.
    height_min_m: lowest point above ground (100 m: 16 wingspans, clear of the ground's shear layer).
    elevation_min_rad, elevation_max_rad: tether elevation range (10..80 deg: the tether stays well
        above the ground and the kite short of the zenith, where the pull along the tether vanishes).
    cyclic_bank_tol_rad: |phi(t1) - phi(0)| (the planar pitch tolerance, 5.7 deg).
    """

    bank_max_rad: float = math.radians(85.0)
    height_min_m: float = 100.0
    elevation_min_rad: float = math.radians(10.0)
    elevation_max_rad: float = math.radians(80.0)
    cyclic_bank_tol_rad: float = 0.09948376736367678

    def __post_init__(self):
        if not 0 < self.bank_max_rad < math.pi / 2:
            raise ValueError(f"bank_max_rad: expected in (0, pi/2), got {self.bank_max_rad}")
        if not 0 <= self.elevation_min_rad < self.elevation_max_rad < math.pi / 2:
            raise ValueError(f"elevation_min_rad/elevation_max_rad: expected 0 <= min < max < pi/2, got "
                             f"{self.elevation_min_rad}, {self.elevation_max_rad}")


def crosswind_pattern(pm: PointMassModel, limits: CrosswindLimits | None = None) -> Pattern:
    """The 3-D crosswind cycle's constraints (module docstring) as a :class:`~optim.pattern.Pattern` on the
    3-D point mass of ``pm``: alpha, height and elevation at every collocation point (alpha and elevation
    buffered in angle units, the height in metres), the terminal box on (x, y, z) about the start (the x
    tolerance the y one), the cyclic bank within ``limits.cyclic_bank_tol_rad``."""
    lim = limits or CrosswindLimits()
    m3 = PointMass3D(pm)
    tr = trim(pm)
    return Pattern(
        dynamics=m3, input_names=("theta_rad", "bank_rad", "tension_N"), position_names=("x_m", "y_m", "z_m"),
        input_lo=np.array([pm.theta_min_rad, -lim.bank_max_rad, pm.tension_min_N]),
        input_hi=np.array([pm.theta_max_rad, lim.bank_max_rad, pm.tension_max_N]),
        input_scale=np.array([(pm.theta_max_rad - pm.theta_min_rad) / 2, lim.bank_max_rad,
                              max(pm.tension_max_N - pm.tension_min_N, 1.0) / 2]),
        state_scale=np.array([10.0, 10.0, 10.0, 2.0, 2.0, 2.0]),
        cyclic_tol=np.array([pm.cyclic_theta_tol_rad, lim.cyclic_bank_tol_rad, pm.cyclic_tension_tol_N]),
        input_tolerance=(1e-3, 1e-3, 1e-2), bound_tolerance=(1e-6, 1e-6, 1e-4),
        terminal_tol=np.array([pm.terminal_y_tol_m, pm.terminal_y_tol_m, pm.terminal_z_tol_m]),
        path=(PathConstraint("alpha", -pm.alpha_max_rad, pm.alpha_max_rad, 1e-3, law=m3.alpha,
                             states=tuple(range(6)), input=0, rest_input=0),
              PathConstraint("height", lim.height_min_m, math.inf, 1e-2, buffer_unit=1.0, state=2),
              PathConstraint("elevation", lim.elevation_min_rad, lim.elevation_max_rad, 1e-3, law=m3.elevation,
                             states=(0, 1, 2))),
        rest_inputs=np.array([tr.theta_rad, 0.0, tr.tension_N]), alpha_max_rad=pm.alpha_max_rad, name="crosswind")


def crosswind_problem(pm: PointMassModel, limits: CrosswindLimits | None = None, segments: int | None = None,
                      intervals_per_segment: int = 2, first_interval_s: float | None = None,
                      periodic: bool = False) -> PumpingCycleProblem:
    """crosswind_problem(pm, limits=None, segments=None, intervals_per_segment=2, first_interval_s=None,
    periodic=False) -> the 3-D problem (module docstring): :class:`~optim.problem.PumpingCycleProblem` with the
    :func:`crosswind_pattern` (6 states, 3 inputs; ``first_interval_s``: the first segment graded for the layer
    after the release at rest, as the planar planner's last grid; ``periodic``: x(t1) = x(t0) with the 6-state
    x(t0) free and its position in the terminal box about (0, y0, z0), the inputs exactly cyclic); its local
    solver is :class:`optim.scp.SCPSolver` as for every pattern."""
    return PumpingCycleProblem(pm, segments=segments, intervals_per_segment=intervals_per_segment,
                               pattern=crosswind_pattern(pm, limits), first_interval_s=first_interval_s,
                               periodic=periodic)


# ---------------------------------------------------------------------------------------- guesses
def figure_eight_guess(pm: PointMassModel, limits: CrosswindLimits, segments: int, duration_s: float | None = None,
                       period_s: float = 12.0, bank_deg: float = 60.0, reel_out_fraction: float = 0.7,
                       pitch_out_deg: float = 10.0):
    """U[N+1, 3]: a generic crosswind pumping guess from the model alone.

    Reel-out for ``reel_out_fraction`` of the cycle at half the tension limit with theta = ``pitch_out_deg``,
    the bank swinging +-min(``bank_deg``, 0.9 phi_max) with period ``period_s`` (the kite crosses the wind to
    and fro, a figure eight on the tether sphere), then reel-in at a tenth of the limit, wings level, pitch 0;
    first and last node at the trim inputs (cyclic). The defaults (12 s, 60 deg, 70 %) are the plan's start;
    measured on the default model, 10 -> 20 -> 40 segments: 71.2, 76.0, 78.1 kJ. :func:`guess_family` varies
    period, swing and reel-out fraction.
    """
    t1 = pm.duration_s if duration_s is None else duration_s
    t = np.linspace(0.0, t1, segments + 1)
    tr = trim(pm)
    out = t < reel_out_fraction * t1
    amp = min(math.radians(bank_deg), 0.9 * limits.bank_max_rad)
    U = np.empty((segments + 1, 3))
    U[:, 0] = np.where(out, math.radians(pitch_out_deg), 0.0)
    U[:, 1] = np.where(out, amp * np.sin(2 * np.pi * t / period_s), 0.0)
    U[:, 2] = np.where(out, 0.5 * pm.tension_max_N, 0.1 * pm.tension_max_N)
    U[0] = U[-1] = [tr.theta_rad, 0.0, tr.tension_N]
    return U


#: the structured family of :func:`guess_family`: (bank period s, bank swing deg, reel-out fraction)
GUESS_FAMILY = tuple((p, b, f) for p in (8.0, 12.0, 16.0, 24.0) for b in (50.0, 60.0, 70.0) for f in (0.6, 0.7))


def guess_family(pm: PointMassModel, limits: CrosswindLimits, segments: int, family=GUESS_FAMILY) -> list:
    """[(name, U[N+1, 3])]: :func:`figure_eight_guess` over bank periods (8..24 s: 1 to 3.5 loops of the
    figure eight during reel-out), swings (50..70 deg: the loop's size) and reel-out fractions (60, 70 %).

    Not the plan's default (module docstring, "Starts"): measured on the default model (``python
    bench/crosswind_guesses.py``), their 10-segment optima span 13.0..71.2 kJ and the default member's is the
    best; short runs rank them differently from their refined optima, and the next-best members leave the
    terminal box when refined (the open-loop trajectory of a resampled plan diverges).
    """
    return [(f"figure eight {p:g} s / {b:g} deg / {100 * f:.0f} %",
             figure_eight_guess(pm, limits, segments, period_s=p, bank_deg=b, reel_out_fraction=f))
            for p, b, f in family]


def from_planar(theta_rad, tension_N, bank_swing_rad: float = 0.0, period_s: float = 10.0,
                duration_s: float = 40.0) -> np.ndarray:
    """U[N+1, 3] of the planar controls lifted to 3-D: the same trajectory, in the y-z plane, when
    ``bank_swing_rad`` = 0; else with the bank swung by +-bank_swing_rad (period ``period_s``, zero at
    both ends) to break the left/right symmetry that makes bank = 0 a stationary point."""
    theta_rad = np.asarray(theta_rad, dtype=float)
    t = np.linspace(0.0, duration_s, len(theta_rad))
    bank = bank_swing_rad * np.sin(2 * np.pi * t / period_s)
    bank[0] = bank[-1] = 0.0
    return np.column_stack([theta_rad, bank, np.asarray(tension_N, dtype=float)])


def power_bound_W(pm: PointMassModel, z_max_m: float) -> float:
    """T_max U(z_max) (W): average tether power cannot exceed it (reel-out speed <= wind speed)."""
    return float(pm.tension_max_N * pm.wind_speed(z_max_m))


@dataclass(frozen=True)
class SteadyCycleEstimate:
    """The steady two-phase pumping cycle of :func:`steady_cycle_estimate` (units in the names)."""

    radial_wind_m_s: float
    alpha_out_rad: float
    reel_out_slip_m_s: float
    reel_out_m_s: float
    reel_in_m_s: float
    reel_in_tension_N: float
    reel_out_s: float
    reel_in_s: float
    energy_J: float
    power_W: float


def steady_cycle_estimate(pm: PointMassModel, z_m: float | None = None, elevation_rad: float | None = None,
                          duration_s: float | None = None) -> SteadyCycleEstimate:
    """steady_cycle_estimate(pm, z_m=z0, elevation_rad=el0) -> SteadyCycleEstimate: what a pumping cycle of this
    point mass can harvest in steady flight, with the tether in one direction (default: the start's).

    Energy balance of the point mass (exact; w the wind velocity, v_a = r' - w, u_r = w . r/|r| the wind
    along the tether, D the drag): T (u_r - d|r|/dt) = D |v_a| + m g z' + m d/dt(|r'|^2/2) - m r''.w. In
    steady flight (the inertial terms dropped; they integrate to a few hundred J over a cycle that starts at
    rest) and with gravity neglected against the tension:

    - reel-out at T_max: d|r|/dt = u_r - D|v_a|/T_max with |v_a|^2 = T_max/(q C_R), C_R = |(C_L, C_D)|; the
      slip D|v_a|/T = C_D / C_R^1.5 sqrt(T_max / q) is smallest at alpha_max (0.54 m/s on the default model);
    - reel-in at speed v_i: the radial relative wind u_r + v_i is part of |v_a| and C_D >= a, so
      T >= q a (u_r + v_i)^2 (least with no lift and no sideways motion);
    - the cycle pays out and hauls in the same length L: t_out v_out = t_in v_in, t_out + t_in = t1, and
      E = L (T_max - T_in) = t1 v_out v_i (T_max - q a (u_r + v_i)^2) / (v_out + v_i), maximised over v_i.

    Default model: u_r = 12.9 m/s, v_out = 12.4 m/s, v_i = 12.5 m/s at 168 N, 20.1 s out and 19.9 s in,
    E = 82.6 kJ, 2.06 kW: below 3x the planar optimum (2.42 kW). An estimate, not a bound: transitions,
    turns and the start at rest cost energy (the plan sits below it), while flying the reel-in high or far
    to the side (smaller u_r) would save some if the cycle had time to get there (at ~10-20 m/s along the
    tether sphere of ~0.9 km, 40 s move the kite by 25-50 deg at most, and climbing costs reel-out power).
    """
    from scipy.optimize import minimize_scalar
    z = pm.z0_m if z_m is None else float(z_m)
    el = math.atan2(pm.z0_m, -pm.y0_m) if elevation_rad is None else float(elevation_rad)
    t1 = pm.duration_s if duration_s is None else float(duration_s)
    q, Tm, a, b, cla = pm.q_m2_kg_m3, pm.tension_max_N, pm.drag_a, pm.drag_b, pm.lift_slope_per_rad
    ur = float(pm.wind_speed(z)) * math.cos(el)

    def slip(al):
        cl = cla * al
        cd = a + b * cl * cl
        return cd / math.hypot(cl, cd) ** 1.5 * math.sqrt(Tm / q)

    res = minimize_scalar(slip, bounds=(1e-3, pm.alpha_max_rad), method="bounded", options={"xatol": 1e-10})
    al = float(res.x) if slip(res.x) < slip(pm.alpha_max_rad) else pm.alpha_max_rad
    vo = ur - slip(al)

    def energy(vi):
        return t1 * vo * vi * (Tm - q * a * (ur + vi) ** 2) / (vo + vi)

    vmax = math.sqrt(Tm / (q * a)) - ur          # reel-in faster than this needs more than T_max
    r = minimize_scalar(lambda v: -energy(v), bounds=(1e-6, vmax), method="bounded", options={"xatol": 1e-9})
    vi = float(r.x)
    E = energy(vi)
    return SteadyCycleEstimate(radial_wind_m_s=ur, alpha_out_rad=al, reel_out_slip_m_s=slip(al), reel_out_m_s=vo,
                               reel_in_m_s=vi, reel_in_tension_N=q * a * (ur + vi) ** 2,
                               reel_out_s=t1 * vi / (vo + vi), reel_in_s=t1 * vo / (vo + vi), energy_J=E,
                               power_W=E / t1)


def full_model_drag_point_mass(model) -> PointMassModel:
    """full_model_drag_point_mass(model) -> the model's point mass with the zero-lift drag of the whole kiteplane.

    The point mass carries C_D0 = a on S = 4.25 m^2 (the area that reproduces the paper's trim); the
    high-fidelity kite has C_D0 on both wings, both tail halves, the fin and the fuselage's reference area:
    0.537 against 0.425 m^2 on the default model, 26 % more (its trim needs 77 N where the point mass needs 61 N).
    This point mass has drag_a scaled to that drag area, lift unchanged. A plan on it
    (``plan_crosswind(model, point_mass=...)``) reels in at the tension the flown kite needs: measured on the
    default plan's warm start, 68.1 kJ planned; flown 3 cycles on the stiff-wing variant at 92 % of it with the
    tether length back within 47 m after 3 cycles (the model's own point-mass plan drifts out by 210 m there).
    """
    from dataclasses import replace
    pm = PointMassModel.from_model(model)
    w, h, f, fu = model.wing, model.horizontal_stabiliser, model.vertical_stabiliser, model.fuselage
    area = (2 * w.span_m * w.chord_m * w.drag_a + 2 * h.area_m2 * h.drag_a + f.area_m2 * f.drag_a
            + fu.reference_area_m2 * fu.drag_a)
    return replace(pm, drag_a=area / pm.area_m2)


def _resample(U, segments):
    U = np.asarray(U, dtype=float)
    tc = np.linspace(0.0, 1.0, len(U))
    tf = np.linspace(0.0, 1.0, segments + 1)
    return np.column_stack([np.interp(tf, tc, U[:, k]) for k in range(U.shape[1])])


# ---------------------------------------------------------------------------------------- plan
def plan_crosswind(model, method: str = "scp", segments=None, solver=None, max_iterations=None, warm_start=None,
                   on_iteration=None, on_progress=None, verbose=False, limits: CrosswindLimits | None = None,
                   levels=(10, 20), planar_start=True, figure_eight=True, bank_swing_deg=0.0,
                   swing_period_s=20.0, start=None, global_options=None, intervals_per_segment=2, nlp_steps=None,
                   planar_plan=None, guesses=None, point_mass: PointMassModel | None = None, periodic=False):
    """plan_crosswind(model, ...) -> optim.PlanResult with pattern 'crosswind' (module docstring).

    Starts: the figure-eight guess refined 10 -> 20 -> 40 segments, and (``planar_start``) the planar
    plan (optim.plan) lifted to 3-D, a feasible stationary point, so the plan is never worse than
    the planar one; ``bank_swing_deg`` > 0 adds the planar plan with a bank swing (period
    ``swing_period_s``; 6 deg / 20 s -> 75.4 kJ on the default model). ``planar_plan``: a planar
    optim.PlanResult of the same model to lift instead of planning it here (saves its ~11 s when the caller
    has one). ``guesses``: [(name, U)] to start from instead of the figure eight (e.g. :func:`guess_family`;
    each refined through ``levels``). ``point_mass``: plan on this point mass instead of the model's (e.g.
    one with the high-fidelity kite's drag; the planar start then needs ``planar_plan`` on it, else it is
    left out). ``warm_start`` (U[N+1, 3]) replaces the guesses by one local run. Only method 'scp'.
    ``periodic=True``: the periodic variant for repeated cycles (:func:`_plan_periodic`): one local run of the
    periodic problem from ``warm_start`` (a crosswind trajectory; a periodic one also gives its initial state) or
    from this function's non-periodic plan.
    """
    if periodic:
        return _plan_periodic(model, method=method, segments=segments, solver=solver, max_iterations=max_iterations,
                              warm_start=warm_start, on_iteration=on_iteration, on_progress=on_progress,
                              verbose=verbose, limits=limits, levels=levels, planar_start=planar_start,
                              figure_eight=figure_eight, intervals_per_segment=intervals_per_segment,
                              planar_plan=planar_plan, point_mass=point_mass)
    if method != "scp":
        raise ValueError(f"method: the crosswind planner has the SCP only, got {method!r}")
    t0 = time.perf_counter()
    pm = point_mass if point_mass is not None else PointMassModel.from_model(model)
    if point_mass is not None and planar_plan is None:
        planar_start = False                     # the model's planar plan is not a plan of this point mass
    lim = limits or CrosswindLimits()
    N = int(segments or pm.segments)
    kw = {"solver": solver or "CLARABEL", "verbose": bool(verbose)}
    if max_iterations:
        kw["max_iterations"] = int(max_iterations)
    # the cvxpy subproblem, not the direct one (optim.direct_qp): this SCP from the figure-eight guess is path-
    # sensitive. Measured on the default model: QPs that agree with the direct path's to 1e-8 (objective and steps)
    # lead it, through different accept / reject decisions, to another 10-segment optimum (68.50 against 71.20 kJ),
    # the 20-segment run then ends infeasible and the plan at 73.97 kJ instead of 78.12 kJ
    kw.setdefault("qp", "cvxpy")
    opt = SCPOptions(**kw)
    grid = sorted({int(n) for n in levels if int(n) < N}) + [N]
    # the last grid's first segment graded for the release layer, as the planar plan's (so a lifted planar plan is
    # the same discrete trajectory, and the 3-D plan is never worse than the planar one)
    h0 = initial_layer_s(pm)
    solvers = {n: SCPSolver(crosswind_problem(pm, lim, segments=n, intervals_per_segment=intervals_per_segment,
                                              first_interval_s=h0 if n == N else None), opt)
               for n in grid}
    starts = []
    if warm_start is not None:
        if hasattr(warm_start, "bank_rad"):          # a crosswind trajectory file
            t = solvers[N].pr.t_nodes
            th = warm_start.to_dict().get("controls_theta_rad")
            warm_start = np.column_stack([warm_start.theta_at(t), np.interp(t, warm_start.t_s, warm_start.bank_rad),
                                          warm_start.tension_at(t)]) if th is None else warm_start
        starts.append(("warm start", np.asarray(warm_start, dtype=float), [N]))
    else:
        if guesses is not None:
            starts += [(name, np.asarray(U, dtype=float), grid) for name, U in guesses]
        elif figure_eight:
            starts.append(("figure eight", figure_eight_guess(pm, lim, grid[0]), grid))
        if planar_start:
            pl = planar_plan
            if pl is None or len(pl.t_s) != N + 1:
                pl = plan_planar(model, method="scp", segments=N, solver=solver, max_iterations=max_iterations)
            # the planar optimum itself is a feasible 3-D point (a stationary one: the energy is even in
            # the bank), so the plan is never worse than the planar one
            starts.append(("planar optimum", from_planar(pl.theta_rad, pl.tension_N), [N]))
            if bank_swing_deg:
                starts.append((f"planar optimum + {bank_swing_deg:g} deg bank swing",
                               from_planar(pl.theta_rad, pl.tension_N, math.radians(bank_swing_deg), swing_period_s,
                                           pm.duration_s), [N]))
    records, finals, best_so_far = [], [], -math.inf
    for name, U, chain in starts:
        res = None
        for level, n in enumerate(chain):
            s = solvers[n]
            t_run = time.perf_counter()
            try:
                res = s.run(None, _resample(U, n), on_iteration=on_iteration, label=f"[crosswind {n} seg: {name}]",
                            info_extra={"stage": "crosswind", "start_index": len(finals), "segments": n})
            except FloatingPointError:
                res = None
                break
            U = res.U
            rec = _record("crosswind", n, name, res, time.perf_counter() - t_run)
            records.append(rec)
            if rec["feasible"] and n == N:
                best_so_far = max(best_so_far, res.energy_J)
            if on_progress is not None:
                on_progress(_progress_info(rec, level, len(finals), len(starts), best_so_far,
                                           time.perf_counter() - t0))
        if res is not None:
            finals.append((name, res))
    if not finals:
        raise FloatingPointError("crosswind: no start gave a collocation solution")
    feas = [f for f in finals if f[1].max_violation <= 1.0]
    name, best = max(feas, key=lambda f: f[1].energy_J) if feas else min(finals, key=lambda f: f[1].max_violation)
    pr = solvers[N].pr
    return _plan_result(pm, pr, lim, best, name, records, time.perf_counter() - t0)


def planned_theta(traj, pm: PointMassModel) -> np.ndarray:
    """planned_theta(traj, pm) -> theta_rad[N+1]: a crosswind trajectory's pitch input at its nodes, theta =
    alpha + gamma (:mod:`optim.pointmass3d`: gamma the flight-path angle of the velocity relative to the air,
    from the node states and the shear law of ``pm``). A trajectory file keeps the body's Euler pitch
    (``theta_rad``, ``pitch_rad``), which differs from theta at bank; this is the planner's input."""
    v = np.column_stack([traj.xdot_m_s, np.asarray(traj.ydot_m_s) + pm.wind_speed(np.asarray(traj.z_m)),
                         traj.zdot_m_s])
    gamma = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    return np.asarray(traj.alpha_rad, float) + gamma


def _plan_periodic(model, *, method, segments, solver, max_iterations, warm_start, on_iteration, on_progress,
                   verbose, limits, levels, planar_start, figure_eight, intervals_per_segment, planar_plan, point_mass):
    """The periodic crosswind cycle: x(t1) = x(t0) (all six states), x(t0) free with its position in the terminal
    box about (0, y0, z0), the inputs exactly cyclic (:class:`PumpingCycleProblem` ``periodic=True``, the planar
    periodic variant's rows on the 3-D pattern). One local SCP run from the non-periodic plan's controls and its
    start at rest (the SCP moves x(t0), as the planar periodic variant does). Measured: started from that plan's
    end state instead (moving, in the box) the SCP made no step in 76 iterations (alpha 40 deg at 8 s: the plan's
    first seconds gather speed from rest)."""
    t0 = time.perf_counter()
    pm = point_mass if point_mass is not None else PointMassModel.from_model(model)
    lim = limits or CrosswindLimits()
    N = int(segments or pm.segments)
    x0 = None
    if warm_start is not None and hasattr(warm_start, "bank_rad"):
        t = np.linspace(warm_start.t_s[0], warm_start.t_s[-1], N + 1)
        th = np.interp(t, warm_start.t_s, planned_theta(warm_start, pm))
        U0 = np.column_stack([th, np.interp(t, warm_start.t_s, warm_start.bank_rad), warm_start.tension_at(t)])
        if getattr(warm_start, "periodic", False):
            x0 = np.array([warm_start.x_m[0], warm_start.y_m[0], warm_start.z_m[0], warm_start.xdot_m_s[0],
                           warm_start.ydot_m_s[0], warm_start.zdot_m_s[0]])
        label, records = "warm start", []
    elif warm_start is not None:
        U0, label, records = _resample(warm_start, N), "warm start", []
    else:
        base = plan_crosswind(model, method=method, segments=N, solver=solver, max_iterations=max_iterations,
                              on_iteration=on_iteration, on_progress=on_progress, verbose=verbose, limits=lim,
                              levels=levels, planar_start=planar_start, figure_eight=figure_eight,
                              intervals_per_segment=intervals_per_segment, planar_plan=planar_plan,
                              point_mass=point_mass)
        U0 = np.column_stack([base.extra["controls_theta_rad"], base.extra["bank_rad"], base.tension_N])
        label, records = f"non-periodic plan ({base.start})", list(base.starts)
        warm_start = trajectory_from_dict(base.to_json())
    kw = {"solver": solver or "CLARABEL", "verbose": bool(verbose)}
    if max_iterations:
        kw["max_iterations"] = int(max_iterations)
    # from rest (the non-periodic plan's start) the first segment is graded for the release layer, as that plan's
    # grid (on a uniform grid the collocation Newton fails there); a periodic warm start's moving start needs none
    h0 = initial_layer_s(pm) if x0 is None else None
    s = SCPSolver(crosswind_problem(pm, lim, segments=N, intervals_per_segment=intervals_per_segment, periodic=True,
                                    first_interval_s=h0), SCPOptions(**kw))
    if x0 is not None:
        s.pr.x0 = x0
    U0 = s.pr.project(U0)
    Xg = None
    if hasattr(warm_start, "bank_rad"):
        # the states by Newton from the start's path, 30 steps (the SCP's own solve takes 8 and then goes interval
        # by interval from rest, which does not converge for a crosswind plan: defects of 34 m/s left, measured on
        # the identified model; from the path Newton converges to 1e-13)
        tp = warm_start.t_s[0] + s.pr.t_points
        pos = planned_path(warm_start, tp, periodic=False)
        Xg = s.pr.simulate_from(U0, np.column_stack([pos, np.gradient(pos, tp, axis=0)]), max_newton=30)
    t_run = time.perf_counter()
    res = s.run(Xg, U0, on_iteration=on_iteration, label=f"[crosswind periodic {N} seg: {label}]",
                info_extra={"stage": "crosswind periodic", "start_index": 0, "segments": N})
    records.append(_record("crosswind periodic", N, label, res, time.perf_counter() - t_run))
    if on_progress is not None:
        on_progress(_progress_info(records[-1], 0, 0, 1, res.energy_J, time.perf_counter() - t0))
    out = _plan_result(pm, s.pr, lim, res, label, records, time.perf_counter() - t0)
    out.extra["periodic"] = True
    return out


def _record(stage: str, segments: int, start: str, res: SCPResult, wall_s: float) -> dict:
    """One local run's record in the plan's ``starts`` (stage, grid, start, energy, feasibility, status, wall s)."""
    return {"stage": stage, "segments": segments, "start": start, "energy_J": res.energy_J,
            "max_violation": res.max_violation, "feasible": bool(res.max_violation <= 1.0),
            "status": res.status, "stop": res.stop, "iterations": res.iterations, "wall_s": wall_s}


def _progress_info(rec: dict, level: int, start_index: int, starts: int, best_energy_J: float,
                   elapsed_s: float) -> dict:
    """The ``on_progress`` info of one local run (the keys :mod:`optim.globalise` gives, from its record)."""
    return {"method": "scp", "stage": rec["stage"], "level": level, "segments": rec["segments"],
            "start_index": start_index, "starts": starts, "start": rec["start"], "energy_J": rec["energy_J"],
            "feasible": rec["feasible"], "status": rec["status"], "iterations": rec["iterations"],
            "wall_s": rec["wall_s"], "best_energy_J": best_energy_J, "elapsed_s": elapsed_s}


def _plan_result(pm, pr: PumpingCycleProblem, lim: CrosswindLimits, r: SCPResult, name, records, wall):
    nodes = pr.node_states(r.X)
    U = r.U
    m3 = pr.dyn
    C = m3.body_dcm(nodes, U)
    C[0] = m3.body_dcm(nodes[0], U[0])
    roll, pitch, yaw = euler_from_dcm(C)
    zmax = float(np.max(r.X[:, 2]))
    bound = power_bound_W(pm, zmax)
    avg = r.energy_J / pr.duration_s
    est = steady_cycle_estimate(pm, duration_s=pr.duration_s)
    planar_nodes = np.column_stack([nodes[:, 1], nodes[:, 2], nodes[:, 4], nodes[:, 5]])
    extra = {"x_m": nodes[:, 0].tolist(), "xdot_m_s": nodes[:, 3].tolist(), "roll_rad": roll.tolist(),
             "pitch_rad": pitch.tolist(), "yaw_rad": np.unwrap(yaw).tolist(), "C_fa": C.tolist(),
             "bank_rad": U[:, 1].tolist(), "alpha_rad": m3.alpha(nodes, U).tolist(),
             "power_bound_W": bound, "fraction_of_bound": avg / bound, "max_height_m": zmax,
             "steady_cycle_estimate_W": est.power_W, "fraction_of_estimate": avg / est.power_W,
             "max_wind_speed_m_s": float(pm.wind_speed(zmax)), "crosswind_limits": asdict(lim)}
    viol = {k: float(v) for k, v in r.violations.items()}
    return PlanResult(t_s=pr.t_nodes, theta_rad=pitch, tension_N=U[:, 2], node_states=planar_nodes,
                      energy_J=r.energy_J, method="scp", iterations=int(sum(rec["iterations"] for rec in records)),
                      wall_s=wall, max_constraint_violation=float(max(viol.values())), status=r.status,
                      message=r.message, point_mass_model=pm.to_dict(), start=name, history=r.history,
                      starts=records, stop=r.stop, subproblem_s=list(r.subproblem_s), pattern="crosswind",
                      extra={**extra, "controls_theta_rad": U[:, 0].tolist(), "crosswind_violations": viol})

