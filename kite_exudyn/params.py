"""Model parameters: typed, frozen dataclasses loaded from a TOML model file and validated.

Entry points: :func:`load_model` (path or ``None`` for the built-in default),
:func:`default_model_path`, :class:`Model`, :class:`ModelError`.

Every field carries its unit in its name (SI) and a description and bounds in its dataclass
metadata; :func:`load_model` rejects a missing field, an unknown key, a wrong type or a
non-physical value with one :class:`ModelError` naming the field, the expected and the given
value. The values and the reasons for every choice the paper leaves open live in
``models/caverly2018.toml`` (SPEC §8, §9).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ModelError

__all__ = [
    "ModelError", "Model", "load_model", "default_model_path", "builtin_model_path", "model_to_dict", "WING_CLAMP_READINGS",
    "Kiteplane", "Wing", "Fuselage", "Stabiliser", "Aerodynamics", "Environment", "WindParameters",
    "Tether", "Control", "ControlSurfaces", "ACTUATIONS", "SURFACE_NAMES", "Initial", "PointMass", "Optimisation",
    "Simulation", "Derivatives", "RigidAircraft",
    "WING_MODELS", "AERODYNAMIC_MODELS", "DERIVATIVE_COEFFICIENTS", "DERIVATIVE_INPUTS", "POINTMASS_SOURCES",
]




def _f(description: str, *, gt: float | None = None, ge: float | None = None,
       lt: float | None = None, le: float | None = None, length: int | None = None, default=dataclasses.MISSING):
    """Dataclass field with a description and bounds (checked by :func:`_check_value`); a field with a
    ``default`` may be left out of a model file (the fields added after model files existed)."""
    return field(default=default, metadata={"description": description, "gt": gt, "ge": ge, "lt": lt, "le": le,
                                            "length": length})


@dataclass(frozen=True)
class Kiteplane:
    total_mass_kg: float = _f("total mass of the kiteplane (fuselage + tail + wings)", gt=0)
    span_m: float = _f("tip-to-tip span", gt=0)


#: The two readings of the wing's clamp (SPEC "Wing clamp: two readings"), see :class:`Wing`.
WING_CLAMP_READINGS = ("paper", "root")
#: The wing models (``wing.model``): Rayleigh-Ritz plates (the paper's) or rigid (no plate coordinates).
WING_MODELS = ("flexible", "rigid")
#: The aerodynamic models (``aerodynamics.model``): the paper's strips at ten load points, or whole-aircraft
#: derivatives at the centre of mass (:mod:`kite_exudyn.derivatives`, the ``[derivatives]`` section).
AERODYNAMIC_MODELS = ("strips", "derivatives")


@dataclass(frozen=True)
class Wing:
    """One wing (the left is the right turned 180 deg about the plate normal), SPEC §3, §8.

    ``clamp`` chooses which edge is the plate's clamped edge x = 0 (SPEC "Wing clamp: two readings"):
    ``"paper"`` the literal §II-III frames (x along the chord, y along the span, clamped along the whole
    span: trailing edge of the right wing, leading edge of the left; a chordwise cantilever of length c),
    ``"root"`` the root chord (x along the span, y along the chord; a spanwise cantilever of length l).
    ``basis_x``/``basis_y`` count the Ritz functions along the plate's own x and y, whichever reading.
    """

    span_m: float = _f("span l of one wing, root to tip", gt=0)
    chord_m: float = _f("chord c", gt=0)
    thickness_m: float = _f("plate thickness h", gt=0)
    youngs_modulus_Pa: float = _f("Young's modulus E", gt=0)
    poisson_ratio: float = _f("Poisson ratio nu", gt=-1.0, lt=0.5)
    mass_kg: float = _f("mass of one wing", gt=0)
    clamp: str = field(metadata={"description": "clamped edge x = 0 of the plate: 'paper' (the whole span "
                                                "long: trailing edge right, leading edge left) or 'root' "
                                                "(the root chord)", "choices": WING_CLAMP_READINGS})
    basis_x: int = _f("number n of Ritz functions x^2..x^(n+1) along the plate's x (away from the clamp)", ge=1, le=8)
    basis_y: int = _f("number m of Ritz functions 1..y^(m-1) along the plate's y (along the clamp)", ge=1, le=8)
    leading_edge_position_m: float = _f("f2 coordinate of the root leading edge")
    lift_slope_per_rad: float = _f("lift-curve slope C2", gt=0)
    added_mass_coefficient: float = _f("added-mass coefficient C1 (on alpha_dot b / U)", ge=0)
    drag_a: float = _f("zero-lift drag coefficient a of C_D = a + b C_L^2", ge=0)
    drag_b: float = _f("induced drag factor b of C_D = a + b C_L^2", ge=0)
    #: optional in a model file (older files have the paper's flexible wings)
    model: str = field(default="flexible", metadata={
        "description": "'flexible' (Rayleigh-Ritz plates, the paper's) or 'rigid' (the wings part of one rigid "
                       "aircraft: no plate coordinates integrated)", "choices": WING_MODELS})

    def __post_init__(self):
        if not isinstance(self.clamp, str) or self.clamp not in WING_CLAMP_READINGS:
            raise ModelError(f"wing.clamp: expected one of {', '.join(map(repr, WING_CLAMP_READINGS))}, "
                             f"got {self.clamp!r}")

    @property
    def area_m2(self) -> float:
        return self.span_m * self.chord_m

    @property
    def density_kg_m3(self) -> float:
        return self.mass_kg / (self.span_m * self.chord_m * self.thickness_m)

    @property
    def flexural_rigidity_N_m(self) -> float:
        """Plate bending stiffness D = E h^3 / (12 (1 - nu^2)) (SPEC §3)."""
        return self.youngs_modulus_Pa * self.thickness_m ** 3 / (12 * (1 - self.poisson_ratio ** 2))

    @property
    def plate_extents_m(self) -> tuple[float, float]:
        """(extent along the plate's x, along its y) in m: (c, l) for the paper's clamp, (l, c) for the root's."""
        return (self.chord_m, self.span_m) if self.clamp == "paper" else (self.span_m, self.chord_m)

    @property
    def clamp_to_free_edge_m(self) -> float:
        """Cantilever length from the clamped edge to the opposite free edge (m): c (paper) or l (root)."""
        return self.plate_extents_m[0]


@dataclass(frozen=True)
class Fuselage:
    length_m: float = _f("length of the cylindrical fuselage along f2", gt=0)
    radius_m: float = _f("radius of the fuselage cylinder", gt=0)
    lift_slope_per_rad: float = _f("lift-curve slope", gt=0)
    added_mass_coefficient: float = _f("added-mass coefficient", ge=0)
    drag_a: float = _f("zero-lift drag coefficient a", ge=0)
    drag_b: float = _f("induced drag factor b", ge=0)
    sideslip_drag_coefficient: float = _f("cross-flow drag coefficient on the side area", ge=0)
    reference_area_m2: float = _f("reference area of the fuselage lift and drag", gt=0)
    aero_centre_position_m: float = _f("f2 coordinate of the fuselage's aerodynamic centre")


@dataclass(frozen=True)
class Stabiliser:
    area_m2: float = _f("area of one surface (one half for the horizontal tail)", gt=0)
    span_m: float = _f("span of one surface from the fuselage surface", gt=0)
    quarter_chord_position_m: float = _f("f2 coordinate of the quarter-chord line")
    lift_slope_per_rad: float = _f("lift-curve slope", gt=0)
    added_mass_coefficient: float = _f("added-mass coefficient", ge=0)
    drag_a: float = _f("zero-lift drag coefficient a", ge=0)
    drag_b: float = _f("induced drag factor b", ge=0)

    @property
    def chord_m(self) -> float:
        return self.area_m2 / self.span_m


#: The stall models of ``aerodynamics.stall`` (kite_exudyn.aero.STALL_MODELS).
STALL_MODELS = ("none", "kirchhoff")


@dataclass(frozen=True)
class Aerodynamics:
    """Aerodynamic options (SPEC §5). ``alpha_attached_max_rad`` bounds the attached-flow range the flights are
    monitored against (:mod:`kite_exudyn.attached_flow`); ``stall`` is ``"none"`` (the paper's linear polar) or
    ``"kirchhoff"`` (:func:`kite_exudyn.aero.stall_law` with the ``stall_*`` parameters, read only then)."""

    alpha_rate_filter_rad_s: float = _f("bandwidth of the first-order filter giving d(alpha_mc)/dt", gt=0)
    elastic_twist_in_alpha: bool = _f("measure the wing's angle of attack against the elastically twisted chord")
    alpha_attached_max_rad: float = _f("largest |alpha| of the attached-flow (linear lift) range the flights are "
                                       "checked against", gt=0, le=math.pi / 2)
    stall: str = _f("stall model: 'none' (the paper's linear lift) or 'kirchhoff' (static flow separation)")
    stall_break_alpha_rad: float = _f("Kirchhoff break angle alpha_1, where the separation point f = 0.7",
                                      gt=0, lt=math.pi / 4)
    stall_attached_width_rad: float = _f("Kirchhoff width S_1 of the separation onset below alpha_1", gt=0)
    stall_separated_width_rad: float = _f("Kirchhoff width S_2 of the separation above alpha_1", gt=0)
    stall_flat_plate_start_rad: float = _f("angle where the blend into the flat plate starts", gt=0)
    stall_flat_plate_end_rad: float = _f("angle where the flat plate takes over fully (<= 45 deg)", gt=0,
                                         le=math.pi / 4)
    #: optional in a model file (older files have the paper's strips)
    model: str = field(default="strips", metadata={
        "description": "'strips' (the paper's ten load points) or 'derivatives' (whole-aircraft coefficients at "
                       "the centre of mass; needs [derivatives])", "choices": AERODYNAMIC_MODELS})

    def __post_init__(self):
        if not isinstance(self.stall, str) or self.stall not in STALL_MODELS:
            raise ModelError(f"aerodynamics.stall: expected one of {', '.join(map(repr, STALL_MODELS))}, "
                             f"got {self.stall!r}")
        if not self.stall_flat_plate_start_rad < self.stall_flat_plate_end_rad:
            raise ModelError(f"aerodynamics.stall_flat_plate_start_rad: expected a value < stall_flat_plate_end_rad "
                             f"= {self.stall_flat_plate_end_rad:g}, got {self.stall_flat_plate_start_rad!r}")


#: The whole-aircraft coefficients of the ``[derivatives]`` section (body axes x forward, y right, z down;
#: Malz et al. 2019) and what each is a derivative by: the constant, alpha, beta, the non-dimensional rates
#: p b / 2V, q c / 2V, r b / 2V, the aileron, elevator and rudder deflections (rad). ``Cm_elevator = [c0, c1,
#: c2]`` is the derivative of C_m by the elevator as the polynomial c0 + c1 alpha + c2 alpha^2 (alpha in rad).
DERIVATIVE_COEFFICIENTS = ("CX", "CY", "CZ", "Cl", "Cm", "Cn")
DERIVATIVE_INPUTS = ("0", "alpha", "beta", "p", "q", "r", "aileron", "elevator", "rudder")
_INPUT_TEXT = {"0": "the constant term", "alpha": "by alpha", "beta": "by beta", "p": "by p b / 2V",
               "q": "by q c / 2V", "r": "by r b / 2V", "aileron": "by the aileron deflection",
               "elevator": "by the elevator deflection", "rudder": "by the rudder deflection"}


def _derivatives_class():
    spec = [("reference_area_m2", float, _f("reference area S of the coefficients", gt=0)),
            ("reference_span_m", float, _f("reference span b (roll and yaw moments; p, r)", gt=0)),
            ("reference_chord_m", float, _f("reference chord c (pitch moment; q)", gt=0)),
            ("alpha_min_rad", float, _f("lower end of the alpha range the coefficients are valid on")),
            ("alpha_max_rad", float, _f("upper end of that alpha range")),
            ("beta_max_rad", float, _f("|beta| bound of that range", gt=0))]
    for c in DERIVATIVE_COEFFICIENTS:
        for i in DERIVATIVE_INPUTS:
            text = _INPUT_TEXT[i] if i == "0" else f"the derivative {_INPUT_TEXT[i]}"
            spec.append((f"{c}_{i}", tuple[float, float, float], field(default=(0.0, 0.0, 0.0), metadata={
                "description": f"{c}: {text}, [c0, c1, c2] of c0 + c1 alpha + c2 alpha^2 (optional: 0)",
                "length": 3})))
    cls = dataclasses.make_dataclass("Derivatives", spec, frozen=True, namespace={
        "__doc__": """Whole-aircraft aerodynamic derivatives (:mod:`kite_exudyn.derivatives`): reference geometry,
    validity range and the 6 x 9 coefficient polynomials of :data:`DERIVATIVE_COEFFICIENTS` by
    :data:`DERIVATIVE_INPUTS` (``CX_alpha`` ...). Optional section, required by ``aerodynamics.model =
    "derivatives"``; in it every polynomial is optional (absent: zero, the model has no such term).""",
        "coefficient_table": lambda self: tuple(tuple(getattr(self, f"{c}_{i}") for i in DERIVATIVE_INPUTS)
                                                for c in DERIVATIVE_COEFFICIENTS)})
    cls.__module__ = __name__
    return cls


#: the ``[derivatives]`` section (a dataclass made field by field from the two tuples above)
Derivatives = _derivatives_class()


@dataclass(frozen=True)
class RigidAircraft:
    """The aircraft as one rigid body (``wing.model = "rigid"``): mass ``kiteplane.total_mass_kg``, this inertia
    about the centre of mass, the tether's attachment point and the surfaces' travel. Body axes x forward, y right,
    z down (those of :mod:`kite_exudyn.derivatives`). Optional section, required by ``wing.model = "rigid"``."""

    inertia_kg_m2: tuple[float, float, float, float] = _f(
        "(J_xx, J_yy, J_zz, J_xz): entries of the inertia tensor about the centre of mass in body axes, J_xz = "
        "J[0, 2] = J[2, 0] = -integral of x z dm (J_xy = J_yz = 0: mirror symmetry)",
        length=4)
    tether_attachment_m: tuple[float, float, float] = _f("the tether's attachment point (bridle) from the centre of "
                                                         "mass, body axes", length=3)
    aileron_max_rad: float = _f("aileron travel |delta_a|", gt=0)
    elevator_max_rad: float = _f("elevator travel |delta_e|", gt=0)
    rudder_max_rad: float = _f("rudder travel |delta_r|", gt=0)

    def __post_init__(self):
        ixx, iyy, izz, ixz = self.inertia_kg_m2
        ev = np.linalg.eigvalsh(np.array([[ixx, 0.0, ixz], [0.0, iyy, 0.0], [ixz, 0.0, izz]]))
        if not (ev[0] > 0 and ev[2] <= ev[0] + ev[1] + 1e-12 * ev[2]):
            raise ModelError(f"rigid_aircraft.inertia_kg_m2: expected a positive-definite inertia whose principal "
                             f"moments meet the triangle inequality, got {list(self.inertia_kg_m2)!r} "
                             f"(principal moments {', '.join(f'{x:g}' for x in ev)})")

    @property
    def inertia_matrix_kg_m2(self) -> np.ndarray:
        """The 3 x 3 inertia tensor J (kg m^2) in body axes."""
        ixx, iyy, izz, ixz = self.inertia_kg_m2
        return np.array([[ixx, 0.0, ixz], [0.0, iyy, 0.0], [ixz, 0.0, izz]])


@dataclass(frozen=True)
class Environment:
    air_density_kg_m3: float = _f("air density rho", gt=0)
    gravity_m_s2: float = _f("gravitational acceleration g", gt=0)


@dataclass(frozen=True)
class WindParameters:
    """The wind section of a model file: shear law and gust statistics (the field itself is kite_exudyn.wind.Wind)."""

    reference_speed_m_s: float = _f("shear law speed at the reference height", ge=0)
    reference_height_m: float = _f("reference height of the shear law", gt=0)
    exponent: float = _f("power-law exponent", ge=0, lt=1)
    gust_std_m_s: float = _f("gust standard deviation per axis", ge=0)
    gust_time_s: float = _f("characteristic time of the squared-exponential gust kernel", gt=0)
    gust_grid_step_s: float = _f("gust sample spacing", gt=0)


@dataclass(frozen=True)
class Tether:
    mass_kg: float = _f("lumped tether/drum mass m_t", gt=0)
    damping_N_s_m: float = _f("tether damping c_t", ge=0)
    stiffness_N_m: float = _f("tether stiffness k_t", gt=0)
    drum_radius_m: float = _f("winch drum radius", gt=0)
    #: optional in a model file (0: no tether drag, the paper's lumped tether has none)
    diameter_m: float = field(default=0.0, metadata={"description": "line diameter d (its aerodynamic drag; used by "
                                                     "the rigid-aircraft replay)", "ge": 0})
    drag_coefficient: float = field(default=0.0, metadata={"description": "cross-flow drag coefficient of the line",
                                                           "ge": 0})


#: How the attitude controller's torque reaches the kite (``control.actuation``): ``"torque"`` the paper's
#: torque on the fuselage, ``"surfaces"`` control-surface deflections found by control allocation.
ACTUATIONS = ("torque", "surfaces")


@dataclass(frozen=True)
class Control:
    k_s: float = _f("weight k of omega in the integral term", ge=0)
    kp_N_m: float = _f("proportional gain k_p", ge=0)
    kd_N_m_s: float = _f("derivative gain k_d", ge=0)
    ki_N_m_per_s: float = _f("integral gain k_i (N m per s of integrated attitude error)", ge=0)
    #: optional in a model file (older files fly the paper's torque)
    actuation: str = field(default="torque", metadata={
        "description": "'torque' (the paper's control torque on the fuselage) or 'surfaces' (elevators, "
                       "ailerons and rudder by control allocation; needs [control_surfaces])",
        "choices": ACTUATIONS})


#: the five control surfaces, in the order of the deflection vector delta (rad, trailing edge down /
#: to the left for the rudder: positive delta raises the strip's lift C_L)
SURFACE_NAMES = ("elevator_r", "elevator_l", "aileron_r", "aileron_l", "rudder")


@dataclass(frozen=True)
class ControlSurfaces:
    """Elevators (each horizontal-stabiliser half), ailerons (outer load strip of each wing) and rudder (fin):
    flap geometry, servo and the control allocation (:mod:`kite_exudyn.allocation`), and the DCM PID gains of
    the surfaces mode (per body axis f1 pitch, f2 roll, f3 yaw). Optional section; required when
    ``control.actuation = "surfaces"``."""

    elevator_chord_ratio: float = _f("flap chord / chord E of the elevators", gt=0, lt=1)
    aileron_chord_ratio: float = _f("flap chord / chord E of the ailerons", gt=0, lt=1)
    rudder_chord_ratio: float = _f("flap chord / chord E of the rudder", gt=0, lt=1)
    elevator_min_rad: float = _f("elevator travel, lower limit (trailing edge up)")
    elevator_max_rad: float = _f("elevator travel, upper limit (trailing edge down)")
    aileron_min_rad: float = _f("aileron travel, lower limit")
    aileron_max_rad: float = _f("aileron travel, upper limit")
    rudder_min_rad: float = _f("rudder travel, lower limit")
    rudder_max_rad: float = _f("rudder travel, upper limit")
    rate_max_rad_s: float = _f("servo rate limit |d delta/dt| (every surface)", gt=0)
    servo_time_constant_s: float = _f("first-order servo lag T: d delta/dt = (delta_c - delta) / T", gt=0)
    control_step_s: float = _f("control step: the allocation runs once per step, the command is held", gt=0)
    allocation_weights: tuple[float, float, float] = _f("W of ||W (B delta - tau_c)||: weights of the "
                                                        "f1 (pitch), f2 (roll), f3 (yaw) moments", length=3)
    regularisation_N2_m2_per_rad2: float = _f("eps of eps ||delta - delta_pref||^2 (delta_pref = 0)", gt=0)
    kp_axes_N_m: tuple[float, float, float] = _f("surfaces-mode k_p per axis (f1, f2, f3)", length=3)
    kd_axes_N_m_s: tuple[float, float, float] = _f("surfaces-mode k_d per axis (f1, f2, f3)", length=3)
    ki_axes_N_m_per_s: tuple[float, float, float] = _f("surfaces-mode k_i per axis (f1, f2, f3)", length=3)
    planner_pitch_rate_max_rad_s: float = _f("the planner's bound on the pitch rate between nodes in surfaces mode",
                                             gt=0)

    def limits(self):
        """(lower (5,), upper (5,)) travel limits (rad) in :data:`SURFACE_NAMES` order."""
        lo = (self.elevator_min_rad, self.elevator_min_rad, self.aileron_min_rad, self.aileron_min_rad,
              self.rudder_min_rad)
        hi = (self.elevator_max_rad, self.elevator_max_rad, self.aileron_max_rad, self.aileron_max_rad,
              self.rudder_max_rad)
        return lo, hi

    def chord_ratios(self):
        """The flap-chord ratios E (5,) in :data:`SURFACE_NAMES` order."""
        e, a, r = self.elevator_chord_ratio, self.aileron_chord_ratio, self.rudder_chord_ratio
        return (e, e, a, a, r)

    def __post_init__(self):
        for name in ("elevator", "aileron", "rudder"):
            lo, hi = getattr(self, f"{name}_min_rad"), getattr(self, f"{name}_max_rad")
            if not lo < 0.0:
                raise ModelError(f"control_surfaces.{name}_min_rad: expected a value < 0 (the travel must "
                                 f"include zero deflection), got {lo!r}")
            if not hi > 0.0:
                raise ModelError(f"control_surfaces.{name}_max_rad: expected a value > 0 (the travel must "
                                 f"include zero deflection), got {hi!r}")
        for name in ("kp_axes_N_m", "kd_axes_N_m_s", "ki_axes_N_m_per_s", "allocation_weights"):
            v = getattr(self, name)
            if any(not x >= 0 for x in v) or (name == "allocation_weights" and any(not x > 0 for x in v)):
                raise ModelError(f"control_surfaces.{name}: expected values "
                                 f"{'> 0' if name == 'allocation_weights' else '>= 0'}, got {list(v)!r}")


@dataclass(frozen=True)
class Initial:
    position_m: tuple[float, float, float] = _f("r_fa_a(0), fuselage centre in F_a", length=3)
    roll_rad: float = _f("initial roll")
    pitch_rad: float = _f("initial pitch")
    yaw_rad: float = _f("initial yaw")


#: where the planner's point-mass values come from: the paper's wing law, or identified from the full kite
POINTMASS_SOURCES = ("paper", "identified")


@dataclass(frozen=True)
class PointMass:
    """The simplified planar model's parameters (SPEC §7): C_L = C_L0 + C_La alpha, C_D = a + c C_L + b C_L^2.

    The paper's point mass is C_L0 = c = 0 with the wing's slope and drag law and the kiteplane's mass; an
    identified one (``kite-exudyn identify``, ``source = "identified"``) carries the values fitted to the full
    kite by a virtual wind-tunnel sweep. The last four fields may be left out (defaults: the paper's form).
    """

    area_m2: float = _f("reference area S of the simplified model", gt=0)
    lift_slope_per_rad: float = _f("lift-curve slope C_L,alpha", gt=0)
    drag_a: float = _f("zero-lift drag coefficient a", ge=0)
    drag_b: float = _f("induced drag factor b", ge=0)
    lift_offset: float = _f("lift coefficient at zero angle of attack C_L0", default=0.0)
    drag_linear: float = _f("linear term c of C_D = a + c C_L + b C_L^2", default=0.0)
    mass_kg: float = _f("mass m of the point mass (0: the kiteplane's total mass)", ge=0, default=0.0)
    source: str = field(default="paper", metadata={"description": "where the values come from: 'paper' or "
                                                                  "'identified' (kite-exudyn identify)",
                                                   "choices": POINTMASS_SOURCES})

    def __post_init__(self):
        if not isinstance(self.source, str) or self.source not in POINTMASS_SOURCES:
            raise ModelError(f"pointmass.source: expected one of {', '.join(map(repr, POINTMASS_SOURCES))}, "
                             f"got {self.source!r}")


@dataclass(frozen=True)
class Optimisation:
    duration_s: float = _f("cycle duration t1", gt=0)
    segments: int = _f("number N of piecewise-linear control segments", ge=1, le=2000)
    theta_min_rad: float = _f("lower pitch bound")
    theta_max_rad: float = _f("upper pitch bound")
    tension_min_N: float = _f("lower tension bound", ge=0)
    tension_max_N: float = _f("upper tension bound", ge=0)
    alpha_max_rad: float = _f("bound on |alpha|", gt=0, lt=math.pi / 2)
    terminal_y_tol_m: float = _f("terminal box half-width in y", ge=0)
    terminal_z_tol_m: float = _f("terminal box half-width in z", ge=0)
    cyclic_theta_tol_rad: float = _f("|theta(t1) - theta(0)| bound", ge=0)
    cyclic_tension_tol_N: float = _f("|T(t1) - T(0)| bound", ge=0)


@dataclass(frozen=True)
class Simulation:
    step_s: float = _f("integrator step size", gt=0, le=0.1)
    spectral_radius: float = _f("generalized-alpha spectral radius at infinity", ge=0, le=1)
    output_step_s: float = _f("channel sample spacing", gt=0)


@dataclass(frozen=True)
class Model:
    """The whole kiteplane model: one frozen dataclass per model-file table."""

    kiteplane: Kiteplane
    wing: Wing
    fuselage: Fuselage
    horizontal_stabiliser: Stabiliser
    vertical_stabiliser: Stabiliser
    aerodynamics: Aerodynamics
    environment: Environment
    wind: WindParameters
    tether: Tether
    control: Control
    initial: Initial
    pointmass: PointMass
    optimisation: Optimisation
    simulation: Simulation
    #: optional section: the control surfaces (required when control.actuation = "surfaces")
    control_surfaces: ControlSurfaces | None = None
    #: optional section: the whole-aircraft derivatives (required when aerodynamics.model = "derivatives")
    derivatives: Derivatives | None = None
    #: optional section: the aircraft as one rigid body (required when wing.model = "rigid")
    rigid_aircraft: RigidAircraft | None = None
    source: str = field(default="<in memory>", compare=False)
    sha256: str = field(default="", compare=False)
    #: the model files this one inherits from (``base = ...``), nearest first, with their SHA-256
    bases: tuple[tuple[str, str], ...] = field(default=(), compare=False)
    #: the ``[identified]`` table of a model file written by ``kite-exudyn identify`` (provenance, free form)
    identified: dict = field(default_factory=dict, compare=False)

    @property
    def fuselage_mass_kg(self) -> float:
        """Fuselage (with tail) mass: total minus the two wings."""
        return self.kiteplane.total_mass_kg - 2 * self.wing.mass_kg

    def replace(self, **sections) -> "Model":
        """Copy with whole sections or ``section__field=value`` entries changed, re-validated.

        Example: ``model.replace(wing__youngs_modulus_Pa=2e8)``.
        """
        data = model_to_dict(self)
        for key, value in sections.items():
            if "__" in key:
                sec, name = key.split("__", 1)
                name = RENAMED_KEYS.get((sec, name), name)
                if sec not in data or name not in data[sec]:
                    raise ModelError(f"{sec}.{name}: unknown parameter")
                data[sec][name] = value
            else:
                if key not in data:
                    raise ModelError(f"{key}: unknown section")
                data[key] = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else dict(value)
        if self.identified:
            data["identified"] = dict(self.identified)
        return model_from_dict(data, source=self.source + " (modified)")


#: the optional sections of a model file (None when absent)
_OPTIONAL_SECTIONS: dict[str, type] = {"control_surfaces": ControlSurfaces, "derivatives": Derivatives,
                                       "rigid_aircraft": RigidAircraft}
_SECTIONS: dict[str, type] = {name: _OPTIONAL_SECTIONS.get(name, tp) for name, tp in typing.get_type_hints(Model).items()
                              if name not in ("source", "sha256", "bases", "identified")}


def _resolve_types(cls) -> dict[str, typing.Any]:
    return typing.get_type_hints(cls)


def _check_value(where: str, value, tp, meta):
    """Type and bound check of one value; returns the converted value."""
    if meta.get("choices"):
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ModelError(f"{where}: expected one of {', '.join(map(repr, meta['choices']))}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ModelError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ModelError(f"{where}: expected a finite number, got {value!r}")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ModelError(f"{where}: expected an integer, got {value!r}")
    elif typing.get_origin(tp) is tuple:
        n = meta.get("length")
        if not isinstance(value, (list, tuple)) or (n is not None and len(value) != n):
            raise ModelError(f"{where}: expected a list of {n} numbers, got {value!r}")
        value = tuple(_check_value(f"{where}[{i}]", v, float, {}) for i, v in enumerate(value))
        return value
    for key, op, text in (("gt", float.__gt__, ">"), ("ge", float.__ge__, ">="),
                          ("lt", float.__lt__, "<"), ("le", float.__le__, "<=")):
        bound = meta.get(key)
        if bound is not None and not op(float(value), float(bound)):
            raise ModelError(f"{where}: expected a value {text} {bound:g}, got {value!r}")
    return value


#: keys renamed since a model file could hold them: (section, old key) -> new key. Old files keep loading.
RENAMED_KEYS = {("control", "ki_N_m_s"): "ki_N_m_per_s"}   # k_i is N m per s; "_N_m_s" read as N m s (k_d's unit)


def _renamed(name: str, table: dict) -> dict:
    """The table with old key names replaced by the new ones (an error if a file gives both)."""
    out = dict(table)
    for (sec, old), new in RENAMED_KEYS.items():
        if sec == name and old in out:
            if new in out:
                raise ModelError(f"{name}.{old}: renamed to {name}.{new}; give only one of them")
            out[new] = out.pop(old)
    return out


def _build_section(name: str, cls, table) -> object:
    if not isinstance(table, dict):
        raise ModelError(f"{name}: expected a table, got {table!r}")
    table = _renamed(name, table)
    hints = _resolve_types(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in table:
        if key not in names:
            raise ModelError(f"{name}.{key}: unknown key (expected one of {', '.join(names)})")
    kwargs = {}
    for f in dataclasses.fields(cls):
        where = f"{name}.{f.name}"
        if f.name not in table and f.default is not dataclasses.MISSING:
            kwargs[f.name] = f.default
            continue
        if f.name not in table:
            if f.default is not dataclasses.MISSING:     # an optional key
                kwargs[f.name] = f.default
                continue
            raise ModelError(f"{where}: missing field ({f.metadata.get('description', '')})")
        kwargs[f.name] = _check_value(where, table[f.name], hints[f.name], f.metadata)
    return cls(**kwargs)


def _check_model(m: Model) -> None:
    """Cross-field physical checks."""
    w = m.wing
    if w.thickness_m >= w.chord_m:
        raise ModelError(f"wing.thickness_m: expected a value < chord_m = {w.chord_m:g}, got {w.thickness_m!r}")
    if m.fuselage_mass_kg <= 0:
        raise ModelError(f"wing.mass_kg: expected a value < total_mass_kg / 2 = "
                         f"{m.kiteplane.total_mass_kg / 2:g} (fuselage mass must stay > 0), got {w.mass_kg!r}")
    span = 2 * w.span_m + 2 * m.fuselage.radius_m
    if abs(span - m.kiteplane.span_m) > 1e-6 * m.kiteplane.span_m:
        raise ModelError(f"kiteplane.span_m: expected 2 wing spans + fuselage diameter = {span:g}, "
                         f"got {m.kiteplane.span_m!r}")
    half = m.fuselage.length_m / 2
    for where, y in (("wing.leading_edge_position_m", w.leading_edge_position_m),
                     ("wing.leading_edge_position_m - chord_m", w.leading_edge_position_m - w.chord_m),
                     ("fuselage.aero_centre_position_m", m.fuselage.aero_centre_position_m),
                     ("horizontal_stabiliser.quarter_chord_position_m", m.horizontal_stabiliser.quarter_chord_position_m),
                     ("vertical_stabiliser.quarter_chord_position_m", m.vertical_stabiliser.quarter_chord_position_m)):
        if not -half <= y <= half:
            raise ModelError(f"{where}: expected a station on the fuselage within [{-half:g}, {half:g}] m, got {y!r}")
    o = m.optimisation
    if o.theta_min_rad >= o.theta_max_rad:
        raise ModelError(f"optimisation.theta_min_rad: expected a value < theta_max_rad = {o.theta_max_rad:g}, "
                         f"got {o.theta_min_rad!r}")
    if o.tension_min_N > o.tension_max_N:
        raise ModelError(f"optimisation.tension_min_N: expected a value <= tension_max_N = {o.tension_max_N:g}, "
                         f"got {o.tension_min_N!r}")
    z0 = m.initial.position_m[2]
    if z0 <= 0:
        raise ModelError(f"initial.position_m[2]: expected a height > 0 m, got {z0!r}")
    if m.control.actuation == "surfaces":
        cs = m.control_surfaces
        if cs is None:
            raise ModelError('control_surfaces: missing section (required by control.actuation = "surfaces")')
        n = cs.control_step_s / m.simulation.step_s
        if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
            raise ModelError(f"control_surfaces.control_step_s: expected a whole multiple of simulation.step_s = "
                             f"{m.simulation.step_s:g}, got {cs.control_step_s!r}")
    if m.aerodynamics.model == "derivatives" and m.derivatives is None:
        raise ModelError('derivatives: missing section (required by aerodynamics.model = "derivatives")')
    if m.wing.model == "rigid" and m.rigid_aircraft is None:
        raise ModelError('rigid_aircraft: missing section (required by wing.model = "rigid")')
    d = m.derivatives
    if d is not None and not d.alpha_min_rad < d.alpha_max_rad:
        raise ModelError(f"derivatives.alpha_min_rad: expected a value < alpha_max_rad = {d.alpha_max_rad:g}, "
                         f"got {d.alpha_min_rad!r}")
    if m.simulation.output_step_s < m.simulation.step_s:
        raise ModelError(f"simulation.output_step_s: expected a value >= step_s = {m.simulation.step_s:g}, "
                         f"got {m.simulation.output_step_s!r}")


def model_from_dict(data: dict, *, source: str = "<in memory>", sha256: str = "",
                    bases: tuple[tuple[str, str], ...] = ()) -> Model:
    """Build and validate a :class:`Model` from a nested dict (the parsed TOML)."""
    if not isinstance(data, dict):
        raise ModelError(f"model: expected a table of sections, got {type(data).__name__}")
    data = dict(data)
    identified = data.pop("identified", {})
    if not isinstance(identified, dict):
        raise ModelError(f"identified: expected a table (the provenance of identified values), got {identified!r}")
    for key in data:
        if key not in _SECTIONS:
            raise ModelError(f"{key}: unknown section (expected one of {', '.join(_SECTIONS)})")
    sections = {}
    for name, cls in _SECTIONS.items():
        if name not in data:
            if name in _OPTIONAL_SECTIONS:
                continue
            raise ModelError(f"{name}: missing section")
        sections[name] = _build_section(name, cls, data[name])
    model = Model(**sections, source=source, sha256=sha256, bases=tuple(bases), identified=dict(identified))
    _check_model(model)
    return model


def model_to_dict(model: Model) -> dict:
    """The model as nested plain dicts (lists for vectors), TOML/JSON-ready."""
    out = {}
    for name in _SECTIONS:
        if getattr(model, name) is None:                  # an optional section left out
            continue
        d = dataclasses.asdict(getattr(model, name))
        out[name] = {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
    return out


def default_model_path() -> Path:
    """Path of the built-in ``models/caverly2018.toml`` (source tree, editable or wheel install)."""
    source_tree = Path(__file__).resolve().parents[1] / "models" / "caverly2018.toml"
    if source_tree.is_file():          # running from a checkout or an editable install
        return source_tree
    from importlib import resources    # installed from a wheel: models/ ships as kite_exudyn._models
    return Path(str(resources.files("kite_exudyn._models").joinpath("caverly2018.toml")))


def builtin_model_path(name: str) -> Path:
    """The built-in model file ``models/<name>.toml`` (source tree or installed wheel)."""
    return default_model_path().with_name(f"{name}.toml")


def _read_toml(p: Path, where: str) -> tuple[dict, bytes]:
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ModelError(f"{where} {str(p)!r}: cannot be read ({exc.strerror or exc})") from None
    try:
        return tomllib.loads(raw.decode("utf-8")), raw
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{where} {str(p)!r}: not valid TOML ({exc})") from None


def _resolve_base(base, child: Path) -> Path:
    """``base = "caverly2018"`` names a built-in model; anything with a slash or ending in .toml is a path,
    relative to the file that names it."""
    if not isinstance(base, str) or not base:
        raise ModelError(f"{child}: base: expected a model name (e.g. \"caverly2018\") or a path, got {base!r}")
    if "/" in base or base.endswith(".toml"):
        p = Path(base)
        return p if p.is_absolute() else child.parent / p
    return builtin_model_path(base)


def _merged(p: Path, chain: list[Path]) -> tuple[dict, list[tuple[str, str]]]:
    """The tables of model file ``p`` over those of its bases (recursively); its bases (path, sha256)."""
    if any(p.resolve() == q.resolve() for q in chain):
        raise ModelError(f"model file {str(p)!r}: base: circular inheritance "
                         f"({' -> '.join(str(q) for q in chain + [p])})")
    data, raw = _read_toml(p, "model file" if not chain else "base model file")
    data = {k: _renamed(k, t) if isinstance(t, dict) else t for k, t in data.items()}   # old key names, per file
    base = data.pop("base", None)
    if base is None:
        return data, []
    bp = _resolve_base(base, p)
    if not bp.is_file():
        raise ModelError(f"{p}: base: no model file {str(bp)!r} (expected a built-in model name or a path)")
    parent, bases = _merged(bp, chain + [p])
    braw = bp.read_bytes()
    for key, table in data.items():
        if key in parent and isinstance(parent[key], dict) and isinstance(table, dict):
            parent[key] = {**parent[key], **table}
        else:
            parent[key] = table
    return parent, [(str(bp), hashlib.sha256(braw).hexdigest())] + bases


def load_model(path: str | Path | None = None) -> Model:
    """load_model(path=None) -> Model

    Read and validate a TOML model file; ``None`` loads the built-in default. A file may inherit: ``base =
    "caverly2018"`` (a built-in model) or ``base = "other.toml"`` (a path relative to it) at its top, and then
    list only the tables and values it changes; its keys are checked like any model file's. The model records
    its file (``source``, ``sha256``) and the files it inherits from (``bases``).
    Raises :class:`ModelError` (one line: field, expected, given) on any problem.
    """
    p = default_model_path() if path is None else Path(path)
    data, bases = _merged(p, [])
    raw = p.read_bytes()
    return model_from_dict(data, source=str(p), sha256=hashlib.sha256(raw).hexdigest(), bases=tuple(bases))


_UNITS = (("_kg_m3", "kg/m^3"), ("_N_m_s", "N m s"), ("_N_s_m", "N s/m"), ("_N_m", "N m"), ("_m_s2", "m/s^2"),
          ("_m_s", "m/s"), ("_rad_s", "rad/s"), ("_per_rad", "1/rad"), ("_kg", "kg"), ("_m2", "m^2"),
          ("_Pa", "Pa"), ("_rad", "rad"), ("_s", "s"), ("_m", "m"), ("_N", "N"))


def model_reference_markdown(path: str | Path | None = None) -> str:
    """The model-file reference as a Markdown table: field, value, unit, source, reason (from the comments).

    The README's model reference is this table for the default model (tests/test_mainjob.py checks it).
    """
    p = default_model_path() if path is None else Path(path)
    rows, section = [], ""
    for line in p.read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s.split("]")[0][1:]
            continue
        if not s or s.startswith("#") or "=" not in s:
            continue
        key, rest = s.split("=", 1)
        value, _, comment = rest.partition("#")
        key = key.strip()
        unit = {"ki_N_m_per_s": "N m/s", "k_s": "s", "exponent": "-"}.get(key) or \
            next((u for suf, u in _UNITS if key.endswith(suf)), "-")
        comment = comment.strip()
        source = "paper" if comment.startswith("[paper]") else "chosen" if comment.startswith("[gap]") else ""
        reason = comment.replace("[paper]", "").replace("[gap]", "").strip() or "(given by the paper)"
        rows.append(f"| `{section}.{key}` | {value.strip()} | {unit} | {source} | {reason.replace('|', '/')} |")
    return "\n".join(["| field | default | unit | source | reason |", "|---|---|---|---|---|"] + rows)
