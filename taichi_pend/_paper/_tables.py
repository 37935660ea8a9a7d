"""The Markdown tables of the reports: :func:`markdown_table`, so that every table has its header,
its rule and rows as wide as the header."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = ["markdown_table"]


def markdown_table(columns: Sequence[str], rows: Iterable[Sequence]) -> str:
    """A Markdown table: the header ``columns``, then one line per row of ``rows`` (each cell
    written with ``str``).  A row with another number of cells than the header is refused
    (a ``ValueError`` naming the row), so a column added to one side only shows at once."""
    columns = [str(c) for c in columns]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = [str(c) for c in row]
        if len(cells) != len(columns):
            raise ValueError(f"a table row has {len(cells)} cells for {len(columns)} columns: {cells}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
