"""Wind: power-law shear plus seeded Gaussian-process gusts (SPEC §5, paper §V-A).

Entry points: :class:`Wind` (``Wind.from_model(model, seed=0, duration_s=..., gusts=True,
shear=True)``, ``Wind.from_function(f)``; ``wind.velocity(t, positions) -> (N,3)``,
``wind.gust(t) -> (3,)``, ``wind.gust_many(times) -> (M,3)``, ``wind.window(t_a, t_b)`` the gust table of a
window), :func:`sample_gusts`,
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
interpolated by a C^2 cubic spline; its coefficients are tabled per window of the flight
(``wind.window(t_a, t_b)``: a flight's chunk, so a day's flight never holds a day's table), so ``gust(t)`` is one
index and one Horner step. A window is bit for bit the whole flight's table there: its samples are the same rows of
the seed's noise stream (drawn from the seed and skipped into: the stream is prefix-stable) filtered by the same
'valid' convolution, its spline is fitted with 128 nodes of overlap each side, and the law indexes the flight's
grid (origin, step, interval), not the window's. The grid covers [-margin, duration + margin] with margin = 2 s +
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
#: nodes of the gust grid fitted beyond each end of a window (s / h = 6.4 s at h = 0.05 s): a not-a-knot cubic
#: spline's end conditions decay by a factor 2 + sqrt(3) = 3.7 per node into the interior, so 128 nodes put them
#: ~1e-73 below the coefficients, far below rounding (measured: 32 nodes already give the same bits)
SPLINE_OVERLAP = 128
#: a window covers its times plus this margin each side (s): a step's Newton iterations and the sampler stay in it
WINDOW_PAD_S = 2.0
#: the length of the window a Python evaluation outside the latest one makes (s, from its time on)
PYTHON_WINDOW_S = 600.0
#: rows of noise drawn at once while skipping to a window's first row (3 floats each: 1.5 MB a block)
NOISE_BLOCK_ROWS = 1 << 16


@jit
def air_velocity_law(t, z, params, coefficients):
    """air_velocity_law(t, z, params, coefficients) -> (v0, v1, v2, status): the air velocity (m/s, F_a) at
    height z (m) and time t (s), the one implementation of the wind field (paper §V-A; module docstring).

    ``params`` = (shear on, U_ref / z_ref^p, p, U_ref, gusts on, t0, h, intervals, first) and ``coefficients``
    (rows, 12) the gust spline's dt^3, dt^2, dt, 1 coefficients per axis of the intervals first ... first + rows - 1
    of the flight's grid t0 + i h, i < intervals (a window of it: :meth:`Wind.window`), as :meth:`Wind.kernel_table`
    gives them. The interval and its dt are those of the flight's grid whatever the window, so every window
    evaluates to the same bits. ``status`` is :data:`WIND_OK`, :data:`WIND_BELOW_GROUND` (z <= 0 with shear) or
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
        i = min(int(u), n_int - 1)              # the interval of the flight's grid
        k = i - int(params[8])                  # its row in the window's table
        if k < 0 or k >= coefficients.shape[0]:
            return nan, nan, nan, WIND_OUTSIDE_GUSTS
        dt = t - (params[5] + i * params[6])
        c = coefficients[k]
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

    The gust spline of a seeded wind is made per window of the flight (:meth:`window`), never for the whole
    flight at once unless asked (:meth:`kernel_table` before any window): a window's table is bit for bit the
    whole flight's on its intervals (its samples are the same draws of the same noise stream filtered the same
    way, its spline is fitted with :data:`SPLINE_OVERLAP` nodes of overlap each side, beyond the reach of the
    not-a-knot ends), so a flight gives the same bits whatever its windows.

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
                 seed: int | None = None, function: Callable | None = None, _stream=None):
        self.reference_speed_m_s = float(reference_speed_m_s)
        self.reference_height_m = float(reference_height_m)
        self.exponent = float(exponent)
        self.shear = bool(shear)
        self.seed = seed
        self.function = function
        self._coef_speed = self.reference_speed_m_s / self.reference_height_m ** self.exponent
        self.gusts = gust_samples_m_s is not None or _stream is not None
        self._window = None                     # (params, coefficients, first, end) of the latest window
        self._stream = _stream                  # (taps, std, margin, h, nodes): samples drawn from the seed on demand
        self._cursor = None                     # (noise row, bit generator state there): the latest draw's start
        if _stream is not None:
            _, _, margin, h, n = _stream
            nodes = -float(margin) + float(h) * np.arange(2)      # the grid's first two nodes, as whole grids give them
            self._t0, self._h, self._n_int = float(nodes[0]), float(nodes[1] - nodes[0]), int(n) - 1
        elif self.gusts:
            t = np.asarray(gust_times_s, dtype=float)
            self._t0, self._h, self._n_int = float(t[0]), float(t[1] - t[0]), len(t) - 1
            self._grid_t = t
            self._grid_g = np.asarray(gust_samples_m_s, dtype=float)
        if self.gusts:
            self.t_min_s = self._t0
            self.t_max_s = float(self._grid_t[-1]) if _stream is None else float(-margin + h * self._n_int)
        else:
            self.t_min_s, self.t_max_s = -math.inf, math.inf

    @classmethod
    def from_model(cls, model, *, seed: int | None = 0, duration_s: float = 40.0, gusts: bool = True,
                   shear: bool = True, margin_s: float | None = None) -> "Wind":
        """Wind.from_model(model, *, seed=0, duration_s=40.0, gusts=True, shear=True, margin_s=None) -> Wind

        ``model.wind`` gives U_ref, z_ref, p, sigma, l and the grid step. ``gusts=False``: no gusts
        (seed unused). ``shear=False``: constant wind U_ref at every height. The gust grid covers
        [-margin, duration + margin], margin default 2 s + 4 l. Nothing is sampled here: the gusts are drawn
        per window (:meth:`window`).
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
        taps = gaussian_filter_taps(h, w.gust_time_s)
        return cls(**kwargs, _stream=(taps, float(w.gust_std_m_s), margin, h, n))

    @classmethod
    def from_function(cls, function: Callable) -> "Wind":
        """Wind.from_function(f) -> Wind with v_air = f(t, positions (N,3)) -> (N,3) (m/s)."""
        return cls(function=function)

    # -- the gust samples and their spline, per window ------------------------------------------------------------
    def _noise(self, r0: int, r1: int) -> np.ndarray:
        """Rows r0 ... r1 - 1 of the seed's white noise (rows of 3: the order one ``standard_normal((n, 3))`` draws
        them in). The stream is prefix-stable, so the rows before r0 are drawn in blocks and dropped; the
        generator's state at r0 is kept, so the next window (later in the flight) starts from there."""
        if self._cursor is None or self._cursor[0] > r0:
            self._cursor = (0, np.random.default_rng(self.seed).bit_generator.state)
        row, state = self._cursor
        bg = np.random.PCG64()
        bg.state = state
        rng = np.random.Generator(bg)
        while row < r0:
            k = min(r0 - row, NOISE_BLOCK_ROWS)
            rng.standard_normal((k, 3))
            row += k
        self._cursor = (r0, bg.state)
        return rng.standard_normal((r1 - r0, 3))

    def _samples(self, j0: int, j1: int) -> tuple[np.ndarray, np.ndarray]:
        """(times (m,), gust samples (m, 3)) at the grid nodes j0 ... j1 - 1, as the whole flight's sampler gives
        them (:func:`sample_gusts`: each node's 'valid' convolution reads the same noise rows)."""
        if self._stream is None:
            return self._grid_t[j0:j1], self._grid_g[j0:j1]
        taps, std, margin, h, _ = self._stream
        noise = self._noise(j0, j1 + len(taps) - 1)
        out = np.empty((j1 - j0, 3))
        for k in range(3):
            out[:, k] = np.convolve(noise[:, k], taps, mode="valid")
        return -margin + h * np.arange(j0, j1), std * out

    def window(self, t_a_s: float, t_b_s: float) -> tuple[np.ndarray, np.ndarray]:
        """window(t_a, t_b) -> (params (9,), coefficients (rows, 12)): the gust table of the intervals covering
        [t_a - WINDOW_PAD_S, t_b + WINDOW_PAD_S] (s; clipped to the sampled range), as :func:`air_velocity_law` reads
        it, bit for bit the whole flight's there (class docstring). It becomes this wind's table (its Python
        evaluations read it, and :meth:`kernel_table` returns it); ``FlightLoads.set_wind_table`` gives it to the
        compiled loads."""
        if not self.gusts:
            return self.kernel_table()
        h, n_int = self._h, self._n_int
        pad = int(math.ceil(WINDOW_PAD_S / h))
        a = min(max(0, int(math.floor((t_a_s - self._t0) / h)) - pad), n_int - 1)
        b = max(min(n_int, int(math.floor((t_b_s - self._t0) / h)) + 1 + pad), a + 1)
        return self._fit(a, b)

    def _fit(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        if self._window is not None and self._window[2:] == (a, b):     # this window already (the build's, then
            return self._window[0], self._window[1]                     # the first chunk's)
        from scipy.interpolate import CubicSpline
        j0, j1 = max(0, a - SPLINE_OVERLAP), min(self._n_int + 1, b + 1 + SPLINE_OVERLAP)
        t, g = self._samples(j0, j1)
        c = CubicSpline(t, g, axis=0, bc_type="not-a-knot").c        # (4, j1 - j0 - 1, 3): dt^3, dt^2, dt, 1
        coef = np.ascontiguousarray(c[:, a - j0:b - j0].transpose(1, 0, 2).reshape(b - a, 12))
        params = np.array(self._head() + (1.0, self._t0, self._h, float(self._n_int), float(a)))
        self._window = (params, coef, a, b)
        return params, coef

    def _head(self) -> tuple:
        return (1.0 if self.shear else 0.0, self._coef_speed, self.exponent, self.reference_speed_m_s)

    def _calm_table(self) -> tuple[np.ndarray, np.ndarray]:
        """The law's table of this field's shear and mean wind alone (gusts off)."""
        return np.array(self._head() + (0.0, 0.0, 1.0, 0.0, 0.0)), np.zeros((1, 12))

    def kernel_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(params (9,), coefficients (rows, 12)): this field as :func:`air_velocity_law` reads it: the latest
        :meth:`window`, or (none yet) the whole flight's table.

        Raises ValueError for a wind given as a function (:meth:`from_function`), which has no table.
        """
        if self.function is not None:
            raise ValueError("Wind.kernel_table: a wind given as a function has no table (evaluate it in Python)")
        if not self.gusts:
            return self._calm_table()
        if self._window is None:
            return self._fit(0, self._n_int)
        return self._window[0], self._window[1]

    def _table(self, t: float | None = None):
        """The table the Python evaluations read; with ``t`` inside the sampled range but outside the latest
        window, a new window from t on (:data:`PYTHON_WINDOW_S` long) first."""
        if self.gusts and t is not None:
            u = (t - self._t0) / self._h
            if 0.0 <= u <= self._n_int:
                i = min(int(u), self._n_int - 1)
                if self._window is None or not self._window[2] <= i < self._window[3]:
                    self.window(t, t + PYTHON_WINDOW_S)
        return self.kernel_table()

    def _air(self, t: float, z: float, params=None):
        table, coef = self._table(float(t))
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
        gusts_only = self._table(float(t))[0].copy()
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
        calm, coef = self._calm_table()                 # the shear alone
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
