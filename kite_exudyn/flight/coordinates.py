"""Where the flight loads' coordinates sit in a coordinate vector, and a state written as such a vector.

Entry points: :class:`FlightCoordinates` (:meth:`~FlightCoordinates.of_system`: the layout of a built Exudyn
system, read from its nodes; :meth:`~FlightCoordinates.local`: the same coordinates without a system, in the order of
the ``flight_loads`` object's local vector: fuselage 7, each wing 7 + N modal, the drum),
:meth:`FlightCoordinates.state_vectors` (a :class:`kite_exudyn.energy.KiteState` as the ODE2 coordinate and
velocity vectors), :func:`node_reference`.

The three rigid nodes (fuselage, each wing's reference frame) are Exudyn ``NodeRigidBodyEP`` s: 3 displacements
and 4 Euler-parameter increments relative to the node's reference coordinates (position and Euler parameters of
the attitude the item was created at). :func:`kite_exudyn.flight.loads_kernels.load_pass` reads a coordinate
vector through this layout (the indices and reference coordinates packed into its buffers by
:class:`kite_exudyn.flight.loads.FlightLoads`), so a trial state that is only read (the trim) needs no system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import load_rigid_body_utilities

__all__ = ["FlightCoordinates", "node_reference"]

#: the coordinate blocks of the flight loads in the order of their local vector (:attr:`FlightCoordinates.indices`)
BLOCKS = ("fuselage", "wing_right", "modal_right", "wing_left", "modal_left", "drum")


def _euler_parameters(C) -> np.ndarray:
    return np.asarray(load_rigid_body_utilities().RotationMatrix2EulerParameters(np.asarray(C, float)))


def node_reference(r_a, C_a) -> np.ndarray:
    """(7,) the reference coordinates of a ``NodeRigidBodyEP`` created at position r_a (m, F_a) and rotation C_a
    (body -> ground): r_a and Exudyn's Euler parameters of C_a (``RotationMatrix2EulerParameters``, the function
    Exudyn's own item helpers, ``ObjectFFRFreducedOrderInterface`` among them, use)."""
    return np.concatenate([np.asarray(r_a, float), _euler_parameters(C_a)])


@dataclass(frozen=True)
class FlightCoordinates:
    """The flight loads' coordinates in a coordinate vector: the first ODE2 index of each block (:data:`BLOCKS`;
    ``drum`` -1 without the tether), the first ODE1 index of the aerodynamic and integral states, the modal count N,
    the reference coordinates ``refs`` (3, 7) of the fuselage, right and left wing nodes, and the ODE2 vector's
    length ``n_ode2``."""

    fuselage: int
    wing_right: int
    modal_right: int
    wing_left: int
    modal_left: int
    drum: int
    ode1: int
    N: int
    refs: np.ndarray
    n_ode2: int

    @classmethod
    def of_system(cls, ks) -> "FlightCoordinates":
        """The layout of a built system (:class:`kite_exudyn.flight.assembly.KiteSystem`), read from its nodes
        (call again after any ``mbs.Assemble``)."""
        mbs = ks.mbs
        wr, wl = ks.wings["right"], ks.wings["left"]
        nodes = (ks.node_fuselage, wr.node_ref, wr.node_modal, wl.node_ref, wl.node_modal)
        i = [int(mbs.GetNodeODE2Index(n)) for n in nodes]
        refs = np.array([np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float)
                         for n in (ks.node_fuselage, wr.node_ref, wl.node_ref)])
        return cls(*i, drum=int(mbs.GetNodeODE2Index(ks.node_drum)) if ks.node_drum >= 0 else -1,
                   ode1=int(mbs.GetNodeODE1Index(ks.node_ode1)) if ks.node_ode1 >= 0 else 0,
                   N=int(wr.plate.basis.size), refs=refs, n_ode2=int(mbs.systemData.ODE2Size()))

    @classmethod
    def local(cls, kite, position_m, C_af, *, tether: bool = True) -> "FlightCoordinates":
        """The flight coordinates alone, in their local order (fuselage 7, right wing 7 + N, left wing 7 + N, the
        drum with ``tether``), referred to the kite at ``position_m`` (F_a, m) with rotation ``C_af``, its wings
        clamped (the reference coordinates a system built in that state would hold). ``kite``: a
        :class:`kite_exudyn.flight.geometry.KiteGeometry` (or anything with its ``wings``)."""
        r_f, C_af = np.asarray(position_m, float), np.asarray(C_af, float)
        N = int(kite.wings["right"].plate.basis.size)
        refs = np.array([node_reference(r_f, C_af)] +
                        [node_reference(r_f + C_af @ kite.wings[s].r_fw_f, C_af @ kite.wings[s].C_fw)
                         for s in ("right", "left")])
        n = 21 + 2 * N
        return cls(0, 7, 14, 14 + N, 21 + N, n if tether else -1, 0, N, refs, n + 1 if tether else n)

    @property
    def indices(self) -> np.ndarray:
        """The ODE2 indices of the flight coordinates in their local order (those of the ``flight_loads``
        object: fuselage 7, right wing 7 + N, left wing 7 + N, the drum)."""
        loc = [self.fuselage + j for j in range(7)]
        for side in ("right", "left"):
            loc += [getattr(self, "wing_" + side) + j for j in range(7)]
            loc += [getattr(self, "modal_" + side) + j for j in range(self.N)]
        if self.drum >= 0:
            loc.append(self.drum)
        return np.array(loc, dtype=np.int64)

    def _rigid(self, k: int, start: int, r_a, C_a, v_a, omega_local, q, qt) -> None:
        """Node k's (0 fuselage, 1 right, 2 left wing) coordinates and rates at position r_a, rotation C_a, velocity
        v_a and body-frame angular velocity, into q[start:start + 7], qt[start:start + 7]."""
        ref = self.refs[k]
        ep = _euler_parameters(C_a)
        if ep @ ref[3:] < 0:                 # same hemisphere as the reference (either sign is the same rotation)
            ep = -ep
        omega_a = np.asarray(C_a) @ np.asarray(omega_local)
        ep_t = np.asarray(load_rigid_body_utilities().AngularVelocity2EulerParameters_t(omega_a, ep))
        q[start:start + 7] = np.concatenate([np.asarray(r_a) - ref[:3], ep - ref[3:]])
        qt[start:start + 7] = np.concatenate([v_a, ep_t])

    def state_vectors(self, st, q: np.ndarray | None = None,
                      qt: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(q, q_t): the ODE2 coordinate and velocity vectors of a :class:`kite_exudyn.energy.KiteState` (``q``/``qt``:
        vectors to fill in place; default zeros of length ``n_ode2``). The drum's only with the tether."""
        q = np.zeros(self.n_ode2) if q is None else q
        qt = np.zeros(self.n_ode2) if qt is None else qt
        self._rigid(0, self.fuselage, st.r_f, st.C_af, st.v_f, st.omega_f, q, qt)
        for k, side in ((1, "right"), (2, "left")):
            if side not in st.wings:
                continue
            ws = st.wings[side]
            self._rigid(k, getattr(self, "wing_" + side), ws.r_a, ws.C_ar, ws.v_a, ws.omega_r, q, qt)
            i = getattr(self, "modal_" + side)
            q[i:i + len(ws.q)] = ws.q
            qt[i:i + len(ws.q)] = ws.q_t
        if st.drum is not None and self.drum >= 0:
            q[self.drum], qt[self.drum] = st.drum
        return q, qt
