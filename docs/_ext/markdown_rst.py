"""The markdown this project writes, as reStructuredText: the reproduction's ``report.md``
(``docs/copy_figures.py``) and the named sections of ``BENCHMARKS.md`` (``benchmarks_md``)."""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["markdown_rst"]

_BOLD = re.compile(r"\*\*(.+?)\*\*")
_CODE = re.compile(r"`([^`]+)`")


def _inline(text: str) -> str:
    """Markdown inline text as reStructuredText: code spans and bold kept, the characters rst
    would read as markup (``*``, ``|``, a trailing ``_``, backslashes) escaped."""
    pieces = []
    for k, part in enumerate(_CODE.split(text)):
        if k % 2:
            pieces.append(f"``{part}``")
            continue
        bold = _BOLD.split(part)
        out = []
        for j, b in enumerate(bold):
            b = b.replace("\\", "\\\\").replace("*", r"\*").replace("|", r"\|")
            b = re.sub(r"(\w)_(?=\W|$)", r"\1\\_", b)
            out.append(f"**{b}**" if j % 2 else b)
        pieces.append("".join(out))
    return "".join(pieces)


def _cells(row: str) -> list[str]:
    """The cells of a pipe-table row; ``\\|`` is a pipe inside a cell."""
    inner = row.strip().removeprefix("|").removesuffix("|")
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def markdown_rst(markdown: str, figures_url: str = "/figures") -> str:
    """The markdown this project writes (``report.md``, sections of ``BENCHMARKS.md``) as
    reStructuredText: ``##`` headings as subsections (underlined with ``~``, below the including
    page's ``-`` sections), pipe tables as ``list-table``, images as figures from
    ``figures_url``, fenced code as ``code-block``; a ``#`` title (the including page has one)
    and HTML comments are left out."""
    out: list[str] = []
    lines = markdown.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("# ") or line.startswith("<!--"):
            i += 1
            continue
        if line.startswith("```"):
            language, i = line[3:].strip() or "text", i + 1
            out += [f".. code-block:: {language}", ""]
            while i < len(lines) and not lines[i].startswith("```"):
                out.append(f"   {lines[i]}" if lines[i].strip() else "")
                i += 1
            out.append("")
            i += 1
            continue
        if line.startswith("## "):
            title = _inline(line[3:].strip())
            out += [title, "~" * len(title), ""]
        elif m := re.match(r"^!\[(.*?)\]\((.+?)\)\s*$", line):
            out += [f".. image:: {figures_url}/{Path(m[2]).name}", f"   :alt: {m[1]}", ""]
        elif line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                if not re.match(r"^\|[\s|:-]+\|$", lines[i].strip()):
                    rows.append(_cells(lines[i]))
                i += 1
            out += [".. list-table::", "   :header-rows: 1", ""]
            for row in rows:
                for j, cell in enumerate(row):
                    out.append(f"   {'* -' if j == 0 else '  -'} {_inline(cell) or '..'}")
            out.append("")
            continue
        elif line.strip():  # a paragraph, or a list of "* " items: their lines joined, so that
            # inline markup may span lines
            items, i = [], i
            while i < len(lines) and lines[i].strip() and not _starts_block(lines[i]):
                text = lines[i].strip()
                if text.startswith("* ") or not items:
                    items.append(text)
                else:
                    items[-1] += " " + text
                i += 1
            for item in items:
                out.append("* " + _inline(item[2:]) if item.startswith("* ") else _inline(item))
            out.append("")
            continue
        i += 1
    return "\n".join(out).rstrip() + "\n"


def _starts_block(line: str) -> bool:
    """A line that starts a heading, a table, an image, fenced code or a comment."""
    return line.startswith(("#", "|", "```", "<!--")) or re.match(r"^!\[", line) is not None
