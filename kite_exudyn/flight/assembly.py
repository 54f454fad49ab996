"""The Exudyn assembly of the kiteplane: builds the multibody system and names every item.

Entry points: :func:`build` (model + :class:`BuildOptions`) -> :class:`KiteSystem`, the handle that names every
node, marker, object and load; :meth:`KiteSystem.solve`. The items are made from the kite's geometry
(:class:`kite_exudyn.flight.geometry.KiteGeometry`: plates, meshes, nodes; no Exudyn). This module creates every
Exudyn item; the state-dependent flight loads are evaluated by :mod:`kite_exudyn.flight.loads` (``ks.flight``),
which writes them into the plain load items made here, once per Newton residual. Those two modules and the run
drivers that call ``SolveDynamic`` (``KiteSystem.solve``, :mod:`kite_exudyn.flight.simulate`) are the ones that
talk to Exudyn; the laws (:mod:`aero`, :mod:`wind`, :mod:`tether`, :mod:`control`, :mod:`plate`, :mod:`energy`)
never do.

Skeleton (Exudyn's own): SystemContainer -> add items -> Assemble -> simulation settings -> solve.

- Fuselage (with tail): ``ObjectRigidBody`` on a ``NodeRigidBodyEP``, centre of mass at the F_f origin,
  thin-walled cylinder inertia (SPEC §3 "rigid cylinder").
- Each wing: ``ObjectFFRFreducedOrder`` whose mode basis is exactly the Rayleigh-Ritz functions
  (transverse rows only) at its mesh nodes and whose reduced stiffness is the analytic K_e
  (:mod:`kite_exudyn.plate`). Mass sits on Gauss-Legendre nodes, so Psi^T M Psi = F and all FFRF
  inertia invariants are exact; massless nodes carry the load points, the wing tip and the drawing grid.
- ``ObjectJointGeneric`` with all six axes locked clamps each wing root frame (F_r, F_l) to the fuselage.
- Gravity: ``LoadMassProportional`` on the rigid fuselage; on each wing one ``LoadForceVector(m_w g)``
  at a ``MarkerSuperElementPosition`` over the mass nodes weighted by mass fraction (the deformed centre
  of mass: exactly conservative, EXUDYN_NOTES).
- Tether (SPEC §5): drum coordinate s on a 1-coordinate ``NodeGenericODE2`` whose ``ObjectGenericODE2`` has the
  mass m_t and the force f - T_w(t) in its ``forceVector``; the tension f = max(0, k_t (|r| - s) + c_t
  d/dt(|r| - s)) pulls the kiteplane's centre of mass toward the winch (a ``LoadForceVector`` on a fuselage
  marker at the undeformed kite's centre of mass).
- Flight loads (with aero, control or tether): plain ``LoadForceVector`` items at the six wing quarter-chord
  mesh nodes, a force and a torque at the fuselage centre, the tether pull; a ``NodeGenericODE1`` with an
  ``ObjectGenericODE1`` (``rhsVector``) for the 30 aerodynamic and 3 controller-integral states. Their values
  come from :class:`kite_exudyn.flight.loads.FlightLoads`.

Geometry in F_f (f1 right span, f2 nose, f3 up), from :func:`kite_exudyn.plate.wing_layout` for the model's
``wing.clamp`` (SPEC §2, "Wing clamp: two readings"): right wing frame F_r at the root/trailing-edge corner
(R, y_le - c, 0), left wing frame F_l at the root/leading-edge corner (-R, y_le, 0), the left frame the right
one turned 180 deg about the plate normal. ``"paper"``: x along the chord, y along the span, z = -f3 (right
axes (f2, f1, -f3), left (-f2, -f1, -f3)), each plate clamped along its x = 0 edge the whole span long
(right: trailing edge, left: leading edge); ``"root"``: right axes (f1, f2, f3), left (-f1, -f2, f3), clamped
along the root chord. Load points, mid-chord points, the deflection tip and the drawing grid are the layout's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Callable

import numpy as np

from ..aero import AeroSurfaces
from ..frames import dcm_from_euler
from .loads import FlightLoads
from ..params import Model, ModelError
from ..plate import wing_layout
from .coordinates import node_reference
from .geometry import WING_SIDES, KiteGeometry, WingGeometry
from ..engine import exudyn_quiet, load_exudyn, load_item_interface

__all__ = ['BuildOptions', 'BuildState', 'WingBody', 'KiteSystem', 'build', 'wing_geometry', 'fuselage_inertia', 'solve_steps']

@dataclass(frozen=True)
class BuildOptions:
    """What to include in the assembly and how to integrate it.

    gravity, tether: include those loads. ``schedule``: a :class:`kite_exudyn.schedule.Schedule` (desired
    attitude of the DCM PID and winch force T_w over time); instead, the callables ``pitch_schedule``
    theta_d(t) (rad) and ``winch_force`` T_w(t) (N) are accepted (evaluated in Python every residual: slower);
    neither: zero pitch and T_w = 0. step_s/spectral_radius: default from the model's ``simulation`` table.
    drawing_grid: (spanwise, chordwise) massless nodes for the 3-D view. The ``initial_*`` fields state the start
    together with the model's ``initial`` table when :func:`build` is given no :class:`BuildState`.

    Without the tether the undeformed kite falls freely, and generalized-alpha integrates the constant acceleration
    exactly (z drops g t^2 / 2):

    >>> from kite_exudyn.params import load_model
    >>> model = load_model()
    >>> ks = build(model, BuildOptions(tether=False))
    >>> ks.solve(0.1)
    True
    >>> z0, z = model.initial.position_m[2], ks.fuselage_state()[0][2]
    >>> print(f"{z0 - z:.6f} m, g t^2 / 2 = {0.5 * model.environment.gravity_m_s2 * 0.1 ** 2:.6f} m")
    0.049050 m, g t^2 / 2 = 0.049050 m
    """

    gravity: bool = True
    tether: bool = True
    winch_force: Callable[[float], float] | None = None
    step_s: float | None = None
    spectral_radius: float | None = None
    drawing_grid: tuple[int, int] = (7, 3)
    initial_velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_angular_velocity_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_tether_tension_N: float = 0.0
    aero: bool = False
    control: bool = False
    wind: object = None                                  # kite_exudyn.wind.Wind (required with aero)
    schedule: object = None                              # kite_exudyn.schedule.Schedule: desired attitude, winch force
    pitch_schedule: Callable[[float], float] | None = None   # or callables: desired pitch theta_d(t) (rad) ...
    initial_integral: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def flight(self) -> bool:
        """Whether the system carries state-dependent loads (aerodynamics, control or tether)."""
        return self.aero or self.control or self.tether


@dataclass(frozen=True)
class BuildState:
    """The state :func:`build` creates the items at (Exudyn takes its initial coordinates when an item is created).

    SI units: ``position_m`` the fuselage centre and ``velocity_m_s`` its velocity in F_a; the attitude as the
    paper's roll, pitch, yaw (:func:`kite_exudyn.frames.dcm_from_euler`); ``angular_velocity_rad_s`` in F_f; the
    wings rigidly attached at that attitude and ``wing_q`` their modal coordinates by side (None: undeformed, at
    rest); ``tether_tension_N`` the tether's tension at rest (the drum reeled out to |r_com| - T/k_t, SPEC §5);
    ``aero_state`` the (10, 3) Jones and filter states (None: steady at alpha = 0,
    :meth:`kite_exudyn.aero.AeroSurfaces.initial_state`); ``integral`` the controller's integral state xi.
    """

    position_m: tuple[float, float, float]
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wing_q: dict | None = None
    tether_tension_N: float = 0.0
    aero_state: np.ndarray | None = None
    integral: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @classmethod
    def of(cls, model: Model, options: BuildOptions | None = None) -> "BuildState":
        """The model's ``initial`` pose with the options' initial rates, tension and integral state."""
        o, ini = options or BuildOptions(), model.initial
        return cls(position_m=tuple(float(v) for v in ini.position_m), roll_rad=float(ini.roll_rad),
                   pitch_rad=float(ini.pitch_rad), yaw_rad=float(ini.yaw_rad), velocity_m_s=o.initial_velocity_m_s,
                   angular_velocity_rad_s=o.initial_angular_velocity_rad_s,
                   tether_tension_N=float(o.initial_tether_tension_N), integral=o.initial_integral)

    @property
    def C_af(self) -> np.ndarray:
        """Rotation F_f -> F_a of the attitude (columns: the fuselage axes in F_a)."""
        return dcm_from_euler(self.roll_rad, self.pitch_rad, self.yaw_rad).T


def fuselage_inertia(mass_kg: float, radius_m: float, length_m: float) -> np.ndarray:
    """Thin-walled cylinder along f2 about its centre (kg m^2): diag(m(R^2/2 + L^2/12), m R^2, same)."""
    t = mass_kg * (radius_m ** 2 / 2 + length_m ** 2 / 12)
    return np.diag([t, mass_kg * radius_m ** 2, t])


def wing_geometry(model: Model, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(C_fw, r_fw_f): wing-frame axes as columns in F_f, and the wing-frame origin in F_f (m), for the model's
    ``wing.clamp`` reading (:func:`kite_exudyn.plate.wing_layout`)."""
    lay = wing_layout(model, side)
    return lay.C_fw, lay.r_fw_f


@dataclass
class WingBody(WingGeometry):
    """One flexible wing in the assembly: its geometry (:class:`kite_exudyn.flight.geometry.WingGeometry`) and the
    numbers of its Exudyn items."""

    node_ref: int = -1               # Exudyn rigid reference node (NodeRigidBodyEP)
    node_modal: int = -1             # Exudyn NodeGenericODE2 of the 9 modal coordinates
    obj: int = -1                    # ObjectFFRFreducedOrder
    marker_root: int = -1            # MarkerNodeRigid on the reference node
    marker_com: int = -1             # MarkerSuperElementPosition, mass-weighted (deformed c.o.m.)
    joint: int = -1                  # ObjectJointGeneric clamp
    load_gravity: int = -1


@dataclass
class KiteSystem:
    """Handle of an assembled kiteplane: every Exudyn item by name, plus the model and options.

    >>> from kite_exudyn.params import load_model
    >>> ks = build(load_model())
    >>> sorted(ks.wings), ks.mbs.systemData.ODE2Size()     # fuselage 7, each wing 7 + 9, the drum 1
    (['left', 'right'], 40)
    """

    model: Model
    options: BuildOptions
    SC: object
    mbs: object
    simulation_settings: object
    node_fuselage: int
    body_fuselage: int
    marker_fuselage: int             # MarkerBodyRigid at the fuselage centre (torques, loads)
    marker_kite_com: int             # MarkerBodyPosition at the undeformed kite centre of mass
    r_com_f: np.ndarray              # that point in F_f (m)
    wings: dict[str, WingBody]
    node_drum: int = -1
    obj_drum: int = -1
    load_gravity_fuselage: int = -1
    obj_flight_loads: int = -1       # ObjectGenericODE2 whose forceVector carries the flight loads' generalised forces
    node_ode1: int = -1              # aerodynamic and controller-integral states
    obj_ode1: int = -1
    flight: "FlightLoads | None" = None   # the flight-load evaluator (kite_exudyn.flight.loads), if any
    frozen_wing_connectors: list = field(default_factory=list)
    last_solver_error: str = ""      # the message of the exception that ended the last solve, if any
    state: BuildState | None = None  # the state the items were created at

    # -- state access (used by energies, channels and tests) --------------------------------
    def fuselage_state(self):
        """(r_a, C_af, v_a, omega_f): position, rotation (body->ground), velocity, body angular velocity."""
        mbs, n = self.mbs, self.node_fuselage
        from exudyn import OutputVariableType as O
        return (np.asarray(mbs.GetNodeOutput(n, O.Position)), np.asarray(mbs.GetNodeOutput(n, O.RotationMatrix)).reshape(3, 3),
                np.asarray(mbs.GetNodeOutput(n, O.Velocity)), np.asarray(mbs.GetNodeOutput(n, O.AngularVelocityLocal)))

    def wing_state(self, side: str):
        """(r_a, C_aw, v_a, omega_w, q, q_t) of a wing's reference frame and modal coordinates."""
        mbs, wb = self.mbs, self.wings[side]
        from exudyn import OutputVariableType as O
        n = wb.node_ref
        return (np.asarray(mbs.GetNodeOutput(n, O.Position)), np.asarray(mbs.GetNodeOutput(n, O.RotationMatrix)).reshape(3, 3),
                np.asarray(mbs.GetNodeOutput(n, O.Velocity)), np.asarray(mbs.GetNodeOutput(n, O.AngularVelocityLocal)),
                np.asarray(mbs.GetNodeOutput(wb.node_modal, O.Coordinates)),
                np.asarray(mbs.GetNodeOutput(wb.node_modal, O.Coordinates_t)))

    def drum_state(self) -> tuple[float, float]:
        """(s, s_t): reeled-out length (m) and reel-out speed (m/s)."""
        from exudyn import OutputVariableType as O
        s = self.mbs.GetNodeOutput(self.node_drum, O.Coordinates)
        st = self.mbs.GetNodeOutput(self.node_drum, O.Coordinates_t)
        return float(np.ravel(s)[0]), float(np.ravel(st)[0])

    def kite_com_state(self):
        """(r, v) of the tether attachment (undeformed kite centre of mass) in F_a."""
        from exudyn import OutputVariableType as O
        return (np.asarray(self.mbs.GetMarkerOutput(self.marker_kite_com, O.Position)),
                np.asarray(self.mbs.GetMarkerOutput(self.marker_kite_com, O.Velocity)))

    def solve(self, end_time_s: float, *, start_time_s: float = 0.0, step_s: float | None = None,
              pre_step=None, post_step=None) -> bool:
        """Integrate from the current state to ``end_time_s`` (s) with implicit generalized-alpha: the one place
        that calls Exudyn's ``SolveDynamic`` (flights, checks and tests all come here).

        Exactly ``round((end_time_s - start_time_s) / h)`` steps of h (:func:`solve_steps`: Exudyn's own end-time
        test may add a sliver step). ``pre_step(mbs, t)`` / ``post_step(mbs, t)`` are Exudyn's step user
        functions (return False to stop); ``post_step`` is called once after every step (not for the initial
        state). Exudyn's console output is muted (:class:`exudyn_quiet`). Returns False when the solver stopped
        early: Newton failed (Exudyn raises on a failed step; that is not an error of the caller's) or a step
        function returned False. A ``KeyboardInterrupt`` inside a user function, which Exudyn wraps in its own
        exception, is raised again as ``KeyboardInterrupt``.
        """
        exu = load_exudyn()
        sd = self.mbs.systemData
        if start_time_s > 0.0:     # continue from the current state
            sd.SetSystemState(sd.GetSystemState(exu.ConfigurationType.Current), exu.ConfigurationType.Initial)
        h = step_s or self.options.step_s or self.model.simulation.step_s
        steps = max(1, int(round((end_time_s - start_time_s) / h)))
        if self.flight is not None:          # the loads at the start state (initial accelerations)
            self.flight.apply(start_time_s, exu.ConfigurationType.Initial)
        try:
            done, error = solve_steps(self.mbs, self.simulation_settings, start_time_s, h, steps,
                                      pre_step=pre_step, post_step=post_step)
        except KeyboardInterrupt:
            raise
        if error is not None:
            self.last_solver_error = error
        return done == steps and error is None


def solve_steps(mbs, settings, start_time_s: float, step_s: float, steps: int, *, pre_step=None,
                post_step=None) -> tuple[int, str | None]:
    """Exactly ``steps`` generalized-alpha steps of ``step_s`` from ``start_time_s`` on ``mbs`` (any Exudyn
    system): (steps done, the solver's one-line error or None).

    Exudyn ends a solve when its summed step times reach ``endTime``: asked for N steps of h it adds a sliver
    step when N h summed in floats ends short (300 000 x 2 ms sum to 599.99999999964 s, and a 3.6e-10 s step
    follows, on which Newton fails when the loads vary in time; EXUDYN_NOTES). So the solver is asked for one
    step more and stopped by the post-step function after the N-th step: the flight ends by its step count.
    ``post_step(mbs, t)`` is called after each of the N steps (Exudyn's initial call, the start state, is not
    passed on); ``pre_step(mbs, t)`` before each step; either returning False stops the solve (fewer steps
    done, no error).
    """
    exu = load_exudyn()
    ti = settings.timeIntegration
    ti.startTime = start_time_s
    ti.numberOfSteps = steps + 1
    ti.endTime = start_time_s + (steps + 1) * step_s
    st = {"done": 0, "first": True}
    # a post-step function set on mbs directly (not through post_step) keeps Exudyn's own calls, the initial one
    # included, and stays installed afterwards
    own = mbs.GetPostStepUserFunction()
    own = own.get("function") if isinstance(own, dict) else None
    if post_step is None and own is not None:
        post_step, initial = own, True
    else:
        initial = False

    def counted(mbs_, t):
        if st["first"]:                       # Exudyn's call at the start state, before the first step
            st["first"] = False
            if t < start_time_s + 0.5 * step_s:
                return post_step(mbs_, t) if initial else True
        st["done"] += 1
        if post_step is not None and not post_step(mbs_, t):
            return False
        return st["done"] < steps             # False after the N-th step: the extra step is never taken

    if pre_step is not None:
        mbs.SetPreStepUserFunction(pre_step)
    mbs.SetPostStepUserFunction(counted)
    error = None
    try:
        with exudyn_quiet():
            mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    except KeyboardInterrupt:
        raise
    except Exception as exc:     # Exudyn's own error type, raised when Newton fails or a user function raised
        if "KeyboardInterrupt" in str(exc):
            raise KeyboardInterrupt from None
        error = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    finally:
        if pre_step is not None:
            mbs.SetPreStepUserFunction(0)
        mbs.SetPostStepUserFunction(own if own is not None else 0)
    return st["done"], error


def _settings(model: Model, options: BuildOptions):
    exu = load_exudyn()
    s = exu.SimulationSettings()
    s.timeIntegration.generalizedAlpha.spectralRadius = (options.spectral_radius if options.spectral_radius is not None
                                                         else model.simulation.spectral_radius)
    s.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
    s.timeIntegration.verboseMode = 0
    s.show.computationTime = False
    s.show.statistics = False
    s.solution.file.write = False
    s.solution.sensors.writePeriod = 1e9
    s.timeIntegration.newton.relativeTolerance = 1e-10
    s.timeIntegration.newton.absoluteTolerance = 1e-10
    if options.aero or options.control:
        # flight: Newton to simulation.newton_relative_tolerance of the initial residual (1e-5: its accuracy and
        # cost against 1e-7 in the model file's reason and bench/newton_check.py), and a new Jacobian (cheap:
        # kite_exudyn.flight.loads) as soon as the modified Newton contracts worse than 0.02 per iteration
        s.timeIntegration.newton.relativeTolerance = model.simulation.newton_relative_tolerance
        s.timeIntegration.newton.modifiedNewtonContractivity = 0.02
        if model.control.actuation == "surfaces":
            # surfaces mode: an aged Jacobian's contraction settles between 0.0056 and 0.02 (4 iterations to 1e-7
            # instead of 3, never triggering an update); a new one as soon as it exceeds 0.005 holds 3 iterations.
            # Measured on the 40 s rate-bounded cycle (seed 0): 3.98 instead of 4.73 residuals and 0.026 instead of
            # 0.016 Jacobians per step (a Jacobian ~ 14 residuals); same tolerance, so the same accuracy (positions
            # within 5e-6 m of full Newton to 1e-10 either way). The torque mode gains nothing from it (bench/surfaces.py)
            s.timeIntegration.newton.modifiedNewtonContractivity = 0.005
    s.timeIntegration.newton.useModifiedNewton = True
    # loads' Jacobian from the kernel (kite_exudyn.flight.loads); structure Jacobians per object
    s.timeIntegration.newton.numericalDifferentiation.doSystemWideDifferentiation = False
    s.linearSolver.solverType = exu.LinearSolverType.EXUdense
    return s


def _add_wing(mbs, wg: WingGeometry, r_fa: np.ndarray, C_af: np.ndarray, v_a, omega_a) -> WingBody:
    """The wing's ``ObjectFFRFreducedOrder`` (module docstring) with its root and centre-of-mass markers."""
    eii = load_item_interface()
    from exudyn.FEM import FEMinterface, ObjectFFRFreducedOrderInterface
    from scipy.sparse import csr_matrix

    pm, xy, mass_nodes, masses, side = wg.plate, wg.mesh_xy, wg.mass_nodes, wg.node_masses, wg.side
    grid_nodes, tris, C_fw, r_fw_f = wg.grid_nodes, wg.grid_triangles, wg.C_fw, wg.r_fw_f
    P = len(xy)
    fem = FEMinterface()
    fem.nodes = {"Position": np.column_stack([xy, np.zeros(P)])}
    diag = np.zeros(3 * P)
    for k, node in enumerate(mass_nodes):
        diag[3 * node:3 * node + 3] = masses[k]
    fem.massMatrix = csr_matrix(np.diag(diag))
    fem.stiffnessMatrix = csr_matrix((3 * P, 3 * P))
    Psi = np.zeros((3 * P, pm.basis.size))
    Psi[2::3, :] = pm.basis.values(xy[:, 0], xy[:, 1])
    fem.modeBasis = {"matrix": Psi, "type": "NormalModes"}
    fem.surface = [{"Name": "grid", "Trigs": grid_nodes.ravel()[tris]}]
    cms = ObjectFFRFreducedOrderInterface(fem, roundMassMatrix=0, roundStiffnessMatrix=0)
    cms.stiffnessMatrixReduced = pm.K_e.copy()
    C_aw = C_af @ C_fw
    r_wa = r_fa + C_af @ r_fw_f
    omega_a = np.asarray(omega_a, float)
    v_w = np.asarray(v_a, float) + np.cross(omega_a, C_af @ r_fw_f)
    items = cms.AddObjectFFRFreducedOrder(mbs, positionRef=list(r_wa), initialVelocity=list(v_w),
                                          rotationMatrixRef=C_aw, initialAngularVelocity=list(omega_a),
                                          gravity=[0, 0, 0], name=f"wing_{side}")
    wb = WingBody(**{f.name: getattr(wg, f.name) for f in fields(WingGeometry)},
                  node_ref=int(items["nRigidBody"]), node_modal=int(items["nGenericODE2"]),
                  obj=int(items["oFFRFreducedOrder"]))
    wb.marker_root = mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=wb.node_ref, name=f"wing_{side}_root"))
    wb.marker_com = mbs.AddMarker(eii.MarkerSuperElementPosition(
        bodyNumber=wb.obj, meshNodeNumbers=[int(i) for i in mass_nodes],
        weightingFactors=list(masses / masses.sum()), name=f"wing_{side}_com"))
    return wb


def build(model: Model, options: BuildOptions | None = None, state: BuildState | None = None) -> KiteSystem:
    """build(model, options=None, state=None) -> KiteSystem

    Assemble fuselage, wings, clamps, gravity and tether in Exudyn, every item created at ``state`` (default: the
    model's initial state, :meth:`BuildState.of`): nothing is written into the state vectors afterwards.
    Example: ``ks = build(load_model()); ks.solve(1.0)``.
    """
    exu = load_exudyn()
    eii = load_item_interface()
    from exudyn.rigidBodyUtilities import AngularVelocity2EulerParameters_t

    if model.wing.model != "flexible" or model.aerodynamics.model != "strips":
        raise ModelError(f"wing.model = {model.wing.model!r}, aerodynamics.model = {model.aerodynamics.model!r}: this "
                         f"build assembles the flexible kiteplane with strips only (expected 'flexible' and 'strips')")
    options = options or BuildOptions()
    state = state if state is not None else BuildState.of(model, options)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    g = model.environment.gravity_m_s2
    r_fa = np.array(state.position_m, float)
    C_af = state.C_af
    v_a = np.array(state.velocity_m_s, float)
    omega_f = np.array(state.angular_velocity_rad_s, float)
    omega_a = C_af @ omega_f

    # fuselage ---------------------------------------------------------------------------------
    m_f = model.fuselage_mass_kg
    J_f = fuselage_inertia(m_f, model.fuselage.radius_m, model.fuselage.length_m)
    ref_f = node_reference(r_fa, C_af)
    ep_t0 = AngularVelocity2EulerParameters_t(omega_a, ref_f[3:])
    n_f = mbs.AddNode(eii.NodeRigidBodyEP(referenceCoordinates=list(ref_f),
                                          initialVelocities=list(v_a) + list(ep_t0), name="fuselage"))
    inertia6 = [J_f[0, 0], J_f[1, 1], J_f[2, 2], J_f[1, 2], J_f[0, 2], J_f[0, 1]]
    b_f = mbs.AddObject(eii.ObjectRigidBody(nodeNumber=n_f, mass=m_f, inertia=inertia6,
                                            name="fuselage"))
    m_fus = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b_f, localPosition=[0, 0, 0], name="fuselage_centre"))

    kite = KiteGeometry.of(model, options.drawing_grid)
    wings = {}
    for side in WING_SIDES:
        wb = _add_wing(mbs, kite.wings[side], r_fa, C_af, v_a, omega_a)
        if state.wing_q is not None:         # the deflected wing (its modal node's initial coordinates)
            mbs.SetNodeParameter(wb.node_modal, "initialCoordinates", [float(v) for v in state.wing_q[side]])
        m_clamp = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b_f, localHT=exu.HT(rotation=wb.C_fw, translation=wb.r_fw_f),
                                                    name=f"fuselage_clamp_{side}"))
        wb.joint = mbs.AddObject(eii.ObjectJointGeneric(
            markerNumbers=[m_clamp, wb.marker_root], constrainedAxes=[1] * 6, name=f"clamp_{side}"))
        wings[side] = wb

    r_com_f = kite.r_com_f                 # centre of mass of the undeformed kite, in F_f
    m_com = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=b_f, localPosition=list(r_com_f), name="kite_com"))

    ks = KiteSystem(model, options, SC, mbs, _settings(model, options), n_f, b_f, m_fus, m_com, r_com_f, wings,
                    state=state)

    if options.gravity:
        m_mass = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=b_f))
        ks.load_gravity_fuselage = mbs.AddLoad(eii.LoadMassProportional(markerNumber=m_mass, loadVector=[0, 0, -g],
                                                                        name="gravity_fuselage"))
        for wb in wings.values():
            wb.load_gravity = mbs.AddLoad(eii.LoadForceVector(markerNumber=wb.marker_com,
                                                              loadVector=[0, 0, -wb.plate.mass_kg * g],
                                                              name=f"gravity_wing_{wb.side}"))
    if options.tether:
        _add_tether(ks, r_fa + C_af @ r_com_f, v_a + np.cross(omega_a, C_af @ r_com_f), state.tether_tension_N)
    if options.flight:
        _add_flight_items(ks, state)
    mbs.Assemble()
    if options.flight:
        ks.flight = FlightLoads.of_options(ks, options)
        ks.flight.install()
    return ks


def _add_tether(ks: KiteSystem, r_com_a: np.ndarray, v_com_a: np.ndarray, tension_N: float) -> None:
    """Lumped-mass tether (SPEC §5): drum node and its object (mass m_t, force f - T_w set by the flight
    loads), and the tether pull on the kite's centre of mass (a plain load, set by the flight loads)."""
    eii = load_item_interface()
    mbs, tp = ks.mbs, ks.model.tether
    dist = float(np.linalg.norm(r_com_a))
    e0 = tension_N / tp.stiffness_N_m
    rate0 = float(r_com_a @ v_com_a) / dist
    ks.node_drum = int(mbs.AddNode(eii.NodeGenericODE2(numberOfODE2Coordinates=1, referenceCoordinates=[0.0],
                                                       initialCoordinates=[dist - e0], initialCoordinates_t=[rate0],
                                                       name="drum")))
    ks.obj_drum = int(mbs.AddObject(eii.ObjectGenericODE2(nodeNumbers=[ks.node_drum], massMatrix=[[tp.mass_kg]],
                                                          stiffnessMatrix=[[0.0]], dampingMatrix=[[0.0]],
                                                          name="drum")))


def _add_flight_items(ks: KiteSystem, state: BuildState) -> None:
    """The items the flight loads write into (:mod:`kite_exudyn.flight.loads`): one ``ObjectGenericODE2`` on the
    fuselage node, both wings' reference and modal nodes (and the drum) with no mass or stiffness, whose
    ``forceVector`` carries the generalised forces of every flight load; and the ODE1 states (30 Jones and
    filter states, 3 controller integrals) with their ``ObjectGenericODE1``."""
    eii = load_item_interface()
    mbs, o = ks.mbs, ks.options
    n_ode1 = (30 if o.aero else 0) + (3 if o.control else 0)
    if n_ode1:
        x0 = np.zeros(n_ode1)
        if o.aero:
            x0[:30] = (AeroSurfaces.from_model(ks.model).initial_state(0.0) if state.aero_state is None
                       else np.asarray(state.aero_state, float)).ravel()
        if o.control:
            x0[n_ode1 - 3:] = state.integral
        ks.node_ode1 = int(mbs.AddNode(eii.NodeGenericODE1(numberOfODE1Coordinates=n_ode1,
                                                           referenceCoordinates=[0.0] * n_ode1,
                                                           initialCoordinates=list(x0), name="aero_control_states")))
        ks.obj_ode1 = int(mbs.AddObject(eii.ObjectGenericODE1(nodeNumbers=[ks.node_ode1],
                                                              systemMatrix=[],
                                                              rhsVector=[0.0] * n_ode1, name="aero_control_rhs")))
    nodes = [ks.node_fuselage]
    for side in ("right", "left"):
        nodes += [ks.wings[side].node_ref, ks.wings[side].node_modal]
    if o.tether:
        nodes.append(ks.node_drum)
    n = 7 + 2 * (7 + ks.wings["right"].plate.basis.size) + (1 if o.tether else 0)
    ks.obj_flight_loads = int(mbs.AddObject(eii.ObjectGenericODE2(nodeNumbers=nodes, forceVector=[0.0] * n,
                                                                  name="flight_loads")))
