"""Model file loading and validation."""

import dataclasses
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from kite_exudyn import ModelError, default_model_path, load_model
from kite_exudyn.params import WING_CLAMP_READINGS, builtin_model_path, model_from_dict, model_to_dict

MODEL_FILES = sorted((Path(__file__).resolve().parents[1] / "models").glob("*.toml"))


def _raw():
    return tomllib.loads(default_model_path().read_text())


def test_default_model_loads_and_matches_paper():
    m = load_model()
    assert m.kiteplane.total_mass_kg == 1.0
    assert m.wing.chord_m == 0.75 and m.wing.thickness_m == 0.02 and m.wing.youngs_modulus_Pa == 1e8
    # products and sums of the file's decimal values: one or two roundings each (4 eps)
    eps = 2.220446049250313e-16
    assert m.wing.area_m2 == pytest.approx(2.25, rel=4 * eps)          # paper: 2.25 m^2 per wing
    assert 2 * m.wing.span_m + 2 * m.fuselage.radius_m == pytest.approx(6.5, rel=4 * eps)
    assert m.fuselage_mass_kg + 2 * m.wing.mass_kg == pytest.approx(1.0, rel=4 * eps)
    assert len(m.sha256) == 64


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.name)
def test_every_field_of_the_file_has_a_unit_and_a_reason_comment(path):
    for line in path.read_text().splitlines():
        s = line.strip()
        if not s or s.startswith("#") or s.startswith("["):
            continue
        key = s.split("=")[0].strip()
        if key == "base":                    # the file it inherits from, not a parameter
            continue
        assert "#" in s, f"{key}: no comment"
        comment = s.split("#", 1)[1]
        # the source of the value: the model's paper ([paper]: Caverly & Forbes 2018; [Malz 2019]: the AP2's
        # reference model) or a gap with its reason
        assert any(tag in comment for tag in ("[paper]", "[Malz 2019]", "[gap]")), \
            f"{key}: neither [paper], [Malz 2019] nor [gap]"


@pytest.mark.parametrize("section,key,value,fragment", [
    ("wing", "mass_kg", 0.0, "wing.mass_kg: expected a value > 0"),
    ("wing", "chord_m", -1.0, "wing.chord_m: expected a value > 0"),
    ("wing", "poisson_ratio", 0.5, "wing.poisson_ratio: expected a value < 0.5"),
    ("wing", "poisson_ratio", -1.0, "wing.poisson_ratio: expected a value > -1"),
    ("wing", "thickness_m", 0.75, "wing.thickness_m: expected a value < chord_m"),
    ("wing", "basis_x", 2.5, "wing.basis_x: expected an integer"),
    ("wing", "youngs_modulus_Pa", "100 MPa", "wing.youngs_modulus_Pa: expected a number"),
    ("tether", "stiffness_N_m", float("nan"), "tether.stiffness_N_m: expected a finite number"),
    ("initial", "position_m", [0.0, 1.0], "initial.position_m: expected a list of 3 numbers"),
])
def test_bad_values_name_field_expected_and_given(section, key, value, fragment):
    raw = _raw()
    raw[section][key] = value
    with pytest.raises(ModelError) as e:
        model_from_dict(raw)
    assert fragment in str(e.value)
    assert repr(value) in str(e.value)


def test_missing_and_unknown_keys():
    raw = _raw()
    del raw["wing"]["chord_m"]
    with pytest.raises(ModelError, match=r"wing\.chord_m: missing field"):
        model_from_dict(raw)
    raw = _raw()
    raw["wing"]["colour"] = "red"
    with pytest.raises(ModelError, match=r"wing\.colour: unknown key"):
        model_from_dict(raw)
    raw = _raw()
    raw["propeller"] = {}
    with pytest.raises(ModelError, match=r"propeller: unknown section"):
        model_from_dict(raw)


def test_model_is_frozen_and_replace_revalidates():
    m = load_model()
    with pytest.raises(Exception):
        m.wing.mass_kg = 2.0
    stiff = m.replace(wing__youngs_modulus_Pa=2e8)
    assert stiff.wing.youngs_modulus_Pa == 2e8 and m.wing.youngs_modulus_Pa == 1e8
    with pytest.raises(ModelError, match="wing.mass_kg"):
        m.replace(wing__mass_kg=0.6)   # leaves no mass for the fuselage


def test_cli_bad_model_file_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    text = default_model_path().read_text().replace("poisson_ratio = 0.3", "poisson_ratio = 0.7")
    bad.write_text(text)
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "validate", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0
    assert "wing.poisson_ratio" in r.stderr and "0.7" in r.stderr
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "validate", str(tmp_path / "nope.toml")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "cannot be read" in r.stderr


def test_wing_clamp_accepts_the_two_readings_and_names_them_when_wrong():
    m = load_model()
    assert WING_CLAMP_READINGS == ("paper", "root")
    for reading in WING_CLAMP_READINGS:
        assert m.replace(wing__clamp=reading).wing.clamp == reading
    for bad in ("tip", "Paper", 1, None):
        raw = _raw()
        raw["wing"]["clamp"] = bad
        with pytest.raises(ModelError) as e:
            model_from_dict(raw)
        msg = str(e.value)
        assert msg.count("\n") == 0
        assert msg.startswith("wing.clamp: expected one of 'paper', 'root'") and repr(bad) in msg
    raw = _raw()
    del raw["wing"]["clamp"]
    with pytest.raises(ModelError, match=r"wing\.clamp: missing field"):
        model_from_dict(raw)


def test_clamp_reading_sets_the_plate_extents():
    w = load_model().wing
    paper, root = (load_model().replace(wing__clamp=r).wing for r in ("paper", "root"))
    assert paper.plate_extents_m == (w.chord_m, w.span_m) and paper.clamp_to_free_edge_m == w.chord_m
    assert root.plate_extents_m == (w.span_m, w.chord_m) and root.clamp_to_free_edge_m == w.span_m


# The variants inherit the default (base = "caverly2018"); they may differ from it only in these [wing] values,
# and must have exactly these values there (whatever reading the default uses).
VARIANTS = {
    "caverly2018_root_clamp.toml": {"clamp": "root", "youngs_modulus_Pa": 1.0e8},
    "caverly2018_root_clamp_stiff.toml": {"clamp": "root", "youngs_modulus_Pa": 1.0e10},
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_variant_model_files_differ_from_the_default_only_where_they_say(name):
    path = default_model_path().parent / name
    variant, default = model_to_dict(load_model(path)), model_to_dict(load_model())
    allowed = VARIANTS[name]
    for section, table in default.items():
        for key, value in table.items():
            if section == "wing" and key in allowed:
                assert variant[section][key] == allowed[key], f"{name}: wing.{key}"
            else:
                assert variant[section][key] == value, f"{name}: {section}.{key} differs from the default"
    assert load_model(path).bases and load_model(path).bases[0][0] == str(default_model_path())
    # every value that differs is marked "variant" in its comment
    for line in path.read_text().splitlines():
        key = line.split("=")[0].strip()
        if "=" in line and not line.lstrip().startswith("#") and key in allowed and \
                default["wing"][key] != allowed[key]:
            assert "variant" in line.split("#", 1)[1], f"{name}: wing.{key} differs without a 'variant' reason"


def test_stiff_root_variant_is_linear_at_500_N():
    """The reason written in the stiff variant's header, recomputed: at the 500 N tether tension carried as
    250 N per wing, the root-clamped strip's load parameter P L^2/EI is below 0.5 and its linear free-edge
    deflection below 0.1 of the span (the paper's E: 42)."""
    from kite_exudyn.elastica import linear_error, wing_strip
    stiff = wing_strip(load_model(default_model_path().parent / "caverly2018_root_clamp_stiff.toml"), "right")
    paper_E = wing_strip(load_model(default_model_path().parent / "caverly2018_root_clamp.toml"), "right")
    assert stiff.clamp == paper_E.clamp == "root" and stiff.length_m == 3.0
    assert stiff.load_parameter(250.0) < 0.5 < 40.0 < paper_E.load_parameter(250.0)
    assert stiff.rr_deflection_m_per_N * 250.0 / stiff.length_m < 0.1
    assert linear_error(stiff.load_parameter(250.0), stiff.stations, stiff.fractions) < 0.005


def test_a_renamed_key_still_loads_and_both_names_are_refused(tmp_path):
    """control.ki_N_m_s (read as N m s, k_d's unit) is now control.ki_N_m_per_s; old files keep loading."""
    text = default_model_path().read_text()
    assert "ki_N_m_per_s = " in text
    old = tmp_path / "old.toml"
    old.write_text(text.replace("ki_N_m_per_s = ", "ki_N_m_s = "))
    assert load_model(old).control.ki_N_m_per_s == load_model().control.ki_N_m_per_s
    both = tmp_path / "both.toml"
    both.write_text(text.replace("ki_N_m_per_s = 4000.0", "ki_N_m_per_s = 4000.0\nki_N_m_s = 4000.0"))
    with pytest.raises(ModelError, match="control.ki_N_m_s: renamed to control.ki_N_m_per_s"):
        load_model(both)
    assert load_model().replace(control__ki_N_m_s=10.0).control.ki_N_m_per_s == 10.0
    child = tmp_path / "child.toml"                 # an old key over a base that has the new one
    child.write_text('base = "caverly2018"\n[control]\nki_N_m_s = 12.0\n')
    assert load_model(child).control.ki_N_m_per_s == 12.0


# --- the additive model choices: wing.model, aerodynamics.model, [derivatives], [rigid_aircraft] ------------


def _ap2_raw():
    return tomllib.loads(builtin_model_path("ampyx_ap2").read_text())


def test_the_default_model_keeps_flexible_wings_and_strips_without_the_new_sections():
    """Files written before the model choices existed load as before: the same values, the new keys defaulted."""
    m = load_model()
    assert m.wing.model == "flexible" and m.aerodynamics.model == "strips"
    assert m.derivatives is None and m.rigid_aircraft is None
    d = model_to_dict(m)
    assert "derivatives" not in d and "rigid_aircraft" not in d
    raw = _raw()
    for section, table in raw.items():          # every value of the file as it was; the rest are new keys' defaults
        cls = type(getattr(m, section))
        defaults = {f.name: f.default for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
        assert {k: v for k, v in d[section].items() if k in table} == table, section
        assert all(k in defaults and v == defaults[k] for k, v in d[section].items() if k not in table), section
    assert set(d) == set(raw)
    assert model_from_dict(d) == m


def test_the_ap2_model_round_trips_and_its_choices_are_checked():
    m = load_model(builtin_model_path("ampyx_ap2"))
    assert model_from_dict(model_to_dict(m)) == m
    assert m.replace(aerodynamics__model="strips").aerodynamics.model == "strips"
    assert m.rigid_aircraft.tether_attachment_m == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("edit, message", [
    (lambda r: r["aerodynamics"].update(model="panels"),
     "aerodynamics.model: expected one of 'strips', 'derivatives', got 'panels'"),
    (lambda r: r["wing"].update(model="stiff"), "wing.model: expected one of 'flexible', 'rigid', got 'stiff'"),
    (lambda r: r.pop("derivatives"), 'derivatives: missing section (required by aerodynamics.model = "derivatives")'),
    (lambda r: r.pop("rigid_aircraft"), 'rigid_aircraft: missing section (required by wing.model = "rigid")'),
    (lambda r: r["derivatives"].update(CX_alpha=[0.4784, 2.5549]),
     "derivatives.CX_alpha: expected a list of 3 numbers, got [0.4784, 2.5549]"),
    (lambda r: r["derivatives"].update(CX_gamma=[0.0, 0.0, 0.0]), "derivatives.CX_gamma: unknown key"),
    (lambda r: r["derivatives"].pop("reference_chord_m"), "derivatives.reference_chord_m: missing field"),
    (lambda r: r["derivatives"].update(reference_area_m2=0.0),
     "derivatives.reference_area_m2: expected a value > 0, got 0.0"),
    (lambda r: r["derivatives"].update(alpha_min_rad=0.2),
     "derivatives.alpha_min_rad: expected a value < alpha_max_rad = 0.15708, got 0.2"),
    (lambda r: r["rigid_aircraft"].update(inertia_kg_m2=[25.0, 32.0, 80.0, 0.0]),
     "rigid_aircraft.inertia_kg_m2: expected a positive-definite inertia whose principal moments meet the "
     "triangle inequality"),
    (lambda r: r["rigid_aircraft"].update(inertia_kg_m2=[25.0, 32.0, 56.0]),
     "rigid_aircraft.inertia_kg_m2: expected a list of 4 numbers"),
])
def test_bad_model_choices_are_one_line_naming_the_field(edit, message):
    raw = _ap2_raw()
    edit(raw)
    with pytest.raises(ModelError) as e:
        model_from_dict(raw)
    assert str(e.value).startswith(message) and "\n" not in str(e.value)


def test_a_strips_model_may_carry_derivatives_unused_and_the_default_may_not_go_rigid_without_its_body():
    raw = _raw()
    raw["aerodynamics"]["model"] = "derivatives"
    with pytest.raises(ModelError, match=r"^derivatives: missing section"):
        model_from_dict(raw)
    raw = _raw()
    raw["derivatives"] = _ap2_raw()["derivatives"]
    assert model_from_dict(raw).derivatives.Cm_alpha == (-0.6027, 0.0, 0.0)
