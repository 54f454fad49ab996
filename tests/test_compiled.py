"""The compiled laws' cache is keyed on the text of every law module (kite_exudyn.compiled)."""

import os

import numba

from kite_exudyn.compiled import law_sources_key


def _package(tmp_path, aero_text: str, commands_text: str):
    (tmp_path / "aero.py").write_text(aero_text)
    (tmp_path / "loads.py").write_text("from .compiled import jit\n@jit\ndef load_pass(x):\n    return x\n")
    (tmp_path / "runs.py").write_text(commands_text)
    return tmp_path


def test_key_follows_every_law_module_and_no_other(tmp_path):
    # loads.load_pass inlines aero.point_load: an edit of aero.py alone must change the key (numba's own index
    # checks only the defining file's time stamp), an edit of a module without compiled laws must not.
    base = law_sources_key(_package(tmp_path, "@jit\ndef point_load(a):\n    return a\n", "X = 1\n"))
    aero_edited = law_sources_key(_package(tmp_path, "@jit\ndef point_load(a):\n    return 2 * a\n", "X = 1\n"))
    other_edited = law_sources_key(_package(tmp_path, "@jit\ndef point_load(a):\n    return a\n", "X = 2\n"))
    assert aero_edited != base
    assert other_edited == base


def test_cache_folder_in_use_carries_the_key():
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen:                                  # the user's own folder is left alone by design
        assert os.path.abspath(numba.config.CACHE_DIR) == os.path.abspath(chosen)
    else:
        assert f"numba-{law_sources_key()}" in numba.config.CACHE_DIR
