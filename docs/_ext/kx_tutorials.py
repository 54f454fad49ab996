"""Tutorials as jupytext percent scripts, executed at build time and rendered with their outputs.

A tutorial is a plain Python file under ``docs/tutorials/`` in jupytext's percent format: cells start with a
``# %%`` line, ``# %% [markdown]`` cells hold MyST markdown as comment lines. It runs as a script
(``python docs/tutorials/first_flight.py``), opens as a notebook (``jupytext --to notebook``, or JupyterLab
with jupytext), and this extension makes it a page of the site: each code cell is executed in order, in one
namespace, in the build's own Python (no Jupyter kernel), and rendered with what it printed, the value of its last
expression and the matplotlib figures it drew (Agg backend, embedded in the page). A cell that raises is a build
warning (an error under ``-W``) naming the file and the cell, and the traceback is shown on the page.

Each tutorial runs in a temporary working folder, so its run folders (``logs/<run-id>/``) do not land in the
source tree. Quick mode (``-D kx_tutorials_quick=1``, the test suite) shortens the runs: after the cell tagged
``parameters`` (papermill's convention, ``# %% tags=["parameters"]``) it runs the assignments listed in the
script's jupytext header under ``kite_exudyn: quick:`` and shows them on the page as an extra cell. The wall time
and CPU time of every tutorial go to ``<outdir>/kx_tutorials.json``.
"""

from __future__ import annotations

import ast
import base64
import contextlib
import io
import json
import os
import re
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from myst_parser.parsers.sphinx_ import MystParser
from sphinx.util import logging

logger = logging.getLogger(__name__)

_CELL = re.compile(r"^# %%(.*)$")
_KIND = re.compile(r"\[(markdown|md|raw)\]")
_META = re.compile(r"(\w+)=(\[[^\]]*\]|\"[^\"]*\"|\S+)")


@dataclass
class Cell:
    kind: str                      # "code" | "markdown" | "raw"
    source: str
    tags: list[str] = field(default_factory=list)
    line: int = 1                  # first line in the script (1-based)


def _uncomment(lines: list[str]) -> str:
    out = []
    for ln in lines:
        if ln.startswith("# "):
            out.append(ln[2:])
        elif ln.rstrip() == "#":
            out.append("")
        else:
            out.append(ln)
    return "\n".join(out)


def read_header(text: str) -> tuple[dict, int]:
    """The jupytext YAML header (``# ---`` ... ``# ---`` at the top) as a dict, and the number of its lines."""
    lines = text.splitlines()
    if not lines or lines[0].rstrip() != "# ---":
        return {}, 0
    for i in range(1, len(lines)):
        if lines[i].rstrip() == "# ---":
            import yaml
            data = yaml.safe_load(_uncomment(lines[1:i])) or {}
            return (data if isinstance(data, dict) else {}), i + 1
    return {}, 0


def parse_percent(text: str) -> list[Cell]:
    """The cells of a jupytext percent script (the header skipped, trailing blank lines of a cell dropped)."""
    _, skip = read_header(text)
    lines = text.splitlines()
    cells: list[Cell] = []
    current: Cell | None = None
    body: list[str] = []

    def close():
        if current is None:
            if any(ln.strip() for ln in body):
                cells.append(Cell("code", "\n".join(body).strip("\n"), line=skip + 1))
            return
        while body and not body[-1].strip():
            body.pop()
        while body and not body[0].strip():
            body.pop(0)
        current.source = _uncomment(body) if current.kind != "code" else "\n".join(body)
        cells.append(current)

    for no, ln in enumerate(lines[skip:], start=skip + 1):
        m = _CELL.match(ln)
        if m is None:
            body.append(ln)
            continue
        close()
        rest = m.group(1)
        kind = _KIND.search(rest)
        tags: list[str] = []
        for key, value in _META.findall(rest):
            if key == "tags":
                try:
                    tags = [str(t) for t in json.loads(value)]
                except ValueError:
                    tags = []
        current = Cell({"md": "markdown"}.get(kind.group(1), kind.group(1)) if kind else "code", "", tags, no + 1)
        body = []
    close()
    return [c for c in cells if c.source.strip() or c.kind != "code"]


@dataclass
class Output:
    kind: str                      # "stream" | "text" | "markdown" | "html" | "png" | "error"
    data: str


def _run_cell(source: str, namespace: dict, filename: str) -> tuple[list[Output], bool]:
    """Execute one cell like a notebook does: its output, the value of a last expression, its new figures."""
    import matplotlib.pyplot as plt
    outputs: list[Output] = []
    stream = io.StringIO()
    ok = True
    value = None
    with contextlib.redirect_stdout(stream), contextlib.redirect_stderr(stream), \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        try:
            tree = ast.parse(source, filename=filename)
            last = tree.body[-1] if tree.body and isinstance(tree.body[-1], ast.Expr) else None
            if last is not None:
                tree.body = tree.body[:-1]
            exec(compile(tree, filename, "exec"), namespace)
            if last is not None:
                value = eval(compile(ast.Expression(last.value), filename, "eval"), namespace)
        except Exception:   # noqa: BLE001 (shown on the page and reported as a build warning)
            ok = False
            outputs.append(Output("error", traceback.format_exc()))
    for w in caught:
        stream.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno))
    if stream.getvalue():
        outputs.insert(0, Output("stream", stream.getvalue()))
    if value is not None and ok:
        if hasattr(value, "_repr_markdown_"):
            outputs.append(Output("markdown", value._repr_markdown_()))
        elif hasattr(value, "_repr_html_"):
            outputs.append(Output("html", value._repr_html_()))
        else:
            outputs.append(Output("text", repr(value)))
    for num in plt.get_fignums():
        fig = plt.figure(num)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
        outputs.append(Output("png", base64.b64encode(buf.getvalue()).decode("ascii")))
    plt.close("all")
    return outputs, ok


def _fence(text: str, info: str, options: str = "") -> str:
    ticks = "`" * max(3, 1 + max((len(m) for m in re.findall(r"`+", text)), default=0))
    return f"{ticks}{info}\n{options}{text.rstrip()}\n{ticks}\n"


def render(cells: list[Cell], results: dict[int, list[Output]]) -> str:
    """The MyST page of the executed cells."""
    parts = []
    for i, cell in enumerate(cells):
        if cell.kind == "markdown":
            parts.append(cell.source + "\n")
            continue
        if cell.kind == "raw":
            continue
        parts.append(_fence(cell.source, "{code-block} python", ":class: kx-input\n\n"))
        for out in results.get(i, []):
            if out.kind in ("stream", "text", "error"):
                parts.append(_fence(out.data, "{code-block} text", f":class: kx-output kx-{out.kind}\n\n"))
            elif out.kind == "markdown":
                parts.append(out.data + "\n")
            elif out.kind == "html":
                parts.append(_fence(out.data, "{raw} html"))
            elif out.kind == "png":
                parts.append(f"```{{image}} data:image/png;base64,{out.data}\n:alt: figure drawn by the cell above\n:class: kx-figure\n```\n")
    return "\n".join(parts)


def quick_parameters(header: dict) -> dict:
    """``kite_exudyn: quick:`` of the jupytext header (in its ``jupyter:`` notebook metadata, or at its top)."""
    meta = header.get("jupyter", {}).get("kite_exudyn") or header.get("kite_exudyn") or {}
    quick = meta.get("quick") or {}
    if not isinstance(quick, dict):
        raise ValueError(f"kite_exudyn.quick: expected a table of parameter values, got {quick!r}")
    return quick


def _assigned(source: str) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
    return names


def quick_cell(header: dict) -> Cell | None:
    quick = quick_parameters(header)
    if not quick:
        return None
    lines = ["# quick mode (the test suite's build): shorter runs"] + [f"{k} = {v!r}" for k, v in quick.items()]
    return Cell("code", "\n".join(lines), ["injected-parameters"])


def execute(path: Path, quick: bool) -> tuple[list[Cell], dict[int, list[Output]], list[str], float, float]:
    """Run a tutorial's cells in order in a temporary working folder; (cells, outputs, errors, wall time, CPU time):
    the CPU time is the build process's (every thread: a campaign's in-process workers count) and its finished child
    processes', in s."""
    text = path.read_text()
    header, _ = read_header(text)
    cells = parse_percent(text)
    if quick:
        extra = quick_cell(header)
        where = next((i for i, c in enumerate(cells) if "parameters" in c.tags), None)
        if extra is not None:
            if where is None:
                raise ValueError(f"{path}: quick parameters given but no cell tagged 'parameters'")
            unknown = sorted(set(quick_parameters(header)) - _assigned(cells[where].source))
            if unknown:
                raise ValueError(f"{path}: quick parameter(s) {', '.join(unknown)} not set in the 'parameters' cell")
            cells.insert(where + 1, extra)
    results: dict[int, list[Output]] = {}
    errors: list[str] = []
    namespace = {"__name__": "__main__", "__file__": str(path)}
    cwd = os.getcwd()
    t0, c0 = time.perf_counter(), _cpu_s()
    with tempfile.TemporaryDirectory(prefix="kx-tutorial-") as work:
        os.chdir(work)
        try:
            for i, cell in enumerate(cells):
                if cell.kind != "code":
                    continue
                outputs, ok = _run_cell(cell.source, namespace, f"{path.name}, cell at line {cell.line}")
                results[i] = outputs
                if not ok:
                    errors.append(f"{path.name}: the cell at line {cell.line} raised:\n{outputs[-1].data}")
                    break
        finally:
            os.chdir(cwd)
    return cells, results, errors, time.perf_counter() - t0, _cpu_s() - c0


def _cpu_s() -> float:
    import resource
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


class PercentScriptParser(MystParser):
    """Source parser of ``tutorials/*.py``: execute, then parse the page as MyST."""

    supported = ("kx-percent",)

    def parse(self, inputstring: str, document) -> None:
        env = document.settings.env
        path = Path(env.doc2path(env.docname))
        quick = bool(env.config.kx_tutorials_quick)
        cells, results, errors, wall, cpu = execute(path, quick)
        for err in errors:
            logger.warning(err, location=env.docname)
        timings = env.__dict__.setdefault("kx_tutorial_times", {})
        timings[env.docname] = {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "quick": quick, "cells": len(cells),
                                "failed": bool(errors)}
        logger.info(f"tutorial {env.docname}: {wall:.1f} s wall, {cpu:.1f} s CPU ({'quick' if quick else 'full'} mode)")
        super().parse(render(cells, results), document)


def _write_times(app, exc) -> None:
    if exc is None:
        times = getattr(app.env, "kx_tutorial_times", {})
        Path(app.outdir).mkdir(parents=True, exist_ok=True)
        (Path(app.outdir) / "kx_tutorials.json").write_text(json.dumps(times, indent=1, sort_keys=True) + "\n")


def _merge_times(app, env, docnames, other) -> None:
    env.__dict__.setdefault("kx_tutorial_times", {}).update(getattr(other, "kx_tutorial_times", {}))


def setup(app):
    app.add_config_value("kx_tutorials_quick", False, "env", types=(bool,))
    app.add_source_suffix(".py", "kx-percent")
    app.add_source_parser(PercentScriptParser)
    app.connect("build-finished", _write_times)
    app.connect("env-merge-info", _merge_times)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}
