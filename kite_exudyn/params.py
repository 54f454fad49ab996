"""Model parameters: typed, frozen dataclasses loaded from a TOML model file and validated.

Entry points: :func:`load_model` (path or ``None`` for the built-in default),
:func:`default_model_path`, :class:`Model`, :class:`ModelError`; the sections (one frozen dataclass per model-file
table: :class:`~kite_exudyn.sections.Wing`, ...) are declared in :mod:`kite_exudyn.sections` and re-exported here.

Every field carries its unit in its name (SI) and a description and bounds in its dataclass
metadata; :func:`load_model` rejects a missing field, an unknown key, a wrong type or a
non-physical value with one :class:`ModelError` naming the field, the expected and the given
value. The values and the reasons for every choice the paper leaves open live in
``models/caverly2018.toml`` (SPEC §8, §9).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ModelError, parse_text, read_text
from .sections import (ACTUATIONS, AERODYNAMIC_MODELS, DERIVATIVE_COEFFICIENTS, DERIVATIVE_INPUTS, POINTMASS_SOURCES,
                       SURFACE_NAMES, WING_CLAMP_READINGS, WING_MODELS, Aerodynamics, Control, ControlSurfaces,
                       Derivatives, Environment, Fuselage, Initial, Kiteplane, Optimisation, PointMass, RigidAircraft,
                       Simulation, Stabiliser, Tether, WindParameters, Wing)

__all__ = [
    "ModelError", "Model", "load_model", "default_model_path", "builtin_model_path", "model_to_dict", "WING_CLAMP_READINGS",
    "Kiteplane", "Wing", "Fuselage", "Stabiliser", "Aerodynamics", "Environment", "WindParameters",
    "Tether", "Control", "ControlSurfaces", "ACTUATIONS", "SURFACE_NAMES", "Initial", "PointMass", "Optimisation",
    "Simulation", "Derivatives", "RigidAircraft",
    "WING_MODELS", "AERODYNAMIC_MODELS", "DERIVATIVE_COEFFICIENTS", "DERIVATIVE_INPUTS", "POINTMASS_SOURCES",
]



@dataclass(frozen=True)
class Model:
    """The whole kiteplane model: one frozen dataclass per model-file table.

    >>> import kite_exudyn as kx
    >>> model = kx.load_model()
    >>> stiff = model.replace(wing__youngs_modulus_Pa=4e8)     # a copy, validated again
    >>> stiff.wing.youngs_modulus_Pa / model.wing.youngs_modulus_Pa, model.wing.youngs_modulus_Pa
    (4.0, 100000000.0)
    """

    kiteplane: Kiteplane
    wing: Wing
    fuselage: Fuselage
    horizontal_stabiliser: Stabiliser
    vertical_stabiliser: Stabiliser
    aerodynamics: Aerodynamics
    environment: Environment
    wind: WindParameters
    tether: Tether
    control: Control
    initial: Initial
    pointmass: PointMass
    optimisation: Optimisation
    simulation: Simulation
    #: optional section: the control surfaces (required when control.actuation = "surfaces")
    control_surfaces: ControlSurfaces | None = None
    #: optional section: the whole-aircraft derivatives (required when aerodynamics.model = "derivatives")
    derivatives: Derivatives | None = None
    #: optional section: the aircraft as one rigid body (required when wing.model = "rigid")
    rigid_aircraft: RigidAircraft | None = None
    source: str = field(default="<in memory>", compare=False)
    sha256: str = field(default="", compare=False)
    #: the model files this one inherits from (``base = ...``), nearest first, with their SHA-256
    bases: tuple[tuple[str, str], ...] = field(default=(), compare=False)
    #: the ``[identified]`` table of a model file written by ``kite-exudyn identify`` (provenance, free form)
    identified: dict = field(default_factory=dict, compare=False)

    @property
    def fuselage_mass_kg(self) -> float:
        """Fuselage (with tail) mass: total minus the two wings."""
        return self.kiteplane.total_mass_kg - 2 * self.wing.mass_kg

    def replace(self, **sections) -> "Model":
        """Copy with whole sections or ``section__field=value`` entries changed, re-validated.

        Example: ``model.replace(wing__youngs_modulus_Pa=2e8)``.
        """
        data = model_to_dict(self)
        for key, value in sections.items():
            if "__" in key:
                sec, name = key.split("__", 1)
                name = RENAMED_KEYS.get((sec, name), name)
                if sec not in data or name not in data[sec]:
                    raise ModelError(f"{sec}.{name}: unknown parameter")
                data[sec][name] = value
            else:
                if key not in data:
                    raise ModelError(f"{key}: unknown section")
                data[key] = dataclasses.asdict(value) if dataclasses.is_dataclass(value) else dict(value)
        if self.identified:
            data["identified"] = dict(self.identified)
        return model_from_dict(data, source=self.source + " (modified)")


#: the optional sections of a model file (None when absent)
_OPTIONAL_SECTIONS: dict[str, type] = {"control_surfaces": ControlSurfaces, "derivatives": Derivatives,
                                       "rigid_aircraft": RigidAircraft}
_SECTIONS: dict[str, type] = {name: _OPTIONAL_SECTIONS.get(name, tp) for name, tp in typing.get_type_hints(Model).items()
                              if name not in ("source", "sha256", "bases", "identified")}


def _resolve_types(cls) -> dict[str, typing.Any]:
    return typing.get_type_hints(cls)


def _check_value(where: str, value, tp, meta):
    """Type and bound check of one value; returns the converted value."""
    if meta.get("choices"):
        if not isinstance(value, str) or value not in meta["choices"]:
            raise ModelError(f"{where}: expected one of {', '.join(map(repr, meta['choices']))}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ModelError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelError(f"{where}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ModelError(f"{where}: expected a finite number, got {value!r}")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ModelError(f"{where}: expected an integer, got {value!r}")
    elif typing.get_origin(tp) is tuple:
        n = meta.get("length")
        if not isinstance(value, (list, tuple)) or (n is not None and len(value) != n):
            raise ModelError(f"{where}: expected a list of {n} numbers, got {value!r}")
        value = tuple(_check_value(f"{where}[{i}]", v, float, {}) for i, v in enumerate(value))
        return value
    for key, op, text in (("gt", float.__gt__, ">"), ("ge", float.__ge__, ">="),
                          ("lt", float.__lt__, "<"), ("le", float.__le__, "<=")):
        bound = meta.get(key)
        if bound is not None and not op(float(value), float(bound)):
            raise ModelError(f"{where}: expected a value {text} {bound:g}, got {value!r}")
    return value


#: keys renamed since a model file could hold them: (section, old key) -> new key. Old files keep loading.
RENAMED_KEYS = {("control", "ki_N_m_s"): "ki_N_m_per_s"}   # k_i is N m per s; "_N_m_s" read as N m s (k_d's unit)


def _renamed(name: str, table: dict) -> dict:
    """The table with old key names replaced by the new ones (an error if a file gives both)."""
    out = dict(table)
    for (sec, old), new in RENAMED_KEYS.items():
        if sec == name and old in out:
            if new in out:
                raise ModelError(f"{name}.{old}: renamed to {name}.{new}; give only one of them")
            out[new] = out.pop(old)
    return out


def _build_section(name: str, cls, table) -> object:
    if not isinstance(table, dict):
        raise ModelError(f"{name}: expected a table, got {table!r}")
    table = _renamed(name, table)
    hints = _resolve_types(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    for key in table:
        if key not in names:
            raise ModelError(f"{name}.{key}: unknown key (expected one of {', '.join(names)})")
    kwargs = {}
    for f in dataclasses.fields(cls):
        where = f"{name}.{f.name}"
        if f.name not in table and f.default is not dataclasses.MISSING:
            kwargs[f.name] = f.default
            continue
        if f.name not in table:
            if f.default is not dataclasses.MISSING:     # an optional key
                kwargs[f.name] = f.default
                continue
            raise ModelError(f"{where}: missing field ({f.metadata.get('description', '')})")
        kwargs[f.name] = _check_value(where, table[f.name], hints[f.name], f.metadata)
    return cls(**kwargs)


def _check_model(m: Model) -> None:
    """Cross-field physical checks."""
    w = m.wing
    if w.thickness_m >= w.chord_m:
        raise ModelError(f"wing.thickness_m: expected a value < chord_m = {w.chord_m:g}, got {w.thickness_m!r}")
    if m.fuselage_mass_kg <= 0:
        raise ModelError(f"wing.mass_kg: expected a value < total_mass_kg / 2 = "
                         f"{m.kiteplane.total_mass_kg / 2:g} (fuselage mass must stay > 0), got {w.mass_kg!r}")
    span = 2 * w.span_m + 2 * m.fuselage.radius_m
    if abs(span - m.kiteplane.span_m) > 1e-6 * m.kiteplane.span_m:
        raise ModelError(f"kiteplane.span_m: expected 2 wing spans + fuselage diameter = {span:g}, "
                         f"got {m.kiteplane.span_m!r}")
    half = m.fuselage.length_m / 2
    for where, y in (("wing.leading_edge_position_m", w.leading_edge_position_m),
                     ("wing.leading_edge_position_m - chord_m", w.leading_edge_position_m - w.chord_m),
                     ("fuselage.aero_centre_position_m", m.fuselage.aero_centre_position_m),
                     ("horizontal_stabiliser.quarter_chord_position_m", m.horizontal_stabiliser.quarter_chord_position_m),
                     ("vertical_stabiliser.quarter_chord_position_m", m.vertical_stabiliser.quarter_chord_position_m)):
        if not -half <= y <= half:
            raise ModelError(f"{where}: expected a station on the fuselage within [{-half:g}, {half:g}] m, got {y!r}")
    o = m.optimisation
    if o.theta_min_rad >= o.theta_max_rad:
        raise ModelError(f"optimisation.theta_min_rad: expected a value < theta_max_rad = {o.theta_max_rad:g}, "
                         f"got {o.theta_min_rad!r}")
    if o.tension_min_N > o.tension_max_N:
        raise ModelError(f"optimisation.tension_min_N: expected a value <= tension_max_N = {o.tension_max_N:g}, "
                         f"got {o.tension_min_N!r}")
    z0 = m.initial.position_m[2]
    if z0 <= 0:
        raise ModelError(f"initial.position_m[2]: expected a height > 0 m, got {z0!r}")
    if m.control.actuation == "surfaces":
        cs = m.control_surfaces
        if cs is None:
            raise ModelError('control_surfaces: missing section (required by control.actuation = "surfaces")')
        n = cs.control_step_s / m.simulation.step_s
        if abs(n - round(n)) > 1e-9 * n or round(n) < 1:
            raise ModelError(f"control_surfaces.control_step_s: expected a whole multiple of simulation.step_s = "
                             f"{m.simulation.step_s:g}, got {cs.control_step_s!r}")
    if m.aerodynamics.model == "derivatives" and m.derivatives is None:
        raise ModelError('derivatives: missing section (required by aerodynamics.model = "derivatives")')
    if m.wing.model == "rigid" and m.rigid_aircraft is None:
        raise ModelError('rigid_aircraft: missing section (required by wing.model = "rigid")')
    d = m.derivatives
    if d is not None and not d.alpha_min_rad < d.alpha_max_rad:
        raise ModelError(f"derivatives.alpha_min_rad: expected a value < alpha_max_rad = {d.alpha_max_rad:g}, "
                         f"got {d.alpha_min_rad!r}")
    if m.simulation.output_step_s < m.simulation.step_s:
        raise ModelError(f"simulation.output_step_s: expected a value >= step_s = {m.simulation.step_s:g}, "
                         f"got {m.simulation.output_step_s!r}")


def model_from_dict(data: dict, *, source: str = "<in memory>", sha256: str = "",
                    bases: tuple[tuple[str, str], ...] = ()) -> Model:
    """Build and validate a :class:`Model` from a nested dict (the parsed TOML)."""
    if not isinstance(data, dict):
        raise ModelError(f"model: expected a table of sections, got {type(data).__name__}")
    data = dict(data)
    identified = data.pop("identified", {})
    if not isinstance(identified, dict):
        raise ModelError(f"identified: expected a table (the provenance of identified values), got {identified!r}")
    for key in data:
        if key not in _SECTIONS:
            raise ModelError(f"{key}: unknown section (expected one of {', '.join(_SECTIONS)})")
    sections = {}
    for name, cls in _SECTIONS.items():
        if name not in data:
            if name in _OPTIONAL_SECTIONS:
                continue
            raise ModelError(f"{name}: missing section")
        sections[name] = _build_section(name, cls, data[name])
    model = Model(**sections, source=source, sha256=sha256, bases=tuple(bases), identified=dict(identified))
    _check_model(model)
    return model


def model_to_dict(model: Model) -> dict:
    """The model as nested plain dicts (lists for vectors), TOML/JSON-ready."""
    out = {}
    for name in _SECTIONS:
        if getattr(model, name) is None:                  # an optional section left out
            continue
        d = dataclasses.asdict(getattr(model, name))
        out[name] = {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
    return out


def default_model_path() -> Path:
    """Path of the built-in ``models/caverly2018.toml`` (source tree, editable or wheel install).

    >>> default_model_path().name
    'caverly2018.toml'
    """
    source_tree = Path(__file__).resolve().parents[1] / "models" / "caverly2018.toml"
    if source_tree.is_file():          # running from a checkout or an editable install
        return source_tree
    from importlib import resources    # installed from a wheel: models/ ships as kite_exudyn._models
    return Path(str(resources.files("kite_exudyn._models").joinpath("caverly2018.toml")))


def builtin_model_path(name: str) -> Path:
    """The built-in model file ``models/<name>.toml`` (source tree or installed wheel)."""
    return default_model_path().with_name(f"{name}.toml")


def _read_toml(p: Path, where: str) -> tuple[dict, bytes]:
    label = f"{where} {str(p)!r}"
    text = read_text(p, "TOML", ModelError, label)
    # the file's bytes (its SHA-256 is the model's provenance): valid UTF-8 encodes back to the same bytes
    return parse_text(text, tomllib.loads, "TOML", ModelError, label), text.encode("utf-8")


def _resolve_base(base, child: Path) -> Path:
    """``base = "caverly2018"`` names a built-in model; anything with a slash or ending in .toml is a path,
    relative to the file that names it."""
    if not isinstance(base, str) or not base:
        raise ModelError(f"{child}: base: expected a model name (e.g. \"caverly2018\") or a path, got {base!r}")
    if "/" in base or base.endswith(".toml"):
        p = Path(base)
        return p if p.is_absolute() else child.parent / p
    return builtin_model_path(base)


def _merged(p: Path, chain: list[Path]) -> tuple[dict, list[tuple[str, str]]]:
    """The tables of model file ``p`` over those of its bases (recursively); its bases (path, sha256)."""
    if any(p.resolve() == q.resolve() for q in chain):
        raise ModelError(f"model file {str(p)!r}: base: circular inheritance "
                         f"({' -> '.join(str(q) for q in chain + [p])})")
    data, raw = _read_toml(p, "model file" if not chain else "base model file")
    data = {k: _renamed(k, t) if isinstance(t, dict) else t for k, t in data.items()}   # old key names, per file
    base = data.pop("base", None)
    if base is None:
        return data, []
    bp = _resolve_base(base, p)
    if not bp.is_file():
        raise ModelError(f"{p}: base: no model file {str(bp)!r} (expected a built-in model name or a path)")
    parent, bases = _merged(bp, chain + [p])
    braw = bp.read_bytes()
    for key, table in data.items():
        if key in parent and isinstance(parent[key], dict) and isinstance(table, dict):
            parent[key] = {**parent[key], **table}
        else:
            parent[key] = table
    return parent, [(str(bp), hashlib.sha256(braw).hexdigest())] + bases


def load_model(path: str | Path | None = None) -> Model:
    """load_model(path=None) -> Model

    Read and validate a TOML model file; ``None`` loads the built-in default. A file may inherit: ``base =
    "caverly2018"`` (a built-in model) or ``base = "other.toml"`` (a path relative to it) at its top, and then
    list only the tables and values it changes; its keys are checked like any model file's. The model records
    its file (``source``, ``sha256``) and the files it inherits from (``bases``).
    Raises :class:`ModelError` (one line: field, expected, given) on any problem.

    >>> model = load_model()                      # models/caverly2018.toml, the paper's kiteplane
    >>> model.wing.span_m, model.wing.chord_m, model.kiteplane.total_mass_kg
    (3.0, 0.75, 1.0)
    """
    p = default_model_path() if path is None else Path(path)
    data, bases = _merged(p, [])
    raw = p.read_bytes()
    return model_from_dict(data, source=str(p), sha256=hashlib.sha256(raw).hexdigest(), bases=tuple(bases))


_UNITS = (("_kg_m3", "kg/m^3"), ("_N_m_s", "N m s"), ("_N_s_m", "N s/m"), ("_N_m", "N m"), ("_m_s2", "m/s^2"),
          ("_m_s", "m/s"), ("_rad_s", "rad/s"), ("_per_rad", "1/rad"), ("_kg", "kg"), ("_m2", "m^2"),
          ("_Pa", "Pa"), ("_rad", "rad"), ("_s", "s"), ("_m", "m"), ("_N", "N"))


def model_reference_markdown(path: str | Path | None = None) -> str:
    """The model-file reference as a Markdown table: field, value, unit, source, reason (from the comments).

    The README's model reference is this table for the default model (tests/test_mainjob.py checks it).
    """
    p = default_model_path() if path is None else Path(path)
    rows, section = [], ""
    for line in p.read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s.split("]")[0][1:]
            continue
        if not s or s.startswith("#") or "=" not in s:
            continue
        key, rest = s.split("=", 1)
        value, _, comment = rest.partition("#")
        key = key.strip()
        unit = {"ki_N_m_per_s": "N m/s", "k_s": "s", "exponent": "-"}.get(key) or \
            next((u for suf, u in _UNITS if key.endswith(suf)), "-")
        comment = comment.strip()
        source = "paper" if comment.startswith("[paper]") else "chosen" if comment.startswith("[gap]") else ""
        reason = comment.replace("[paper]", "").replace("[gap]", "").strip() or "(given by the paper)"
        rows.append(f"| `{section}.{key}` | {value.strip()} | {unit} | {source} | {reason.replace('|', '/')} |")
    return "\n".join(["| field | default | unit | source | reason |", "|---|---|---|---|---|"] + rows)
