"""The ``>>>`` examples in the docstrings of the public names run and print what they say.

Collected from the modules that define the public names of ``kite_exudyn`` and ``optim`` (the names of both
``__all__``), so an example added to any of them is run here; each prints rounded values, so another CPU's
rounding cannot change its output.
"""

import doctest
import importlib

import pytest

import kite_exudyn
import optim


def _defining_modules() -> list[str]:
    mods = {f"kite_exudyn.{m}" for m in kite_exudyn._EXPORTS.values()}
    for name in optim.__all__:
        obj = getattr(optim, name)
        mods.add(getattr(obj, "__module__", None) or "optim")
    return sorted(m for m in mods if m.startswith(("kite_exudyn", "optim")))


def _examples(module: str) -> list[doctest.DocTest]:
    mod = importlib.import_module(module)
    return [t for t in doctest.DocTestFinder(exclude_empty=True).find(mod, module) if t.examples]


MODULES = [m for m in _defining_modules() if _examples(m)]


def test_there_are_examples_to_run():
    # the public names given a ``>>>`` example so far: Model, load_model, default_model_path, ModelError (its
    # module errors), plate_matrices, wing_matrices, clamped_frequencies_hz, KiteSystem, BuildOptions,
    # FlightCallbacks, Wind, optim.PointMassModel, optim.trim, optim.GlobalOptions; the others are shown at work in
    # the tutorials (the API page's example column)
    names = {t.name.rsplit(".", 1)[-1] for m in MODULES for t in _examples(m)}
    assert {"Model", "load_model", "default_model_path", "plate_matrices", "wing_matrices", "clamped_frequencies_hz",
            "KiteSystem", "BuildOptions", "FlightCallbacks", "Wind", "PointMassModel", "trim",
            "GlobalOptions"} <= names, sorted(names)


@pytest.mark.parametrize("module", MODULES)
def test_docstring_examples_run(module):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in _examples(module):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0 and result.failed == 0, f"{module}: {result.failed} of {result.attempted} failed"
