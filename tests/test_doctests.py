"""The ``>>>`` examples in the docstrings of the public names run and print what they say.

Collected from the modules that define the public names of ``kite_exudyn`` and ``optim`` (the names of both
``__all__``), so an example added to any of them is run here; each prints rounded values, so another CPU's
rounding cannot change its output.
"""

import doctest
import importlib
from pathlib import Path

import pytest

import kite_exudyn
import optim

ROOT = Path(__file__).resolve().parents[1]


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


def _missing_examples() -> list[str]:
    """The public names of ``kite_exudyn`` and ``optim`` whose docstring has no ``>>>`` example and that no tutorial
    uses (the tutorials' uses as the site's API page reads them: ``docs/_ext/kx_reference.tutorial_uses``)."""
    import inspect
    import sys
    ext = str(ROOT / "docs" / "_ext")
    if ext not in sys.path:
        sys.path.insert(0, ext)
    import kx_reference
    uses = set().union(*kx_reference.tutorial_uses(str(ROOT / "docs")).values())
    missing = []
    for pkg in (kite_exudyn, optim):
        for name in pkg.__all__:
            if name.startswith("__"):
                continue
            obj = getattr(pkg, name)
            doc = inspect.getdoc(obj) if (inspect.isclass(obj) or callable(obj)) else kx_reference._attr_doc(pkg, name)
            if not (doc and ">>>" in doc) and f"{pkg.__name__}.{name}" not in uses:
                missing.append(f"{pkg.__name__}.{name}")
    return missing


def test_every_public_name_has_an_example_that_runs():
    """Each public name has a ``>>>`` example (run by the test below) or is used in a tutorial (run by the site
    build in tests/test_docs.py)."""
    missing = _missing_examples()
    assert not missing, "public names with neither an example nor a tutorial use: " + ", ".join(missing)


@pytest.mark.parametrize("module", MODULES)
def test_docstring_examples_run(module):
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in _examples(module):
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0 and result.failed == 0, f"{module}: {result.failed} of {result.attempted} failed"
