"""Whole-aircraft aerodynamics: force and moment coefficients polynomial in alpha (Malz et al. 2019).

Entry points: :func:`coefficients` (the six coefficients of one state; the law, compiled), :func:`body_loads`
(force and moment at the centre of mass in body axes from the air-relative velocity and the body rates;
compiled), :func:`coefficient_table` (a :class:`~kite_exudyn.params.Derivatives` section as the (6, 9, 3) array
the laws take), :func:`air_angles`, :func:`trimmed_coefficients` (the trimmed polar the planner's point mass is
identified from), :class:`DerivativeLoads` (a numpy front end for scripts and checks).

The model ([Malz 2019]: E. C. Malz, J. Koenemann, S. Sieberling, S. Gros, "A reference model for airborne wind
energy systems for optimization and control", Renewable Energy 140 (2019) 1004-1011; the numbers in
``models/ampyx_ap2.toml`` are read from awebox's ``awebox/opts/kite_data/ampyx_data.py``, which ships the same
AP2 model): in body axes x forward, y right (starboard), z down, each coefficient C of (CX, CY, CZ, Cl, Cm, Cn)
is a sum over the inputs u_j = (1, alpha, beta, p^, q^, r^, delta_a, delta_e, delta_r):

    C = sum_j u_j (c_j0 + c_j1 alpha + c_j2 alpha^2)

with alpha = atan2(u_z, u_x) and beta = asin(u_y / V) of the aircraft's velocity relative to the air u (body
axes, V = |u|), the non-dimensional rates p^ = p b / 2V, q^ = q c / 2V, r^ = r b / 2V of the body rates
(p, q, r), and the deflections in rad (aileron: positive rolls left, Cl_aileron < 0; elevator: trailing edge
down positive, Cm_elevator < 0; rudder: positive gives side force to the right, CY_rudder > 0, and yaws left,
Cn_rudder < 0). The loads at the centre of mass:

    F = q_bar S (CX, CY, CZ),   M = q_bar S (b Cl, c Cm, b Cn),   q_bar = rho V^2 / 2.

With this beta the model's static signs are the stable ones: CY_beta < 0 (side force against the sideslip),
Cn_beta > 0 (weathercock), Cl_beta < 0 (dihedral effect), Cm_alpha < 0. (awebox defines its sideslip from the
flow velocity in its own body frame and so flips the sign of beta before applying the same table.)

No Exudyn. The laws take plain floats and the table as a C-contiguous float64 array, so the compiled flight pass
can call them (:mod:`kite_exudyn.compiled`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .compiled import jit
from .params import DERIVATIVE_COEFFICIENTS, DERIVATIVE_INPUTS, Derivatives

__all__ = ["coefficients", "body_loads", "coefficient_table", "air_angles", "trimmed_coefficients", "DerivativeLoads",
           "V_MIN_M_S",
           "COEFFICIENTS", "INPUTS"]

COEFFICIENTS = DERIVATIVE_COEFFICIENTS
INPUTS = DERIVATIVE_INPUTS

#: floor of the airspeed in the rate non-dimensionalisation and the angles (m/s): keeps them finite at rest
V_MIN_M_S = 0.1


def coefficient_table(derivatives: Derivatives) -> np.ndarray:
    """The section's polynomials as a (6, 9, 3) float64 array: [coefficient, input, power of alpha]."""
    return np.ascontiguousarray(np.array(derivatives.coefficient_table(), dtype=np.float64))


@jit
def _term(table, i, j, a, a2):
    """The polynomial c0 + c1 alpha + c2 alpha^2 of coefficient i by input j."""
    return table[i, j, 0] + table[i, j, 1] * a + table[i, j, 2] * a2


@jit
def coefficients(table, alpha, beta, p_hat, q_hat, r_hat, aileron, elevator, rudder):
    """coefficients(table, alpha, beta, p^, q^, r^, delta_a, delta_e, delta_r) -> (CX, CY, CZ, Cl, Cm, Cn).

    ``table`` is :func:`coefficient_table`'s (6, 9, 3) array; angles and deflections in rad, rates
    non-dimensional (p b / 2V, q c / 2V, r b / 2V).
    """
    a = float(alpha)
    a2 = a * a
    u1, u2, u3, u4, u5 = a, float(beta), float(p_hat), float(q_hat), float(r_hat)
    u6, u7, u8 = float(aileron), float(elevator), float(rudder)
    out = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for i in range(6):
        out[i] = (_term(table, i, 0, a, a2) + u1 * _term(table, i, 1, a, a2) + u2 * _term(table, i, 2, a, a2)
                  + u3 * _term(table, i, 3, a, a2) + u4 * _term(table, i, 4, a, a2) + u5 * _term(table, i, 5, a, a2)
                  + u6 * _term(table, i, 6, a, a2) + u7 * _term(table, i, 7, a, a2) + u8 * _term(table, i, 8, a, a2))
    return out[0], out[1], out[2], out[3], out[4], out[5]


@jit
def air_angles(ux, uy, uz):
    """air_angles(u_x, u_y, u_z) -> (V, alpha, beta) of the air-relative velocity in body axes (m/s, rad, rad).

    alpha = atan2(u_z, u_x), beta = asin(u_y / V); V floored at :data:`V_MIN_M_S` in the quotient.
    """
    V = math.sqrt(ux * ux + uy * uy + uz * uz)
    Vs = max(V, V_MIN_M_S)
    s = max(-1.0, min(1.0, uy / Vs))
    return V, math.atan2(uz, ux), math.asin(s)


@jit
def body_loads(table, S, b, c, rho, ux, uy, uz, p, q, r, aileron, elevator, rudder):
    """body_loads(table, S, b, c, rho, u_x, u_y, u_z, p, q, r, delta_a, delta_e, delta_r)
    -> (F (3), M (3), V, alpha, beta).

    Force (N) and moment about the centre of mass (N m) in body axes (x forward, y right, z down) of the aircraft
    moving with velocity u (m/s) relative to the air and rotating at (p, q, r) (rad/s), both in body axes.
    """
    V, alpha, beta = air_angles(ux, uy, uz)
    Vs = max(V, V_MIN_M_S)
    CX, CY, CZ, Cl, Cm, Cn = coefficients(table, alpha, beta, p * b / (2.0 * Vs), q * c / (2.0 * Vs),
                                          r * b / (2.0 * Vs), aileron, elevator, rudder)
    qS = 0.5 * rho * V * V * S
    return (qS * CX, qS * CY, qS * CZ), (qS * b * Cl, qS * c * Cm, qS * b * Cn), V, alpha, beta


@jit
def trimmed_coefficients(table, alpha):
    """trimmed_coefficients(table, alpha) -> (C_L, C_D, delta_e): lift and drag coefficients (wind axes) of the
    aircraft in steady straight flight at angle of attack ``alpha`` (rad; beta, rates, aileron and rudder zero)
    with the elevator that zeroes the pitching moment. C_m is linear in delta_e, C_m = A + B delta_e with A the
    (1, alpha) terms and B the elevator polynomial, so delta_e = -A / B; then with (CX, CZ) in body axes (x
    forward, z down): C_L = CX sin(alpha) - CZ cos(alpha), C_D = -CX cos(alpha) - CZ sin(alpha)."""
    a = float(alpha)
    a2 = a * a
    A = _term(table, 4, 0, a, a2) + a * _term(table, 4, 1, a, a2)
    B = _term(table, 4, 7, a, a2)
    de = -A / B
    CX, _, CZ, _, _, _ = coefficients(table, a, 0.0, 0.0, 0.0, 0.0, 0.0, de, 0.0)
    sa, ca = math.sin(a), math.cos(a)
    return CX * sa - CZ * ca, -CX * ca - CZ * sa, de


@dataclass(frozen=True)
class DerivativeLoads:
    """The derivative model of one aircraft, as numpy front end of the compiled laws.

    ``DerivativeLoads.from_section(model.derivatives)``; then ``loads.coefficients(alpha, beta, p^, q^, r^,
    delta_a, delta_e, delta_r)`` (arrays broadcast) and ``loads.body(u_body, omega_body, deltas, rho)``.
    """

    table: np.ndarray
    area_m2: float
    span_m: float
    chord_m: float

    @classmethod
    def from_section(cls, d: Derivatives) -> "DerivativeLoads":
        return cls(coefficient_table(d), d.reference_area_m2, d.reference_span_m, d.reference_chord_m)

    def coefficients(self, alpha, beta=0.0, p_hat=0.0, q_hat=0.0, r_hat=0.0, aileron=0.0, elevator=0.0,
                     rudder=0.0) -> np.ndarray:
        """The six coefficients, shape (..., 6), for broadcast arrays of the inputs."""
        args = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                     (alpha, beta, p_hat, q_hat, r_hat, aileron, elevator, rudder)))
        out = np.empty(args[0].shape + (6,))
        for k in np.ndindex(args[0].shape):
            out[k] = coefficients(self.table, *(float(a[k]) for a in args))
        return out

    def body(self, u_body_m_s, omega_body_rad_s, deflections_rad, rho_kg_m3: float):
        """(force N (n, 3), moment N m (n, 3), airspeed m/s (n,), alpha rad (n,), beta rad (n,)) for rows of the
        air-relative velocity, the body rates and the (aileron, elevator, rudder) deflections."""
        u = np.atleast_2d(np.asarray(u_body_m_s, dtype=float))
        w = np.broadcast_to(np.atleast_2d(np.asarray(omega_body_rad_s, dtype=float)), u.shape)
        dl = np.broadcast_to(np.atleast_2d(np.asarray(deflections_rad, dtype=float)), u.shape)
        F, M, V, al, be = (np.empty((len(u), 3)), np.empty((len(u), 3)), np.empty(len(u)), np.empty(len(u)),
                           np.empty(len(u)))
        for k in range(len(u)):
            F[k], M[k], V[k], al[k], be[k] = body_loads(self.table, self.area_m2, self.span_m, self.chord_m,
                                                        float(rho_kg_m3), *map(float, u[k]), *map(float, w[k]),
                                                        *map(float, dl[k]))
        return F, M, V, al, be
