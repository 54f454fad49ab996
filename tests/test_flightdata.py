"""The flight-data reader against the file read independently (scipy.io.loadmat, fields written out here),
and its one-line errors on files that are not the expected structure."""

import numpy as np
import pytest
import scipy.io
from scipy.integrate import cumulative_trapezoid, trapezoid
from scipy.spatial.transform import Rotation

from kite_exudyn.errors import FlightDataError, InputError
from kite_exudyn.flightdata import (FIELDS, PHASES, builtin_flight_data_path, flight_phases, ground_signal_lag_s,
                                    read_flight_data)

AP2 = builtin_flight_data_path()


@pytest.fixture(scope="module")
def data():
    return read_flight_data()


@pytest.fixture(scope="module")
def raw():
    """The file as scipy gives it: structs as 1 x 1 record arrays, every field a 2-D (or 3-D) array."""
    m = scipy.io.loadmat(str(AP2))["validationData"][0, 0]
    return {"top": m, "init": m["initialState"][0, 0], "ctrl": m["controls"][0, 0], "resp": m["response"][0, 0]}


def test_builtin_file_is_the_projects_copy():
    assert AP2.is_file() and AP2.parent.name == "ap2" and AP2.parent.parent.name == "data"
    assert (AP2.parent / "NOTICE.md").is_file()
    assert AP2.stat().st_size == 595908      # the data set's file, unchanged (NOTICE.md)


@pytest.mark.parametrize("k", [0, -1], ids=["first", "last"])
def test_samples_against_the_file_read_directly(data, raw, k):
    r, c, top = raw["resp"], raw["ctrl"], raw["top"]
    # every value is the file's number itself (a copy, no arithmetic): compared exactly
    assert data.position_m[k].tolist() == r["p"][:, k].tolist()
    assert data.velocity_m_s[k].tolist() == r["v"][:, k].tolist()
    assert data.dcm_body_to_earth[k].tolist() == r["R"][:, :, k].tolist()
    assert data.body_rate_rad_s[k].tolist() == r["w"][:, k].tolist()
    assert data.velocity_body_m_s[k].tolist() == r["velocityBody"][:, k].tolist()
    assert data.roll_pitch_yaw_rad[k].tolist() == r["rollPitchYaw"][:, k].tolist()
    for attr, name in (("tether_tension_N", "tetherTension"), ("tether_speed_m_s", "tetherSpeed"),
                       ("angle_of_attack_rad", "angleOfAttack"), ("sideslip_rad", "sideSlip"),
                       ("mechanical_power_W", "mechanicalWork"), ("average_power_W", "averagePower"),
                       ("airspeed_m_s", "airspeed")):
        assert getattr(data, attr)[k] == r[name][0, k], attr
    for attr, name in (("aileron_rad", "aileron"), ("elevator_rad", "elevator"), ("rudder_rad", "rudder"),
                       ("control_time_s", "times")):
        assert getattr(data, attr)[k] == c[name][0, k], attr
    assert data.wind_m_s[k].tolist() == c["wind"][:, k].tolist()
    assert data.unix_time_s[k] == top["times"][0, k]
    assert data.sample_index[k] == top["indizes"][k, 0]


def test_first_and_last_samples_against_the_printed_file():
    """The same samples against numbers printed from the file once by hand (5-6 significant digits, hence the
    rtol of each line): a reader that transposed a 3 x n field or took the wrong struct misses them by far more."""
    d = read_flight_data()
    assert d.samples == 2467 and d.unix_time_s.size == 2468
    np.testing.assert_allclose(d.position_m[0], [-121.62301, 279.23199, -167.41804], rtol=1e-6)
    np.testing.assert_allclose(d.position_m[-1], [-101.23019, 284.49447, -172.30933], rtol=1e-6)
    np.testing.assert_allclose(d.velocity_m_s[0], [24.11667, 26.04366, 8.30831], rtol=1e-5)
    np.testing.assert_allclose(d.dcm_body_to_earth[0][0], [0.87679, -0.44489, 0.18249], rtol=1e-4)
    np.testing.assert_allclose(d.dcm_body_to_earth[-1][:, 0], [0.82202, 0.47172, 0.31900], rtol=1e-4)
    np.testing.assert_allclose([d.tether_tension_N[0], d.tether_tension_N[-1]], [701.50079, 446.28159], rtol=1e-7)
    np.testing.assert_allclose([d.tether_speed_m_s[0], d.tether_speed_m_s[-1]], [-2.24456, -3.37760], rtol=1e-5)
    np.testing.assert_allclose([d.average_power_W[-1]], [4932.33215], rtol=1e-8)
    np.testing.assert_allclose(d.wind_m_s[0], [-4.25051, 13.11883, 0.0], atol=1e-5)
    np.testing.assert_allclose(d.initial_position_m, [-122.10476, 278.71053, -167.58565], rtol=1e-6)
    np.testing.assert_allclose(d.initial_body_rate_rad_s, [0.02164, -0.03601, -0.30241], rtol=1e-3)
    assert d.control_time_s[0] == 0.0
    # controls.times is the time base from the cycle start (exactly: the file stores the same doubles)
    assert np.array_equal(d.control_time_s, d.unix_time_s[:-1] - d.unix_time_s[0])
    # 49.34 s at 50 Hz; the response sample k lies one step after control sample k
    assert d.duration_s == pytest.approx(49.34, abs=1e-3) and d.sample_step_s == pytest.approx(0.02, abs=1e-6)
    np.testing.assert_allclose(d.time_s[:2], [0.02, 0.04], atol=1e-3)


def test_phases_split_the_cycle_into_one_traction_and_one_retraction(data):
    ph = flight_phases(data)
    t = data.time_s
    assert set(ph) == set(PHASES)
    starts = [(round(float(t[k]), 2), str(ph[k])) for k in np.flatnonzero(np.r_[True, ph[1:] != ph[:-1]])]
    # measured: a short turn, reel-out until 25.1 s, the turn, reel-in to the end (ground-station clock)
    assert [p for _, p in starts] == ["transition", "traction", "transition", "retraction"]
    assert 0.5 < starts[1][0] < 2 and 24 < starts[2][0] < 26 and 26 < starts[3][0] < 28
    # traction harvests: the tension x speed integral over the traction phase is positive, over retraction negative
    trac, retr = ph == "traction", ph == "retraction"
    assert data.mechanical_power_W[trac].mean() > 5e3 and data.mechanical_power_W[retr].mean() < 0


# --- bad files -------------------------------------------------------------------------------------------


def _cells():
    """The file as nested dicts (simplify_cells), to write modified copies with savemat."""
    return scipy.io.loadmat(str(AP2), simplify_cells=True)["validationData"]


def _write(tmp_path, tree, name="bad.mat"):
    p = tmp_path / name
    scipy.io.savemat(str(p), {"validationData": tree} if tree is not None else {"other": np.zeros(3)})
    return p


def test_a_rewritten_copy_reads_back_the_same(tmp_path):
    """The bad-file tests below edit a savemat copy; unedited, that copy reads as the original."""
    d0, d1 = read_flight_data(), read_flight_data(_write(tmp_path, _cells(), "copy.mat"))
    for attr in FIELDS:
        assert np.array_equal(getattr(d0, attr), getattr(d1, attr)), attr


@pytest.mark.parametrize("section, field", [("response", "tetherTension"), ("controls", "wind"),
                                            ("initialState", "R"), ("response", "velocityBody")])
def test_a_missing_field_is_named(tmp_path, section, field):
    tree = _cells()
    del tree[section][field]
    with pytest.raises(FlightDataError, match=rf"^flight data '.*bad\.mat': missing field "
                                              rf"validationData\.{section}\.{field}$"):
        read_flight_data(_write(tmp_path, tree))


def test_a_missing_struct_or_variable_is_named(tmp_path):
    tree = _cells()
    del tree["response"]
    with pytest.raises(FlightDataError, match=r"missing field validationData\.response$"):
        read_flight_data(_write(tmp_path, tree))
    with pytest.raises(FlightDataError, match=r"missing variable 'validationData'"):
        read_flight_data(_write(tmp_path, None, "other.mat"))
    tree = _cells()
    tree["controls"] = np.zeros(3)
    with pytest.raises(FlightDataError, match=r"validationData\.controls is not a struct"):
        read_flight_data(_write(tmp_path, tree))


def test_wrong_shape_and_non_finite_values_are_named(tmp_path):
    tree = _cells()
    tree["response"]["p"] = tree["response"]["p"][:, :-1]            # one sample short
    with pytest.raises(FlightDataError, match=r"validationData\.response\.p: expected shape 3x2467, got 3x2466$"):
        read_flight_data(_write(tmp_path, tree))
    tree = _cells()
    tree["response"]["airspeed"] = tree["response"]["airspeed"].copy()
    tree["response"]["airspeed"][7] = np.nan
    with pytest.raises(FlightDataError, match=r"validationData\.response\.airspeed: expected finite numbers, "
                                              r"got nan at element 7$"):
        read_flight_data(_write(tmp_path, tree))
    tree = _cells()
    tree["times"] = tree["times"][::-1].copy()
    with pytest.raises(FlightDataError, match=r"validationData\.times: expected strictly increasing times"):
        read_flight_data(_write(tmp_path, tree))
    tree = _cells()
    tree["response"]["tetherSpeed"] = "fast"
    with pytest.raises(FlightDataError, match=r"validationData\.response\.tetherSpeed: expected numbers"):
        read_flight_data(_write(tmp_path, tree))


def test_a_file_that_is_not_matlab_or_absent_is_one_line(tmp_path):
    p = tmp_path / "notes.mat"
    p.write_text("not a MATLAB file\n")
    with pytest.raises(FlightDataError, match=r"^flight data '.*notes\.mat': not a MATLAB 5 file \(") as e:
        read_flight_data(p)
    assert "\n" not in str(e.value) and isinstance(e.value, InputError)      # exit status 2 at the command line
    with pytest.raises(FlightDataError, match=r"^flight data '.*absent\.mat': no such file$"):
        read_flight_data(tmp_path / "absent.mat")


# --- frames and sign conventions, established from the data (docs/AP2_DATA.md) ---------------------------
#
# Each check pits the convention against its alternatives: the data's own noise (position wander, timing jitter,
# vane and estimator errors) sets how close the right one comes, and the wrong ones miss by far more.


def _windowed(x, t, n):
    """(x(t + n dt) - x(t)) / (n dt) and the window lengths."""
    w = t[n:] - t[:-n]
    return (x[n:] - x[:-n]) / w[:, None], w


def test_velocity_is_the_derivative_of_position(data):
    """v = dp/dt in the earth frame, to the data's accuracy over 1 s windows.

    The position jitters by +-10 ms in time (0.25-0.4 m at 25-38 m/s, so 0.02 s differences scatter by tens
    of m/s) and wanders against the integral of v by metres (4.9 m over the cycle); over 1 s the jitter is at most
    2 x 38 m/s x 10 ms / 1 s = 0.75 m/s, and the measured rms mismatch is 0.77 m/s, 3.4 % of the rms ground speed
    (22.4 m/s). Bound: 1.0 m/s rms; bias 0.15 m/s per axis (0.10 m/s measured: the 4.9 m drift over 49 s); the
    slope 1 within 1 % horizontally, within 5 % vertically (measured 1.006, 1.007, 1.036: the height rate of p is
    3.6 % above v_z, the one scale difference in the data). The alternatives -v, R^T v, v - wind miss by 12-44 m/s.
    """
    t, p = data.time_s, data.position_m

    def mismatch(v, lag=0):
        vv = np.roll(v, lag, axis=0)
        integral = cumulative_trapezoid(vv, t, axis=0, initial=0)
        dp, _ = _windowed(p, t, 50)
        dv, _ = _windowed(integral, t, 50)
        sl = slice(10, -10)      # np.roll wraps 10 samples at most
        return dp[sl], dv[sl]

    dp, dv = mismatch(data.velocity_m_s)
    err = dp - dv
    rms = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))
    speed_rms = float(np.sqrt(np.mean(np.sum(data.velocity_m_s ** 2, axis=1))))
    assert rms < 1.0 and rms < 0.05 * speed_rms
    assert np.all(np.abs(err.mean(axis=0)) < 0.15)
    slopes = [np.polyfit(dv[:, i], dp[:, i], 1)[0] for i in range(3)]
    assert abs(slopes[0] - 1) < 0.01 and abs(slopes[1] - 1) < 0.01 and abs(slopes[2] - 1) < 0.05
    # no lag: the best shift of v against p within +-5 samples is within one sample of zero
    lags = range(-5, 6)
    best = min(lags, key=lambda k: np.mean(np.sum(np.subtract(*mismatch(data.velocity_m_s, k)) ** 2, axis=1)))
    assert abs(best) <= 1
    for wrong in (-data.velocity_m_s, data.velocity_body_m_s, data.velocity_m_s - data.wind_m_s):
        a, b = mismatch(wrong)
        assert np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))) > 10 * rms


def test_initial_state_is_one_step_before_the_first_response(data):
    """p0 + v0 dt = p[0] to 2 mm: the response sample k lies one step (0.02 s, 0.7 m of flight) after control k."""
    dt = data.unix_time_s[1] - data.unix_time_s[0]
    gap = data.initial_position_m + data.initial_velocity_m_s * dt - data.position_m[0]
    assert np.linalg.norm(gap) < 2e-3 < 0.1 * np.linalg.norm(data.initial_velocity_m_s) * dt


def test_R_maps_body_to_earth_as_yaw_pitch_roll(data):
    """R^T v = velocityBody (to rounding), R orthonormal, R = R_z(yaw) R_y(pitch) R_x(roll) of rollPitchYaw."""
    R, v = data.dcm_body_to_earth, data.velocity_m_s
    # a 3-term dot product of |R_ij| <= 1 and |v| <= 38 m/s: rounding <= 3 x 38 x 2^-52 ~ 3e-14 m/s
    np.testing.assert_allclose(np.einsum("nji,nj->ni", R, v), data.velocity_body_m_s, rtol=0, atol=3e-14 * 4)
    assert np.abs(np.einsum("nji,nj->ni", np.transpose(R, (0, 2, 1)), v) - data.velocity_body_m_s).max() > 10
    np.testing.assert_allclose(np.einsum("nki,nkj->nij", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    assert np.all(np.linalg.det(R) > 0)
    roll, pitch, yaw = data.roll_pitch_yaw_rad.T
    c, s = np.cos, np.sin
    Rz = np.array([[c(yaw), -s(yaw), 0 * yaw], [s(yaw), c(yaw), 0 * yaw], [0 * yaw, 0 * yaw, 1 + 0 * yaw]])
    Ry = np.array([[c(pitch), 0 * pitch, s(pitch)], [0 * pitch, 1 + 0 * pitch, 0 * pitch], [-s(pitch), 0 * pitch, c(pitch)]])
    Rx = np.array([[1 + 0 * roll, 0 * roll, 0 * roll], [0 * roll, c(roll), -s(roll)], [0 * roll, s(roll), c(roll)]])
    R_euler = np.einsum("ijn,jkn,kln->nil", Rz, Ry, Rx)
    # products of three rotations of unit entries: rounding ~ 10 eps; the file's Euler angles are stored to double
    np.testing.assert_allclose(R_euler, R, atol=1e-12)


def test_body_rates_are_in_the_body_frame(data):
    """w = vee(R^T dR/dt): the rotation from R(t - 2 dt) to R(t + 2 dt), seen in the body frame, over 4 dt.

    Measured: correlation 0.985, 0.969, 0.984 per axis, rms error 0.026, 0.035, 0.050 rad/s (attitude-estimate
    noise over 0.08 s) against rms rates of 0.15, 0.14, 0.26 rad/s; the earth-frame reading vee(dR/dt R^T) misses
    by 0.19, 0.20, 0.10 rad/s. Bounds: correlation > 0.95, the earth-frame error at least twice the body-frame's.
    """
    R, t, w = data.dcm_body_to_earth, data.time_s, data.body_rate_rad_s[2:-2]
    span = (t[4:] - t[:-4])[:, None]
    body = Rotation.from_matrix(np.einsum("nji,njk->nik", R[:-4], R[4:])).as_rotvec() / span
    earth = Rotation.from_matrix(np.einsum("nij,nkj->nik", R[4:], R[:-4])).as_rotvec() / span
    rms = lambda e: np.sqrt(np.mean(e ** 2, axis=0))
    assert all(np.corrcoef(body[:, i], w[:, i])[0, 1] > 0.95 for i in range(3))
    assert np.all(rms(earth - w) > 2 * rms(body - w))


def test_z_points_down(data):
    """The earth frame's z points down: the aircraft is 150-219 m above the station (z < 0), the tether rises
    18-38 deg, and the body z axis (down through the belly) has a positive earth z component throughout (>= 0.49:
    the aircraft never flies inverted)."""
    p = data.position_m
    height = -p[:, 2]
    assert 140 < height.min() < height.max() < 230
    elevation = np.degrees(np.arcsin(height / data.tether_distance_m))
    assert 15 < elevation.min() < elevation.max() < 40
    assert data.dcm_body_to_earth[:, 2, 2].min() > 0.4


def test_wind_is_the_airs_velocity(data):
    """wind = the air's velocity (where it blows to): |v - wind| is the airspeed (rms 0.81 m/s, mean +0.13 m/s;
    |v + wind| misses by 9.9 m/s rms), and R^T (v - wind) gives the measured angle of attack and sideslip to
    2.6 and 2.3 deg rms (vanes against an estimated wind; the other sign: 99 deg). The wind is horizontal and
    not constant (10.2-18.8 m/s, mean 12.8 m/s), blowing toward 103 deg from x; the aircraft flies downwind of
    the station (mean azimuth 126 deg)."""
    v, w, R = data.velocity_m_s, data.wind_m_s, data.dcm_body_to_earth
    rms = lambda e: float(np.sqrt(np.mean(np.square(e))))
    air = v - w
    assert rms(np.linalg.norm(air, axis=1) - data.airspeed_m_s) < 1.0
    assert rms(np.linalg.norm(v + w, axis=1) - data.airspeed_m_s) > 5.0
    for rel, ok in ((air, True), (v + w, False)):
        b = np.einsum("nji,nj->ni", R, rel)
        alpha = np.arctan2(b[:, 2], b[:, 0])
        beta = np.arcsin(b[:, 1] / np.linalg.norm(b, axis=1))
        e_alpha, e_beta = rms(alpha - data.angle_of_attack_rad), rms(beta - data.sideslip_rad)
        if ok:
            assert e_alpha < np.radians(3.5) and e_beta < np.radians(3.5)
        else:
            assert e_alpha > np.radians(30)
    speed = np.linalg.norm(w, axis=1)
    assert np.all(w[:, 2] == 0) and 10 < speed.min() and speed.max() < 19 and speed.max() - speed.min() > 5
    to = np.degrees(np.arctan2(w[:, 1], w[:, 0]).mean())
    pm = data.position_m.mean(axis=0)
    assert abs(np.degrees(np.arctan2(pm[1], pm[0])) - to) < 30


def test_tether_speed_reels_out_positive_and_lags_the_aircraft(data):
    """Positive tether speed reels out, and the winch's signals are 4.4 s late against the aircraft's.

    At that lag the tether speed follows the aircraft's radial speed p . v / |p| with rms 1.28 m/s (correlation
    0.984); without it the rms is 5.6 m/s: the aircraft moves out at 8.5 m/s for the first 2 s while the winch is
    still reeling in. A physical lag of seconds between a taut tether's two ends is impossible (wave speed
    ~km/s), so it is a clock offset of the logs. Over the cycle the winch reels out 154 m and in again (net
    0.9 m) while |p| returns to within 0.1 m."""
    lag, rms = ground_signal_lag_s(data)
    assert 3.5 < lag < 5.0 and rms < 1.5
    r, s = data.radial_speed_m_s, data.tether_speed_m_s
    k = int(round(lag / data.sample_step_s))
    assert np.corrcoef(s[k:], r[:-k])[0, 1] > 0.95
    assert np.sqrt(np.mean((s - r) ** 2)) > 3 * rms                         # the unshifted signals disagree
    assert np.sqrt(np.mean((-s[k:] - r[:-k]) ** 2)) > 5 * rms               # and so does the other sign
    reeled = trapezoid(s, data.time_s)
    assert abs(reeled) < 2 and abs(data.tether_distance_m[-1] - data.tether_distance_m[0]) < 1


def test_power_is_tension_times_speed_and_averages_4_93_kW(data):
    """mechanicalWork = tetherTension x tetherSpeed (the file's product, bit for bit), an instantaneous power;
    averagePower is its accumulated energy over the whole cycle's duration (within 5 W of sum/n at every
    sample, exactly so at the end: 4932.33 W against the samples' mean 4932.35 W; trapezoid over time 4934.98 W)."""
    T, s, P = data.tether_tension_N, data.tether_speed_m_s, data.mechanical_power_W
    assert np.array_equal(P, T * s)
    mean = P.mean()
    assert abs(mean - 4932.35) < 0.01
    running = np.cumsum(P) / data.samples
    assert np.abs(running - data.average_power_W).max() < 5.0
    assert abs(data.average_power_W[-1] - mean) < 0.05
    assert 26 < T.min() < 28 and 2336 < T.max() < 2338 and -11.2 < s.min() < -11.0 and 9.6 < s.max() < 9.8
