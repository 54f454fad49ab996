"""The house as the imports draw it: no import circle, the layers respected, every module importable alone.

Read from the source with ``ast`` (module-level imports; function-local ones are listed separately and allowed
only for the heavy optional dependencies named in LAZY), and checked by importing every module as the
first project module of an interpreter.
"""

import ast
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("kite_exudyn", "optim")

#: floors, bottom to top (README "Project layout"): the laws (top-level modules), then the rooms by run kind
#: (subpackages); a module may import only its own floor and lower ones
FLOORS = {
    1: {"errors", "compiled", "params", "frames", "plate", "aero", "wind", "tether", "control", "schedule", "energy",
        "control_surfaces", "allocation", "elastica", "channels", "runs", "flightdata", "derivatives", "checkpoint",
        "closure", "trajectory", "comparison", "reporting", "attached_flow", "validity", "totals", "actuation",
        "executor", "engine", "sections", "layout"},
    2: {"output"},
    3: {"flight", "replay"},
    4: {"plan", "validation"},
    5: {"campaigns"},
    6: {"jobs"},
    7: {"commands", "__main__", "__init__"},
}


def _modules():
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            rel = p.relative_to(ROOT).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), p


def _target(module: str, node: ast.ImportFrom, is_pkg: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_pkg:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _edges(scope: str):
    """(module, imported project module) pairs; scope 'module' = top-level statements, 'function' = inside defs."""
    known = {m for m, _ in _modules()}
    for module, path in _modules():
        tree = ast.parse(path.read_text())
        is_pkg = path.name == "__init__.py"
        nodes = []
        if scope == "module":
            for node in tree.body:
                nodes.append(node)
                if isinstance(node, (ast.If, ast.Try)):        # guarded top-level imports
                    nodes.extend(ast.walk(node))
        else:
            for fn in ast.walk(tree):
                if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    nodes.extend(ast.walk(fn))
        for node in nodes:
            if isinstance(node, ast.ImportFrom):
                target = _target(module, node, is_pkg)
                names = [target] + [f"{target}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                while name and name not in known:
                    name = name.rpartition(".")[0]
                if name and name != module and name.split(".")[0] in PACKAGES:
                    yield module, name, path, node.lineno


def test_no_import_circle():
    graph = {}
    for a, b, _, _ in _edges("module"):
        graph.setdefault(a, set()).add(b)
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(m):] + [m]))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)


def _floor(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "kite_exudyn":
        return None
    name = parts[1] if len(parts) > 1 else "__init__"
    return next((f for f, names in FLOORS.items() if name in names), None)


def test_imports_run_down_the_floors_and_optim_uses_only_laws_and_runs():
    for a, b, path, line in _edges("module"):
        fa, fb = _floor(a), _floor(b)
        if a.startswith("optim"):
            assert not b.startswith("kite_exudyn") or _floor(b) == 1, f"{path}:{line}: optim imports {b}"
            continue
        assert fa is not None, f"{a}: not placed on a floor (add it to FLOORS and the README layout)"
        if fb is not None:
            assert fb <= fa, f"{path}:{line}: {a} (floor {fa}) imports {b} (floor {fb})"
        assert not (b.startswith("kite_exudyn.commands") and not a.startswith(("kite_exudyn.commands", "kite_exudyn.__main__"))), \
            f"{path}:{line}: the library imports the command layer ({b})"


def test_no_function_local_imports_of_project_modules():
    local = [f"{p.relative_to(ROOT)}:{line} imports {b}" for a, b, p, line in _edges("function")]
    assert not local, "function-local imports of project modules:\n" + "\n".join(local)


#: run in one fresh interpreter: for each module, every project module is dropped from ``sys.modules`` and the
#: module is imported first, with file descriptor 1 captured (C-level writes too: exudyn announces its fast build
#: on stdout). Each module is then the first project module imported, as in an interpreter of its own; only the
#: third-party packages (numpy, numba, ...) stay loaded between imports, and they carry no project state.
_IMPORT_EACH = r"""
import importlib, json, os, sys, tempfile
bad = []
for m in sys.argv[1:]:
    for k in [k for k in sys.modules if k.split(".")[0] in ("kite_exudyn", "optim")]:
        del sys.modules[k]
    with tempfile.TemporaryFile() as buf:
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(buf.fileno(), 1)
        err = ""
        try:
            importlib.import_module(m)
        except BaseException as exc:
            err = f"{type(exc).__name__}: {exc}"
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        buf.seek(0)
        out = buf.read().decode(errors="replace")
    if err or out.strip():
        bad.append([m, (err + " " + out)[-400:]])
print(json.dumps(bad))
"""


@pytest.mark.parametrize("package", PACKAGES)
def test_every_module_imports_on_its_own(package):
    """Every module imports as the first project module of an interpreter, and prints nothing on stdout
    (--json owns it)."""
    mods = [m for m, _ in _modules() if m.split(".")[0] == package and not m.endswith("__main__")]
    r = subprocess.run([sys.executable, "-c", _IMPORT_EACH, *mods], capture_output=True, text=True, timeout=300,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    bad = json.loads(r.stdout.strip().splitlines()[-1])
    assert not bad, "\n".join(f"{m}: {out}" for m, out in bad)
    assert len(mods) > 10          # the walk found the package's modules


def test_importing_the_packages_does_not_import_exudyn():
    """``import kite_exudyn, optim`` has no global side effect: Exudyn is loaded where a flight is built."""
    code = "import kite_exudyn, optim, sys; print('exudyn' in sys.modules, hasattr(sys, 'exudynFast'))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False"]


@pytest.mark.parametrize("preset, module", [("", "exudynCPPfast"), ("import sys; sys.exudynFast = False; ", "exudynCPP")])
def test_exudyn_build_is_the_fast_one_unless_the_user_chose(preset, module, monkeypatch):
    """The engine loads Exudyn's build without range checks (same results, faster) unless the user chose one,
    and prints nothing on stdout while doing so (exudyn announces the fast build there)."""
    monkeypatch.delenv("EXUDYN_MODULE", raising=False)
    code = preset + ("from kite_exudyn.engine import load_exudyn; import sys; load_exudyn(); "
                     "print(sorted(k for k in sys.modules if k.startswith('exudyn.exudynCPP'))[0])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [f"exudyn.{module}"]


def test_every_subpackage_is_installed():
    """pyproject.toml lists the packages it installs: every folder of the two packages with an ``__init__.py`` must be
    among them (a room missing there is absent from a non-editable install: the CLI fails to import)."""
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for pkg in PACKAGES for p in (ROOT / pkg).rglob("__init__.py")}
    assert found <= listed, f"not in pyproject.toml [tool.setuptools] packages: {sorted(found - listed)}"

