"""Model files that inherit (``base = ...``): the merged model equals the base with the listed values changed,
errors are one line naming what is wrong, and run folders keep every file and the merged result."""

import json
import subprocess
import sys

import pytest

from kite_exudyn import load_model
from kite_exudyn.params import ModelError, builtin_model_path, model_to_dict
from kite_exudyn.runs import new_run


def _write(path, text):
    path.write_text(text)
    return path


def test_a_file_that_inherits_changes_only_what_it_lists(tmp_path):
    child = _write(tmp_path / "stiff.toml", 'base = "caverly2018"\n\n[wing]\nyoungs_modulus_Pa = 4.0e8\n')
    base, m = load_model(), load_model(child)
    want = model_to_dict(base)
    want["wing"]["youngs_modulus_Pa"] = 4.0e8
    assert model_to_dict(m) == want
    assert m.source == str(child) and m.bases[0][0] == str(builtin_model_path("caverly2018"))
    # a chain through a relative path: grandchild -> child -> built-in
    grand = _write(tmp_path / "grand.toml", 'base = "stiff.toml"\n\n[wind]\nreference_speed_m_s = 7.0\n')
    g = load_model(grand)
    want["wind"]["reference_speed_m_s"] = 7.0
    assert model_to_dict(g) == want and [b for b, _ in g.bases] == [str(child), str(builtin_model_path("caverly2018"))]


@pytest.mark.parametrize("text, match", [
    ('base = "no_such_model"\n', "base: no model file"),
    ('base = 3\n', "base: expected a model name"),
    ('base = "caverly2018"\n[wing]\nbogus = 1\n', "wing.bogus: unknown key"),
    ('base = "caverly2018"\n[wing]\nyoungs_modulus_Pa = -1.0\n', "wing.youngs_modulus_Pa: expected a value > 0"),
    ('base = "caverly2018"\n[nonsense]\nx = 1\n', "nonsense: unknown section"),
])
def test_bad_inheritance_is_one_line(tmp_path, text, match):
    p = _write(tmp_path / "bad.toml", text)
    with pytest.raises(ModelError, match=match):
        load_model(p)
    r = subprocess.run([sys.executable, "-m", "kite_exudyn", "validate", str(p), "--logs", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and match.split(":")[0] in r.stderr


def test_circular_inheritance_is_refused(tmp_path):
    _write(tmp_path / "a.toml", 'base = "b.toml"\n')
    _write(tmp_path / "b.toml", 'base = "a.toml"\n')
    with pytest.raises(ModelError, match="circular inheritance"):
        load_model(tmp_path / "a.toml")


def test_run_folders_keep_the_files_and_the_merged_model(tmp_path):
    child = _write(tmp_path / "stiff.toml", 'base = "caverly2018"\n\n[wing]\nyoungs_modulus_Pa = 4.0e8\n')
    m = load_model(child)
    run = new_run(tmp_path / "logs", kind="test")
    run.copy_model(m)
    assert (run.path / "model.toml").read_text() == child.read_text()
    assert (run.path / "model.base1.toml").read_text() == builtin_model_path("caverly2018").read_text()
    assert json.loads((run.path / "model.json").read_text()) == model_to_dict(m)
