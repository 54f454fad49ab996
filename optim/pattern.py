"""The constraints of a pumping pattern as data: :class:`Pattern` (inputs, bounds, scales, cyclic tolerances,
terminal box) and its :class:`PathConstraint` rows, for the one SCP of :mod:`optim.scp` and the problem of
:mod:`optim.problem`. :func:`planar_pattern` is the paper's planar cycle (SPEC §7); the 3-D crosswind cycle is
:func:`optim.crosswind.crosswind_pattern`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .pointmass import PointMassModel, trim

__all__ = ["PathConstraint", "Pattern", "planar_pattern"]


@dataclass(frozen=True)
class PathConstraint:
    """lo <= g(x, u) <= hi at every collocation point: a nonconvex row of the pattern, buffered in the SCP.

    ``law(x, u)`` is the pointwise law (:mod:`optim.pointmass` style), depending on the states ``states`` and,
    if ``input`` is not None, on that input; or, with ``state`` set (law None), g is that state itself
    (linear: exact in the QP, no curvature). ``buffer_unit``: the size of one unit of its buffer (m; None: the
    SCP's ``alpha_scale_rad``, for angles); ``tolerance``: the unit of its violation in ``max_violation``; ``rest_input``: at t = 0, at rest, g equals
    that input (alpha = theta), checked too (the paper's problem, not the periodic one).
    """

    name: str
    lo: float
    hi: float
    tolerance: float
    buffer_unit: float | None = None
    law: Callable | None = None
    states: tuple = ()
    input: int | None = None
    state: int | None = None
    rest_input: int | None = None

    @property
    def linear(self) -> bool:
        return self.law is None

    def excess(self, g):
        """Per-point excess over the bounds (g's unit, 0 inside)."""
        return np.maximum(0.0, g - self.hi) + np.maximum(0.0, self.lo - g)

    def violation(self, g) -> float:
        """Largest excess (g's unit, 0 inside)."""
        return float(max(0.0, np.max(g) - self.hi, self.lo - np.min(g)))


@dataclass(frozen=True)
class Pattern:
    """The constraints of one pumping pattern as data (the SCP of :mod:`optim.scp` takes them, for every pattern).

    dynamics: the point-mass laws (``rhs``, ``alpha``, ``radial_power``, ``jacobian``, ``hessian``, ``x0``,
        ``nx``, ``nu``): a :class:`~optim.pointmass.PointMassModel` (planar) or a
        :class:`~optim.pointmass3d.PointMass3D`.
    input_names, position_names: names of the inputs (theta first, the tension last) and of the position
        states (the history's keys carry units: ``theta_rad``, ``y_m``).
    input_lo, input_hi: input bounds; input_scale: a unit of du (half the input range);
        state_scale: a unit of dx (m, m/s).
    cyclic_tol: |u(t1) - u(0)| per input; input_tolerance, bound_tolerance: the violation units of the cyclic
        rows and of the bounds per input.
    terminal_tol: the terminal box's half widths about the initial position (m).
    path: the :class:`PathConstraint` rows (alpha first).
    rest_inputs: the inputs held by the paper's equilibrium guess (the trim).
    pitch_rate_max_rad_s: |theta_k+1 - theta_k| / dt bound (None: none); reports_pitch_rate: the
        ``pitch_rate`` violation group exists (the planar problem's).
    name: 'planar' | 'crosswind' (the iteration records of other patterns than planar carry it).
    """

    dynamics: object
    input_names: tuple
    position_names: tuple
    input_lo: np.ndarray
    input_hi: np.ndarray
    input_scale: np.ndarray
    state_scale: np.ndarray
    cyclic_tol: np.ndarray
    input_tolerance: tuple
    bound_tolerance: tuple
    terminal_tol: np.ndarray
    path: tuple
    rest_inputs: np.ndarray
    alpha_max_rad: float
    pitch_rate_max_rad_s: float | None = None
    reports_pitch_rate: bool = False
    name: str = "planar"

    @property
    def curved(self) -> tuple:
        """The path rows with curvature (nonlinear laws): their multipliers enter the reduced Hessian."""
        return tuple(c for c in self.path if not c.linear)

    def project(self, U, duration_s: float, periodic: bool = False) -> np.ndarray:
        """U meeting every linear input constraint: the bounds, |theta(0)| <= alpha_max (at rest alpha = theta),
        the last node within the cyclic tolerance of the first (``periodic``: equal to it, no bound on theta(0)),
        and the pitch-rate bound if any."""
        U = np.array(U, dtype=float)
        for k in range(U.shape[1]):
            U[:, k] = np.clip(U[:, k], self.input_lo[k], self.input_hi[k])
        if periodic:
            U[-1] = U[0]
            return U
        U[0, 0] = np.clip(U[0, 0], -self.alpha_max_rad, self.alpha_max_rad)
        for k in range(U.shape[1]):
            U[-1, k] = np.clip(U[-1, k], U[0, k] - self.cyclic_tol[k], U[0, k] + self.cyclic_tol[k])
        rate = self.pitch_rate_max_rad_s
        if rate is not None:
            # the pitch-rate bound: clip each step forward from theta(0), the last node into the cyclic tolerance,
            # then backward from it (the two chains meet: the box is convex and theta(0) itself is feasible)
            d = rate * duration_s / (len(U) - 1)
            for k in range(1, len(U)):
                U[k, 0] = np.clip(U[k, 0], U[k - 1, 0] - d, U[k - 1, 0] + d)
            U[-1, 0] = np.clip(U[-1, 0], U[0, 0] - self.cyclic_tol[0], U[0, 0] + self.cyclic_tol[0])
            for k in range(len(U) - 2, 0, -1):
                U[k, 0] = np.clip(U[k, 0], U[k + 1, 0] - d, U[k + 1, 0] + d)
        return U


def planar_pattern(pm: PointMassModel) -> Pattern:
    """The paper's planar pumping cycle (SPEC §7) as a :class:`Pattern` (module docstring)."""
    tr = trim(pm)
    return Pattern(
        dynamics=pm, input_names=("theta_rad", "tension_N"), position_names=("y_m", "z_m"),
        input_lo=np.array([pm.theta_min_rad, pm.tension_min_N]), input_hi=np.array([pm.theta_max_rad, pm.tension_max_N]),
        input_scale=np.array([max(pm.theta_max_rad - pm.theta_min_rad, 1e-3) / 2,
                              max(pm.tension_max_N - pm.tension_min_N, 1.0) / 2]),
        state_scale=np.array([10.0, 10.0, 2.0, 2.0]),
        cyclic_tol=np.array([pm.cyclic_theta_tol_rad, pm.cyclic_tension_tol_N]),
        input_tolerance=(1e-3, 1e-2), bound_tolerance=(1e-6, 1e-4),
        terminal_tol=np.array([pm.terminal_y_tol_m, pm.terminal_z_tol_m]),
        path=(PathConstraint("alpha", -pm.alpha_max_rad, pm.alpha_max_rad, 1e-3, law=pm.alpha,
                             states=tuple(range(4)), input=0, rest_input=0),),
        rest_inputs=np.array([tr.theta_rad, tr.tension_N]), alpha_max_rad=pm.alpha_max_rad,
        pitch_rate_max_rad_s=pm.pitch_rate_max_rad_s, reports_pitch_rate=True, name="planar")
