"""The flight-data reader against the file read independently (scipy.io.loadmat, fields written out here),
and its one-line errors on files that are not the expected structure."""

import numpy as np
import pytest
import scipy.io

from kite_exudyn.errors import FlightDataError, InputError
from kite_exudyn.flightdata import FIELDS, PHASES, builtin_flight_data_path, flight_phases, read_flight_data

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
