"""Channel registry and Parquet I/O (kite_exudyn.channels)."""

import numpy as np
import pyarrow.parquet as pq
import pytest

from kite_exudyn import channels as ch
from kite_exudyn.aero import LOAD_POINT_NAMES as LOAD_POINTS
from kite_exudyn.channels import (CHANNELS, ChannelWriter, entity_path, read_channel_metadata,
                                  read_channels, register_channel, series_name)

PROJECT_NAMES = ["time_s", "r_x_m", "r_y_m", "r_z_m", "roll_rad", "pitch_rad", "yaw_rad",
                 "wingtip_deflection_m", "wind_x_m_s", "wind_y_m_s", "wind_z_m_s", "tension_N",
                 "reel_out_speed_m_s", "p_tether_W", "p_attitude_W", "p_net_W", "e_net_J",
                 "v_x_m_s", "v_y_m_s", "v_z_m_s", "pitch_desired_rad", "winch_force_N", "tether_length_m",
                 "e_tether_J", "e_attitude_J", "airspeed_m_s", "left_wingtip_deflection_m"]


def _batch(k, t0=0.0, names=None):
    names = names or list(CHANNELS)
    t = t0 + 0.02 * np.arange(k)
    return {n: (t if n == "time_s" else np.sin(t + i)) for i, n in enumerate(names)}


def test_registry_has_the_project_names_with_units_and_groups():
    for n in PROJECT_NAMES:
        assert n in CHANNELS, n
    assert len(LOAD_POINTS) == 10
    for p in LOAD_POINTS:
        assert CHANNELS[f"alpha_{p}_rad"].group == f"aero/{p}"
    assert entity_path("p_net_W") == "/power/p_net_W"
    assert entity_path("tension_N") == "/tether/tension_N"
    assert entity_path("wind_y_m_s") == "/wind/wind_y_m_s"
    assert entity_path("alpha_fin_rad") == "/aero/fin/alpha_fin_rad"
    assert entity_path("r_z_m") == "/kite/r_z_m"
    assert series_name("v_x_m_s") == "v_x [m/s]" and series_name("p_net_W") == "p_net [W]"
    for spec in CHANNELS.values():
        assert spec.unit and spec.description


def test_unregistered_name_raises_and_register_channel_admits_it(tmp_path):
    w = ChannelWriter(tmp_path / "c.parquet")
    with pytest.raises(ValueError, match="my_extra_x"):
        w.append({"time_s": np.zeros(2), "my_extra_x": np.zeros(2)})
    with pytest.raises(ValueError, match="group"):
        register_channel("my_bad_group_x", "m", "d", "nowhere")
    try:
        register_channel("my_extra_x", "m", "an extra", "kite")
        register_channel("my_extra_x", "m", "an extra", "kite")  # idempotent
        with pytest.raises(ValueError, match="already registered"):
            register_channel("my_extra_x", "s", "other", "kite")
        w.append({"time_s": np.zeros(2), "my_extra_x": np.ones(2)})
        w.close()
        assert read_channels(tmp_path / "c.parquet")["my_extra_x"].tolist() == [1.0, 1.0]
    finally:
        ch.CHANNELS.pop("my_extra_x", None)


def test_roundtrip_units_metadata_and_row_groups(tmp_path):
    path = tmp_path / "channels.parquet"
    with ChannelWriter(path, metadata={"run_id": "r-1", "seed": 3}) as w:
        for i in range(3):
            w.append(_batch(5, t0=i * 0.1))
    cols = read_channels(path)
    assert list(cols)[0] == "time_s" and set(cols) == set(CHANNELS)
    assert cols["time_s"].dtype == np.float64 and cols["time_s"].shape == (15,)
    np.testing.assert_array_equal(cols["time_s"][5:10], 0.1 + 0.02 * np.arange(5))   # float64 through Parquet: exact
    meta = read_channel_metadata(path)
    assert meta["file"]["run_id"] == "r-1" and meta["file"]["seed"] == "3"
    assert meta["channels"]["tension_N"]["unit"] == "N"
    assert meta["channels"]["p_net_W"]["description"] == CHANNELS["p_net_W"].description
    assert meta["row_groups"] == 3 and meta["rows"] == 15


def test_batches_must_match_and_have_equal_lengths(tmp_path):
    w = ChannelWriter(tmp_path / "c.parquet")
    w.append({"time_s": np.zeros(3), "p_net_W": np.zeros(3)})
    with pytest.raises(ValueError, match="missing"):
        w.append({"time_s": np.zeros(3)})
    with pytest.raises(ValueError, match="lengths"):
        w.append({"time_s": np.zeros(3), "p_net_W": np.zeros(2)})
    w.close()
    w.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        w.append({"time_s": np.zeros(3), "p_net_W": np.zeros(3)})


def test_interrupted_run_closed_in_finally_keeps_k_batches(tmp_path):
    path = tmp_path / "channels.parquet"
    w = ChannelWriter(path, metadata={"run_id": "x"})
    k = 4
    with pytest.raises(RuntimeError):
        try:
            for i in range(10):
                if i == k:
                    raise RuntimeError("simulation diverged")
                w.append(_batch(7, t0=i))
        finally:
            w.close()
    assert pq.ParquetFile(path).metadata.num_row_groups == k
    assert read_channels(path)["p_net_W"].shape == (k * 7,)


def test_declared_channels_give_an_empty_readable_file(tmp_path):
    path = tmp_path / "c.parquet"
    ChannelWriter(path, channels=["p_net_W", "time_s"]).close()
    cols = read_channels(path)
    assert list(cols) == ["time_s", "p_net_W"] and cols["time_s"].shape == (0,)


def test_a_closed_writer_lets_go_of_pyarrows_writer(tmp_path):
    """pyarrow's ParquetWriter keeps the file metadata of every row group written (~0.8 kB per column and row
    group) for as long as it lives, closed or not; a flight writes one part per chunk for hours, so a closed
    ChannelWriter must not keep it alive (a closed part's writer is gone, the file complete)."""
    import gc
    import weakref
    w = ChannelWriter(tmp_path / "c.parquet", metadata={"run_id": "r"})
    w.append({"time_s": np.arange(3.0), "r_x_m": np.ones(3)})
    inner = weakref.ref(w._writer)
    w.close()
    gc.collect()
    assert inner() is None
    assert pq.ParquetFile(tmp_path / "c.parquet").metadata.num_rows == 3
    w.close()                                          # idempotent
