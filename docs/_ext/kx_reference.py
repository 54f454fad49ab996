"""Sphinx directives that generate the reference pages from the code, so that they cannot drift from it.

- ``.. kx-api:: PACKAGE``: every public name of ``PACKAGE.__all__`` (a summary table, then the autodoc entry of
  each from its docstring; a dataclass also gets the table of its fields). A public name without a docstring is a
  build warning (an error under ``-W``).
- ``.. kx-model-reference::``: every section and key of the model file from the dataclasses of
  :mod:`kite_exudyn.params` (type, unit, bounds, description) with the built-in model's value and its
  ``[paper]`` / ``[gap]`` reason from ``models/caverly2018.toml``. A key without a reason is a build warning.
- ``.. kx-channel-reference::``: every channel of the registry :data:`kite_exudyn.channels.CHANNELS` (after
  importing every module of the package, so that channels registered anywhere are listed), by group.
- ``.. kx-cli-reference::``: every command of ``kite_exudyn.commands.build_parser()`` with its usage and a table
  of its arguments (defaults, choices, help).

All four walk the code at build time: a field, channel, command or public name added later appears without any
edit of the pages.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import inspect
import io
import pkgutil
import sys
import textwrap
import tokenize
import typing
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import make_id

from kx_docstrings import fix_text

logger = logging.getLogger(__name__)


# -- small node builders (generated text goes into text nodes, never through a parser) ------------------------------

def _text_cell(value) -> nodes.Node:
    if isinstance(value, nodes.Node):
        return value
    return nodes.paragraph("", "", nodes.Text("" if value is None else str(value)))


def _literal(text: str) -> nodes.Node:
    return nodes.paragraph("", "", nodes.literal(text, text))


def _xref(target: str, text: str | None = None, reftype: str = "obj") -> nodes.Node:
    text = text or target.rsplit(".", 1)[-1]
    ref = addnodes.pending_xref("", refdomain="py", reftype=reftype, reftarget=target, refexplicit=True,
                                refwarn=False)
    ref += nodes.literal(text, text, classes=["xref", "py", "py-obj"])
    return nodes.paragraph("", "", ref)


def table(headers: list[str], rows: list[list], widths: list[int] | None = None,
          classes: tuple[str, ...] = ()) -> nodes.table:
    """A docutils table of ``rows`` (cells: str or nodes) under ``headers``."""
    widths = widths or [1] * len(headers)
    tbl = nodes.table(classes=["kx-reference", *classes])
    group = nodes.tgroup(cols=len(headers))
    tbl += group
    for w in widths:
        group += nodes.colspec(colwidth=w)
    head = nodes.thead()
    group += head
    row = nodes.row()
    for h in headers:
        row += nodes.entry("", _text_cell(h))
    head += row
    body = nodes.tbody()
    group += body
    for r in rows:
        row = nodes.row()
        for cell in r:
            row += nodes.entry("", _text_cell(cell))
        body += row
    return tbl


class _Sections:
    """Helper for directives that return sections (titles with ids, in the page's table of contents)."""

    def section(self: SphinxDirective, title: str, key: str) -> nodes.section:
        sid = make_id(self.env, self.state.document, "", key)
        sec = nodes.section(ids=[sid], names=[nodes.fully_normalize_name(key)])
        sec += nodes.title(title, title)
        self.state.document.note_implicit_target(sec, sec)
        return sec

    def parse_rst(self: SphinxDirective, text: str, into: nodes.Element) -> nodes.Element:
        """Parse ``text`` (reST, e.g. autodoc directives or a module docstring) into ``into``."""
        lines = StringList(text.splitlines(), source=self.get_source_info()[0])
        self.state.nested_parse(lines, self.content_offset, into)
        return into


def _first_line(doc: str | None) -> str:
    """The first sentence group of a docstring (its first paragraph), without a leading signature line
    (``trim(pm, y_m=y0) -> TrimResult: text`` gives ``text``)."""
    if not doc:
        return ""
    paras = [p for p in inspect.cleandoc(doc).split("\n\n") if p.strip()]
    first = " ".join(paras[0].split())
    head = first.split("(", 1)[0]
    if head.isidentifier() and first.startswith(head + "("):
        depth, end = 0, None
        for i, ch in enumerate(first):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and ch == ")":
                end = i + 1
                break
        if end is not None:
            rest = first[end:].lstrip()
            if rest.startswith("->"):      # the return annotation: up to a colon or the end
                ret, colon, tail = rest[2:].partition(": ")
                rest = tail if colon else ""
            rest = rest.lstrip(":").strip()
            first = rest or (" ".join(paras[1].split()) if len(paras) > 1 else "")
    return first


# -- API reference ---------------------------------------------------------------------------------------------------

def _public_names(module) -> list[str]:
    """``__all__`` without dunders; a module without ``__all__``: the classes and functions it defines."""
    if hasattr(module, "__all__"):
        return [n for n in module.__all__ if not (n.startswith("__") and n.endswith("__"))]
    return [n for n, o in vars(module).items() if not n.startswith("_")
            and (inspect.isclass(o) or inspect.isfunction(o)) and getattr(o, "__module__", None) == module.__name__]


def _attr_doc(module, name: str) -> str:
    """The ``#:`` comment of a module-level constant, from the module that defines it (this one or another of the
    same top-level package that holds the same object)."""
    from sphinx.pycode import ModuleAnalyzer
    top = module.__name__.split(".")[0]
    candidates = [module.__name__] + sorted(m for m in sys.modules if m.startswith(top + ".") or m == top)
    value = getattr(module, name)
    for modname in candidates:
        mod = sys.modules.get(modname)
        if mod is None or getattr(mod, name, object()) is not value:
            continue
        try:
            docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
        except Exception:   # noqa: BLE001 (a module without source: no comment)
            continue
        if ("", name) in docs:
            return "\n".join(docs[("", name)]).strip()
    return ""


def _export(module, name: str):
    """The object a public name stands for. A package that loads its names lazily (``kite_exudyn._EXPORTS``: name
    -> submodule) can have the attribute shadowed by a submodule of the same name once that is imported (``import
    kite_exudyn.identify`` sets ``kite_exudyn.identify`` to the module): the declared export is then the
    submodule's attribute of that name."""
    obj = getattr(module, name)
    exports = getattr(module, "_EXPORTS", {})
    if inspect.ismodule(obj) and name in exports and hasattr(obj, name):
        return getattr(obj, name)
    return obj


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    return "function" if callable(obj) else "data"


def _field_comments(cls) -> dict[str, str]:
    """Trailing ``# comment`` of each annotated field line in a class body (``status: str  # completed | ...``)."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
    except (OSError, TypeError):
        return {}
    comments: dict[int, str] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT:
            comments[tok.start[0]] = tok.string.lstrip("#").strip()
    out = {}
    for node in ast.parse(source).body[0].body:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            c = comments.get(node.end_lineno)
            if c and not c.startswith(":"):
                out[node.target.id] = c
    return out


def _type_text(tp) -> str:
    if isinstance(tp, str):
        return tp
    return getattr(tp, "__name__", None) if isinstance(tp, type) else str(tp).replace("typing.", "")


def dataclass_fields_table(cls) -> nodes.table | None:
    """Name, type, default and description of each field of a dataclass."""
    fields = [f for f in dataclasses.fields(cls) if f.repr or f.init]
    if not fields:
        return None
    comments = _field_comments(cls)
    rows = []
    for f in fields:
        if f.default is not dataclasses.MISSING:
            default = repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = f"{getattr(f.default_factory, '__name__', 'factory')}()"
        else:
            default = "(required)"
        desc = f.metadata.get("description") or comments.get(f.name, "")
        rows.append([_literal(f.name), _type_text(f.type), default, desc])
    return table(["field", "type", "default", "description"], rows, [22, 16, 14, 48])


def _insert_fields(box: nodes.Element, fields: nodes.Node | None) -> None:
    """Put the table of fields after the class's own docstring, before its members."""
    content = next(iter(box.findall(addnodes.desc_content)), None)
    if fields is None or content is None:
        return
    members = [i for i, child in enumerate(content.children) if isinstance(child, (addnodes.desc, addnodes.index))]
    content.insert(members[0] if members else len(content.children), fields)


class ApiDirective(SphinxDirective, _Sections):
    """``.. kx-api:: kite_exudyn``: the module's docstring, a summary table and every public name.

    Options: ``:require-docstrings:`` makes a public name without a docstring a build warning (the packages'
    pages); ``:examples:`` adds a column saying where each name is shown at work (its docstring's example, the
    tutorials that use it); ``:link-reexports:`` documents a class or function defined in another module of the project by a link to
    it instead of a second copy (the module pages).
    """

    required_arguments = 1
    has_content = False
    option_spec = {"require-docstrings": directives.flag, "link-reexports": directives.flag,
                   "examples": directives.flag}

    def _home(self, name: str, n: str, obj) -> str | None:
        """Where ``obj`` is documented when not here (module pages only): the package page when the package exports
        it, else the project module that defines it when that is another one (a re-export); None: here."""
        if "link-reexports" not in self.options:
            return None
        top = name.split(".")[0]
        package = importlib.import_module(top)
        if n in _public_names(package) and _export(package, n) is obj:
            return top
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            return None
        home = getattr(obj, "__module__", "") or ""
        return home if home != name and (home == top or home.startswith(top + ".")) else None

    def run(self):
        name = self.arguments[0]
        module = importlib.import_module(name)
        for modname in [m for m in sys.modules if m == name or m.startswith(name + ".")]:
            self.env.note_dependency(getattr(sys.modules[modname], "__file__", None) or "")
        result: list[nodes.Node] = []
        intro = nodes.container()
        top = name.split(".")[0]
        # a module whose full name is also an exported name of its package (kite_exudyn.identify, the module and
        # the function): the package's entry keeps the name, the module page does not index it again
        clash = name != top and name.rsplit(".", 1)[-1] in _public_names(importlib.import_module(top))
        self.parse_rst(f".. automodule:: {name}\n   :no-members:\n" + ("   :no-index:\n" if clash else ""), intro)
        result += intro.children
        names = _public_names(module)
        if not names:
            return result
        rows = []
        uses = tutorial_uses(self.env.srcdir) if "examples" in self.options else {}
        for path in (Path(self.env.srcdir) / "tutorials").glob("*.py") if uses else ():
            self.env.note_dependency(str(path))
        for n in names:
            obj = _export(module, n)
            kind, home = _kind(obj), self._home(name, n, obj)
            doc = _attr_doc(module, n) if kind == "data" else inspect.getdoc(obj)
            if not doc and "require-docstrings" in self.options:
                logger.warning(f"{name}.{n}: public name without a docstring", location=self.get_location())
            target = (f"{home}.{n}" if home in ("kite_exudyn", "optim") else f"{home}.{obj.__qualname__}") if home \
                else f"{name}.{n}"
            what, messages = self.state.inline_text(fix_text(_first_line(doc)), self.lineno)
            row = [_xref(target, n), kind + (f" (from {home})" if home else ""),
                   nodes.paragraph("", "", *what, *messages)]
            if "examples" in self.options:
                where = nodes.paragraph()
                if _has_example(doc):
                    where += nodes.Text("docstring")
                for doc_name in sorted(d for d, used in uses.items() if f"{name}.{n}" in used):
                    if len(where):
                        where += nodes.Text(", ")
                    ref = addnodes.pending_xref("", refdomain="std", reftype="doc", reftarget="/" + doc_name,
                                                refexplicit=True, refwarn=True)
                    ref += nodes.inline(doc_name, doc_name.split("/")[-1].replace("_", " "))
                    where += ref
                row.append(where if len(where) else "-")
            rows.append(row)
        summary = self.section("Summary", f"{name}-summary")
        if "examples" in self.options:
            summary += nodes.paragraph("", "", nodes.Text(
                "example: where the name is shown at work: its docstring's example, and the tutorials whose code "
                "uses it (read from the tutorials at build time)."))
            summary += table(["name", "kind", "what", "example"], rows, [20, 10, 52, 18])
        else:
            summary += table(["name", "kind", "what"], rows, [22, 14, 64])
        result.append(summary)
        for n in names:
            obj = _export(module, n)
            if self._home(name, n, obj):
                continue                  # linked from the summary to the module that documents it
            full = f"{name}.{n}"
            box = nodes.container()
            kind = _kind(obj)
            if kind == "exception":
                self.parse_rst(f".. autoexception:: {full}\n", box)
            elif kind == "class":
                many = dataclasses.is_dataclass(obj) and len(dataclasses.fields(obj)) > 6
                # a dataclass with many fields: its signature would repeat the table of fields below it
                self.parse_rst(f".. autoclass:: {full}{'(...)' if many else ''}\n", box)
                if dataclasses.is_dataclass(obj):
                    _insert_fields(box, dataclass_fields_table(obj))
            elif kind == "function" and getattr(module, n) is not obj:
                # shadowed by its submodule (see _export): autodoc would find the module; described by hand
                try:
                    sig = str(inspect.signature(obj))
                except (TypeError, ValueError):
                    sig = "(...)"
                doc = fix_text(inspect.getdoc(obj) or "")
                self.parse_rst(f".. py:function:: {n}{sig}\n   :module: {name}\n\n" + textwrap.indent(doc, "   ")
                               + "\n", box)
            elif kind == "function":
                self.parse_rst(f".. autofunction:: {full}\n", box)
            else:
                doc = _attr_doc(module, n)
                value = repr(obj)
                head = f".. py:data:: {n}\n   :module: {name}\n"
                head += f"   :value: {value}\n" if len(value) <= 80 and "\n" not in value else \
                    f"   :type: {type(obj).__name__}\n"
                self.parse_rst(head + "\n" + textwrap.indent(fix_text(doc), "   ") + "\n", box)
            result += box.children
        return result


def tutorial_uses(srcdir: str | Path) -> dict[str, set[str]]:
    """Tutorial docname -> the names of the project's packages its code cells use (``kx.simulate``, ``from optim
    import plan``), read with ``ast`` from ``tutorials/*.py``."""
    from kx_tutorials import parse_percent
    out = {}
    for path in sorted((Path(srcdir) / "tutorials").glob("*.py")):
        used: set[str] = set()
        aliases: dict[str, str] = {}
        for cell in parse_percent(path.read_text()):
            if cell.kind != "code":
                continue
            try:
                tree = ast.parse(cell.source)
            except SyntaxError:
                continue
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    for a in node.names:
                        aliases[a.asname or a.name] = a.name
                elif isinstance(node, ast.ImportFrom) and node.module:
                    used |= {f"{node.module}.{a.name}" for a in node.names}
                elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                        and node.value.id in aliases:
                    used.add(f"{aliases[node.value.id]}.{node.attr}")
        out[f"tutorials/{path.stem}"] = used
    return out


def _has_example(doc: str | None) -> bool:
    return bool(doc) and ("Example" in doc or ">>>" in doc)


def project_modules(packages=("kite_exudyn", "optim")) -> list[str]:
    """Every module of the packages (sub-packages included, ``__main__`` left out), packages first."""
    out = []
    for pkg_name in packages:
        pkg = importlib.import_module(pkg_name)
        out.append(pkg_name)
        out += [info.name for info in pkgutil.walk_packages(pkg.__path__, pkg_name + ".")
                if info.name.rsplit(".", 1)[-1] != "__main__"]
    return out


MODULE_DIR = "reference/modules"


def write_module_pages(app) -> None:
    """``builder-inited``: one page per module under ``docs/reference/modules/`` (generated, not committed), and
    their index. A file is rewritten only when its text changes; pages of modules that no longer exist go."""
    if not app.config.kx_module_pages:
        return
    folder = Path(app.srcdir) / MODULE_DIR
    folder.mkdir(parents=True, exist_ok=True)
    pages = {}
    modules = [m for m in project_modules() if m not in ("kite_exudyn", "optim")]
    for mod in modules:
        title = f"``{mod}``"
        pages[f"{mod}.rst"] = f"{title}\n{'=' * len(title)}\n\n.. kx-api:: {mod}\n   :link-reexports:\n"
    title = "Modules"
    pages["index.rst"] = (f"{title}\n{'=' * len(title)}\n\n"
                          "Every module of the two packages with its public names (``__all__``), each documented once: "
                          "a name the package exports links to the package's page, a name imported from another "
                          "module to that module's page. Generated at build time: a module added to a package appears "
                          "here by itself.\n\n.. kx-module-index::\n\n.. toctree::\n   :hidden:\n\n"
                          + "".join(f"   {m}\n" for m in modules))
    for fname, text in pages.items():
        path = folder / fname
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
    for path in folder.glob("*.rst"):
        if path.name not in pages:
            path.unlink()


class ModuleIndexDirective(SphinxDirective):
    """``.. kx-module-index::``: a table of every module with the first line of its docstring."""

    has_content = False

    def run(self):
        rows = []
        for mod in project_modules():
            m = importlib.import_module(mod)
            what, messages = self.state.inline_text(fix_text(_first_line(m.__doc__)), self.lineno)
            page = "api_" + mod if mod in ("kite_exudyn", "optim") else f"modules/{mod}"
            ref = addnodes.pending_xref("", refdomain="std", reftype="doc", reftarget=f"/reference/{page}",
                                        refexplicit=True, refwarn=True)
            ref += nodes.literal(mod, mod)
            rows.append([nodes.paragraph("", "", ref), nodes.paragraph("", "", *what, *messages)])
        return [table(["module", "what"], rows, [30, 70])]


# -- model-file reference -------------------------------------------------------------------------------------------

def _reference_rows(path: Path) -> dict[str, dict[str, str]]:
    """``section.key`` -> value, unit, source, reason: the rows of :func:`kite_exudyn.params.model_reference_markdown`
    (the README's table, parsed from the model file's comments)."""
    from kite_exudyn.params import model_reference_markdown
    out = {}
    for line in model_reference_markdown(path).splitlines()[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 5:
            continue
        key = cells[0].strip("`")
        out[key] = {"value": cells[1], "unit": cells[2], "source": cells[3], "reason": cells[4]}
    # the Markdown table writes a reason's "|" as "/" (a table cell); the page keeps the comment's own text
    section = ""
    for line in path.read_text().splitlines():
        s = line.strip()
        if s.startswith("["):
            section = s.split("]")[0][1:]
        elif s and not s.startswith("#") and "=" in s and "#" in s:
            key = f"{section}.{s.split('=', 1)[0].strip()}"
            reason = s.split("#", 1)[1].replace("[paper]", "").replace("[gap]", "").strip()
            if key in out and reason and "|" in reason:
                out[key]["reason"] = reason
    return out


def _section_comments(path: Path) -> dict[str, str]:
    """``[section]  # comment`` of the model file: the comment of each table header."""
    out = {}
    for line in path.read_text().splitlines():
        s = line.strip()
        if s.startswith("[") and "]" in s:
            name, _, rest = s[1:].partition("]")
            comment = rest.strip()
            if comment.startswith("#"):
                out[name.strip()] = comment.lstrip("#").strip()
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, tuple):
        return str(list(v))
    return repr(v)


def _unit_of(key: str, rows_of: dict) -> str:
    """The unit of a key from its name, as the model file's table infers it (kite_exudyn.params._UNITS)."""
    from kite_exudyn import params
    for suffix, unit in getattr(params, "_UNITS", ()):
        if key.endswith(suffix):
            return unit
    return "-"


def _bounds_text(meta) -> str:
    parts = []
    for key, op in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
        b = meta.get(key)
        if b is not None:
            parts.append(f"{op} {b:g}" if isinstance(b, (int, float)) and not isinstance(b, bool) else f"{op} {b}")
    if meta.get("choices"):
        parts.append("one of " + ", ".join(repr(c) for c in meta["choices"]))
    if meta.get("length"):
        parts.append(f"{meta['length']} numbers")
    return ", ".join(parts) or "-"


def _sections_of(obj, prefix: str = ""):
    """(dotted section name, section dataclass instance) of a model, nested tables included."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            name = prefix + f.name
            yield name, value
            yield from _sections_of(value, name + ".")


class ModelReferenceDirective(SphinxDirective, _Sections):
    """``.. kx-model-reference::`` (option ``:model: PATH``, default the built-in model)."""

    has_content = False
    option_spec = {"model": directives.unchanged}

    def run(self):
        from kite_exudyn import params, sections
        path = Path(self.options["model"]) if "model" in self.options else params.default_model_path()
        if not path.is_absolute():
            path = Path(self.env.srcdir) / path
        self.env.note_dependency(str(path))
        self.env.note_dependency(params.__file__)
        self.env.note_dependency(sections.__file__)
        model = params.load_model(path)
        rows_of = _reference_rows(path)
        sec_comments = _section_comments(path)
        hints_cache: dict[type, dict] = {}
        result = []
        for section, value in _sections_of(model):
            cls = type(value)
            hints = hints_cache.setdefault(cls, typing.get_type_hints(cls))
            sec = self.section(f"[{section}]", f"model-{section}")
            intro = " ".join(x for x in (sec_comments.get(section, ""),) if x)
            if intro:
                sec += nodes.paragraph("", "", nodes.Text(intro + "."if not intro.endswith(".") else intro))
            doc = inspect.getdoc(cls)
            if doc and cls.__doc__ and not cls.__doc__.startswith(cls.__name__ + "("):   # not dataclass's own
                self.parse_rst(fix_text(doc), sec)
            sec += nodes.paragraph("", "", nodes.Text("Section class: "),
                                   *_xref(f"{cls.__module__}.{cls.__name__}", cls.__name__,
                                          "class").children)
            rows = []
            for f in dataclasses.fields(cls):
                if dataclasses.is_dataclass(getattr(value, f.name)):
                    continue
                key = f"{section}.{f.name}"
                info = rows_of.get(key)
                if info is None and (f.default is not dataclasses.MISSING
                                     or f.default_factory is not dataclasses.MISSING):
                    # an optional key (a default in the dataclass, so that older model files keep loading)
                    info = {"value": _toml_value(getattr(value, f.name)), "unit": _unit_of(f.name, rows_of),
                            "source": "optional", "reason": "not in the model file: the default of "
                                                            f"kite_exudyn.params.{cls.__name__}"}
                elif info is None:
                    logger.warning(f"{path.name}: {key} has no line in the model file (its value and reason)",
                                   location=self.get_location())
                    info = {"value": repr(getattr(value, f.name)), "unit": "-", "source": "", "reason": ""}
                elif not info["source"]:
                    logger.warning(f"{path.name}: {key} has neither a [paper] nor a [gap] tag with its reason",
                                   location=self.get_location())
                rows.append([_literal(f.name), _type_text(hints.get(f.name, f.type)), info["value"], info["unit"],
                             _bounds_text(f.metadata), f.metadata.get("description", ""),
                             info["source"] or "-", info["reason"]])
            sec += table(["key", "type", "default", "unit", "bounds", "meaning", "source", "reason"], rows,
                         [16, 7, 10, 6, 9, 20, 6, 26], classes=("kx-model-table",))
            result.append(sec)
        return result


class ModelVariantsDirective(SphinxDirective, _Sections):
    """``.. kx-model-variants::``: the built-in model files that inherit (``base = ...``): their header comment and
    every key they change, with its value and reason."""

    has_content = False

    def run(self):
        import tomllib

        from kite_exudyn import params, sections
        folder = params.default_model_path().parent
        result = []
        for path in sorted(folder.glob("*.toml")):
            data = tomllib.loads(path.read_text())
            if "base" not in data:
                continue
            self.env.note_dependency(str(path))
            params.load_model(path)               # it must load: a broken variant is a build error, not a page
            header = []
            for line in path.read_text().splitlines():
                if not line.startswith("#"):
                    break
                header.append(line[1:].strip())
            sec = self.section(f"{path.name}", f"variant-{path.stem}")
            sec += nodes.paragraph("", "", nodes.Text(f"base = {data['base']!r}. "), nodes.Text(
                " ".join(" ".join(header).split())))
            rows_of = _reference_rows(path)
            rows = [[_literal(key), info["value"], info["unit"], info["source"] or "-", info["reason"]]
                    for key, info in rows_of.items() if key.split(".")[0]]     # not the top-level ``base``
            sec += table(["key", "value", "unit", "source", "reason"], rows, [24, 10, 6, 6, 54])
            result.append(sec)
        return result


# -- channel reference ----------------------------------------------------------------------------------------------

def import_all(package_name: str) -> list[str]:
    """Import every module of a package (so that every registration at import time has run); the failures."""
    package = importlib.import_module(package_name)
    failed = []
    for info in pkgutil.walk_packages(package.__path__, package_name + "."):
        if info.name.rsplit(".", 1)[-1] == "__main__":     # running it would start the command line
            continue
        try:
            importlib.import_module(info.name)
        except Exception as exc:   # noqa: BLE001 (reported as a build warning)
            failed.append(f"{info.name}: {exc}")
    return failed


class ChannelReferenceDirective(SphinxDirective, _Sections):
    """``.. kx-channel-reference::``: every registered channel, by group."""

    has_content = False

    def run(self):
        for problem in import_all("kite_exudyn"):
            logger.warning(f"channel reference: cannot import {problem}", location=self.get_location())
        from kite_exudyn import channels
        self.env.note_dependency(channels.__file__)
        groups: dict[str, list] = {}
        for name, spec in channels.CHANNELS.items():
            head = spec.group.partition("/")[0]
            groups.setdefault(head, []).append((name, spec))
        order = list(channels.GROUPS) + sorted(set(groups) - set(channels.GROUPS))
        result = []
        for g in order:
            if g not in groups:
                continue
            sec = self.section(f"{g}", f"channels-{g}")
            rows = [[_literal(n), s.unit, s.description, _literal(channels.entity_path(n))] for n, s in groups[g]]
            sec += table(["channel", "unit", "meaning", "rerun entity"], rows, [22, 7, 50, 21])
            result.append(sec)
        return result


# -- CLI reference --------------------------------------------------------------------------------------------------

def _action_name(action: argparse.Action) -> str:
    if action.option_strings:
        flags = ", ".join(action.option_strings)
        if action.nargs == 0:
            return flags
        metavar = action.metavar or action.dest.upper()
        if isinstance(metavar, tuple):
            metavar = " ".join(metavar)
        return f"{flags} {metavar}"
    return action.metavar or action.dest


def _action_help(parser: argparse.ArgumentParser, action: argparse.Action) -> str:
    if not action.help or action.help == argparse.SUPPRESS:
        return ""
    try:
        return parser._get_formatter()._expand_help(action)   # %(default)s and friends, as --help prints them
    except (KeyError, TypeError, ValueError):
        return action.help


def _action_default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS):
        return "-"
    return repr(action.default) if isinstance(action.default, str) else str(action.default)


class CliReferenceDirective(SphinxDirective, _Sections):
    """``.. kx-cli-reference::``: every command of the ``kite-exudyn`` parser."""

    has_content = False

    def run(self):
        from kite_exudyn import commands
        self.env.note_dependency(commands.__file__)
        parser = commands.build_parser()
        result: list[nodes.Node] = [nodes.literal_block(parser.format_usage(), parser.format_usage().strip())]
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        helps = {a.dest: a.help for a in sub._choices_actions}
        for name, cmd in sub.choices.items():
            sec = self.section(f"kite-exudyn {name}", f"cli-{name}")
            if helps.get(name):
                sec += nodes.paragraph("", "", nodes.Text(helps[name][0].upper() + helps[name][1:] + "."))
            module = getattr(commands, "COMMANDS", {}).get(name)
            if module is not None:
                self.env.note_dependency(module.__file__)
                if module.__doc__:
                    self.parse_rst(fix_text(inspect.cleandoc(module.__doc__)), sec)
            usage = cmd.format_usage().strip()
            sec += nodes.literal_block(usage, usage, language="text")
            rows = []
            for action in cmd._actions:
                if isinstance(action, argparse._HelpAction):
                    continue
                choices = ", ".join(map(str, action.choices)) if action.choices else "-"
                rows.append([_literal(_action_name(action)), _action_default(action), choices,
                             _action_help(cmd, action)])
            sec += table(["argument", "default", "choices", "meaning"], rows, [28, 12, 14, 46])
            result.append(sec)
        return result


def _aliases() -> dict[str, str]:
    """Defining name -> documented name of every object the packages export (``kite_exudyn.flight.assembly.KiteSystem``
    -> ``kite_exudyn.KiteSystem``): each is documented once, on its package's page."""
    out = {}
    for top in ("kite_exudyn", "optim"):
        package = importlib.import_module(top)
        for n in _public_names(package):
            obj = _export(package, n)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                out[f"{obj.__module__}.{obj.__qualname__}"] = f"{top}.{n}"
    return out


def _resolve_alias(app, env, node, contnode):
    """``missing-reference``: a reference to an exported object by its defining module's name resolves to its entry
    on the package's page."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    aliases = env.__dict__.setdefault("kx_aliases", None) or _aliases()
    env.kx_aliases = aliases
    for candidate in (target, f"{node.get('py:module')}.{target}" if node.get("py:module") else None):
        if candidate and candidate in aliases:
            node = node.deepcopy()
            node["reftarget"] = aliases[candidate]
            node["refspecific"] = False
            domain = env.get_domain("py")
            return domain.resolve_xref(env, node["refdoc"], app.builder, node.get("reftype", "obj"),
                                       aliases[candidate], node, contnode)
    return None


def setup(app):
    app.connect("missing-reference", _resolve_alias)
    app.add_config_value("kx_module_pages", False, "env", types=(bool,))
    app.connect("builder-inited", write_module_pages)
    app.add_directive("kx-api", ApiDirective)
    app.add_directive("kx-module-index", ModuleIndexDirective)
    app.add_directive("kx-model-reference", ModelReferenceDirective)
    app.add_directive("kx-model-variants", ModelVariantsDirective)
    app.add_directive("kx-channel-reference", ChannelReferenceDirective)
    app.add_directive("kx-cli-reference", CliReferenceDirective)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
