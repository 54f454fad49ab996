"""Surfaces-mode actuation in a flight: once per control step, the DCM PID's demand -> allocation -> servos.

Entry points: :class:`SurfaceActuation` (``SurfaceActuation(flight_loads, model, step_s)``; ``step(t)`` after every
converged integrator step, ``sample()`` the channel values, ``summary()`` the flight's figures).

No Exudyn calls: it reads the latest load pass (:meth:`kite_exudyn.flight.loads.FlightLoads.control_demand`: the demand
tau_c and the control-effectiveness matrix B at the converged state) and writes the next control step's
deflections into the pass's table (:meth:`kite_exudyn.flight.loads.FlightLoads.set_deflections`). Per control step T:

1. delta_c = the constrained allocation (:class:`kite_exudyn.allocation.ControlAllocator`, DAQP, warm-started) of
   tau_c with B, the travel and the rate limit r_max T about the previous command (Härkegård 2004's rate
   constraint on the command sequence);
2. the servos: delta(t_k + T) = :func:`kite_exudyn.control_surfaces.servo_law` (first-order lag toward delta_c,
   exact over T with the command held, change clipped to r_max T, result clipped to the travel);
3. the passes of the next step see delta linear in t from delta(t_k) to delta(t_k + T), so the deflection rate
   is constant over the step and never exceeds r_max;
4. anti-windup by conditional integration: while the step's allocation is saturated the PID's integral holds
   (its rate is zeroed in the load pass for that step).

The allocation is timed (``time.perf_counter`` around the call; not ``time.thread_time``, a system call that
costs milliseconds on this sandboxed machine) and counted: saturated steps (a bound active),
per-axis unmet demand (|B delta_c - tau_c|_i > 1 % of |tau_c|), and fallbacks to the clipped pseudo-inverse.
"""

from __future__ import annotations

import time

import numpy as np

from .allocation import ControlAllocator
from .params import SURFACE_NAMES

__all__ = ["SurfaceActuation", "AXES"]

#: the body axes of the moments (tau_c components), F_f: f1 pitch, f2 roll, f3 yaw
AXES = ("f1", "f2", "f3")


class SurfaceActuation:
    """The control-step function of the surfaces mode (module docstring), bound to a flight's loads."""

    def __init__(self, flight_loads, model, step_s: float):
        self.fl = flight_loads
        self.surfaces = flight_loads.control_surfaces
        if self.surfaces is None:
            raise ValueError('control.actuation: "surfaces" needs a flight built with aero and control')
        self.allocator = ControlAllocator.from_model(model)
        self.dt = self.surfaces.control_step_s
        self.stride = max(1, int(round(self.dt / step_s)))
        self.command = np.zeros(5)
        self.delta = np.zeros(5)
        self.rate = np.zeros(5)
        self.residual = np.zeros(3)
        self.saturated = False
        self.steps = 0
        self.n_saturated = 0
        self.n_axis_unmet = np.zeros(3, dtype=int)
        self.max_residual = 0.0
        self.times_s: list[float] = []           # wall time of each allocation call (s)
        self.fl.set_deflections(0.0, self.dt, self.delta, self.delta)

    def step(self, k: int, t: float) -> None:
        """After integrator step k (the converged state at t = k h): allocate and move the servos every
        ``stride`` steps (k = 0 before the first step)."""
        if k % self.stride:
            return
        tau_c, B = self.fl.control_demand()
        t0 = time.perf_counter()
        a = self.allocator.allocate(B, tau_c, self.command)
        self.times_s.append(time.perf_counter() - t0)
        new = self.surfaces.servo_step(self.delta, a.delta, self.dt)
        self.fl.set_deflections(t, self.dt, self.delta, new, integrate=not a.saturated)
        self.rate = (new - self.delta) / self.dt
        self.delta, self.command, self.residual, self.saturated = new, a.delta, a.residual, a.saturated
        self.steps += 1
        self.n_saturated += int(a.saturated)
        self.n_axis_unmet += np.abs(a.residual) > 0.01 * np.linalg.norm(tau_c)
        self.max_residual = max(self.max_residual, float(np.linalg.norm(a.residual)))

    def save(self) -> dict:
        """JSON-able state for a checkpoint (``Flight.extra_states``): command, deflection, rate, the pass's
        deflection table and the counters."""
        return {"command": self.command.tolist(), "delta": self.delta.tolist(), "rate": self.rate.tolist(),
                "residual": self.residual.tolist(), "saturated": self.saturated, "steps": self.steps,
                "n_saturated": self.n_saturated, "n_axis_unmet": self.n_axis_unmet.tolist(),
                "max_residual": self.max_residual, "flaps": self.fl._flaps.tolist()}

    def load(self, state) -> None:
        """Restore :meth:`save`'s state (a resumed flight goes on with the same servos and command)."""
        if state is None:
            return
        self.command, self.delta, self.rate = (np.array(state[k], float) for k in ("command", "delta", "rate"))
        self.residual = np.array(state["residual"], float)
        self.saturated, self.steps, self.n_saturated = bool(state["saturated"]), int(state["steps"]), int(state["n_saturated"])
        self.n_axis_unmet = np.array(state["n_axis_unmet"], dtype=int)
        self.max_residual = float(state["max_residual"])
        self.fl._flaps[:] = state["flaps"]

    def sample(self) -> dict[str, float]:
        """The channel values in force now: commands and rates of the current control step, its allocation's
        saturation and residual (the deflections themselves come from the load pass)."""
        ch = {}
        for j, name in enumerate(SURFACE_NAMES):
            ch[f"delta_command_{name}_rad"] = self.command[j]
            ch[f"delta_rate_{name}_rad_s"] = self.rate[j]
        for i, ax in enumerate(AXES):
            ch[f"allocation_residual_{ax}_N_m"] = self.residual[i]
        ch["allocation_saturated"] = float(self.saturated)
        return ch

    def summary(self) -> dict:
        """The flight's allocation figures (summary.json ``surfaces``)."""
        n = max(self.steps, 1)
        t = np.array(self.times_s) * 1e6
        return {"control_steps": self.steps, "saturated_fraction": self.n_saturated / n,
                "unmet_fraction_per_axis": {ax: float(self.n_axis_unmet[i] / n) for i, ax in enumerate(AXES)},
                "max_residual_N_m": self.max_residual, "fallbacks": self.allocator.fallbacks,
                "allocation_median_us": float(np.median(t)) if t.size else 0.0,
                "allocation_p99_us": float(np.percentile(t, 99)) if t.size else 0.0}
