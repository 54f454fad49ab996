"""Wind: power-law shear plus seeded Gaussian-process gusts (SPEC §5, paper §V-A).

Entry points: :class:`Wind` (``Wind.from_model(model, seed=0, duration_s=..., gusts=True,
shear=True)``, ``Wind.from_function(f)``; ``wind.velocity(t, positions) -> (N,3)``,
``wind.gust(t) -> (3,)``, ``wind.gust_many(times) -> (M,3)``), :func:`sample_gusts`,
:func:`gaussian_filter_taps`.

Air velocity in F_a (m/s) at a point of height z > 0:

    v_air(t, z) = (0, -U_ref (z / z_ref)^p, 0) + g(t)

(the air moves toward -y). ``g`` has three independent components, each a stationary zero-mean
Gaussian process with the squared-exponential kernel k(tau) = sigma^2 exp(-tau^2 / (2 l^2)).

Sampler (exact, O(n) per tap): white noise w_j ~ N(0, 1) on a grid of step h, filtered by the
Gaussian taps G_m = exp(-(m h)^2 / (2 s^2)), s = l / sqrt(2), normalised so sum G_m^2 = 1, then
scaled by sigma. The autocorrelation of the output at lag n h is sum_m G_m G_(m+n) / sum G_m^2,
which by the Poisson summation formula equals exp(-(n h)^2 / (4 s^2)) = exp(-(n h)^2 / (2 l^2)) up
to an aliasing error of order exp(-pi^2 s^2 / h^2) (below 1e-300 for s = 0.71 s, h = 0.05 s): the SE
kernel, exactly, on the grid. The taps are cut at |m h| <= 8 s (tail < 1e-13). Unlike a Cholesky
factor of the n x n kernel matrix it needs no jitter (the SE kernel matrix is numerically
singular for h << l) and costs O(n · taps), not O(n^3). Between grid nodes the sample is
interpolated by a C^2 cubic spline; its coefficients are precomputed, so ``gust(t)`` is one
index and one Horner step. The grid covers [-margin, duration + margin] with margin = 2 s +
4 l, so a solver evaluating slightly outside [0, duration] stays on sampled wind; beyond it,
a ``ValueError`` names the time. A seeded ``numpy.random.default_rng(seed)`` draws the noise:
the same seed gives bit-identical wind.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .compiled import jit

__all__ = ["Wind", "sample_gusts", "gaussian_filter_taps", "air_velocity_law", "WIND_OK", "WIND_BELOW_GROUND",
           "WIND_OUTSIDE_GUSTS"]

#: status codes of :func:`air_velocity_law`
WIND_OK, WIND_BELOW_GROUND, WIND_OUTSIDE_GUSTS = 0, 1, 2


@jit
def air_velocity_law(t, z, params, coefficients):
    """air_velocity_law(t, z, params, coefficients) -> (v0, v1, v2, status): the air velocity (m/s, F_a) at
    height z (m) and time t (s), the one implementation of the wind field (paper §V-A; module docstring).

    ``params`` = (shear on, U_ref / z_ref^p, p, U_ref, gusts on, t0, h, intervals) and ``coefficients``
    (intervals, 12) the gust spline's dt^3, dt^2, dt, 1 coefficients per axis, as :meth:`Wind.kernel_table`
    gives them. ``status`` is :data:`WIND_OK`, :data:`WIND_BELOW_GROUND` (z <= 0 with shear) or
    :data:`WIND_OUTSIDE_GUSTS` (t outside the sampled gusts); the velocity is then NaN.
    """
    nan = math.nan
    g0 = 0.0
    g1 = 0.0
    g2 = 0.0
    if params[4] != 0.0:                        # gust spline: one interval, Horner in dt
        u = (t - params[5]) / params[6]
        n_int = int(params[7])
        if not (0.0 <= u <= n_int):
            return nan, nan, nan, WIND_OUTSIDE_GUSTS
        i = min(int(u), n_int - 1)
        dt = t - (params[5] + i * params[6])
        c = coefficients[i]
        g0 = ((c[0] * dt + c[3]) * dt + c[6]) * dt + c[9]
        g1 = ((c[1] * dt + c[4]) * dt + c[7]) * dt + c[10]
        g2 = ((c[2] * dt + c[5]) * dt + c[8]) * dt + c[11]
    if params[0] != 0.0:
        if not z > 0.0:
            return nan, nan, nan, WIND_BELOW_GROUND
        speed = params[1] * z ** params[2]
    else:
        speed = params[3]
    return g0, g1 - speed, g2, WIND_OK


def gaussian_filter_taps(step_s: float, time_s: float) -> np.ndarray:
    """gaussian_filter_taps(step_s, time_s) -> taps (2M+1,), unit 2-norm.

    The discrete Gaussian filter exp(-(m h)^2 / (2 s^2)), s = time_s / sqrt(2), whose
    autocorrelation is the SE kernel of characteristic time ``time_s`` (s) on the grid of step ``step_s``.
    """
    s = time_s / math.sqrt(2.0)
    M = int(math.ceil(8.0 * s / step_s))
    m = np.arange(-M, M + 1) * step_s
    G = np.exp(-m * m / (2.0 * s * s))
    return G / math.sqrt(float(np.dot(G, G)))


def sample_gusts(rng: np.random.Generator, n: int, step_s: float, time_s: float, std_m_s: float,
                 axes: int = 3) -> np.ndarray:
    """sample_gusts(rng, n, step_s, time_s, std_m_s, axes=3) -> (n, axes) gust samples (m/s).

    A stationary zero-mean Gaussian process with kernel std^2 exp(-tau^2 / (2 time^2)) on n
    grid points of spacing step_s, independent per axis (see the module docstring).
    """
    G = gaussian_filter_taps(step_s, time_s)
    noise = rng.standard_normal((n + len(G) - 1, axes))
    out = np.empty((n, axes))
    for k in range(axes):
        out[:, k] = np.convolve(noise[:, k], G, mode="valid")
    return std_m_s * out


class Wind:
    """Wind field v_air(t, positions) in F_a (SPEC §5). Build with :meth:`from_model` or :meth:`from_function`.

    Attributes: ``seed`` (int or None), ``gusts`` (bool), ``shear`` (bool), ``reference_speed_m_s``,
    ``reference_height_m``, ``exponent``, ``t_min_s``/``t_max_s`` (range of the gust samples).

    >>> import numpy as np
    >>> from kite_exudyn.params import load_model
    >>> wind = Wind.from_model(load_model(), seed=0, duration_s=10.0, gusts=False)
    >>> print(f"{wind.shear_speed(400.0):.2f} m/s at 400 m")      # 6.15 z^(1/7), toward -y
    14.47 m/s at 400 m
    >>> bool(wind.velocity(0.0, np.array([[0.0, -800.0, 400.0]]))[0, 1] < 0)
    True
    """

    def __init__(self, *, reference_speed_m_s: float = 0.0, reference_height_m: float = 1.0,
                 exponent: float = 0.0, shear: bool = True, gust_times_s=None, gust_samples_m_s=None,
                 seed: int | None = None, function: Callable | None = None):
        self.reference_speed_m_s = float(reference_speed_m_s)
        self.reference_height_m = float(reference_height_m)
        self.exponent = float(exponent)
        self.shear = bool(shear)
        self.seed = seed
        self.function = function
        self._coef_speed = self.reference_speed_m_s / self.reference_height_m ** self.exponent
        self.gusts = gust_samples_m_s is not None
        if self.gusts:
            from scipy.interpolate import CubicSpline
            t = np.asarray(gust_times_s, dtype=float)
            spline = CubicSpline(t, np.asarray(gust_samples_m_s, dtype=float), axis=0, bc_type="not-a-knot")
            self._t0 = float(t[0])
            self._h = float(t[1] - t[0])
            self._n_int = len(t) - 1
            # (n-1, 4, 3): coefficients of dt^3, dt^2, dt, 1 on each interval
            self._c = np.ascontiguousarray(spline.c.transpose(1, 0, 2))
            self.t_min_s, self.t_max_s = float(t[0]), float(t[-1])
            self._grid_t = t
            self._grid_g = np.asarray(gust_samples_m_s, dtype=float)
        else:
            self.t_min_s, self.t_max_s = -math.inf, math.inf

    @classmethod
    def from_model(cls, model, *, seed: int | None = 0, duration_s: float = 40.0, gusts: bool = True,
                   shear: bool = True, margin_s: float | None = None) -> "Wind":
        """Wind.from_model(model, *, seed=0, duration_s=40.0, gusts=True, shear=True, margin_s=None) -> Wind

        ``model.wind`` gives U_ref, z_ref, p, sigma, l and the grid step. ``gusts=False``: no gusts
        (seed unused). ``shear=False``: constant wind U_ref at every height. The gust grid covers
        [-margin, duration + margin], margin default 2 s + 4 l.
        """
        w = model.wind
        kwargs = dict(reference_speed_m_s=w.reference_speed_m_s, reference_height_m=w.reference_height_m,
                      exponent=w.exponent, shear=shear, seed=seed if gusts else None)
        if not gusts or w.gust_std_m_s == 0.0:
            return cls(**kwargs)
        if seed is None:
            raise ValueError("Wind.from_model: gusts need an integer seed (reproducibility), got None")
        margin = 2.0 + 4.0 * w.gust_time_s if margin_s is None else float(margin_s)
        h = w.gust_grid_step_s
        n = int(math.ceil((duration_s + 2 * margin) / h)) + 1
        t = -margin + h * np.arange(n)
        g = sample_gusts(np.random.default_rng(seed), n, h, w.gust_time_s, w.gust_std_m_s)
        return cls(**kwargs, gust_times_s=t, gust_samples_m_s=g)

    @classmethod
    def from_function(cls, function: Callable) -> "Wind":
        """Wind.from_function(f) -> Wind with v_air = f(t, positions (N,3)) -> (N,3) (m/s)."""
        return cls(function=function)

    def kernel_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(params (8,), coefficients (intervals, 12)): this field as :func:`air_velocity_law` reads it.

        Raises ValueError for a wind given as a function (:meth:`from_function`), which has no table.
        """
        if self.function is not None:
            raise ValueError("Wind.kernel_table: a wind given as a function has no table (evaluate it in Python)")
        if self.gusts:
            params = (1.0, self._t0, self._h, float(self._n_int))
            coef = np.ascontiguousarray(self._c.reshape(self._n_int, 12))
        else:
            params, coef = (0.0, 0.0, 1.0, 0.0), np.zeros((1, 12))
        head = (1.0 if self.shear else 0.0, self._coef_speed, self.exponent, self.reference_speed_m_s)
        return np.array(head + params), coef

    def _table(self):
        tab = getattr(self, "_kernel_table", None)
        if tab is None:
            tab = self._kernel_table = self.kernel_table()
        return tab

    def _air(self, t: float, z: float, params=None):
        table, coef = self._table()
        v0, v1, v2, status = air_velocity_law(float(t), float(z), table if params is None else params, coef)
        if status == WIND_OUTSIDE_GUSTS:
            raise ValueError(f"wind gust: time t = {float(t)!r} s is outside the sampled range "
                             f"[{self.t_min_s:g}, {self.t_max_s:g}] s; build the Wind with a longer duration_s")
        if status == WIND_BELOW_GROUND:
            raise ValueError(f"wind shear: height z = {float(z)!r} m is not above the ground (z must be > 0)")
        return v0, v1, v2

    def gust(self, t: float) -> np.ndarray:
        """gust(t) -> (3,) gust velocity g(t) in F_a (m/s); zeros without gusts."""
        if not self.gusts:
            return np.zeros(3)
        gusts_only = self._table()[0].copy()
        gusts_only[0] = gusts_only[3] = 0.0             # no shear, no mean wind: the law returns g(t)
        return np.array(self._air(t, 1.0, gusts_only))

    def gust_many(self, times) -> np.ndarray:
        """gust_many(times (M,)) -> (M,3) gust velocities (for logging and tests)."""
        times = np.asarray(times, dtype=float)
        if not self.gusts:
            return np.zeros(times.shape + (3,))
        return np.array([self.gust(t) for t in times.ravel()]).reshape(times.shape + (3,))

    def shear_speed(self, z_m) -> np.ndarray:
        """shear_speed(z) -> U_ref (z / z_ref)^p (m/s, toward -y); ``ValueError`` for z <= 0."""
        z = np.asarray(z_m, dtype=float)
        params, coef = self._table()
        calm = params.copy()
        calm[4] = 0.0                                   # the shear part of the law alone
        out = np.empty(z.shape)
        for i, zi in np.ndenumerate(z):
            v0, v1, v2, status = air_velocity_law(0.0, float(zi), calm, coef)
            if status == WIND_BELOW_GROUND:
                raise ValueError(f"wind shear: height z = {float(zi)!r} m is not above the ground (z must be > 0)")
            out[i] = -v1
        return out if out.ndim else float(out)

    def velocity(self, t: float, positions) -> np.ndarray:
        """velocity(t, positions (N,3)) -> (N,3) air velocity in F_a (m/s) at time t (s).

        ``ValueError`` for a height z <= 0 (with shear) or a time outside the gust samples.
        """
        if self.function is not None:
            p = np.asarray(positions, dtype=float)
            out = np.asarray(self.function(t, p), dtype=float)
            if out.shape != p.shape:
                raise ValueError(f"wind function: expected an array of shape {p.shape}, got {out.shape}")
            return out
        z = np.asarray(positions, dtype=float)[:, 2]
        return np.array([self._air(t, zi) for zi in z]).reshape(len(z), 3)
