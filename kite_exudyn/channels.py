"""The named output channels of a run (units, descriptions, groups) and their Parquet I/O.

Entry points: :data:`CHANNELS` (name -> :class:`ChannelSpec`), :func:`register_channel`,
:func:`entity_path` (the rerun entity of a channel), :class:`ChannelWriter` (incremental Parquet,
one row group per batch), :func:`read_channels`, :func:`read_channel_metadata`.

Every stored quantity carries its unit in its name (``tension_N``, ``time_s``). A channel's
``group`` decides where it lives in the rerun recording: ``kite``, ``wind``, ``tether``, ``power``
or ``aero/<load point>`` -> entity ``/<group>/<name>``. Writing a name that is not registered
raises ``ValueError`` naming it; extra channels are added with :func:`register_channel`.

Example::

    with ChannelWriter(run.file("channels.parquet"), metadata={"run_id": run.run_id}) as w:
        w.append({"time_s": t, "p_net_W": p, ...})      # one row group per call
    cols = read_channels(run.file("channels.parquet"))  # {"time_s": array, ...}
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from .aero import LOAD_POINT_NAMES
from .params import SURFACE_NAMES

__all__ = ["ChannelSpec", "CHANNELS", "GROUPS", "register_channel", "entity_path",
           "series_name", "ChannelWriter", "ChannelsOnDisk", "read_channels", "read_channel_metadata",
           "merge_channel_files"]

#: Top-level groups; ``aero`` is always ``aero/<point>``.
GROUPS: tuple[str, ...] = ("kite", "wind", "tether", "power", "aero")


@dataclass(frozen=True)
class ChannelSpec:
    """One channel: SI ``unit`` (as in its name), one-line ``description``, rerun ``group``."""

    unit: str
    description: str
    group: str


def _check_group(group: str) -> None:
    head, _, tail = group.partition("/")
    if head not in GROUPS or (head == "aero") != bool(tail) or "/" in tail:
        raise ValueError(f"channel group {group!r}: expected one of kite, wind, tether, power, "
                         "aero/<point>")


CHANNELS: dict[str, ChannelSpec] = {}


def register_channel(name: str, unit: str, description: str, group: str) -> ChannelSpec:
    """Register an extra output channel; re-registering the same spec is a no-op.

    Raises ValueError for a bad name or group, or a name already registered differently.
    """
    if not name or not name.replace("_", "").isalnum() or name[0].isdigit():
        raise ValueError(f"channel name {name!r}: expected letters, digits and underscores")
    _check_group(group)
    spec = ChannelSpec(unit=unit, description=description, group=group)
    old = CHANNELS.get(name)
    if old is not None and old != spec:
        raise ValueError(f"channel {name!r} is already registered as {old}")
    CHANNELS[name] = spec
    return spec


def _builtin() -> None:
    k = "kite"
    for name, unit, desc, group in [
        ("time_s", "s", "simulated time (the recording's sim_time timeline)", k),
        ("r_x_m", "m", "kite (fuselage centre) position, x component in F_a", k),
        ("r_y_m", "m", "kite (fuselage centre) position, y component in F_a", k),
        ("r_z_m", "m", "kite (fuselage centre) position, z component in F_a (up)", k),
        ("v_x_m_s", "m/s", "kite velocity, x component in F_a", k),
        ("v_y_m_s", "m/s", "kite velocity, y component in F_a", k),
        ("v_z_m_s", "m/s", "kite velocity, z component in F_a", k),
        ("roll_rad", "rad", "roll angle, derived from C_fa (plot output only)", k),
        ("pitch_rad", "rad", "pitch angle, derived from C_fa (plot output only)", k),
        ("yaw_rad", "rad", "yaw angle, derived from C_fa (plot output only)", k),
        ("pitch_desired_rad", "rad", "desired pitch of the attitude controller (from the trajectory)", k),
        ("roll_desired_rad", "rad", "desired roll of the attitude controller (the schedule's, plus a tracker's "
         "correction)", k),
        ("yaw_desired_rad", "rad", "desired yaw of the attitude controller (the schedule's, plus a tracker's "
         "correction)", k),
        ("bank_rad", "rad", "flown bank: the body's up axis made normal to the apparent wind, its angle from wings "
         "level toward the horizontal normal (v x a3)/|v x a3| (the crosswind planner's bank, "
         "optim.pointmass3d.flown_bank_alpha; v the kite's velocity relative to the air)", k),
        ("bank_desired_rad", "rad", "bank of the desired attitude in the same apparent wind (as bank_rad)", k),
        ("wingtip_deflection_m", "m", "right wing: elastic deflection of its leading-edge tip (the paper's w(c, l)), "
         "positive upward (along +f3 of the undeformed wing; the paper's clamp has the wing frame's z = -f3, so this "
         "is -w there)", k),
        ("left_wingtip_deflection_m", "m", "left wing: elastic deflection of its tip, positive upward: the trailing-edge "
         "tip under the paper's clamp (its leading edge is the clamped edge, w = 0 there), the leading-edge tip under "
         "the root clamp", k),
        ("wing_deflection_ratio", "-", "linear-validity monitor: largest elastic |w| over both wings' plates (9 x 9 "
         "grid with the free corners) / the clamp-to-free-edge length (0.75 m paper clamp, 3 m root clamp); linear "
         "plate theory is trusted to 0.1 (kite_exudyn.validity)", k),
        ("wing_slope_rad", "rad", "linear-validity monitor: largest elastic slope arctan |grad w| over both wings' "
         "plates", k),
        ("wing_load_N", "N", "aerodynamic load across the plate (along the wing's normal, positive upward at rest), "
         "summed over a wing's three load points, of the wing with the larger |load|", k),
        ("airspeed_m_s", "m/s", "kite speed relative to the air at the fuselage centre", k),
        ("wind_x_m_s", "m/s", "wind velocity at the kite, x component in F_a", "wind"),
        ("wind_y_m_s", "m/s", "wind velocity at the kite, y component in F_a", "wind"),
        ("wind_z_m_s", "m/s", "wind velocity at the kite, z component in F_a", "wind"),
        ("tension_N", "N", "tether tension at the kite |f_T|", "tether"),
        ("reel_out_speed_m_s", "m/s", "tether reel-out speed (positive paying out)", "tether"),
        ("winch_force_N", "N", "winch force T (winch torque / drum radius)", "tether"),
        ("tether_length_m", "m", "unstretched tether length paid out", "tether"),
        ("p_tether_W", "W", "tether power |f_T| x reel-out speed", "power"),
        ("p_attitude_W", "W", "attitude-control power -tau_c . omega_f", "power"),
        ("p_net_W", "W", "net power P_tether + P_attitude", "power"),
        ("e_tether_J", "J", "tether energy, integral of p_tether_W", "power"),
        ("e_attitude_J", "J", "attitude-control energy, integral of p_attitude_W", "power"),
        ("e_net_J", "J", "net energy, integral of p_net_W", "power"),
        # the energy balance of the kiteplane: the power of each load on it, and its mechanical energy
        ("p_aero_W", "W", "power of all aerodynamic loads on the kiteplane (sum f_k . v_k)", "power"),
        ("p_tether_kite_W", "W", "power of the tether force on the kiteplane (f_T . v_com)", "power"),
        ("p_control_W", "W", "power of the control torque on the fuselage (tau_c . omega_f)", "power"),
        ("e_mech_J", "J", "kiteplane mechanical energy: kinetic + wing strain + gravity potential", "power"),
        ("attitude_error_rad", "rad", "attitude error: the rotation angle of C_fd = C_fa C_da^T (fuselage against "
         "the desired frame)", k),
    ]:
        register_channel(name, unit, desc, group)
    # surfaces mode (control.actuation = "surfaces"): deflections, commands, rates, the allocation
    for s in SURFACE_NAMES:
        register_channel(f"delta_{s}_rad", "rad", f"deflection of the {s} (trailing edge down / rudder to the "
                         "left positive: raises its strip's C_L)", "kite")
        register_channel(f"delta_command_{s}_rad", "rad", f"allocated command of the {s} over the control step",
                         "kite")
        register_channel(f"delta_rate_{s}_rad_s", "rad/s", f"deflection rate of the {s} over the control step",
                         "kite")
    for ax, what in (("f1", "pitch"), ("f2", "roll"), ("f3", "yaw")):
        register_channel(f"tau_demand_{ax}_N_m", "N m", f"attitude controller's demand tau_c about {ax} ({what})",
                         "kite")
        register_channel(f"allocation_residual_{ax}_N_m", "N m", f"allocation residual (B delta - tau_c) about {ax}",
                         "kite")
    register_channel("allocation_saturated", "-", "1 when a travel or rate bound was active in the step's "
                     "allocation, else 0", "kite")
    for p in LOAD_POINT_NAMES:
        register_channel(f"alpha_{p}_rad", "rad", f"effective angle of attack at load point {p} "
                         "(quarter chord)", f"aero/{p}")


_builtin()


def entity_path(name: str) -> str:
    """The rerun entity of a registered channel: ``/<group>/<name>``."""
    return f"/{_spec(name).group}/{name}"


def series_name(name: str) -> str:
    """The series label with its unit, e.g. ``p_net [W]`` for ``p_net_W``."""
    spec = _spec(name)
    suffix = "_" + spec.unit.replace("/", "_")
    base = name[: -len(suffix)] if name.endswith(suffix) else name
    return f"{base} [{spec.unit}]"


def _spec(name: str) -> ChannelSpec:
    try:
        return CHANNELS[name]
    except KeyError:
        raise ValueError(f"unregistered channel {name!r} (register it with register_channel)") from None


def _check_names(names: Iterable[str]) -> list[str]:
    names = list(names)
    unknown = [n for n in names if n not in CHANNELS]
    if unknown:
        raise ValueError(f"unregistered channel(s) {', '.join(map(repr, unknown))} "
                         "(register them with register_channel)")
    return names


class ChannelWriter:
    """Incremental Parquet writer of channels: one float64 row group per :meth:`append`.

    ``ChannelWriter(path, channels=None, metadata=None)``. The column set is ``channels`` or,
    if None, the keys of the first batch (``time_s`` first, then registry order); every later
    batch must carry exactly the same names. Field metadata holds ``unit`` and ``description``;
    file metadata holds ``metadata`` (e.g. run_id; values JSON-encoded unless str).
    The file is complete once :meth:`close` ran (call it in ``finally``; the writer is also a
    context manager): a run interrupted after k batches leaves a readable file of k row groups.
    """

    def __init__(self, path: str | Path, channels: Iterable[str] | None = None,
                 metadata: Mapping[str, object] | None = None):
        self.path = Path(path)
        self._metadata = {str(k): (v if isinstance(v, str) else json.dumps(v))
                          for k, v in (metadata or {}).items()}
        self._names: list[str] | None = _order(_check_names(channels)) if channels is not None else None
        self._writer = None
        self._schema = None
        self.batches = 0
        self.rows = 0
        self._closed = False

    @property
    def channels(self) -> list[str] | None:
        return None if self._names is None else list(self._names)

    def _open(self):
        import pyarrow as pa
        import pyarrow.parquet as pq
        fields = [pa.field(n, pa.float64(), nullable=False,
                           metadata={"unit": CHANNELS[n].unit, "description": CHANNELS[n].description,
                                     "group": CHANNELS[n].group})
                  for n in self._names]
        meta = dict(self._metadata)
        meta["kite_exudyn.format"] = "channels/1"
        self._schema = pa.schema(fields, metadata=meta)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = pq.ParquetWriter(self.path, self._schema, compression="zstd")

    def append(self, columns: Mapping[str, np.ndarray]) -> None:
        """Write one batch (one row group): ``{name: 1-D array}``, all the same length."""
        if self._closed:
            raise ValueError(f"{self.path}: ChannelWriter is closed")
        names = _check_names(columns)
        if self._names is None:
            self._names = _order(names)
        if set(names) != set(self._names):
            missing = sorted(set(self._names) - set(names))
            extra = sorted(set(names) - set(self._names))
            raise ValueError(f"batch channels differ from the file's: missing {missing}, extra {extra}")
        arrays = {n: np.ascontiguousarray(columns[n], dtype=np.float64).reshape(-1) for n in names}
        lengths = {a.shape[0] for a in arrays.values()}
        if len(lengths) != 1:
            raise ValueError(f"batch columns have different lengths {sorted(lengths)}")
        if self._writer is None:
            self._open()
        import pyarrow as pa
        table = pa.Table.from_arrays([pa.array(arrays[n]) for n in self._names], schema=self._schema)
        self._writer.write_table(table, row_group_size=max(1, table.num_rows))
        self.batches += 1
        self.rows += table.num_rows

    def close(self) -> None:
        """Finish the file (idempotent). With no batch written and a known column set, an empty file."""
        if self._closed:
            return
        self._closed = True
        if self._writer is None and self._names is not None:
            self._open()
        if self._writer is not None:
            self._writer.close()
            # pyarrow's writer keeps the file's metadata (~0.8 kB per column and row group, measured: 38 kB per
            # 2 s batch of a flight's 45 channels) for as long as it lives, closed or not: let it go
            self._writer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _order(names: list[str]) -> list[str]:
    rank = {n: i for i, n in enumerate(CHANNELS)}
    return sorted(dict.fromkeys(names), key=lambda n: rank[n])


def read_channels(path: str | Path, names: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """All (or the named) channels of a channels Parquet file as ``{name: float64 array}``."""
    import pyarrow.parquet as pq
    table = pq.read_table(Path(path), columns=None if names is None else list(names))
    return {n: table.column(n).to_numpy().astype(np.float64, copy=False) for n in table.column_names}


class ChannelsOnDisk(Mapping):
    """The channels of a Parquet file as a read-only mapping ``{name: float64 array}``, read lazily: a
    column is read from the file the first time it is asked for, then kept. A flight's result holds this
    instead of its channels, so a long flight costs no memory for them until they are used.
    A missing or empty file reads as no channels."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._names: list[str] | None = None
        self._cache: dict[str, np.ndarray] = {}

    def _keys(self) -> list[str]:
        if self._names is None:
            if not self.path.exists():
                self._names = []
            else:
                import pyarrow.parquet as pq
                pf = pq.ParquetFile(self.path)
                self._names = list(pf.schema_arrow.names) if pf.metadata.num_rows else []
        return self._names

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            if name not in self._keys():
                raise KeyError(name)
            self._cache[name] = read_channels(self.path, [name])[name]
        return self._cache[name]

    def __iter__(self):
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def __repr__(self) -> str:
        return f"ChannelsOnDisk({str(self.path)!r}, {len(self)} channels)"


#: rows per row group of a joined channel file (5.5 min at 50 Hz): a Parquet writer keeps ~1 kB of metadata per
#: column and row group in memory until it closes (measured with pyarrow 18+), so a day of 2 s batches would cost
#: GBs, while the join holds one row group's tables and their concatenation: measured on 90 parts of 2000 rows x 45
#: channels, the join's peak above the flight's is 84 MB at 65 536 rows, 30 MB at 16 384, 17 MB at 4096 (a day:
#: 264 row groups, ~10 MB of metadata)
MERGED_ROW_GROUP_ROWS = 16_384


def merge_channel_files(parts: Iterable[str | Path], path: str | Path, *, until_s: float | None = None) -> int:
    """Write the rows of the channel files ``parts`` (in order) into one file ``path`` in row groups of
    :data:`MERGED_ROW_GROUP_ROWS` (memory: one row group), keeping rows with ``time_s <= until_s`` when given;
    the file is written beside ``path`` and renamed onto it (atomic). Returns the number of rows written. One
    part and no ``until_s``: the part is renamed."""
    import os

    import pyarrow as pa
    import pyarrow.parquet as pq
    parts, path = [Path(p) for p in parts], Path(path)
    if len(parts) == 1 and until_s is None:
        rows = pq.ParquetFile(parts[0]).metadata.num_rows
        os.replace(parts[0], path)
        return rows
    tmp = path.with_name(path.name + ".tmp")
    writer, rows, buf, n_buf = None, 0, [], 0

    def write(tables):
        nonlocal writer
        table = pa.concat_tables(tables)
        if writer is None:
            writer = pq.ParquetWriter(tmp, table.schema, compression="zstd")
        writer.write_table(table, row_group_size=max(1, table.num_rows))

    try:
        for part in parts:
            pf = pq.ParquetFile(part)
            for g in range(pf.metadata.num_row_groups):
                table = pf.read_row_group(g)
                if until_s is not None:
                    t = table.column("time_s").to_numpy()
                    table = table.slice(0, int(np.searchsorted(t, until_s, side="right")))
                if not table.num_rows:
                    continue
                buf.append(table)
                n_buf += table.num_rows
                rows += table.num_rows
                if n_buf >= MERGED_ROW_GROUP_ROWS:
                    write(buf)
                    buf, n_buf = [], 0
        if buf:
            write(buf)
    finally:
        if writer is not None:
            writer.close()
    if writer is None:
        return 0
    os.replace(tmp, path)
    return rows


def read_channel_metadata(path: str | Path) -> dict:
    """``{"file": {key: str}, "channels": {name: {"unit", "description", "group"}}, "row_groups": n}``."""
    import pyarrow.parquet as pq
    pf = pq.ParquetFile(Path(path))
    schema = pf.schema_arrow
    file_meta = {k.decode(): v.decode() for k, v in (schema.metadata or {}).items()
                 if not k.startswith(b"ARROW:")}
    chans = {f.name: {k.decode(): v.decode() for k, v in (f.metadata or {}).items()} for f in schema}
    return {"file": file_meta, "channels": chans, "row_groups": pf.metadata.num_row_groups,
            "rows": pf.metadata.num_rows}
