"""The documentation site builds from the sources with every warning an error, and its generated pages cover the
code: every public name, every key of the model file (with its reason), every channel, every command-line
option, and every tutorial, executed in its quick mode.

The expected lists are read here independently of the generators in docs/_ext: the packages' ``__all__``, the
model file parsed with ``tomllib`` and its comments read line by line, the channel registry after importing every
module, the argument parsers.
"""

import html
import importlib
import json
import pkgutil
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def _sphinx(src: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", *extra,
                           "-d", str(out / "doctrees"), str(src), str(out / "html")],
                          capture_output=True, text=True, timeout=900, cwd=out)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The whole site, built once, fresh, in quick mode (the tutorials' short flights), warnings as errors."""
    out = tmp_path_factory.mktemp("site")
    t0 = time.perf_counter()
    r = _sphinx(DOCS, out, "-D", "kx_tutorials_quick=1")
    wall = time.perf_counter() - t0
    assert r.returncode == 0, f"the site build failed:\n{r.stdout[-3000:]}\n{r.stderr[-8000:]}"
    print(f"site built in {wall:.1f} s")
    return out / "html"


def _text(page: Path) -> str:
    """The page's text: tags dropped, entities decoded, whitespace collapsed."""
    raw = page.read_text()
    raw = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", raw)
    return html.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", raw)))


def _section(page: Path, section_id: str) -> str:
    """The text of one ``<section id=...>`` of a page, up to the next section."""
    raw = page.read_text()
    start = raw.index(f'id="{section_id}"')
    end = raw.find("<section", start)
    chunk = raw[start:end if end > 0 else len(raw)]
    return html.unescape(re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", chunk)))


def test_site_builds_without_warnings(site):
    assert (site / "index.html").is_file()
    for page in ("reference/api_kite_exudyn", "reference/api_optim", "reference/model_file", "reference/channels",
                 "reference/cli", "results", "SPEC", "EXUDYN_NOTES", "PLANNER_NOTES", "RERUN_NOTES",
                 "tutorials/first_flight"):
        assert (site / f"{page}.html").is_file(), page


@pytest.mark.parametrize("package", ["kite_exudyn", "optim"])
def test_api_reference_documents_every_public_name(site, package):
    mod = importlib.import_module(package)
    page = (site / "reference" / f"api_{package}.html").read_text()
    names = [n for n in mod.__all__ if not (n.startswith("__") and n.endswith("__"))]
    missing = [n for n in names if f'id="{package}.{n}"' not in page]
    assert not missing, f"{package}: not documented on the API page: {missing}"
    # and each entry carries its docstring's first words (the text autodoc read from the object)
    text = _text(site / "reference" / f"api_{package}.html")
    for n in names:
        doc = getattr(mod, n).__doc__ if callable(getattr(mod, n)) else None
        if doc and not doc.lstrip().startswith(n + "("):
            words = " ".join(doc.split()[:3]).replace("``", "")
            if "`" not in words and "|" not in words:
                assert words in text, f"{package}.{n}: docstring start {words!r} not on the page"


def test_every_module_has_its_page_with_its_public_names(site):
    import kite_exudyn
    import optim
    modules = [info.name for pkg in (kite_exudyn, optim)
               for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".") if not info.name.endswith("__main__")]
    assert len(modules) >= 40
    index = _text(site / "reference" / "modules" / "index.html")
    for mod in modules:
        assert f" {mod} " in index, mod
        page = site / "reference" / "modules" / f"{mod}.html"
        assert page.is_file(), mod
        text = _text(page)
        for n in getattr(importlib.import_module(mod), "__all__", []):
            assert f" {n} " in text, f"{mod}.{n}"


def test_api_summary_names_the_tutorials_that_use_each_name(site):
    """The summary's example column: every ``kx.<name>`` in a tutorial's code links that tutorial in the name's row."""
    import kite_exudyn
    page = (site / "reference" / "api_kite_exudyn.html").read_text()
    summary = page[page.index('id="kite_exudyn-summary"'):]
    summary = summary[:summary.index("</table>")]
    rows = {re.sub(r"<[^>]+>", "", r).split()[0]: r for r in re.findall(r"<tr.*?</tr>", summary, re.S)[1:]}
    uncovered = []
    for script in sorted((DOCS / "tutorials").glob("*.py")):
        code = "\n".join(line.split("#", 1)[0] for line in script.read_text().splitlines())   # markdown is comments
        for n in set(re.findall(r"\bkx\.(\w+)\b", code)) & set(kite_exudyn.__all__):
            assert f"tutorials/{script.stem}.html" in rows[n], f"{n}: {script.stem} not in its row"
    for n, row in rows.items():
        if row.rstrip().endswith("<p>-</p></td>\n</tr>") or re.search(r"<td><p>-</p></td>\s*</tr>$", row):
            uncovered.append(n)
    print(f"kite_exudyn names without an example yet: {len(uncovered)} of {len(rows)}: {', '.join(uncovered)}")


def _model_file_rows(path: Path) -> dict[str, tuple[str, str]]:
    """``section.key`` -> (tag, reason) from the model file's comments, read line by line."""
    rows, section = {}, ""
    for line in path.read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s[1:s.index("]")]
        elif s and not s.startswith("#") and "=" in s and not s.startswith("base"):
            key = s.split("=", 1)[0].strip()
            comment = s.split("#", 1)[1].strip() if "#" in s else ""
            tag = "paper" if comment.startswith("[paper]") else "chosen" if comment.startswith("[gap]") else ""
            rows[f"{section}.{key}"] = (tag, comment.split("]", 1)[-1].strip())
    return rows


def test_model_reference_has_every_key_with_its_reason(site):
    path = ROOT / "models" / "caverly2018.toml"
    def tables(data, prefix=""):          # {dotted section: {key: value}}, nested tables as their own sections
        out = {}
        for name, table in data.items():
            if isinstance(table, dict):
                out[prefix + name] = {k: v for k, v in table.items() if not isinstance(v, dict)}
                out.update(tables({k: v for k, v in table.items() if isinstance(v, dict)}, prefix + name + "."))
        return out

    sections = tables(tomllib.loads(path.read_text()))
    rows = _model_file_rows(path)
    page = site / "reference" / "model_file.html"
    assert len(rows) == sum(len(t) for t in sections.values()), "every key of the file read with its comment"
    for section, table in sections.items():
        text = _section(page, f"model-{section}")
        for key, value in table.items():
            tag, reason = rows[f"{section}.{key}"]
            assert tag, f"{section}.{key}: the model file gives neither [paper] nor [gap]"
            assert f" {key} " in text, f"{section}.{key} missing from its section"
            assert f" {tag} " in text
            if reason:
                assert " ".join(reason.split()) in text, f"{section}.{key}: reason not on the page"
    # the bounds come from the dataclasses' metadata: spot-check two written in params.py
    assert re.search(r" poisson_ratio float 0\.3 - > -1, < 0\.5 ", _section(page, "model-wing"))
    assert re.search(r" segments int 40 - >= 1, <= 2000 ", _section(page, "model-optimisation"))


def test_model_reference_lists_every_builtin_variant_with_its_changes(site):
    page = site / "reference" / "model_file.html"
    variants = [p for p in sorted((ROOT / "models").glob("*.toml")) if "base" in tomllib.loads(p.read_text())]
    assert variants, "the repository ships variants that inherit"
    for path in variants:
        text = _section(page, f"variant-{path.stem}")
        for key, (tag, reason) in _model_file_rows(path).items():
            assert f" {key} " in text, f"{path.name}: {key}"
            if reason:
                assert " ".join(reason.split()) in text, f"{path.name}: {key} reason"


def test_channel_reference_lists_every_registered_channel(site):
    import kite_exudyn
    for info in pkgutil.walk_packages(kite_exudyn.__path__, "kite_exudyn."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)
    from kite_exudyn.channels import CHANNELS
    text = _text(site / "reference" / "channels.html")
    assert len(CHANNELS) >= 40
    for name, spec in CHANNELS.items():
        assert f" {name} {spec.unit} " in text, name
        assert f"/{spec.group}/{name}" in text, name


def test_cli_reference_lists_every_command_and_option(site):
    import argparse

    from kite_exudyn.commands import build_parser
    page = site / "reference" / "cli.html"
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) >= {"validate", "optimize", "simulate", "figures", "campaign", "run"}
    for name, parser in sub.choices.items():
        text = _section(page, f"cli-{name}")
        assert f"usage: kite-exudyn {name}" in text
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            for flag in action.option_strings:
                assert flag in text, f"{name} {flag}"
            if action.help and "%(" not in action.help:
                assert " ".join(action.help.split()) in text, f"{name} {action.dest}: help text"


def test_tutorials_run_in_quick_mode(site):
    times = json.loads((site / "kx_tutorials.json").read_text())
    scripts = sorted(p.stem for p in (DOCS / "tutorials").glob("*.py"))
    assert scripts and sorted(k.split("/")[-1] for k in times) == scripts
    for doc, info in times.items():
        assert info["quick"] and not info["failed"], doc
        page = (site / f"{doc}.html").read_text()
        assert "quick mode" in re.sub(r"<[^>]+>", "", page), f"{doc}: the quick parameters cell is shown"
        print(f"{doc}: {info['wall_s']} s wall, {info['cpu_s']} s CPU")
        # the budget, 30 s per tutorial in quick mode, on the build's CPU time: the wall time on the shared
        # 2-core machine is 1-3x it with the load of other jobs (measured alone at load 12: 3.3-8.6 s CPU,
        # 6.5-19.6 s wall), so a wall-time bound would test the machine's load, not the tutorial
        assert info["cpu_s"] < 30.0, (doc, info)
    first = (site / "tutorials" / "first_flight.html").read_text()
    assert first.count('src="data:image/png;base64,') >= 1, "the tutorial's figure is on the page"
    # the quick flight is the 1 s one asked for in the script's header, and it completed
    assert re.search(r"status: completed", first) and re.search(r"simulated 1\.00 s in", first)


def test_a_public_name_without_docstring_fails_the_build(tmp_path):
    """The API directive's check can fail: a package whose public function has no docstring does not build."""
    pkg = tmp_path / "src" / "demo_pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text('"""A demo package."""\n__all__ = ["documented", "bare", "LIMIT"]\n'
                                     '#: a limit (N)\nLIMIT = 5.0\n\n'
                                     'def documented(x):\n    """Return |x| in m (SPEC §1)."""\n    return abs(x)\n\n'
                                     'def bare(x):\n    return x\n')
    src = tmp_path / "site"
    src.mkdir()
    (src / "conf.py").write_text(f"import sys\nsys.path[:0] = [{str(DOCS / '_ext')!r}, {str(tmp_path / 'src')!r}]\n"
                                 "extensions = ['sphinx.ext.autodoc', 'kx_docstrings', 'kx_reference']\n")
    (src / "index.rst").write_text("Demo\n====\n\n.. kx-api:: demo_pkg\n   :require-docstrings:\n")
    r = _sphinx(src, tmp_path)
    assert r.returncode != 0
    assert "demo_pkg.bare: public name without a docstring" in r.stderr
    assert "documented" not in r.stderr and "LIMIT" not in r.stderr
    # with the docstring given, the same package builds, and |x| reads as an absolute value, not a substitution
    (pkg / "__init__.py").write_text((pkg / "__init__.py").read_text().replace(
        "def bare(x):\n", 'def bare(x):\n    """Return x."""\n'))
    r = _sphinx(src, tmp_path)
    assert r.returncode == 0, r.stderr
    text = _text(tmp_path / "html" / "index.html")
    assert "Return |x| in m (SPEC §1)." in text and "a limit (N)" in text


def test_house_docstrings_read_as_meant():
    """The docstring reader (docs/_ext/kx_docstrings.py): |r| stays text, literals and literal blocks untouched,
    ``name: text`` option lists with hanging indents become bullet lists; docutils parses the result cleanly."""
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        from kx_docstrings import fix_lines
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    from docutils.core import publish_doctree
    doc = ["Speed d|r|/dt in m/s; ``|keep|`` and :math:`|x|` unchanged.", "",
           "levels: segments of the explore grid", "    (the last is the problem's).",
           "keep: how many go on.", "", "Example::", "", "    a = |b|", ""]
    fixed = fix_lines(doc)
    assert fixed[0] == r"Speed d\|r\|/dt in m/s; ``|keep|`` and :math:`|x|` unchanged."
    assert fixed[2:5] == ["- levels: segments of the explore grid", "  (the last is the problem's).",
                          "- keep: how many go on."]
    assert fixed[-2] == "    a = |b|"
    tree = publish_doctree("\n".join(fixed), settings_overrides={"report_level": 1, "halt_level": 5})
    messages = [m.astext() for m in tree.findall(lambda n: n.tagname == "system_message")]
    assert not messages, messages
    assert "d|r|/dt" in tree.astext() and len(list(tree.findall(lambda n: n.tagname == "bullet_list"))) == 1
    # the unfixed lines are what plain reST rejects (the reason for the reader)
    raw = publish_doctree("\n".join(doc), settings_overrides={"report_level": 1, "halt_level": 5})
    assert any(n.tagname == "system_message" for n in raw.findall())
