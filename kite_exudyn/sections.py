"""The sections of a model file: one typed, frozen dataclass per TOML table, every field with its unit in its name.

Each field is declared with :func:`_f` (a description and bounds that :func:`kite_exudyn.params.load_model` checks);
the names of the choices a section offers (:data:`WING_MODELS`, :data:`ACTUATIONS`, :data:`SURFACE_NAMES`, ...) live
beside it. :class:`kite_exudyn.params.Model` holds one of each.
"""

from __future__ import annotations


import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ModelError

__all__ = ['Kiteplane', 'WING_CLAMP_READINGS', 'WING_MODELS', 'AERODYNAMIC_MODELS', 'Wing', 'Fuselage', 'Stabiliser', 'STALL_MODELS', 'Aerodynamics', 'DERIVATIVE_COEFFICIENTS', 'DERIVATIVE_INPUTS', 'Derivatives', 'RigidAircraft', 'Environment', 'WindParameters', 'Tether', 'ACTUATIONS', 'Control', 'SURFACE_NAMES', 'ControlSurfaces', 'Initial', 'POINTMASS_SOURCES', 'PointMass', 'Optimisation', 'Simulation']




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
    newton_relative_tolerance: float = _f("Newton tolerance of a flight with loads, relative to each step's initial "
                                          "residual (the modified Newton's stop)", gt=0, lt=1, default=1e-5)
