"""The flight loads of the kiteplane: one compiled pass per Newton residual and its exact Jacobian.

Entry points: :class:`FlightLoads` (built by :func:`kite_exudyn.flight.assembly.build` as ``ks.flight``):
``flight.evaluate(t, q, q_t, x) -> LoadPass`` (every load and rate at a state, readable),
``flight.forces(t, q, q_t, x)`` (the generalised forces and ODE1 rates only), ``flight.apply()`` (evaluate at
the system's state and write the loads into their Exudyn items), ``flight.jacobian_triplets(...)``;
:class:`LoadPass`.

What is evaluated is composed of the law modules in one compiled function,
:func:`kite_exudyn.flight.loads_kernels.load_pass` (paper §III-B, §III-E, §IV; SPEC §5, §6): the strip aerodynamics
at the ten load points with the wind field at each point, the Jones and alpha-filter state rates, the DCM PID
torque and integral rate against the scheduled attitude, the control surfaces and the tether and drum. This
module packs the model's tables into the kernels' buffers and unpacks their results, both by the kernels'
named layouts (:data:`kite_exudyn.flight.loads_kernels.TABLES`, :data:`~kite_exudyn.flight.loads_kernels.WORK`, ...).

How it drives Exudyn (EXUDYN_NOTES, "Levers for the flight loads' cost"):

- ``mbs.SetPreNewtonResidualUserFunction``: before every Newton residual, ONE call reads the coordinates,
  runs the pass and writes plain parameters: the ``forceVector`` of the ``flight_loads`` object (the
  generalised forces of the wing points' forces on the wings' FFRF coordinates, of the fuselage's forces
  and moments plus the control torque, of the tether pull at the kite's centre of mass, and the drum's
  tension - winch force) and the ``rhsVector`` of the ``ObjectGenericODE1`` that carries the 30 aerodynamic
  and 3 integral states. It is not called during Jacobians nor for the initial accelerations, so
  :meth:`FlightLoads.apply` sets the loads before every solve.
- ``mbs.SetSystemJacobianUserFunction``: the loads' Jacobian, from the kernel: central differences of the
  load vectors and rates with respect to every coordinate they depend on (ODE2 coordinates, their rates,
  the ODE1 states), computed in compiled code (:func:`~kite_exudyn.flight.loads_kernels.fd_load_jacobian`), mapped
  to Newton-Jacobian triplets (:func:`~kite_exudyn.flight.loads_kernels.assemble_jacobian`) and scaled by Exudyn's
  factors. ``doSystemWideDifferentiation`` stays off.

Sign and factor conventions (read in Exudyn 1.13.6's CSolverImplicitSecondOrder::ComputeNewtonJacobian and
checked against ``solver.GetSystemJacobian()`` of the system-wide numerical Jacobian in tests/test_loads.py):
the ODE2 rows of the Newton Jacobian are scalODE2 (beta' M - dRHS/dq - gamma' dRHS/dq_t - dRHS/dx); the
user function is called with (factorODE2, factorODE2_t, factorODE1) = (-scalODE2, -gamma' scalODE2,
-scalODE2) for those rows. The ODE1 rows are dRHS1/dq + gamma' dRHS1/dq_t + dRHS1/dx - (2/h) 1 (unscaled),
so their entries use factors (1, gamma' = factorODE2_t / factorODE2, 1).

The slow reference of the same loads (per-item Python user functions and Exudyn's system-wide numerical
Jacobian) lives with the tests (``tests/support/reference_loads.py``); it uses :meth:`FlightLoads.detach`
and :meth:`FlightLoads.forces`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..aero import LOAD_POINT_NAMES, AeroResult, AeroSurfaces
from ..control import DcmPid
from ..control_surfaces import SurfaceSet
from ..engine import load_exudyn
from ..schedule import Schedule
from ..wind import WIND_OK, WIND_OUTSIDE_GUSTS
from .coordinates import BLOCKS, FlightCoordinates
from .loads_kernels import (FLAPS, INDICES, INPUTS, KINEMATICS_ONLY, SCALARS, TABLES, WIND_FROM_TABLE, WIND_GIVEN,
                            WORK, assemble_jacobian, fd_load_jacobian, load_pass)

__all__ = ["FlightLoads", "LoadPass", "load_pass", "fd_load_jacobian", "assemble_jacobian", "WIND_FROM_TABLE",
           "WIND_GIVEN", "KINEMATICS_ONLY"]

INP, POINTS = INPUTS.start, WORK.start.points


@dataclass
class LoadPass:
    """Every load and rate of one :func:`load_pass` (copies; F_a components unless named ``_f``).

    Fuselage state ``r_f``, ``A_f`` (C_af, body -> ground), ``v_f``, ``omega_f`` (body frame); aerodynamics
    (None without): ``points`` (10, 3) load points, ``wind_points`` air velocity there, ``point_velocities``,
    ``aero`` (:class:`kite_exudyn.aero.AeroResult`), ``point_forces`` (= aero.force_N), ``body_force`` and
    ``aero_torque`` (tail, fin, fuselage: force and moment about the fuselage centre); ``torque`` (aero +
    control on the fuselage); control: ``tau_f`` (F_f), ``xi_t``, ``C_da``; the schedule: ``roll_d``,
    ``theta_d``, ``yaw_d``, ``winch_force``; tether: ``tension``, ``tether_force``, ``drum_force``,
    ``stretch``, ``stretch_rate``, ``s``, ``s_t``, ``r_com``, ``v_com``; ``rates`` the ODE1 right-hand side;
    ``generalised_forces`` on the flight coordinates (:attr:`FlightLoads.coordinates`).
    """

    r_f: np.ndarray
    A_f: np.ndarray
    v_f: np.ndarray
    omega_f: np.ndarray
    torque: np.ndarray
    rates: np.ndarray
    generalised_forces: np.ndarray
    roll_d: float
    theta_d: float
    yaw_d: float
    winch_force: float
    points: np.ndarray | None = None
    wind_points: np.ndarray | None = None
    point_velocities: np.ndarray | None = None
    aero: AeroResult | None = None
    point_forces: np.ndarray | None = None
    body_force: np.ndarray | None = None
    aero_torque: np.ndarray | None = None
    tau_f: np.ndarray | None = None
    xi_t: np.ndarray | None = None
    C_da: np.ndarray | None = None
    tension: float = 0.0
    tether_force: np.ndarray | None = None
    drum_force: float = 0.0
    stretch: float = 0.0
    stretch_rate: float = 0.0
    s: float = 0.0
    s_t: float = 0.0
    r_com: np.ndarray | None = None
    v_com: np.ndarray | None = None
    #: control: the attitude controller's demand tau_c (F_f); equals tau_f in torque mode, tau_f is zero in surfaces
    #: mode (the demand goes to the control allocation)
    tau_demand: np.ndarray | None = None
    #: surfaces mode: the deflections (5,) (rad, kite_exudyn.params.SURFACE_NAMES order) and the
    #: control-effectiveness matrix B (3, 5) (moment about the centre of mass per rad, F_f)
    deflections: np.ndarray | None = None
    effectiveness: np.ndarray | None = None


class FlightLoads:
    """The state-dependent loads of the kiteplane (module docstring), bound to one assembled system or to a
    coordinate layout alone.

    ``FlightLoads(ks, wind=..., schedule=..., aero=..., control=..., tether=...)`` is made by
    :func:`kite_exudyn.flight.assembly.build` (``ks.flight``) after it added the ``flight_loads`` object and the
    ODE1 states; :meth:`install` binds it to the coordinates and registers the pre-Newton and Jacobian
    functions (call :meth:`bind` again after any later ``mbs.Assemble``). With ``coordinates`` (a
    :class:`kite_exudyn.flight.coordinates.FlightCoordinates`, e.g. ``FlightCoordinates.local(kite, r, C)``) and
    ``ks`` a :class:`kite_exudyn.flight.geometry.KiteGeometry`, the same passes run on those coordinates with no
    Exudyn system (:meth:`evaluate`, :meth:`forces`, :meth:`jacobian_triplets`: the trim's loads). ``schedule`` is a
    :class:`kite_exudyn.schedule.Schedule` or a pair of Python callables (theta_d(t), T(t)), which are then
    evaluated in Python every residual. A wind given as a function (``Wind.from_function``) is evaluated in
    Python too (between two compiled stages); the model's shear and gust field is compiled.
    """

    def __init__(self, ks, *, wind, schedule, aero: bool, control: bool, tether: bool,
                 coordinates: FlightCoordinates | None = None):
        m = ks.model
        if aero and wind is None:
            raise ValueError("BuildOptions.wind: required when aero=True (a kite_exudyn.wind.Wind)")
        self.ks = ks
        self.wind = wind
        self.aero, self.control, self.tether = bool(aero), bool(control), bool(tether)
        self.names = LOAD_POINT_NAMES
        self.surfaces = AeroSurfaces.from_model(m)
        self.pid = DcmPid.from_model(m)
        #: the control surfaces (kite_exudyn.control_surfaces.SurfaceSet) in surfaces mode, else None
        self.control_surfaces = (SurfaceSet.from_model(m) if control and aero and m.control.actuation == "surfaces"
                                 else None)
        self.n_aero = 30 if aero else 0
        self.n_ode1 = self.n_aero + (3 if control else 0)
        self.twist = bool(m.aerodynamics.elastic_twist_in_alpha)
        self.N = ks.wings["right"].plate.basis.size
        if isinstance(schedule, Schedule) or schedule is None:
            self.schedule = schedule or Schedule.constant(0.0, 0.0)
            self._callables = None
        else:
            pitch, tension = schedule
            self.schedule = Schedule.constant(0.0, 0.0, source="Python callables")
            self._callables = (pitch or (lambda t: 0.0), tension or (lambda t: 0.0))
        if wind is not None and wind.function is None:
            self._wp, self._wc = wind.kernel_table()
            self._python_wind = False
        else:
            self._wp, self._wc = np.zeros(9), np.zeros((1, 12))
            self._python_wind = wind is not None
        self._W = np.zeros((10, 3))
        self.counters = {"residuals": 0, "jacobians": 0}
        self._bound = False
        #: the layout of the coordinates the passes read (kite_exudyn.flight.coordinates): given, or the system's
        self.layout = coordinates
        self._system = coordinates is None
        self._sd = None
        #: False after :meth:`detach`: the passes no longer write into the Exudyn items
        self.writes = True

    @classmethod
    def of_options(cls, kite, options, coordinates: FlightCoordinates | None = None) -> "FlightLoads":
        """The loads a system built with ``options`` (:class:`kite_exudyn.flight.assembly.BuildOptions`) carries:
        its wind, its schedule (or its ``pitch_schedule`` / ``winch_force`` callables), its aero, control and tether
        switches; on ``kite`` (the built system, or a geometry with ``coordinates``)."""
        schedule = options.schedule
        if schedule is None and (options.pitch_schedule is not None or options.winch_force is not None):
            schedule = (options.pitch_schedule, options.winch_force)
        return cls(kite, wind=options.wind, schedule=schedule, aero=options.aero, control=options.control,
                   tether=options.tether, coordinates=coordinates)

    # -- tables -------------------------------------------------------------------------------------------
    def _constant_tables(self) -> dict:
        """The model's tables of :func:`load_pass`, by name (F_f and wing-frame components)."""
        ks, m, N = self.ks, self.ks.model, self.N
        R, hs, vs, f = m.fuselage.radius_m, m.horizontal_stabiliser, m.vertical_stabiliser, m.fuselage
        y_h, y_v = hs.quarter_chord_position_m, vs.quarter_chord_position_m
        body_qc = np.array([[R + hs.span_m / 2, y_h, 0.0], [-(R + hs.span_m / 2), y_h, 0.0],
                            [0.0, y_v, R + vs.span_m / 2], [0.0, f.aero_centre_position_m, 0.0]])
        chords = np.array([hs.chord_m, hs.chord_m, vs.chord_m, f.length_m])
        body_mc = body_qc - np.outer(chords / 4, [0.0, 1.0, 0.0])
        # span / chord axes in F_f: tail and fuselage span ~f1, fin span ~f3; chord toward the nose f2
        body_es = np.array([[1.0, 0, 0], [1.0, 0, 0], [0, 0, 1.0], [1.0, 0, 0]])
        body_ec = np.tile([0.0, 1.0, 0.0], (4, 1))
        XY, PHI = np.zeros((2, 6, 3)), np.zeros((2, 6, N))
        SS, SC, E0 = np.zeros((2, 3, N)), np.zeros((2, 3, N)), np.zeros((2, 2, 3))
        for k, side in enumerate(("right", "left")):
            wb = ks.wings[side]
            xy = wb.mesh_xy[np.concatenate([wb.load_nodes, wb.midchord_nodes])]
            b = wb.plate.basis
            es0, ec0 = wb.span_axis, wb.chord_axis          # undeformed, wing-frame components
            XY[k, :, :2] = xy
            PHI[k] = b.values(xy[:, 0], xy[:, 1])
            dx, dy = b.dx(xy[:3, 0], xy[:3, 1]), b.dy(xy[:3, 0], xy[:3, 1])
            SS[k] = es0[0] * dx + es0[1] * dy               # slope of w along the span axis
            SC[k] = ec0[0] * dx + ec0[1] * dy               # ... along the chord axis (twist)
            E0[k] = np.stack([es0, ec0])
        tp = m.tether
        kp, kd, ki, kk = self.pid.gains()
        sc = SCALARS.pack({"half_rho": 0.5 * m.environment.air_density_kg_m3,
                           "filter_bandwidth": m.aerodynamics.alpha_rate_filter_rad_s,
                           "u_min": self.surfaces.u_min_m_s, "twist": 1.0 if self.twist else 0.0,
                           "k_t": tp.stiffness_N_m, "c_t": tp.damping_N_s_m, "r_com_f": ks.r_com_f,
                           "kp": kp, "kd": kd, "ki": ki, "k": kk, "stall": self.surfaces.stall})
        inputs = INPUTS.pack({"mode": 0.0 if self._callables is None else 1.0,
                              "periodic": 1.0 if self.schedule.periodic else 0.0})
        surfaces = self.control_surfaces is not None
        flaps = FLAPS.pack({"mode": 1.0 if surfaces else 0.0, "dt": 1.0, "gate": 1.0,
                            "lift_gain": self.control_surfaces.lift_gain_per_rad if surfaces else np.zeros(5)})
        return {"XY": XY, "PHI": PHI, "SS": SS, "SC": SC, "E0": E0,
                "body": np.stack([body_qc, body_mc, body_es, body_ec]),
                "consts": self.surfaces.kernel_constants(), "scalars": sc, "wind": self._wp, "inputs": inputs,
                "flaps": flaps}

    def _pack(self, refs: np.ndarray, idx: dict, nl: int) -> None:
        """Pack the tables into ``F`` and size the work buffer ``ws`` by the kernels' layouts; ``ints`` holds
        the indices ``idx``, the counts and the offsets of the sized fields."""
        n1 = self.n_ode1
        self._F = TABLES.pack({"refs": refs, **self._constant_tables()}, N=self.N)
        tables = TABLES.views(self._F, N=self.N)
        self._wind_slot = tables["wind"]             # a view: set_wind_table writes a new window's parameters here
        self._inputs = tables["inputs"]              # a view: the callables and the tracking loop write here
        #: the control-surface table (a view, kite_exudyn.flight.loads_kernels.FLAPS): the step function writes here
        self._flaps = tables["flaps"]
        self._flap_fields = FLAPS.views(self._flaps)
        self._dims = {"n_rates": max(n1, 1), "nl": nl}
        self._ws = np.zeros(WORK.size(**self._dims))
        sized = {**TABLES.offsets(N=self.N), **WORK.offsets(**self._dims)}
        self._ints = INDICES.pack({**idx, "nl": nl, "n1": n1, **{f: sized[f] for f in TABLES.sized + WORK.sized}},
                                  dtype=np.int64)
        #: views of the latest pass's work buffer, by field (kite_exudyn.flight.loads_kernels.WORK)
        self._w = WORK.views(self._ws, **self._dims)
        self._rates, self._gen = self._w["rates"], self._w["gen"]

    def set_wind_table(self, params, coefficients) -> None:
        """Evaluate the wind on a new gust table (``params`` (9,), ``coefficients`` (rows, 12): a
        :meth:`kite_exudyn.wind.Wind.window` of this flight's wind) from the next pass on: its parameters into the
        wind slot of the packed tables, its coefficients in place of the last ones (so the loads hold one window)."""
        params = np.asarray(params, dtype=float)
        if self._python_wind or self.wind is None:
            raise ValueError("FlightLoads.set_wind_table: this flight's wind has no table (none, or a function)")
        if params.shape != self._wp.shape or params[:8].tolist() != self._wp[:8].tolist():
            raise ValueError("FlightLoads.set_wind_table: params must be a window of this flight's wind (the same "
                             f"shear and gust grid), got {params.tolist()}")
        self._wp, self._wc = params, np.ascontiguousarray(coefficients, dtype=float)
        if self._bound:
            self._wind_slot[:] = params
            if self._system:
                self._pre = self._pre_newton_closure()      # it binds the coefficient array once

    def bind(self) -> None:
        """Coordinate indices and reference values of the nodes (bound to a system: call after every
        ``mbs.Assemble``; with a given layout, that layout's)."""
        c = FlightCoordinates.of_system(self.ks) if self._system else self.layout
        if (c.drum >= 0) != self.tether:
            raise ValueError(f"FlightLoads: tether={self.tether} but the coordinate layout has "
                             f"{'a' if c.drum >= 0 else 'no'} drum")
        self.layout = c
        idx = {name: getattr(c, name) for name in BLOCKS}
        idx.update(ode1=c.ode1, n_aero=self.n_aero, control=int(self.control), N=self.N, tether=int(self.tether))
        #: the ODE2 indices of the coordinates the flight loads act on (the flight_loads object's)
        self.coordinates = c.indices
        nl = len(self.coordinates)
        self._pack(c.refs, idx, nl)
        self.n_ode2 = c.n_ode2
        self.i_ode1 = c.ode1
        self._dY = np.zeros((nl + self.n_ode1, 2 * nl + self.n_ode1))
        self._trip = np.zeros(((nl + self.n_ode1) ** 2, 3))
        self._bound = True
        if self._system:
            self._sd = self.ks.mbs.systemData
            self._pre = self._pre_newton_closure()

    # -- one pass ------------------------------------------------------------------------------------------
    def _run(self, t: float, q, qt, x, ws) -> None:
        """The pass into the work buffer ``ws``: compiled throughout, or with the Python parts (callable
        schedule, function wind) evaluated around it."""
        if self._callables is not None:
            pitch, tension = self._callables
            inp = self._inputs
            inp[INP.roll], inp[INP.pitch], inp[INP.yaw], inp[INP.tension] = 0.0, float(pitch(t)), 0.0, float(tension(t))
        table = self.schedule.table
        if self._python_wind:
            load_pass(t, q, qt, x, self._ints, self._F, self._wc, table, self._W, KINEMATICS_ONLY, ws)
            self._W[:] = self.wind.velocity(t, ws[POINTS:POINTS + 30].reshape(10, 3).copy())
            status = load_pass(t, q, qt, x, self._ints, self._F, self._wc, table, self._W, WIND_GIVEN, ws)
        else:
            status = load_pass(t, q, qt, x, self._ints, self._F, self._wc, table, self._W, WIND_FROM_TABLE, ws)
        if status != WIND_OK:
            self._raise(status, t, ws)

    def _raise(self, status: int, t: float, ws) -> None:
        if status == WIND_OUTSIDE_GUSTS:
            self.wind.gust(t)                    # raises the wind's own ValueError naming t outside the flight's
            first, rows = int(self._wp[8]), len(self._wc)
            t0, h = self._wp[5], self._wp[6]
            raise ValueError(f"wind gust: time t = {float(t)!r} s is outside the loads' gust window "
                             f"[{t0 + first * h:g}, {t0 + (first + rows) * h:g}] s; give them the window with "
                             f"FlightLoads.set_wind_table(*wind.window(t_a, t_b))")
        z = ws[POINTS:POINTS + 30].reshape(10, 3)[:, 2]
        bad = z[~(z > 0)]
        raise ValueError(f"wind shear: height z = {float(bad[0]) if bad.size else float('nan')!r} m is not above "
                         f"the ground (z must be > 0)")

    def _result(self, ws) -> LoadPass:
        """The LoadPass of a work buffer ``ws`` (L,), or of a stack of them (n, L): then every field has a leading
        sample axis and the scalars are (n,) arrays."""
        v = WORK.views(np.array(ws, dtype=float), **self._dims)          # views of one copy
        one = v["r_f"].ndim == 1

        def scalar(a):
            return float(a) if one else a

        lp = LoadPass(r_f=v["r_f"], A_f=v["A_f"], v_f=v["v_f"], omega_f=v["omega_f"], torque=v["torque"],
                      rates=v["rates"][..., :self.n_ode1], generalised_forces=v["gen"],
                      roll_d=scalar(v["attitude_d"][..., 0]), theta_d=scalar(v["attitude_d"][..., 1]),
                      yaw_d=scalar(v["attitude_d"][..., 2]), winch_force=scalar(v["winch_force"]))
        if self.aero:
            lp.points, lp.wind_points, lp.point_velocities = v["points"], v["wind_points"], v["point_velocities"]
            lp.aero = AeroResult(v["force"], v["state_rate"], v["alpha_qc"], v["C_L"], v["lift"], v["drag"], v["C_D"],
                                 v["airspeed"])
            lp.point_forces, lp.body_force, lp.aero_torque = v["force"], v["body_force"], v["aero_torque"]
        if self.control:
            lp.tau_f, lp.xi_t, lp.C_da, lp.tau_demand = v["tau_f"], v["xi_t"], v["C_da"], v["tau_demand"]
        if self.control_surfaces is not None:
            lp.deflections = v["deflections"]
            lp.effectiveness = v["B_columns"].swapaxes(-1, -2)
        if self.tether:
            lp.tension, lp.drum_force, lp.stretch = (scalar(v[k]) for k in ("tension", "drum_force", "stretch"))
            lp.stretch_rate, lp.s, lp.s_t = (scalar(v[k]) for k in ("stretch_rate", "s", "s_t"))
            lp.tether_force, lp.r_com, lp.v_com = v["tether_force"], v["r_com"], v["v_com"]
        return lp

    def control_demand(self) -> tuple[np.ndarray, np.ndarray]:
        """(tau_c (3,), B (3, 5)) of the latest pass (copies): the attitude controller's demand (F_f) and the
        control-effectiveness matrix (surfaces mode), what the control allocation needs each control step."""
        return self._w["tau_demand"].copy(), self._w["B_columns"].T.copy()

    def set_deflections(self, t0: float, dt: float, delta0, delta1, integrate: bool = True) -> None:
        """Surfaces mode: the deflections over the control step (t0, t0 + dt), linear from delta0 to delta1 (rad,
        :data:`kite_exudyn.params.SURFACE_NAMES` order); the passes read them from the packed table. ``integrate``
        False holds the PID's integral over the step (conditional-integration anti-windup)."""
        f = self._flap_fields
        f["t0"][...], f["dt"][...] = t0, dt
        f["delta0"][:] = delta0
        f["delta1"][:] = delta1
        f["gate"][...] = 1.0 if integrate else 0.0

    def set_corrections(self, pitch_rad: float, tension_N: float, bounds, roll_rad: float = 0.0) -> None:
        """A tracking loop's corrections, added to the scheduled roll, pitch and winch force from now on (the kernel
        saturates pitch and force to ``bounds`` = (pitch_min, pitch_max, T_min, T_max); the caller bounds the roll);
        between two calls they are held. Written into the packed inputs (no Python per residual)."""
        if self._callables is not None:
            raise ValueError("set_corrections: the schedule is given as Python callables; correct those instead")
        inp = self._inputs
        inp[INP.mode], inp[INP.roll], inp[INP.pitch], inp[INP.tension] = 2.0, roll_rad, pitch_rad, tension_N
        inp[INP.pitch_min], inp[INP.pitch_max], inp[INP.tension_min], inp[INP.tension_max] = bounds

    def last_tether_length(self) -> float:
        """Paid-out tether length s (m) of the latest pass (the drum coordinate)."""
        return float(self._w["s"])

    def last_fuselage(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r_f, v_f, omega_f) of the latest pass (copies): the cheap part of :meth:`last_pass`."""
        return self._w["r_f"].copy(), self._w["v_f"].copy(), self._w["omega_f"].copy()

    def snapshot(self) -> np.ndarray:
        """A copy of the latest pass's work buffer (cheap: one array copy); :meth:`passes` unpacks a stack."""
        return self._ws.copy()

    def passes(self, snapshots) -> LoadPass:
        """passes(snapshots (n, L)) -> LoadPass whose fields carry a leading sample axis (n, ...)."""
        return self._result(np.asarray(snapshots))

    def _x(self, x):
        return np.asarray(x, float) if self.n_ode1 else np.zeros(1)

    def evaluate(self, t: float, q, qt, x) -> LoadPass:
        """evaluate(t, q, q_t, x) -> LoadPass: every load and rate at the coordinates (q, q_t, x) (Exudyn's
        ODE2 coordinates, their rates, the ODE1 coordinates) and time t (s). Does not touch Exudyn."""
        if not self._bound:
            self.bind()
        ws = np.zeros_like(self._ws)
        self._run(float(t), np.asarray(q, float), np.asarray(qt, float), self._x(x), ws)
        return self._result(ws)

    def forces(self, t: float, q, qt, x) -> tuple[np.ndarray, np.ndarray]:
        """forces(t, q, q_t, x) -> (generalised forces (nl,) on :attr:`coordinates`, ODE1 rates (n1,)): the
        loads Exudyn needs, without unpacking the rest; views of the latest-pass buffer, valid until the next
        pass (copy to keep). Does not touch Exudyn."""
        if not self._bound:
            self.bind()
        self._run(float(t), np.asarray(q, float), np.asarray(qt, float), self._x(x), self._ws)
        return self._gen, self._rates[:self.n_ode1]

    # -- Exudyn side ---------------------------------------------------------------------------------------
    def _require_system(self, what: str) -> None:
        if not self._system:
            raise RuntimeError(f"FlightLoads.{what}: these loads are not bound to an Exudyn system (made on a given "
                               f"coordinate layout: evaluate and forces only)")

    def _state(self, configuration=None):
        sd = self._sd
        if configuration is None:
            return (sd.GetODE2Coordinates(copy=False), sd.GetODE2Coordinates_t(copy=False),
                    sd.GetODE1Coordinates(copy=False) if self.n_ode1 else self._rates)
        return (np.asarray(sd.GetODE2Coordinates(configuration=configuration)),
                np.asarray(sd.GetODE2Coordinates_t(configuration=configuration)),
                np.asarray(sd.GetODE1Coordinates(configuration=configuration)) if self.n_ode1 else np.zeros(1))

    def _write(self) -> None:
        """Write the last pass into the Exudyn items: two plain parameters (none after :meth:`detach`)."""
        if not self.writes:
            return
        mbs = self.ks.mbs
        mbs.SetObjectParameter(self.ks.obj_flight_loads, "forceVector", self._gen)
        if self.n_ode1:
            mbs.SetObjectParameter(self.ks.obj_ode1, "rhsVector", self._rates)

    def apply(self, t: float | None = None, configuration=None) -> LoadPass:
        """Evaluate at the system's state (``configuration``: Exudyn's ConfigurationType, default Current)
        and time t (default: the system's time) and write the loads into their items; call before every
        solve (the pre-Newton function does not run for the initial accelerations)."""
        self._require_system("apply")
        if not self._bound:
            self.bind()
        if t is None:
            t = float(self._sd.GetTime())
        q, qt, x = self._state(configuration)
        self._run(float(t), q, qt, x, self._ws)
        self._write()
        return self._result(self._ws)

    def last_pass(self) -> LoadPass:
        """The pass of the latest Newton residual (after a converged step: at the converged state)."""
        return self._result(self._ws)

    def pre_newton_function(self, mbs, t, newton_it, discontinuous_it) -> None:
        """The pre-Newton residual function :meth:`install` registers (one pass at Exudyn's current state, its
        loads written into the items); public so that a caller may wrap it (e.g. to time it)."""
        self._pre(t, newton_it)

    def _pre_newton_closure(self):
        """The body of :meth:`pre_newton_function` with everything it reads bound once (made by :meth:`bind`):
        per residual one compiled pass and two parameter writes, and the Python around them kept to a few
        lookups. The coordinates are read as views of Exudyn's own vectors (``copy=False``), fetched again at
        each step's first residual (Newton iteration 0, or a new time) and reused by the step's other
        residuals: Exudyn updates those vectors in place during a step's Newton iterations."""
        sd, mbs = self._sd, self.ks.mbs
        get_q, get_qt, get_x = sd.GetODE2Coordinates, sd.GetODE2Coordinates_t, sd.GetODE1Coordinates
        set_parameter, counters = mbs.SetObjectParameter, self.counters
        obj_loads, obj_ode1, gen, rates = self.ks.obj_flight_loads, self.ks.obj_ode1, self._gen, self._rates
        n1 = self.n_ode1
        tail = (self._ints, self._F, self._wc, self.schedule.table, self._W, WIND_FROM_TABLE, self._ws)
        compiled = self._callables is None and not self._python_wind
        views = {"t": None, "state": None}

        def pre(t, newton_it):
            if newton_it == 0 or t != views["t"] or views["state"] is None:
                views["t"] = t
                views["state"] = (get_q(copy=False), get_qt(copy=False), get_x(copy=False) if n1 else rates)
            q, qt, x = views["state"]
            if compiled:
                status = load_pass(t, q, qt, x, *tail)
                if status != WIND_OK:
                    self._raise(status, t, self._ws)
            else:
                self._run(t, q, qt, x, self._ws)
            if self.writes:
                set_parameter(obj_loads, "forceVector", gen)
                if n1:
                    set_parameter(obj_ode1, "rhsVector", rates)
            counters["residuals"] += 1

        return pre

    def jacobian_triplets(self, t: float, q, qt, x, f2: float, f2t: float, f1: float) -> np.ndarray:
        """(nnz, 3) triplets (row, column, value) of the loads' Newton-Jacobian terms at (q, q_t, x), scaled
        by Exudyn's factors (module docstring)."""
        if not self._bound:
            self.bind()
        q, qt, x = np.array(q, float), np.array(qt, float), np.array(self._x(x))
        ws = np.zeros_like(self._ws)
        if self._python_wind or self._callables is not None:
            self._fd_python(float(t), q, qt, x, ws)
        else:
            fd_load_jacobian(float(t), q, qt, x, self._ints, self._F, self._wc, self.schedule.table, self._W, ws,
                             self.coordinates, self._dY)
        k = assemble_jacobian(self._dY, self.coordinates, self.n_ode2 + self.i_ode1, self.n_ode1, float(f2),
                              float(f2t), float(f1), self._trip)
        return self._trip[:k]

    def _fd_python(self, t, q, qt, x, ws) -> None:
        """:func:`fd_load_jacobian` with the Python parts in the pass (same steps, same differences)."""
        loc, nl, n1 = self.coordinates, len(self.coordinates), self.n_ode1
        v = WORK.views(ws, **self._dims)
        arrs = [q, qt, x]
        for j in range(2 * nl + n1):
            a, g = (0, loc[j]) if j < nl else (1, loc[j - nl]) if j < 2 * nl else (2, self.i_ode1 + j - 2 * nl)
            z = arrs[a][g]
            h = 1e-6 * max(1.0, abs(z))
            ys = []
            for sgn in (1.0, -1.0):
                arrs[a][g] = z + sgn * h
                self._run(t, *arrs, ws)
                ys.append(np.concatenate([v["gen"], v["rates"][:n1]]))
            arrs[a][g] = z
            self._dY[:, j] = (ys[0] - ys[1]) / (2.0 * h)

    def jacobian_function(self, mbs, t, f2, f2t, f1):
        """The system-Jacobian function :meth:`install` registers (the loads' terms at Exudyn's current state,
        as a sparse MatrixContainer); public so that a caller may wrap it (e.g. to time it)."""
        exu = load_exudyn()
        q, qt, x = self._state()
        trip = self.jacobian_triplets(t, q, qt, x, f2, f2t, f1)
        self.counters["jacobians"] += 1
        mc = exu.MatrixContainer()
        n = self.n_ode2 + self._sd.ODE1Size() + self._sd.AEsize()
        mc.SetWithSparseMatrix(trip, n, n, useDenseMatrix=False)
        return mc

    def install(self) -> None:
        """Bind, register the pre-Newton and Jacobian functions and set Exudyn's settings for them."""
        self._require_system("install")
        ks = self.ks
        self.bind()
        ks.mbs.SetPreNewtonResidualUserFunction(self.pre_newton_function)
        ks.mbs.SetSystemJacobianUserFunction(self.jacobian_function)
        ti = ks.simulation_settings.timeIntegration
        ti.newton.numericalDifferentiation.doSystemWideDifferentiation = False
        ti.computeLoadsJacobian = 0
        self.apply()

    def detach(self) -> None:
        """Unregister the pre-Newton and Jacobian functions, zero the loads in the items and stop writing them
        (:attr:`writes` False): for another load path on the same items (the tests' reference path), which
        then evaluates the loads with :meth:`forces`."""
        self._require_system("detach")
        ks, mbs = self.ks, self.ks.mbs
        self.bind()
        self.writes = False
        mbs.SetPreNewtonResidualUserFunction(0)
        mbs.SetSystemJacobianUserFunction(0)
        mbs.SetObjectParameter(ks.obj_flight_loads, "forceVector", np.zeros(len(self.coordinates)))
        if self.n_ode1:
            mbs.SetObjectParameter(ks.obj_ode1, "rhsVector", np.zeros(self.n_ode1))
