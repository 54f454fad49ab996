"""Read the house's docstrings as their authors mean them, without rewriting them.

The docstrings of kite_exudyn and optim are reST written as plain text: ``literals``, ``Example::`` blocks,
``:func:`` roles, and two habits that plain reST reads otherwise:

- ``|r|`` for an absolute value or a norm: in reST a substitution reference (an error: "Undefined substitution
  referenced"). Outside literals, roles and literal blocks every ``|`` is escaped.
- option lists written ``name: what it does`` with a hanging indent for the continuation lines (a definition list
  that "ends without a blank line" in reST): a run of two or more such entries becomes a bullet list
  ``- name: ...``.

Used on every docstring autodoc reads (``autodoc-process-docstring``) and on the module docstrings the reference
directives parse (:func:`fix_lines`).
"""

from __future__ import annotations

import re

_SPAN = re.compile(r"(``.+?``|:[\w:.+-]+:`[^`]*`|`[^`]*`_{0,2})")
_ENTRY = re.compile(r"^(\s*)([A-Za-z_][\w.]*(\[[^\]]*\])?(\([^)]*\))?): \S")
_BULLET = re.compile(r"^\s*([-*+]|\d+[.)]|#\.) ")


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _escape_bars(line: str) -> str:
    if "|" not in line:
        return line
    parts = _SPAN.split(line)
    # split with one group: even indices are plain text, odd ones the literal/role spans
    return "".join(p.replace("|", r"\|") if i % 2 == 0 else p for i, p in enumerate(parts))


def _literal_mask(lines: list[str]) -> list[bool]:
    """True for the lines of literal blocks (after ``::``), directive bodies and doctest blocks."""
    mask = [False] * len(lines)
    block_indent = None       # indent of the line that opened a literal block / directive
    for i, line in enumerate(lines):
        s = line.strip()
        if block_indent is not None:
            if not s or _indent(line) > block_indent:
                mask[i] = True
                continue
            block_indent = None
        if s.startswith(">>>"):
            mask[i] = True
            continue
        if s.startswith(".. ") or s.endswith("::"):
            mask[i] = s.startswith(".. ")
            block_indent = _indent(line)
    return mask


def _entry_lists(lines: list[str], mask: list[bool]) -> list[str]:
    """Runs of ``name: text`` entries (hanging continuation lines) -> bullet lists."""
    out: list[str] = []
    i, n = 0, len(lines)
    while i < n:
        m = _ENTRY.match(lines[i]) if not mask[i] else None
        prev_blank = not out or not out[-1].strip()
        if m is None or not prev_blank:
            out.append(lines[i])
            i += 1
            continue
        base = len(m.group(1))
        entries, j = [], i
        while j < n and not mask[j]:
            mj = _ENTRY.match(lines[j])
            if mj is None or len(mj.group(1)) != base:
                break
            body = [lines[j]]
            j += 1
            while j < n and lines[j].strip() and _indent(lines[j]) > base and not mask[j]:
                body.append(lines[j])
                j += 1
            entries.append(body)
        ends_clean = j >= n or not lines[j].strip()
        if len(entries) < 2 or not ends_clean:
            out.append(lines[i])
            i += 1
            continue
        pad = " " * base
        for body in entries:
            out.append(f"{pad}- {body[0].strip()}")
            out.extend(f"{pad}  {line.strip()}" for line in body[1:])
        i = j
    return out


def fix_lines(lines: list[str]) -> list[str]:
    """The docstring's lines as reST that reads the way the house writes them (see the module docstring)."""
    mask = _literal_mask(lines)
    lines = _entry_lists(lines, mask)
    mask = _literal_mask(lines)
    return [line if m else _escape_bars(line) for line, m in zip(lines, mask)]


def fix_text(text: str) -> str:
    return "\n".join(fix_lines(text.splitlines()))


def _process_docstring(app, what, name, obj, options, lines):
    lines[:] = fix_lines(lines)


def setup(app):
    app.connect("autodoc-process-docstring", _process_docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
