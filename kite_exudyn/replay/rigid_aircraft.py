"""A rigid aircraft on a tether to a speed-controlled winch, in Exudyn: the replay's engine.

Entry points: :class:`ReplayDrive` (the deflections, wind and winch speed that drive it, sampled and held),
:func:`replay_loads` (the compiled pass: derivative aerodynamics at the centre of mass, the tether, gravity),
:class:`RigidAircraftSystem` (``RigidAircraftSystem.build(model, drive, state)`` then ``.solve(t0, t1)``),
:class:`RigidState`.

One rigid body (``wing.model = "rigid"``: no plate coordinates; ``NodeRigidBodyEP`` + ``ObjectRigidBody``, the
mass ``kiteplane.total_mass_kg`` and the inertia of ``[rigid_aircraft]``) in the earth frame of the drive (the
AP2 data's: z down, gravity along +z). The loads (``aerodynamics.model = "derivatives"``,
:mod:`kite_exudyn.derivatives`) are set as the flexible kite's are (:mod:`kite_exudyn.flight.loads`): before every
Newton residual one call reads the node's state and runs :func:`replay_loads` once, which writes a global
force (aerodynamic + tether + gravity) and a body-fixed moment (aerodynamic + the tether's about the centre of
mass) into one ``LoadForceVector`` and one ``LoadTorqueVector``. The loads' Jacobian is left to modified Newton
(its terms are small: the tether's 748 N/m against 36.8 kg, aerodynamic damping of order q S c^2 / V).

The tether is a straight elastic line from the winch (the earth frame's origin) to the attachment point:
tension T = max(0, k (l - L) + c (dl/dt - dL/dt)) with l the distance, k and c from ``[tether]``, and the
unstretched length L(t) = L(t0) + the integral of the winch speed (reel-out positive). L(t0) is set so that the
tension at the start equals the given one. Its aerodynamic drag is lumped at the aircraft: rho c_d d l V^2 / 8
along the aircraft's air-relative velocity (Houska & Diehl 2007; ``tether.diameter_m``, ``drag_coefficient``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


from ..compiled import jit
from ..derivatives import body_loads, coefficient_table
from ..frames import ep_kinematics
from ..params import Model, ModelError
from ..engine import exudyn_quiet, load_exudyn, load_item_interface

__all__ = ["ReplayDrive", "RigidState", "RigidAircraftSystem", "replay_loads", "replay_pass", "held_index",
           "tether_rest_length"]


#: a time within this of a sample time counts as at it (s): the solver's accumulated step times and the samples'
#: times differ by rounding, and a flight restarted at a sample must hold the same sample as one passing it
HOLD_TOLERANCE_S = 1e-9


@jit
def held_index(t, times):
    """The index k of the sample held at time t: times[k] <= t < times[k + 1] (0 before, n - 1 after), with t
    moved forward by :data:`HOLD_TOLERANCE_S`."""
    n = times.shape[0]
    t = t + HOLD_TOLERANCE_S
    if t <= times[0]:
        return 0
    if t >= times[n - 1]:
        return n - 1
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if times[mid] <= t:
            lo = mid
        else:
            hi = mid
    return lo


@jit
def tether_rest_length(t, times, speed, reeled):
    """(integral of the held winch speed from times[0] to t, the speed at t): reeled[k] + speed[k] (t - times[k])."""
    k = held_index(t, times)
    return reeled[k] + speed[k] * (t - times[k]), speed[k]


@jit
def replay_loads(table, geometry, tether, t, r, A, v, w, times, deflections, wind, speed, reeled, length0):
    """replay_loads(...) -> (force (3, earth), moment (3, body), (tension, airspeed, alpha, beta, l, L)).

    ``geometry`` = (S, b, c, rho, m, g_x, g_y, g_z, a_x, a_y, a_z) (the gravity vector in the earth frame, the
    attachment point in body axes), ``tether`` = (k, c, c_d d); the state: position ``r``, ``A`` the 9 entries of the
    body-to-earth rotation (row-major), velocity ``v`` (earth), body rates ``w``; the drive at t: held
    deflections and wind, the winch speed and its integral (``reeled``), and ``length0`` = L at times[0]'s
    integral origin (L(t) = length0 + integral).
    """
    S, b, c, rho, m = geometry[0], geometry[1], geometry[2], geometry[3], geometry[4]
    k = held_index(t, times)
    d_a, d_e, d_r = deflections[k, 0], deflections[k, 1], deflections[k, 2]
    # air-relative velocity in body axes: A^T (v - wind)
    ex, ey, ez = v[0] - wind[k, 0], v[1] - wind[k, 1], v[2] - wind[k, 2]
    ux = A[0] * ex + A[3] * ey + A[6] * ez
    uy = A[1] * ex + A[4] * ey + A[7] * ez
    uz = A[2] * ex + A[5] * ey + A[8] * ez
    Fb, Mb, V, alpha, beta = body_loads(table, S, b, c, rho, ux, uy, uz, w[0], w[1], w[2], d_a, d_e, d_r)
    # the attachment point and its velocity in the earth frame
    ax, ay, az = geometry[8], geometry[9], geometry[10]
    px = r[0] + A[0] * ax + A[1] * ay + A[2] * az
    py = r[1] + A[3] * ax + A[4] * ay + A[5] * az
    pz = r[2] + A[6] * ax + A[7] * ay + A[8] * az
    cx, cy, cz = w[1] * az - w[2] * ay, w[2] * ax - w[0] * az, w[0] * ay - w[1] * ax      # w x a (body)
    vx = v[0] + A[0] * cx + A[1] * cy + A[2] * cz
    vy = v[1] + A[3] * cx + A[4] * cy + A[5] * cz
    vz = v[2] + A[6] * cx + A[7] * cy + A[8] * cz
    l = math.sqrt(px * px + py * py + pz * pz)
    integral, rate = tether_rest_length(t, times, speed, reeled)
    L = length0 + integral
    e0, e1, e2 = px / l, py / l, pz / l
    stretch = l - L
    T = 0.0
    if stretch > 0.0:
        T = max(0.0, tether[0] * stretch + tether[1] * (e0 * vx + e1 * vy + e2 * vz - rate))
    ftx, fty, ftz = -T * e0, -T * e1, -T * e2
    # the line's drag, lumped at the aircraft (Houska & Diehl 2007): the air speed along a straight line grows
    # from 0 at the winch to V at the aircraft, drag per length rho c_d d (V s / l)^2 / 2 at s; its moment about
    # the winch over l is rho c_d d V^2 l / 8, along the aircraft's air-relative velocity
    D = 0.125 * rho * tether[2] * l * V
    ftx, fty, ftz = ftx - D * ex, fty - D * ey, ftz - D * ez
    F = (A[0] * Fb[0] + A[1] * Fb[1] + A[2] * Fb[2] + ftx + m * geometry[5],
         A[3] * Fb[0] + A[4] * Fb[1] + A[5] * Fb[2] + fty + m * geometry[6],
         A[6] * Fb[0] + A[7] * Fb[1] + A[8] * Fb[2] + ftz + m * geometry[7])
    # the tether's moment about the centre of mass, body axes: a x (A^T f_t)
    fbx = A[0] * ftx + A[3] * fty + A[6] * ftz
    fby = A[1] * ftx + A[4] * fty + A[7] * ftz
    fbz = A[2] * ftx + A[5] * fty + A[8] * ftz
    M = (Mb[0] + ay * fbz - az * fby, Mb[1] + az * fbx - ax * fbz, Mb[2] + ax * fby - ay * fbx)
    return F, M, (T, V, alpha, beta, l, L)


@jit
def replay_pass(table, geometry, tether, t, ref, q, qt, times, deflections, wind, speed, reeled, length0):
    """:func:`replay_loads` at the state of the node's coordinates: reference ``ref`` (7: position, Euler
    parameters) plus ``q``, rates ``qt`` (Exudyn's ODE2 coordinates of the one ``NodeRigidBodyEP``), through
    :func:`kite_exudyn.frames.ep_kinematics` (rotation body -> earth and body rates, as Exudyn computes them)."""
    r = (ref[0] + q[0], ref[1] + q[1], ref[2] + q[2])
    A, w = ep_kinematics(ref[3] + q[3], ref[4] + q[4], ref[5] + q[5], ref[6] + q[6], qt[3], qt[4], qt[5], qt[6])
    v = (qt[0], qt[1], qt[2])
    return replay_loads(table, geometry, tether, t, r, A, v, w, times, deflections, wind, speed, reeled, length0)


@dataclass(frozen=True)
class ReplayDrive:
    """The inputs of a replay, on the aircraft's clock, each held from its sample time to the next.

    ``times_s`` (n,), ``deflections_rad`` (n, 3: aileron, elevator, rudder), ``wind_m_s`` (n, 3, earth frame),
    ``winch_speed_m_s`` (n,, reel-out positive), ``gravity_m_s2`` (3,, earth frame). ``reeled_m`` is the
    integral of the held winch speed from times_s[0].
    """

    times_s: np.ndarray
    deflections_rad: np.ndarray
    wind_m_s: np.ndarray
    winch_speed_m_s: np.ndarray
    gravity_m_s2: np.ndarray
    reeled_m: np.ndarray = field(init=False)

    def __post_init__(self):
        t = np.ascontiguousarray(self.times_s, dtype=float)
        s = np.ascontiguousarray(self.winch_speed_m_s, dtype=float)
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "deflections_rad", np.ascontiguousarray(self.deflections_rad, dtype=float))
        object.__setattr__(self, "wind_m_s", np.ascontiguousarray(self.wind_m_s, dtype=float))
        object.__setattr__(self, "winch_speed_m_s", s)
        object.__setattr__(self, "gravity_m_s2", np.asarray(self.gravity_m_s2, dtype=float))
        object.__setattr__(self, "reeled_m", np.ascontiguousarray(np.r_[0.0, np.cumsum(s[:-1] * np.diff(t))]))


@dataclass(frozen=True)
class RigidState:
    """Position (m) and velocity (m/s) in the earth frame, body-to-earth rotation, body rates (rad/s)."""

    position_m: np.ndarray
    velocity_m_s: np.ndarray
    dcm_body_to_earth: np.ndarray
    body_rate_rad_s: np.ndarray


def _check_model(model: Model) -> None:
    if model.wing.model != "rigid" or model.aerodynamics.model != "derivatives":
        raise ModelError(f"wing.model = {model.wing.model!r}, aerodynamics.model = {model.aerodynamics.model!r}: "
                         f"the rigid-aircraft build needs 'rigid' and 'derivatives'")


class RigidAircraftSystem:
    """The Exudyn system of one rigid aircraft on its tether, built at a state, and its samples."""

    def __init__(self, model: Model, drive: ReplayDrive, state: RigidState, *, tension_N: float,
                 start_time_s: float):
        exu = load_exudyn()
        eii = load_item_interface()
        from exudyn.rigidBodyUtilities import AngularVelocity2EulerParameters_t, RotationMatrix2EulerParameters

        _check_model(model)
        self.model, self.drive = model, drive
        d, ra = model.derivatives, model.rigid_aircraft
        g = drive.gravity_m_s2
        self.table = coefficient_table(d)
        self.geometry = np.array([d.reference_area_m2, d.reference_span_m, d.reference_chord_m,
                                  model.environment.air_density_kg_m3, model.kiteplane.total_mass_kg,
                                  g[0], g[1], g[2], *ra.tether_attachment_m])
        self.tether = np.array([model.tether.stiffness_N_m, model.tether.damping_N_s_m,
                                model.tether.drag_coefficient * model.tether.diameter_m])
        self.SC = exu.SystemContainer()
        mbs = self.mbs = self.SC.AddSystem()
        A = np.asarray(state.dcm_body_to_earth, float)
        ep0 = np.asarray(RotationMatrix2EulerParameters(A))
        ep_t0 = np.asarray(AngularVelocity2EulerParameters_t(A @ np.asarray(state.body_rate_rad_s, float), ep0))
        self.node = mbs.AddNode(eii.NodeRigidBodyEP(referenceCoordinates=list(state.position_m) + list(ep0),
                                                    initialVelocities=list(state.velocity_m_s) + list(ep_t0)))
        J = ra.inertia_matrix_kg_m2
        body = mbs.AddObject(eii.ObjectRigidBody(nodeNumber=self.node, mass=model.kiteplane.total_mass_kg,
                                                 inertia=[J[0, 0], J[1, 1], J[2, 2], J[1, 2], J[0, 2], J[0, 1]]))
        marker = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
        self.load_force = mbs.AddLoad(eii.LoadForceVector(markerNumber=marker, loadVector=[0.0, 0.0, 0.0]))
        self.load_torque = mbs.AddLoad(eii.LoadTorqueVector(markerNumber=marker, loadVector=[0.0, 0.0, 0.0],
                                                            bodyFixed=True))
        mbs.Assemble()
        self.reference = np.array(list(state.position_m) + list(ep0), dtype=float)
        # L(t0) from the given tension: T = k (l - L) + c (e . v_attachment - dL/dt)
        att = np.asarray(ra.tether_attachment_m, float)
        p = np.asarray(state.position_m, float) + A @ att
        l = float(np.linalg.norm(p))
        v_att = np.asarray(state.velocity_m_s, float) + A @ np.cross(np.asarray(state.body_rate_rad_s, float), att)
        integral, rate = tether_rest_length(float(start_time_s), drive.times_s, drive.winch_speed_m_s, drive.reeled_m)
        k, c = self.tether[0], self.tether[1]
        stretch = max(0.0, (float(tension_N) - c * (float(p @ v_att) / l - rate)) / k)
        self.length0 = l - stretch - integral
        mbs.SetPreNewtonResidualUserFunction(self._residual)
        s = self.settings = exu.SimulationSettings()
        s.timeIntegration.generalizedAlpha.spectralRadius = model.simulation.spectral_radius
        s.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        s.timeIntegration.verboseMode = 0
        s.solution.file.write = False
        s.solution.sensors.writePeriod = 1e9
        s.timeIntegration.newton.relativeTolerance = 1e-10
        s.timeIntegration.newton.absoluteTolerance = 1e-10
        s.timeIntegration.newton.useModifiedNewton = True
        s.linearSolver.solverType = exu.LinearSolverType.EXUdense
        self.samples: list[tuple] = []
        self.last_solver_error = ""

    def _pass(self, t, r, A, v, w, length0=None):
        dr = self.drive
        return replay_loads(self.table, self.geometry, self.tether, float(t), np.asarray(r, float),
                            np.asarray(A, float), np.asarray(v, float), np.asarray(w, float), dr.times_s,
                            dr.deflections_rad, dr.wind_m_s, dr.winch_speed_m_s, dr.reeled_m,
                            self.length0 if length0 is None else float(length0))

    def state(self, configuration=None):
        """The node's position, rotation body -> earth (9 entries, row-major), velocity and body rates, in the
        current (or the given) configuration."""
        exu = load_exudyn()
        cfg = configuration or exu.ConfigurationType.Current
        mbs, n = self.mbs, self.node
        r = mbs.GetNodeOutput(n, exu.OutputVariableType.Position, configuration=cfg)
        A = mbs.GetNodeOutput(n, exu.OutputVariableType.RotationMatrix, configuration=cfg)
        v = mbs.GetNodeOutput(n, exu.OutputVariableType.Velocity, configuration=cfg)
        w = mbs.GetNodeOutput(n, exu.OutputVariableType.AngularVelocityLocal, configuration=cfg)
        return r, A, v, w

    def _apply(self, t, configuration=None):
        r, A, v, w = self.state(configuration)
        F, M, aux = self._pass(t, r, A, v, w)
        self.mbs.SetLoadParameter(self.load_force, "loadVector", list(F))
        self.mbs.SetLoadParameter(self.load_torque, "loadVector", list(M))
        return r, A, v, w, aux

    def _residual(self, mbs, t, newton_iteration, discontinuous_iteration):
        """Before every Newton residual: one compiled pass on the node's coordinates, two load parameters."""
        sd = self.mbs.systemData
        dr = self.drive
        F, M, _ = replay_pass(self.table, self.geometry, self.tether, t, self.reference, sd.GetODE2Coordinates(),
                              sd.GetODE2Coordinates_t(), dr.times_s, dr.deflections_rad, dr.wind_m_s,
                              dr.winch_speed_m_s, dr.reeled_m, self.length0)
        mbs.SetLoadParameter(self.load_force, "loadVector", list(F))
        mbs.SetLoadParameter(self.load_torque, "loadVector", list(M))
        return True

    def _record(self, mbs, t):
        if t >= self._next_output_s - 0.5 * self._step_s:
            self._next_output_s += self._output_step_s
            r, A, v, w, aux = self._apply(t)
            self.samples.append((t, np.array(r), np.array(A).reshape(3, 3), np.array(v), np.array(w), aux))
            if self._stop is not None and self._stop(len(self.samples), self.samples[-1]):
                return False
        return True

    def solve(self, start_time_s: float, end_time_s: float, *, output_step_s: float, stop=None) -> bool:
        """Integrate from the build state at ``start_time_s`` to ``end_time_s``, sampling every ``output_step_s``
        (a whole number of steps; ``samples`` gets (t, r, A, v, w, (tension, V, alpha, beta, l, L)) including the
        start). ``stop(k, sample) -> True`` ends early. False if Newton failed or ``stop`` ended it."""
        exu = load_exudyn()
        h = self.model.simulation.step_s
        every = output_step_s / h
        if abs(every - round(every)) > 1e-9 * every or round(every) < 1:
            raise ModelError(f"simulation.step_s: expected a whole fraction of the output step {output_step_s:g} s, "
                             f"got {h!r}")
        self._step_s, self._output_step_s, self._next_output_s = h, output_step_s, start_time_s + output_step_s
        self._stop = stop
        s = self.settings
        s.timeIntegration.startTime = start_time_s
        s.timeIntegration.endTime = end_time_s
        s.timeIntegration.numberOfSteps = max(1, int(round((end_time_s - start_time_s) / h)))
        r, A, v, w, aux = self._apply(start_time_s, exu.ConfigurationType.Initial)
        self.samples = [(start_time_s, np.array(r), np.array(A).reshape(3, 3), np.array(v), np.array(w), aux)]
        self.mbs.SetPostStepUserFunction(self._record)
        try:
            with exudyn_quiet():
                return bool(self.mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha))
        except KeyboardInterrupt:
            raise
        except Exception as exc:     # Exudyn raises its own error when Newton fails or a user function raised
            if "KeyboardInterrupt" in str(exc):
                raise KeyboardInterrupt from None
            self.last_solver_error = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            return False
        finally:
            self.mbs.SetPostStepUserFunction(0)
