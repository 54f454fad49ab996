"""Read the house's docstrings as their authors mean them, without rewriting them.

The docstrings of kite_exudyn and optim are reST written as plain text: ``literals``, ``Example::`` blocks,
``:func:`` roles, and two habits that plain reST reads otherwise:

- ``|r|`` for an absolute value or a norm: in reST a substitution reference (an error: "Undefined substitution
  referenced"). Outside literals, roles and literal blocks every ``|`` is escaped.
- option lists written ``name: what it does`` with a hanging indent for the continuation lines (a definition list
  that "ends without a blank line" in reST): a run of two or more such entries becomes a bullet list
  ``- name: ...``; other paragraphs with hanging indents (attributes laid out in columns) become literal blocks,
  so their columns stay aligned.

Used on every docstring autodoc reads (``autodoc-process-docstring``) and on the module docstrings the reference
directives parse (:func:`fix_lines`).
"""

from __future__ import annotations

import re

_SPAN = re.compile(r"(``.+?``|:[\w:.+-]+:`[^`]*`|`[^`]*`_{0,2})")
_ENTRY = re.compile(r"^(\s*)([A-Za-z_][\w.]*(\[[^\]]*\])?(\([^)]*\))?(, [A-Za-z_][\w.]*)*): \S")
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


def _is_structure(line: str) -> bool:
    """A line that starts a reST construct of its own (a list item, a field, a directive, a table, a doctest)."""
    s = line.strip()
    return bool(_BULLET.match(line)) or s.startswith((":", ".. ", ">>>", "+-", "|")) or s.endswith("::")


def _hanging_blocks(lines: list[str], mask: list[bool]) -> list[str]:
    """Paragraphs with hanging-indent continuation lines, which reST reads as broken definition lists or
    unexpected indentation: a run of ``name: text`` entries becomes a bullet list, any other such paragraph (text
    laid out in columns, ``C_fw (3, 3)   wing-frame axes ...``) a literal block, so its columns stay aligned.
    A valid definition list (every unindented line followed by its indented definition) is left alone."""
    out: list[str] = []
    i, n = 0, len(lines)
    while i < n:
        if mask[i] or not lines[i].strip() or (out and out[-1].strip()):
            out.append(lines[i])
            i += 1
            continue
        j = i
        while j < n and lines[j].strip() and not mask[j]:
            j += 1
        block = lines[i:j]
        base = _indent(block[0])
        deeper = [_indent(ln) > base for ln in block]
        if len(block) < 2 or not any(deeper[1:]) or any(_indent(ln) < base for ln in block) \
                or _is_structure(block[0]) or any(ln.rstrip().endswith("::") for ln in block):
            out.extend(block)
            i = j
            continue
        heads = [k for k, d in enumerate(deeper) if not d]
        if all(k + 1 < len(block) and deeper[k + 1] for k in heads):      # a valid definition list
            out.extend(block)
        elif all(_ENTRY.match(block[k]) for k in heads) and len(heads) >= 2:
            pad = " " * base
            for k, ln in enumerate(block):
                out.append(f"{pad}- {ln.strip()}" if not deeper[k] else f"{pad}  {ln.strip()}")
        else:
            pad = " " * base
            out.extend([f"{pad}::", ""] + [f"{pad}    {ln[base:]}" for ln in block])
            if j < n and lines[j].strip():
                out.append("")
        i = j
    return out


def fix_lines(lines: list[str]) -> list[str]:
    """The docstring's lines as reST that reads the way the house writes them (see the module docstring)."""
    mask = _literal_mask(lines)
    lines = _hanging_blocks(lines, mask)
    mask = _literal_mask(lines)
    return [line if m else _escape_bars(line) for line, m in zip(lines, mask)]


def fix_text(text: str) -> str:
    return "\n".join(fix_lines(text.splitlines()))


def _process_docstring(app, what, name, obj, options, lines):
    lines[:] = fix_lines(lines)


def setup(app):
    app.connect("autodoc-process-docstring", _process_docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
