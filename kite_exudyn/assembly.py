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
    mbs.Assemble()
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
