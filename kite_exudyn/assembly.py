"""The Exudyn assembly of the kiteplane: the only module that talks to Exudyn.

Entry points: :func:`build` (model + :class:`BuildOptions`) -> :class:`KiteSystem`, the handle that
names every node, marker, object, load and sensor; :meth:`KiteSystem.solve`.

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
- Tether (SPEC §5): drum coordinate s on a 1-coordinate ``NodeGenericODE2`` (mass m_t); the tension
  f = max(0, k_t (|r| - s) + c_t d/dt(|r| - s)) pulls the kiteplane's centre of mass toward the winch and the
  drum with m_t s'' = f - T_w(t). The centre of mass used is the undeformed kite's, a fuselage-fixed point.

Geometry in F_f (f1 right span, f2 nose, f3 up): right wing root frame F_r at the root/trailing-edge
corner (R, y_le - c, 0) with axes (f1, f2, f3); left wing frame F_l at the root/leading-edge corner
(-R, y_le, 0) with axes (-f1, -f2, f3): the same plate turned 180 deg about f3 (SPEC §2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .params import Model
from .plate import PlateMatrices, gauss_mass_nodes, wing_matrices

__all__ = ["BuildOptions", "WingBody", "KiteSystem", "build", "wing_geometry", "fuselage_inertia"]

WING_SIDES = ("right", "left")


@dataclass(frozen=True)
class BuildOptions:
    """What to include in the assembly and how to integrate it.

    gravity, tether: include those loads. winch_force: T_w(t) in N (default: constant ``None`` = the
    static stretch of the initial state is zero and T_w = 0). step_s/spectral_radius: default from the
    model's ``simulation`` table. drawing_grid: (spanwise, chordwise) massless nodes for the 3-D view.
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
    pitch_schedule: Callable[[float], float] | None = None   # desired pitch theta_d(t) (rad); default 0
    initial_integral: tuple[float, float, float] = (0.0, 0.0, 0.0)


def fuselage_inertia(mass_kg: float, radius_m: float, length_m: float) -> np.ndarray:
    """Thin-walled cylinder along f2 about its centre (kg m^2): diag(m(R^2/2 + L^2/12), m R^2, same)."""
    t = mass_kg * (radius_m ** 2 / 2 + length_m ** 2 / 12)
    return np.diag([t, mass_kg * radius_m ** 2, t])


def wing_geometry(model: Model, side: str) -> tuple[np.ndarray, np.ndarray]:
    """(C_fw, r_fw_f): wing-frame axes as columns in F_f, and the wing-frame origin in F_f (m)."""
    w, R = model.wing, model.fuselage.radius_m
    if side == "right":
        return np.eye(3), np.array([R, w.leading_edge_position_m - w.chord_m, 0.0])
    if side == "left":
        return np.diag([-1.0, -1.0, 1.0]), np.array([-R, w.leading_edge_position_m, 0.0])
    raise ValueError(f"side: expected 'right' or 'left', got {side!r}")


@dataclass
class WingBody:
    """One flexible wing in the assembly, with its mesh-node bookkeeping (indices into the mesh)."""

    side: str
    C_fw: np.ndarray
    r_fw_f: np.ndarray
    plate: PlateMatrices
    mesh_xy: np.ndarray              # (P, 2) mesh-node coordinates in the wing frame (m)
    mass_nodes: np.ndarray           # indices of the mass-carrying Gauss nodes
    node_masses: np.ndarray          # their masses (kg)
    load_nodes: np.ndarray           # 3 quarter-chord load points, inboard -> outboard
    midchord_nodes: np.ndarray       # the 3 mid-chord points at the same stations
    tip_le_node: int                 # leading-edge wing tip (wingtip deflection w(c, l) for the right wing)
    grid_nodes: np.ndarray           # (gs, gc) drawing grid
    grid_triangles: np.ndarray       # (T, 3) into grid_nodes.ravel()
    node_ref: int = -1               # Exudyn rigid reference node (NodeRigidBodyEP)
    node_modal: int = -1             # Exudyn NodeGenericODE2 of the 9 modal coordinates
    obj: int = -1                    # ObjectFFRFreducedOrder
    marker_root: int = -1            # MarkerNodeRigid on the reference node
    marker_com: int = -1             # MarkerSuperElementPosition, mass-weighted (deformed c.o.m.)
    joint: int = -1                  # ObjectJointGeneric clamp
    load_gravity: int = -1

    @property
    def shapes(self) -> np.ndarray:
        """RR shape-function table (P, N) at all mesh nodes."""
        return self.plate.basis.values(self.mesh_xy[:, 0], self.mesh_xy[:, 1])


def _wing_mesh(model: Model, side: str, grid: tuple[int, int]):
    w = model.wing
    l, c = w.span_m, w.chord_m
    pm = wing_matrices(w)
    gauss_xy, masses = gauss_mass_nodes(pm.basis, pm.mass_kg)
    stations = l * (np.arange(3) + 0.5) / 3          # centres of the three thirds of the span
    # quarter chord: 3c/4 from the trailing edge (right wing, y from TE), c/4 from the LE (left wing)
    y_qc = 0.75 * c if side == "right" else 0.25 * c
    y_le = c if side == "right" else 0.0
    load_xy = np.column_stack([stations, np.full(3, y_qc)])
    mid_xy = np.column_stack([stations, np.full(3, 0.5 * c)])
    tip_xy = np.array([[l, y_le]])
    gs, gc = grid
    gx, gy = np.meshgrid(np.linspace(0, l, gs), np.linspace(0, c, gc), indexing="ij")
    grid_xy = np.column_stack([gx.ravel(), gy.ravel()])
    xy = np.vstack([gauss_xy, load_xy, mid_xy, tip_xy, grid_xy])
    n0 = len(gauss_xy)
    idx = np.arange(len(xy))
    grid_nodes = idx[n0 + 7:].reshape(gs, gc)
    tris = []
    for i in range(gs - 1):
        for j in range(gc - 1):
            a, b, cc, d = i * gc + j, (i + 1) * gc + j, (i + 1) * gc + j + 1, i * gc + j + 1
            tris += [(a, b, cc), (a, cc, d)]
    return pm, xy, idx[:n0], masses, idx[n0:n0 + 3], idx[n0 + 3:n0 + 6], int(n0 + 6), grid_nodes, np.array(tris)


@dataclass
class KiteSystem:
    """Handle of an assembled kiteplane: every Exudyn item by name, plus the model and options."""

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
    load_tether: int = -1
    load_gravity_fuselage: int = -1
    extra: dict = field(default_factory=dict)   # items added by later stages (aero, control), by name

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

    def solve(self, end_time_s: float, *, start_time_s: float = 0.0, step_s: float | None = None) -> bool:
        """Integrate from the current state to ``end_time_s`` with implicit generalized-alpha."""
        import exudyn as exu
        s = self.simulation_settings
        sd = self.mbs.systemData
        if start_time_s > 0.0:     # continue from the current state
            sd.SetSystemState(sd.GetSystemState(exu.ConfigurationType.Current), exu.ConfigurationType.Initial)
        h = step_s or self.options.step_s or self.model.simulation.step_s
        s.timeIntegration.startTime = start_time_s
        s.timeIntegration.endTime = end_time_s
        s.timeIntegration.numberOfSteps = max(1, int(round((end_time_s - start_time_s) / h)))
        return bool(self.mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha))


def _settings(model: Model, options: BuildOptions):
    import exudyn as exu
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
        # flight: Newton to 1e-8 and a stricter contraction test before reusing the Jacobian; measured over
        # 20 s against 1e-10: positions within 2e-8 m, tension within 1e-7 N, 40-50 % faster (bench/sim_speed.py)
        s.timeIntegration.newton.relativeTolerance = 1e-8
        s.timeIntegration.newton.modifiedNewtonContractivity = 0.05
    s.timeIntegration.newton.useModifiedNewton = True
    s.timeIntegration.newton.numericalDifferentiation.doSystemWideDifferentiation = True
    s.linearSolver.solverType = exu.LinearSolverType.EXUdense
    return s


def _add_wing(mbs, model: Model, side: str, r_fa: np.ndarray, C_af: np.ndarray, v_a, omega_a, grid):
    import exudyn.itemInterface as eii
    from exudyn.FEM import FEMinterface, ObjectFFRFreducedOrderInterface
    from scipy.sparse import csr_matrix

    C_fw, r_fw_f = wing_geometry(model, side)
    pm, xy, mass_nodes, masses, load_nodes, mid_nodes, tip, grid_nodes, tris = _wing_mesh(model, side, grid)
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
    wb = WingBody(side, C_fw, r_fw_f, pm, xy, mass_nodes, masses, load_nodes, mid_nodes, tip, grid_nodes, tris,
                  node_ref=int(items["nRigidBody"]), node_modal=int(items["nGenericODE2"]),
                  obj=int(items["oFFRFreducedOrder"]))
    wb.marker_root = mbs.AddMarker(eii.MarkerNodeRigid(nodeNumber=wb.node_ref, name=f"wing_{side}_root"))
    wb.marker_com = mbs.AddMarker(eii.MarkerSuperElementPosition(
        bodyNumber=wb.obj, meshNodeNumbers=[int(i) for i in mass_nodes],
        weightingFactors=list(masses / masses.sum()), name=f"wing_{side}_com"))
    return wb


def build(model: Model, options: BuildOptions | None = None) -> KiteSystem:
    """build(model, options=None) -> KiteSystem

    Assemble fuselage, wings, clamps, gravity and tether in Exudyn at the model's initial state.
    Example: ``ks = build(load_model()); ks.solve(1.0)``.
    """
    import exudyn as exu
    import exudyn.itemInterface as eii
    from exudyn.rigidBodyUtilities import RotationMatrix2EulerParameters, AngularVelocity2EulerParameters_t
    from .frames import dcm_from_euler

    options = options or BuildOptions()
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    g = model.environment.gravity_m_s2
    ini = model.initial
    r_fa = np.array(ini.position_m, float)
    C_af = dcm_from_euler(ini.roll_rad, ini.pitch_rad, ini.yaw_rad).T
    v_a = np.array(options.initial_velocity_m_s, float)
    omega_f = np.array(options.initial_angular_velocity_rad_s, float)
    omega_a = C_af @ omega_f

    # fuselage ---------------------------------------------------------------------------------
    m_f = model.fuselage_mass_kg
    J_f = fuselage_inertia(m_f, model.fuselage.radius_m, model.fuselage.length_m)
    ep0 = RotationMatrix2EulerParameters(C_af)
    ep_t0 = AngularVelocity2EulerParameters_t(omega_a, ep0)
    n_f = mbs.AddNode(eii.NodeRigidBodyEP(referenceCoordinates=list(r_fa) + list(ep0),
                                          initialVelocities=list(v_a) + list(ep_t0), name="fuselage"))
    inertia6 = [J_f[0, 0], J_f[1, 1], J_f[2, 2], J_f[1, 2], J_f[0, 2], J_f[0, 1]]
    b_f = mbs.AddObject(eii.ObjectRigidBody(nodeNumber=n_f, mass=m_f, inertia=inertia6,
                                            name="fuselage"))
    m_fus = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b_f, localPosition=[0, 0, 0], name="fuselage_centre"))

    wings = {}
    for side in WING_SIDES:
        wb = _add_wing(mbs, model, side, r_fa, C_af, v_a, omega_a, options.drawing_grid)
        m_clamp = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=b_f, localHT=exu.HT(rotation=wb.C_fw, translation=wb.r_fw_f),
                                                    name=f"fuselage_clamp_{side}"))
        wb.joint = mbs.AddObject(eii.ObjectJointGeneric(
            markerNumbers=[m_clamp, wb.marker_root], constrainedAxes=[1] * 6, name=f"clamp_{side}"))
        wings[side] = wb

    # centre of mass of the undeformed kite, in F_f
    r_com_f = np.zeros(3)
    for wb in wings.values():
        r_com_f += wb.C_fw @ (wb.plate.c0) + wb.plate.mass_kg * wb.r_fw_f
    r_com_f = r_com_f / model.kiteplane.total_mass_kg
    m_com = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=b_f, localPosition=list(r_com_f), name="kite_com"))

    ks = KiteSystem(model, options, SC, mbs, _settings(model, options), n_f, b_f, m_fus, m_com, r_com_f, wings)

    if options.gravity:
        m_mass = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=b_f))
        ks.load_gravity_fuselage = mbs.AddLoad(eii.LoadMassProportional(markerNumber=m_mass, loadVector=[0, 0, -g],
                                                                        name="gravity_fuselage"))
        for wb in wings.values():
            wb.load_gravity = mbs.AddLoad(eii.LoadForceVector(markerNumber=wb.marker_com,
                                                              loadVector=[0, 0, -wb.plate.mass_kg * g],
                                                              name=f"gravity_wing_{wb.side}"))
    if options.tether:
        _add_tether(ks, r_fa + C_af @ r_com_f, v_a + np.cross(omega_a, C_af @ r_com_f))
    if options.aero or options.control:
        FlightLoads(ks).install()
    mbs.Assemble()
    if "flight" in ks.extra:
        ks.extra["flight"].bind()
    return ks


def _add_tether(ks: KiteSystem, r_com_a: np.ndarray, v_com_a: np.ndarray) -> None:
    """Lumped-mass tether (SPEC §5): drum node + ObjectGenericODE2 + the pull on the kite c.o.m."""
    import exudyn as exu
    import exudyn.itemInterface as eii
    mbs, tp = ks.mbs, ks.model.tether
    O = exu.OutputVariableType
    dist = float(np.linalg.norm(r_com_a))
    e0 = ks.options.initial_tether_tension_N / tp.stiffness_N_m
    rate0 = float(r_com_a @ v_com_a) / dist
    ks.node_drum = int(mbs.AddNode(eii.NodeGenericODE2(numberOfODE2Coordinates=1, referenceCoordinates=[0.0],
                                                       initialCoordinates=[dist - e0], initialCoordinates_t=[rate0],
                                                       name="drum")))
    winch = ks.options.winch_force or (lambda t: 0.0)
    m_com, n_drum = ks.marker_kite_com, ks.node_drum
    k, c = tp.stiffness_N_m, tp.damping_N_s_m

    def tension(q_s, q_st):
        r = np.asarray(mbs.GetMarkerOutput(m_com, O.Position))
        v = np.asarray(mbs.GetMarkerOutput(m_com, O.Velocity))
        d = float(np.sqrt(r @ r))
        e, edot = d - q_s, float(r @ v) / d - q_st
        return max(0.0, k * e + c * edot), r / d

    def drum_force(mbs_, t, itemIndex, q, q_t):
        f, _ = tension(q[0], q_t[0])
        return [f - winch(t)]

    def kite_force(mbs_, t, load):
        s = mbs.GetNodeOutput(n_drum, O.Coordinates)
        st = mbs.GetNodeOutput(n_drum, O.Coordinates_t)
        f, u = tension(float(np.ravel(s)[0]), float(np.ravel(st)[0]))
        return list(-f * u)

    ks.obj_drum = mbs.AddObject(eii.ObjectGenericODE2(nodeNumbers=[n_drum], massMatrix=[[tp.mass_kg]],
                                                      stiffnessMatrix=[[0.0]], dampingMatrix=[[0.0]],
                                                      forceUserFunction=drum_force, name="drum"))
    ks.load_tether = mbs.AddLoad(eii.LoadForceVector(markerNumber=m_com, loadVector=[0, 0, 0],
                                                     loadVectorUserFunction=kite_force, name="tether"))
    ks.extra["tether_tension"] = tension


# -- states and the engine's own energies (validation) ------------------------------------------

def _set_node_rigid(mbs, node: int, r_a, C_a, v_a, omega_local, coords, coords_t) -> None:
    from exudyn.rigidBodyUtilities import RotationMatrix2EulerParameters, AngularVelocity2EulerParameters_t
    ref = np.asarray(mbs.GetNodeParameter(node, "referenceCoordinates"), float)
    ep = np.asarray(RotationMatrix2EulerParameters(np.asarray(C_a)))
    if ep @ ref[3:] < 0:                 # same hemisphere as the reference (either sign is the same rotation)
        ep = -ep
    omega_a = np.asarray(C_a) @ np.asarray(omega_local)
    ep_t = np.asarray(AngularVelocity2EulerParameters_t(omega_a, ep))
    i = mbs.GetNodeODE2Index(node)
    coords[i:i + 7] = np.concatenate([np.asarray(r_a) - ref[:3], ep - ref[3:]])
    coords_t[i:i + 7] = np.concatenate([v_a, ep_t])


def set_state(ks: KiteSystem, st, *, configuration=None) -> None:
    """Write a :class:`kite_exudyn.energy.KiteState` into the system's current (or given) configuration."""
    import exudyn as exu
    cfg = configuration or exu.ConfigurationType.Current
    sd = ks.mbs.systemData
    q = np.array(sd.GetODE2Coordinates(configuration=cfg))
    qt = np.array(sd.GetODE2Coordinates_t(configuration=cfg))
    _set_node_rigid(ks.mbs, ks.node_fuselage, st.r_f, st.C_af, st.v_f, st.omega_f, q, qt)
    for side, ws in st.wings.items():
        wb = ks.wings[side]
        _set_node_rigid(ks.mbs, wb.node_ref, ws.r_a, ws.C_ar, ws.v_a, ws.omega_r, q, qt)
        i = ks.mbs.GetNodeODE2Index(wb.node_modal)
        q[i:i + len(ws.q)] = ws.q
        qt[i:i + len(ws.q)] = ws.q_t
    if st.drum is not None and ks.node_drum >= 0:
        i = ks.mbs.GetNodeODE2Index(ks.node_drum)
        q[i], qt[i] = st.drum
    sd.SetODE2Coordinates(list(q), configuration=cfg)
    sd.SetODE2Coordinates_t(list(qt), configuration=cfg)


def get_state(ks: KiteSystem):
    """The current mechanical state as a :class:`kite_exudyn.energy.KiteState`."""
    from .energy import KiteState, WingState
    r, C, v, w = ks.fuselage_state()
    wings = {side: WingState(*ks.wing_state(side)) for side in ks.wings}
    drum = ks.drum_state() if ks.node_drum >= 0 else None
    r_com, v_com = ks.kite_com_state()
    return KiteState(r, C, v, w, wings, drum, r_com, v_com)


def engine_energies(ks: KiteSystem) -> dict[str, float]:
    """Energies from Exudyn's own outputs: KineticEnergy of each body, 1/2 q^T K q with the object's
    stored reduced stiffness, m g z of Exudyn's mass-weighted wing marker, drum 1/2 m_t s_t^2."""
    import exudyn as exu
    O = exu.OutputVariableType
    mbs, g = ks.mbs, ks.model.environment.gravity_m_s2
    out = {"fuselage_kinetic": mbs.GetObjectOutputBody(ks.body_fuselage, O.KineticEnergy, localPosition=[0, 0, 0]),
           "fuselage_gravity": ks.model.fuselage_mass_kg * g * ks.fuselage_state()[0][2]}
    for side, wb in ks.wings.items():
        K = np.asarray(mbs.GetObjectParameter(wb.obj, "stiffnessMatrixReduced").Convert2DenseMatrix())
        q = np.asarray(mbs.GetNodeOutput(wb.node_modal, O.Coordinates))
        out[f"wing_{side}_kinetic"] = mbs.GetObjectOutputBody(wb.obj, O.KineticEnergy, localPosition=[0, 0, 0])
        out[f"wing_{side}_strain"] = 0.5 * q @ K @ q
        out[f"wing_{side}_gravity"] = wb.plate.mass_kg * g * np.asarray(mbs.GetMarkerOutput(wb.marker_com, O.Position))[2]
    if ks.node_drum >= 0:
        r, _ = ks.kite_com_state()
        s, st = ks.drum_state()
        e = float(np.linalg.norm(r)) - s
        out["tether_strain"] = 0.5 * ks.model.tether.stiffness_N_m * e * e if e > 0 else 0.0
        M_drum = float(np.asarray(mbs.GetObjectParameter(ks.obj_drum, "massMatrix").Convert2DenseMatrix()).reshape(-1)[0])
        out["tether_kinetic"] = 0.5 * M_drum * st * st
    out["total"] = sum(out.values())
    return out


# -- aerodynamics, wind and attitude control (issues 3, 4) ----------------------------------------

def _skew(a) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _ep_kinematics(ep, ep_t):
    """Rotation matrix (body -> ground) and local angular velocity from Euler parameters (Exudyn's)."""
    e0, e1, e2, e3 = ep
    A = np.array([[e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3, 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2)],
                  [2 * (e1 * e2 + e0 * e3), e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3, 2 * (e2 * e3 - e0 * e1)],
                  [2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3]])
    G = np.array([[-e1, e0, e3, -e2], [-e2, -e3, e0, e1], [-e3, e2, -e1, e0]])
    return A, 2.0 * (G @ ep_t)


class FlightLoads:
    """All state-dependent loads of the flying kiteplane, computed in ONE vectorised pass per state.

    Every Exudyn user function (6 wing point loads, fuselage force and torque, tether force, drum force,
    the ODE1 right-hand side of the 30 aerodynamic + 3 controller-integral states) calls :meth:`update`,
    which reads the system's current coordinate vectors (3 calls), returns at once if the state and time
    are those of the last evaluation, and otherwise evaluates the pure laws (:mod:`aero`, :mod:`wind`,
    :mod:`control`, :mod:`tether`) for all load points together. So solver iterations, Jacobian
    perturbations and every user function see one consistent state, and the Python work per evaluation
    is one pass, not one per load.

    Load points (SPEC §5): 3 per wing at the quarter chord of the *deformed* wing (the RR shape functions
    give position, velocity and the local span/chord axes including elastic slope and twist), the two
    horizontal-tail halves at mid-span, the fin at mid-span, the fuselage's aerodynamic centre.
    """

    def __init__(self, ks: KiteSystem):
        from .aero import LOAD_POINT_NAMES, AeroSurfaces
        from .control import DcmPid
        self.ks = ks
        m = ks.model
        o = ks.options
        if o.aero and o.wind is None:
            raise ValueError("BuildOptions.wind: required when aero=True (a kite_exudyn.wind.Wind)")
        self.names = LOAD_POINT_NAMES
        self.surfaces = AeroSurfaces.from_model(m)
        self.rho = m.environment.air_density_kg_m3
        self.omega_filter = m.aerodynamics.alpha_rate_filter_rad_s
        self.pid = DcmPid.from_model(m)
        self.pitch = o.pitch_schedule or (lambda t: 0.0)
        self.winch = o.winch_force or (lambda t: 0.0)
        self.n_aero = 30 if o.aero else 0
        self.twist = m.aerodynamics.elastic_twist_in_alpha
        self.n_ode1 = self.n_aero + (3 if o.control else 0)
        # body-fixed points of the tail and fuselage, in F_f: quarter chord (load) and mid chord
        R, hs, vs, f = m.fuselage.radius_m, m.horizontal_stabiliser, m.vertical_stabiliser, m.fuselage
        y_h, y_v = hs.quarter_chord_position_m, vs.quarter_chord_position_m
        self.body_qc = np.array([[R + hs.span_m / 2, y_h, 0.0], [-(R + hs.span_m / 2), y_h, 0.0],
                                 [0.0, y_v, R + vs.span_m / 2], [0.0, f.aero_centre_position_m, 0.0]])
        chords = np.array([hs.chord_m, hs.chord_m, vs.chord_m, f.length_m])
        self.body_mc = self.body_qc - np.outer(chords / 4, [0.0, 1.0, 0.0])
        # span / chord axes in F_f: tail and fuselage span ~f1, fin span ~f3; chord toward the nose f2
        self.body_es = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]])
        self.body_ec = np.tile([0.0, 1.0, 0.0], (4, 1))
        self.wing_tables = {}
        for side, wb in ks.wings.items():
            pts = np.concatenate([wb.load_nodes, wb.midchord_nodes])
            xy = wb.mesh_xy[pts]
            b = wb.plate.basis
            self.wing_tables[side] = (np.column_stack([xy, np.zeros(len(pts))]), b.values(xy[:, 0], xy[:, 1]),
                                      b.dx(xy[:, 0], xy[:, 1]), b.dy(xy[:, 0], xy[:, 1]),
                                      -1.0 if side == "left" else 1.0)
        self._key = None
        self._memo: dict = {}
        self.out = {}
        # hot path: plain-float kernel (kite_exudyn.fastkernel, checked against the pure laws); False ->
        # the numpy reference pass below, built directly on aero/wind/control/tether
        self.fast = True
        self._fast = None
        self.verify_cache = False       # True: every cache hit is re-checked against the full state
        # One ODE2 pass of Exudyn calls the drum's forceUserFunction (objects first), then the loads in
        # index order: tether, 6 wing points, body force, torque. After a full state check made by the
        # drum, exactly that sequence (same t) reuses the result without reading the state again; any
        # other caller or order does the full check.
        self._t = None
        self._pos = 0
        self._seq = ()
        self._leader = None
        if ks.node_drum >= 0:
            self._leader = FlightLoads._uf_drum.__code__
            seq = [FlightLoads._uf_tether.__code__]
            if o.aero:
                seq += [self._uf_point(0).__code__] * 6 + [FlightLoads._uf_body_force.__code__]
            self._seq = tuple(seq + [FlightLoads._uf_body_torque.__code__])
        self._nseq = len(self._seq)
        import sys
        self._getframe = sys._getframe
        self._sd = None
        self._x0 = np.zeros(0)

    # installation --------------------------------------------------------------------------------
    def install(self) -> None:
        import exudyn.itemInterface as eii
        ks, mbs = self.ks, self.ks.mbs
        ks.extra["flight"] = self
        if self.n_ode1:
            x0 = np.zeros(self.n_ode1)
            if self.n_aero:
                x0[:30] = self.surfaces.initial_state(0.0).ravel()
            if ks.options.control:
                x0[self.n_aero:] = ks.options.initial_integral
            self.node_ode1 = int(mbs.AddNode(eii.NodeGenericODE1(numberOfODE1Coordinates=self.n_ode1,
                                                                 referenceCoordinates=[0.0] * self.n_ode1,
                                                                 initialCoordinates=list(x0), name="aero_control_states")))
            mbs.AddObject(eii.ObjectGenericODE1(nodeNumbers=[self.node_ode1],
                                                systemMatrix=np.zeros((self.n_ode1, self.n_ode1)),
                                                rhsVector=[0.0] * self.n_ode1, rhsUserFunction=self._uf_ode1,
                                                name="aero_control_rhs"))
        if ks.options.aero:
            self.wing_load_markers = {}
            for side, wb in ks.wings.items():
                for k, node in enumerate(wb.load_nodes):
                    mk = mbs.AddMarker(eii.MarkerSuperElementPosition(bodyNumber=wb.obj, meshNodeNumbers=[int(node)],
                                                                      weightingFactors=[1.0], name=f"aero_{side}_{k}"))
                    idx = (0 if side == "right" else 3) + k
                    mbs.AddLoad(eii.LoadForceVector(markerNumber=mk, loadVector=[0, 0, 0],
                                                    loadVectorUserFunction=self._uf_point(idx),
                                                    name=f"aero_{self.names[idx]}"))
            mbs.AddLoad(eii.LoadForceVector(markerNumber=ks.marker_fuselage, loadVector=[0, 0, 0],
                                            loadVectorUserFunction=self._uf_body_force, name="aero_body_force"))
        mbs.AddLoad(eii.LoadTorqueVector(markerNumber=ks.marker_fuselage, loadVector=[0, 0, 0],
                                         loadVectorUserFunction=self._uf_body_torque, name="aero_control_torque"))
        if ks.node_drum >= 0:      # route the tether through the same single pass
            mbs.SetLoadParameter(ks.load_tether, "loadVectorUserFunction", self._uf_tether)
            mbs.SetObjectParameter(ks.obj_drum, "forceUserFunction", self._uf_drum)

    def bind(self) -> None:
        """After Assemble: coordinate indices and reference values for reading states from vectors."""
        ks, mbs = self.ks, self.ks.mbs
        def rigid(n):
            return mbs.GetNodeODE2Index(n), np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float)
        self.i_f, self.ref_f = rigid(ks.node_fuselage)
        self.i_w = {s: rigid(wb.node_ref) for s, wb in ks.wings.items()}
        self.i_q = {s: mbs.GetNodeODE2Index(wb.node_modal) for s, wb in ks.wings.items()}
        self.N = ks.wings["right"].plate.basis.size
        self.i_drum = mbs.GetNodeODE2Index(ks.node_drum) if ks.node_drum >= 0 else None
        self.i_ode1 = mbs.GetNodeODE1Index(self.node_ode1) if self.n_ode1 else None

    # the single pass -----------------------------------------------------------------------------
    def invalidate(self) -> None:
        """Forget every cached evaluation (after changing the model of the loads, e.g. in tests)."""
        self._key = None
        self._memo.clear()

    def update(self, t: float) -> dict:
        pos = self._pos
        if pos < self._nseq and t == self._t and self._getframe(1).f_code is self._seq[pos]:
            self._pos = pos + 1             # next load of the ODE2 pass the drum opened: same state
            if not self.verify_cache:
                return self.out
            sd = self.ks.mbs.systemData
            x = sd.GetODE1Coordinates() if self.n_ode1 else np.zeros(0)
            key = (t, sd.GetODE2Coordinates().tobytes(), sd.GetODE2Coordinates_t().tobytes(), x.tobytes())
            if key != self._key:
                raise AssertionError(f"FlightLoads cache: state changed inside an ODE2 pass (t = {t!r})")
            return self.out
        self._pos = self._nseq              # close the pass
        sd = self._sd
        if sd is None:
            sd = self._sd = self.ks.mbs.systemData
        q = sd.GetODE2Coordinates()
        qt = sd.GetODE2Coordinates_t()
        x = sd.GetODE1Coordinates() if self.n_ode1 else self._x0
        key = (t, q.tobytes(), qt.tobytes(), x.tobytes())
        if key != self._key:
            self._key = key
            # states recur: Exudyn's Jacobian perturbs every coordinate once for the ODE2 and once for the
            # ODE1 right-hand side; a small memo of recent states serves the second visit (27 % of the
            # evaluations of a pumping flight, 8 % faster). compute() is a pure function of (t, q, qt, x).
            memo = self._memo
            out = memo.get(key)
            if out is None:
                out = self.compute(t, q, qt, x)
                memo[key] = out
                if len(memo) > 400:
                    del memo[next(iter(memo))]      # oldest first (dicts keep insertion order)
            self.out = out
        if self._getframe(1).f_code is self._leader:
            self._pos = 0                   # the drum opens an ODE2 pass
        self._t = t
        return self.out

    def compute(self, t: float, q, qt, x) -> dict:
        """Evaluate every load and rate at coordinates (q, q_t, x) and time t.

        ``self.fast``: True (default) -> :class:`kite_exudyn.fastkernel.FastFlight`, same numbers (numba-compiled
        if numba is importable, else plain Python floats); "python" / "compiled" -> that variant; False -> the
        numpy reference pass below on the pure-law modules.
        """
        if self.fast:
            k = self._fast
            if k is None or k.twist != bool(self.twist) or self.fast != k.mode:   # after bind / a switch
                from .fastkernel import FastFlight
                k = self._fast = FastFlight(self, compiled={"python": False, "compiled": True}.get(self.fast))
                k.mode = self.fast
            return k.compute(t, q, qt, x)
        o = self.ks.options
        i, ref = self.i_f, self.ref_f
        r_f = ref[:3] + q[i:i + 3]
        A_f, w_f = _ep_kinematics(ref[3:] + q[i + 3:i + 7], qt[i + 3:i + 7])
        v_f = qt[i:i + 3]
        out = {"r_f": r_f, "A_f": A_f, "v_f": v_f, "omega_f": w_f}
        torque = np.zeros(3)
        if self.n_aero:
            P_qc, V_qc, V_mc, E_s, E_c = [], [], [], [], []
            for side in ("right", "left"):
                j, refw = self.i_w[side]
                A_w, w_w = _ep_kinematics(refw[3:] + q[j + 3:j + 7], qt[j + 3:j + 7])
                r_w, v_w = refw[:3] + q[j:j + 3], qt[j:j + 3]
                k = self.i_q[side]
                qe, qe_t = q[k:k + self.N], qt[k:k + self.N]
                X0, Phi, Phx, Phy, sgn = self.wing_tables[side]
                u = X0.copy()
                u[:, 2] = Phi @ qe
                du = u @ _skew(w_w).T          # omega x u, row-wise
                du[:, 2] += Phi @ qe_t
                p = r_w + u @ A_w.T
                v = v_w + du @ A_w.T
                es = np.zeros((3, 3))
                es[:, 0] = 1.0
                es[:, 2] = Phx[:3] @ qe         # bending slope tilts the span axis
                es /= np.sqrt(1.0 + es[:, 2] ** 2)[:, None]
                ec = np.zeros((3, 3))
                ec[:, 1] = 1.0
                if self.twist:                  # optional: elastic twist rotates the chord (divergent, see model file)
                    ec[:, 2] = Phy[:3] @ qe
                    ec -= np.einsum("ij,ij->i", ec, es)[:, None] * es
                    ec /= np.sqrt(np.einsum("ij,ij->i", ec, ec))[:, None]
                P_qc.append(p[:3]); V_qc.append(v[:3]); V_mc.append(v[3:])
                E_s.append(sgn * (es @ A_w.T)); E_c.append(sgn * (ec @ A_w.T))
            Pb = r_f + self.body_qc @ A_f.T
            W = _skew(w_f).T
            V_qc.append(v_f + (self.body_qc @ W) @ A_f.T)
            V_mc.append(v_f + (self.body_mc @ W) @ A_f.T)
            P_qc.append(Pb)
            E_s.append(self.body_es @ A_f.T); E_c.append(self.body_ec @ A_f.T)
            P = np.vstack(P_qc)
            # the wind at the quarter chord is used at the mid chord too (same station, < 0.2 m apart)
            wind_qc = o.wind.velocity(t, P)
            res = self.surfaces.evaluate(np.vstack(V_qc) - wind_qc, np.vstack(V_mc) - wind_qc,
                                         np.vstack(E_s), np.vstack(E_c), x[:30].reshape(10, 3),
                                         self.rho, self.omega_filter)
            F = res.force_N
            out.update(points=P, aero=res, wind_points=wind_qc, point_forces=F, point_velocities=np.vstack(V_qc))
            out["body_force"] = F[6:].sum(axis=0)
            arm, Fb = P[6:] - r_f, F[6:]
            torque = np.array([(arm[:, 1] * Fb[:, 2] - arm[:, 2] * Fb[:, 1]).sum(),
                               (arm[:, 2] * Fb[:, 0] - arm[:, 0] * Fb[:, 2]).sum(),
                               (arm[:, 0] * Fb[:, 1] - arm[:, 1] * Fb[:, 0]).sum()])
            out["aero_torque"] = torque
        if o.control:
            from .control import desired_dcm
            theta_d = float(self.pitch(t))
            C_da = desired_dcm(theta_d)
            tau_f, xi_t = self.pid.torque_and_rate(A_f.T, C_da, w_f, x[self.n_aero:self.n_aero + 3])
            out.update(tau_f=tau_f, xi_t=xi_t, theta_d=theta_d)
            torque = torque + A_f @ tau_f
        out["torque"] = torque
        if self.i_drum is not None:
            rc = self.ks.r_com_f
            r = r_f + A_f @ rc
            vv = v_f + A_f @ (_skew(w_f) @ rc)
            s, st = q[self.i_drum], qt[self.i_drum]
            d = float(np.sqrt(r @ r))
            e = d - s
            edot = float(r @ vv) / d - st
            tp = self.ks.model.tether
            f = max(0.0, tp.stiffness_N_m * e + tp.damping_N_s_m * edot)
            Tw = float(self.winch(t))
            out.update(tension=f, tether_force=-f / d * r, drum_force=f - Tw, winch_force=Tw, stretch=e,
                       stretch_rate=edot, s=s, s_t=st, r_com=r, v_com=vv)
        return out

    # thin Exudyn adapters --------------------------------------------------------------------------
    def _uf_point(self, idx: int):
        def uf(mbs, t, load):
            return self.update(t)["point_forces"][idx].tolist()
        return uf

    def _uf_body_force(self, mbs, t, load):
        return self.update(t)["body_force"].tolist()

    def _uf_body_torque(self, mbs, t, load):
        return self.update(t)["torque"].tolist()

    def _uf_tether(self, mbs, t, load):
        return self.update(t)["tether_force"].tolist()

    def _uf_drum(self, mbs, t, itemIndex, q, q_t):
        return [self.update(t)["drum_force"]]

    def _uf_ode1(self, mbs, t, itemIndex, q):
        out = self.update(t)
        rates = np.empty(self.n_ode1)
        if self.n_aero:
            rates[:30] = out["aero"].state_rate.ravel()
        if "xi_t" in out:
            rates[self.n_aero:] = out["xi_t"]
        return rates.tolist()


def ode2_residual(ks: KiteSystem) -> np.ndarray:
    """Exudyn's ODE2 right-hand side (generalised forces, loads included) at the system's Initial state.

    Used by tests and checks to read the engine's own load mapping (e.g. the virtual-work test).
    """
    import exudyn as exu
    solver = exu.MainSolverImplicitSecondOrder()
    solver.InitializeSolver(ks.mbs, ks.simulation_settings)
    solver.ComputeODE2RHS(ks.mbs)
    return np.array(solver.GetSystemResidual())[:len(ks.mbs.systemData.GetODE2Coordinates())]


class exudyn_output_to(object):
    """Context manager: Exudyn's console messages are suppressed, never printed on stdout.

    Commands promise exactly one JSON object on stdout with ``--json``; Exudyn prints solver banners
    and warnings to the console, so every solve runs inside this. (``log_path`` is accepted for
    symmetry with a future file sink; Exudyn 1.13's ``config.printFileName`` is read-only.)
    """

    def __init__(self, log_path=None):
        self.log_path = log_path

    def __enter__(self):
        import exudyn as exu
        self._saved = exu.config.printToConsole
        exu.config.printToConsole = False
        return self

    def __exit__(self, *exc):
        import exudyn as exu
        exu.config.printToConsole = self._saved
        return False


def freeze_wings(ks: KiteSystem) -> list[int]:
    """freeze_wings(ks) -> connector indices: hold all elastic coordinates of both wings at zero.

    The rigid kiteplane (issue 4 control tests, trim checks): one ``ObjectConnectorCoordinate`` per modal
    coordinate between a ``MarkerNodeCoordinate`` on a ground node and that coordinate, then re-Assemble.
    The ODE2 coordinate numbering is unchanged (a ground node has none); the wings stay clamped to the
    fuselage by their joints, so the whole kite moves as one rigid body.
    """
    import exudyn.itemInterface as eii
    mbs = ks.mbs
    n_g = mbs.AddNode(eii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0], name="freeze_ground"))
    m_g = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=n_g, coordinate=0))
    objs = []
    for side, wb in ks.wings.items():
        for i in range(wb.plate.basis.size):
            m_q = mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=wb.node_modal, coordinate=i))
            objs.append(int(mbs.AddObject(eii.ObjectConnectorCoordinate(markerNumbers=[m_g, m_q],
                                                                        name=f"freeze_{side}_{i}"))))
    mbs.Assemble()
    if "flight" in ks.extra:
        ks.extra["flight"].bind()
    ks.extra["frozen_wings"] = objs
    return objs
