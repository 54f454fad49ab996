"""The ``extend=`` hook: the caller's own items in the Exudyn system a flight builds, flown with their own channels.

A sensor that adds no item leaves the flight bit for bit as it was and logs what the flight's own channel says; a
payload on a spring, added to the built system, moves as Newton's law for its spring says, and its channels are in
``channels.parquet`` (with their units) and in the recording.
"""

import numpy as np
import pytest

from kite_exudyn.channels import CHANNELS, read_channel_metadata, read_channels, register_channel
from kite_exudyn.engine import load_exudyn, load_item_interface
from kite_exudyn.flight.simulate import simulate
from kite_exudyn.params import load_model



@pytest.fixture(scope="module", autouse=True)
def test_channels():
    """The tests' own channels, registered for this module only (the channel registry is the package's: other
    tests, e.g. the docs' channel reference, compare it with what the package itself registers)."""
    names = [f"test_payload_{a}_m" for a in "xyz"] + ["test_sensor_height_m"]
    for a in "xyz":
        register_channel(f"test_payload_{a}_m", "m", f"test payload position, {a} in F_a", "kite")
    register_channel("test_sensor_height_m", "m", "test sensor: fuselage height read from Exudyn", "kite")
    yield names
    for n in names:
        CHANNELS.pop(n, None)

PAYLOAD_KG = 0.05
PAYLOAD_HZ = 2.0                          # the payload's own frequency on its spring, f = sqrt(k/m) / (2 pi)
HANG_M = 0.1                              # the spring's unstretched offset below the fuselage centre
PULL_M = np.array([0.01, 0.0, -0.02])     # released this far from its static place: it swings at 2 Hz


@pytest.fixture(scope="module")
def model():
    return load_model()


def _fly(model, tmp_path, duration_s, extend=None, record=False):
    return simulate(model, duration_s=duration_s, gusts=False, seed=0, logs_dir=tmp_path, record=record,
                    extend=extend)


def test_a_sensor_without_items_logs_its_quantity_and_changes_nothing(model, tmp_path):
    def sensor(ks):
        return lambda t: {"test_sensor_height_m": float(ks.fuselage_state()[0][2])}
    plain = _fly(model, tmp_path, 0.3)
    sensed = _fly(model, tmp_path, 0.3, extend=sensor)
    assert plain.status == sensed.status == "completed"
    a, b = plain.channels, sensed.channels
    assert set(b) - set(a) == {"test_sensor_height_m"}
    for name in a:                        # the re-assembly and the restored state: the same arithmetic, bit for bit
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    # Exudyn's node position against the load pass's r_f (reference + displacement, both): rounding of ~400 m
    np.testing.assert_allclose(b["test_sensor_height_m"], b["r_z_m"], rtol=0, atol=1e-12)


def _payload(ks):
    """A point mass hanging from the fuselage centre on an isotropic undamped spring, released :data:`PULL_M`
    from its static place."""
    exu, eii = load_exudyn(), load_item_interface()
    mbs, g = ks.mbs, ks.model.environment.gravity_m_s2
    k = PAYLOAD_KG * (2 * np.pi * PAYLOAD_HZ) ** 2
    r0 = np.asarray(ks.fuselage_state()[0]) + [0.0, 0.0, -HANG_M - PAYLOAD_KG * g / k] + PULL_M
    n = mbs.AddNode(eii.NodePoint(referenceCoordinates=list(r0), name="test_payload"))
    body = mbs.AddObject(eii.MassPoint(nodeNumber=n, mass=PAYLOAD_KG, name="test_payload"))
    m_pod = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    m_anchor = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ks.body_fuselage, localPosition=[0.0, 0.0, 0.0]))
    mbs.AddObject(eii.CartesianSpringDamper(markerNumbers=[m_anchor, m_pod], stiffness=[k] * 3, damping=[0.0] * 3,
                                            offset=[0.0, 0.0, -HANG_M], name="test_payload_spring"))
    mbs.AddLoad(eii.LoadMassProportional(markerNumber=mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body)),
                                         loadVector=[0.0, 0.0, -g]))
    O = exu.OutputVariableType

    def probe(t):
        p = mbs.GetNodeOutput(n, O.Position)
        return {f"test_payload_{a}_m": float(p[i]) for i, a in enumerate("xyz")}
    return probe


def test_a_payload_on_a_spring_flies_with_its_channels(model, tmp_path):
    import rerun as rr
    res = _fly(model, tmp_path, 1.0, extend=_payload, record=True)
    assert res.status == "completed", res.summary.message
    path = res.run_dir / "channels.parquet"
    c = read_channels(path)
    meta = read_channel_metadata(path)["channels"]
    for a in "xyz":
        assert meta[f"test_payload_{a}_m"]["unit"] == "m"
    entities = {str(p) for p in rr.chunk.RrdReader(str(res.run_dir / "recording.rrd")).store().schema().entity_paths()}
    assert any(p.endswith("/kite/test_payload_z_m") for p in entities), sorted(entities)[:20]
    # Newton's law of the payload, m r'' = k (r_f + offset - r) - m g e_z, with r'' the second central difference
    # of its sampled position (h = 0.02 s). For a swing at omega that difference is a (sin(omega h/2)/(omega h/2))^2
    # = a (1 - (omega h)^2 / 12 + ...): the payload's 2 Hz swing gives 4.4e-3 of its amplitude (~3 m/s^2 from the
    # 2 cm pull), taken x 1.2; the fuselage's own wing ringing (21.6 Hz, a fraction of a mm) reaches it through the
    # spring as < 1e-3 m/s^2 (measured 5e-4 from rest): 2e-3 m/s^2 is added for it. The generalized-alpha period
    # error at omega h = 0.025 per step is ~5e-5, below both. A spring law 5 % off must miss by far more.
    g, h = model.environment.gravity_m_s2, c["time_s"][1] - c["time_s"][0]
    w = 2 * np.pi * PAYLOAD_HZ
    offset = {"x": 0.0, "y": 0.0, "z": -HANG_M}
    for a in "xyz":
        r = c[f"test_payload_{a}_m"]
        acc = (r[2:] - 2 * r[1:-1] + r[:-2]) / h ** 2
        stretch = c[f"r_{a}_m"][1:-1] + offset[a] - r[1:-1]
        law = w ** 2 * stretch - (g if a == "z" else 0.0)
        tol = 1.2 * (w * h) ** 2 / 12 * np.abs(law).max() + 2e-3
        err = np.abs(acc - law).max()
        print(f"{a}: max |r'' - law| {err:.3g} m/s^2 (tolerance {tol:.3g}), max |law| {np.abs(law).max():.3g} m/s^2")
        assert err < tol, a
        if a != "y":                      # the pulled axes: a wrong stiffness is seen
            assert np.abs(acc - (1.05 * w ** 2 * stretch - (g if a == "z" else 0.0))).max() > 5 * tol, a
    # it hangs below the fuselage at about its static stretch, and it moved (the kite carries it)
    drop = c["r_z_m"] - c["test_payload_z_m"]
    assert drop.min() > HANG_M and np.ptp(c["test_payload_z_m"]) > 1e-3


def test_the_hook_refuses_bad_channels_in_one_line(model, tmp_path):
    with pytest.raises(ValueError, match="channel 'not_registered_m' is not registered"):
        _fly(model, tmp_path, 0.1, extend=lambda ks: (lambda t: {"not_registered_m": 1.0}))
    with pytest.raises(ValueError, match="channel 'tension_N' is one the flight writes itself"):
        _fly(model, tmp_path, 0.1, extend=lambda ks: (lambda t: {"tension_N": 1.0}))
    with pytest.raises(TypeError, match="extend: expected a function"):
        _fly(model, tmp_path, 0.1, extend=3)
