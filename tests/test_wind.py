"""Tests of kite_exudyn.wind: gust statistics vs the SE kernel, reproducibility, shear law (SPEC §5)."""

import numpy as np
import pytest

from kite_exudyn.params import load_model
from kite_exudyn.wind import Wind, gaussian_filter_taps, sample_gusts

MODEL = load_model()
SIGMA = MODEL.wind.gust_std_m_s
ELL = MODEL.wind.gust_time_s
H = MODEL.wind.gust_grid_step_s
EPS = np.finfo(float).eps


def kernel(tau):
    return SIGMA ** 2 * np.exp(-np.asarray(tau) ** 2 / (2 * ELL ** 2))


def estimator_std(n, m):
    """Exact standard deviation of c_hat(m h) = (1/n) sum_i g_i g_(i+m) for one zero-mean Gaussian
    record with kernel k (Isserlis: Var = (1/n^2) sum_d (n - |d|) [k_d^2 + k_(d+m) k_(d-m)])."""
    d = np.arange(-(n - 1), n)
    k = lambda j: kernel(j * H)  # noqa: E731
    return np.sqrt(np.sum((n - np.abs(d)) * (k(d) ** 2 + k(d + m) * k(d - m)))) / n


def test_gust_statistics_match_kernel_over_many_seeds():
    seeds, T = range(100), 200.0
    n_lag = {0.0: 0, 0.5: 10, 1.0: 20, 2.0: 40}
    n = int(round(T / H))
    times = (np.arange(n + max(n_lag.values())) + 0.5) * H      # mid-nodes: tests the interpolation too
    sums = {lag: 0.0 for lag in n_lag}
    for seed in seeds:
        g = Wind.from_model(MODEL, seed=seed, duration_s=T + 3.0).gust_many(times)   # (n+40, 3)
        for lag, m in n_lag.items():
            sums[lag] += np.mean(g[:n] * g[m:n + m], axis=0).sum()
    records = 3 * len(seeds)                                   # independent axes and seeds
    for lag, m in n_lag.items():
        c_hat = sums[lag] / records
        se = estimator_std(n, m) / np.sqrt(records)
        # 4.5 standard errors: false-alarm probability < 1e-5 per check for a correct sampler
        assert abs(c_hat - kernel(lag)) <= 4.5 * se, (lag, c_hat, kernel(lag), se)
    std_hat = np.sqrt(sums[0.0] / records)
    assert abs(std_hat - SIGMA) <= 4.5 * estimator_std(n, 0) / np.sqrt(records) / (2 * SIGMA)


def test_sampler_autocorrelation_is_the_se_kernel_on_the_grid():
    """Deterministic: the filter's autocorrelation equals exp(-tau^2 / (2 l^2)) (Poisson summation)."""
    G = gaussian_filter_taps(H, ELL)
    # sums of len(G) = 227 positive products: rounding <= len(G) eps (pairwise summation: far less); the aliasing
    # error of the Poisson sum is exp(-pi^2 s^2 / h^2) < 1e-300 and the cut tail exp(-64 / 2) ~ 1e-14 relative
    n = len(G)
    assert np.dot(G, G) == pytest.approx(1.0, rel=n * EPS, abs=0)
    for m in range(0, 80, 5):
        ac = np.dot(G[:len(G) - m], G[m:])
        assert ac == pytest.approx(np.exp(-(m * H) ** 2 / (2 * ELL ** 2)), abs=n * EPS + 1e-13)


def test_same_seed_bit_identical_different_seed_differs():
    pts = np.array([[0.0, -800.0, 400.0], [3.0, -800.0, 401.0]])
    ts = np.linspace(0.0, 40.0, 301)
    a = Wind.from_model(MODEL, seed=7, duration_s=40.0)
    b = Wind.from_model(MODEL, seed=7, duration_s=40.0)
    c = Wind.from_model(MODEL, seed=8, duration_s=40.0)
    assert a.seed == 7
    va = np.array([a.velocity(t, pts) for t in ts])
    vb = np.array([b.velocity(t, pts) for t in ts])
    vc = np.array([c.velocity(t, pts) for t in ts])
    assert np.array_equal(va, vb)
    assert not np.allclose(va, vc)
    assert np.array_equal(a.gust_many(ts), np.array([a.gust(t) for t in ts]))    # one law, the same numbers


def test_spline_passes_through_samples_and_is_smooth():
    """The gusts interpolate the documented samples: sample_gusts(default_rng(seed), n, h, l, sigma) on the grid
    t_min + k h (public attributes and function; the grid starts at t_min_s and has the model's step)."""
    w = Wind.from_model(MODEL, seed=3, duration_s=10.0)
    n = int(round((w.t_max_s - w.t_min_s) / H)) + 1
    grid = w.t_min_s + H * np.arange(n)
    samples = sample_gusts(np.random.default_rng(3), n, H, ELL, SIGMA)
    # the spline holds the samples exactly at its nodes; the law finds a node's interval with the step h = t[1] - t[0],
    # which differs from the grid's step by ~eps |t_min| (|t_min| = 6 s), so node k is met ~k eps |t_min| away in
    # time, times |g'| <= 4 m/s^2: <= 4 n eps |t_min| x 4 m/s^2 = 1.3e-11 m/s for the n ~ 6e2 nodes (measured
    # 1.8e-13 in every setting)
    atol = 4 * n * EPS * abs(w.t_min_s) * 4.0
    assert np.allclose(w.gust_many(grid[5:-5]), samples[5:-5], rtol=0, atol=atol)
    t = np.linspace(0, 10, 100001)
    g = w.gust_many(t)
    # no jumps: |g'| <= ~4 sigma / l = 4 m/s^2 for this kernel, so steps of 1e-4 s move < 4e-4 m/s; 1e-3
    assert np.max(np.abs(np.diff(g, axis=0))) < 1e-3


def test_shear_profile_exact_and_gust_added():
    calm = Wind.from_model(MODEL, gusts=False)
    z = np.array([1.0, 10.0, 400.0, 433.7])
    pts = np.column_stack([np.zeros(4), -800 * np.ones(4), z])
    v = calm.velocity(12.3, pts)
    expect = MODEL.wind.reference_speed_m_s * (z / MODEL.wind.reference_height_m) ** (1 / 7)
    # U_ref (z / z_ref)^p against (U_ref / z_ref^p) z^p: a power (libm, < 1 ulp), a product, a quotient: ~4 eps; 1e-14
    assert np.allclose(v[:, 1], -expect, rtol=1e-14, atol=0)
    assert np.all(v[:, [0, 2]] == 0)
    assert v[2, 1] == pytest.approx(-6.15 * 400 ** (1 / 7), rel=1e-14, abs=0)
    gusty = Wind.from_model(MODEL, seed=1, duration_s=20.0)
    # (gust - shear) + shear: the shear speed ~13 m/s rounds the sum to eps x 13 = 3e-15; 1e-14
    assert np.allclose(gusty.velocity(5.0, pts) - v, gusty.gust(5.0), rtol=0, atol=1e-14)
    const = Wind.from_model(MODEL, gusts=False, shear=False)
    assert np.array_equal(const.velocity(0.0, pts)[:, 1], np.full(4, -MODEL.wind.reference_speed_m_s))   # no arithmetic


@pytest.mark.parametrize("z", [0.0, -5.0])
def test_height_at_or_below_ground_raises(z):
    w = Wind.from_model(MODEL, seed=0, duration_s=5.0)
    with pytest.raises(ValueError, match=f"height z = {z!r} m"):
        w.velocity(1.0, np.array([[0.0, 0.0, 10.0], [0.0, 0.0, z]]))


def test_time_outside_samples_raises_and_options():
    w = Wind.from_model(MODEL, seed=0, duration_s=5.0)
    w.gust(-1.0)                                                    # inside the margin
    with pytest.raises(ValueError, match="outside the sampled range"):
        w.gust(100.0)
    f = Wind.from_function(lambda t, p: np.tile([1.0, 2.0, t], (len(p), 1)))
    assert np.array_equal(f.velocity(3.0, np.zeros((2, 3))), [[1, 2, 3], [1, 2, 3]])
    bad = Wind.from_function(lambda t, p: np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        bad.velocity(0.0, np.zeros((2, 3)))
    assert np.array_equal(Wind.from_model(MODEL, gusts=False).gust(1e6), np.zeros(3))


def _whole_flight_table(seed, duration_s):
    """The gust spline of the whole flight made at once (today's sampler and scipy's spline over every node): the
    reference the windows must equal bit for bit."""
    from scipy.interpolate import CubicSpline
    margin = 2.0 + 4.0 * ELL
    n = int(np.ceil((duration_s + 2 * margin) / H)) + 1
    t = -margin + H * np.arange(n)
    g = sample_gusts(np.random.default_rng(seed), n, H, ELL, SIGMA)
    c = CubicSpline(t, g, axis=0, bc_type="not-a-knot").c.transpose(1, 0, 2).reshape(n - 1, 12)
    return Wind(reference_speed_m_s=1.0, gust_times_s=t, gust_samples_m_s=g, seed=seed), c


def test_a_window_is_the_whole_flights_table_bit_for_bit():
    """Windows at the start, inside and at the end of a 600 s flight, out of order (so the noise stream is restarted
    and skipped into): their spline coefficients and the gusts evaluated on them are the whole flight's, exactly
    (the same noise draws, the same convolution sums, and the spline's ends 128 nodes away)."""
    duration, seed = 600.0, 7
    whole, c_whole = _whole_flight_table(seed, duration)
    wind = Wind.from_model(MODEL, seed=seed, duration_s=duration)
    rng = np.random.default_rng(0)
    for t_a in (-10.0, 0.0, 300.3, 560.0, 600.0, 41.7):
        params, coef = wind.window(t_a, t_a + 40.0)
        first = int(params[8])
        assert 0 < len(coef) < len(c_whole) // 10                   # a window, not the flight
        assert np.array_equal(coef, c_whole[first:first + len(coef)]), t_a
        ts = rng.uniform(max(t_a, wind.t_min_s), min(t_a + 40.0, wind.t_max_s), 50)
        for t in ts:
            assert np.array_equal(wind.gust(t), whole.gust(t)), t
    # a Python evaluation far from the latest window makes its own window: the same law
    for t in rng.uniform(wind.t_min_s, wind.t_max_s, 50):
        assert np.array_equal(wind.gust(t), whole.gust(t)), t


def test_the_compiled_law_refuses_a_time_outside_its_window():
    """Inside the flight but outside the table's window, the law says so (it never evaluates another interval's
    coefficients); the window's own intervals give the whole table's values."""
    from kite_exudyn.wind import WIND_OK, WIND_OUTSIDE_GUSTS, air_velocity_law
    wind = Wind.from_model(MODEL, seed=1, duration_s=200.0)
    params_all, coef_all = Wind.from_model(MODEL, seed=1, duration_s=200.0).kernel_table()
    params, coef = wind.window(100.0, 110.0)
    for t in (100.0, 105.3, 110.0):
        assert air_velocity_law(t, 300.0, params, coef) == air_velocity_law(t, 300.0, params_all, coef_all)
        assert air_velocity_law(t, 300.0, params, coef)[3] == WIND_OK
    for t in (50.0, 150.0):
        assert air_velocity_law(t, 300.0, params, coef)[3] == WIND_OUTSIDE_GUSTS
        assert air_velocity_law(t, 300.0, params_all, coef_all)[3] == WIND_OK
