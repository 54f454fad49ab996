"""A built system's state read and written by the paper's variables, its engine energies and residual, frozen wings.

Entry points: :func:`get_state` / :func:`set_state` (a :class:`kite_exudyn.energy.KiteState` from / into the
system's coordinates), :func:`state_coordinates` (the ODE2 vectors of a state, nothing written: what the trim
evaluates), :func:`engine_energies` (each body's energy as Exudyn computes it, for the cross-validation),
:func:`ode2_residual`, :func:`freeze_wings` (the rigid kiteplane). The system itself is built by
:func:`kite_exudyn.flight.assembly.build`.
"""

from __future__ import annotations

import numpy as np

from ..energy import KiteState, WingState
from ..tether import stretch, tether_energy
from ..engine import load_exudyn, load_item_interface
from .assembly import KiteSystem
from .coordinates import FlightCoordinates

__all__ = ['state_coordinates', 'set_state', 'get_state', 'engine_energies', 'ode2_residual', 'freeze_wings']


# -- states and the engine's own energies (validation) ------------------------------------------

def state_coordinates(ks: KiteSystem, st, q: np.ndarray | None = None,
                      qt: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(q, q_t): the system's ODE2 coordinate and velocity vectors of a :class:`kite_exudyn.energy.KiteState`, from
    the nodes' reference coordinates (nothing is written into the system;
    :meth:`kite_exudyn.flight.coordinates.FlightCoordinates.state_vectors`). ``q``/``qt``: vectors to fill in place
    (default: zeros; every ODE2 coordinate belongs to the fuselage, a wing or the drum)."""
    return FlightCoordinates.of_system(ks).state_vectors(st, q, qt)


def set_state(ks: KiteSystem, st, *, configuration=None) -> None:
    """Write a :class:`kite_exudyn.energy.KiteState` into the system's current (or given) configuration (the
    validation's random states; a flight is built at its state instead, :class:`BuildState`)."""
    exu = load_exudyn()
    cfg = configuration or exu.ConfigurationType.Current
    sd = ks.mbs.systemData
    q, qt = state_coordinates(ks, st, np.array(sd.GetODE2Coordinates(configuration=cfg)),
                              np.array(sd.GetODE2Coordinates_t(configuration=cfg)))
    sd.SetODE2Coordinates(list(q), configuration=cfg)
    sd.SetODE2Coordinates_t(list(qt), configuration=cfg)


def get_state(ks: KiteSystem):
    """The current mechanical state as a :class:`kite_exudyn.energy.KiteState`."""
    r, C, v, w = ks.fuselage_state()
    wings = {side: WingState(*ks.wing_state(side)) for side in ks.wings}
    drum = ks.drum_state() if ks.node_drum >= 0 else None
    r_com, v_com = ks.kite_com_state()
    return KiteState(r, C, v, w, wings, drum, r_com, v_com)


def engine_energies(ks: KiteSystem) -> dict[str, float]:
    """Energies from Exudyn's own outputs: KineticEnergy of each body, 1/2 q^T K q with the object's
    stored reduced stiffness, m g z of Exudyn's mass-weighted wing marker, drum 1/2 m_t s_t^2."""
    exu = load_exudyn()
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
        out["tether_strain"] = tether_energy(stretch(r, s), 0.0, st, ks.model.tether).strain_J
        M_drum = float(np.asarray(mbs.GetObjectParameter(ks.obj_drum, "massMatrix").Convert2DenseMatrix()).reshape(-1)[0])
        out["tether_kinetic"] = 0.5 * M_drum * st * st
    out["total"] = sum(out.values())
    return out


def ode2_residual(ks: KiteSystem) -> np.ndarray:
    """Exudyn's ODE2 right-hand side (generalised forces, loads included) at the system's Initial state.

    Used by tests and checks to read the engine's own load mapping (e.g. the virtual-work test).
    """
    exu = load_exudyn()
    if ks.flight is not None:              # the flight loads at that state (plain parameters)
        ks.flight.apply(configuration=exu.ConfigurationType.Initial)
    solver = exu.MainSolverImplicitSecondOrder()
    solver.InitializeSolver(ks.mbs, ks.simulation_settings)
    solver.ComputeODE2RHS(ks.mbs)
    return np.array(solver.GetSystemResidual())[:len(ks.mbs.systemData.GetODE2Coordinates())]


def freeze_wings(ks: KiteSystem) -> list[int]:
    """freeze_wings(ks) -> connector indices: hold all elastic coordinates of both wings at zero.

    The rigid kiteplane (control tests, trim checks): one ``ObjectConnectorCoordinate`` per modal
    coordinate between a ``MarkerNodeCoordinate`` on a ground node and that coordinate, then re-Assemble.
    The ODE2 coordinate numbering is unchanged (a ground node has none); the wings stay clamped to the
    fuselage by their joints, so the whole kite moves as one rigid body.
    """
    eii = load_item_interface()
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
    if ks.flight is not None:
        ks.flight.bind()
    ks.frozen_wing_connectors = objs
    return objs
