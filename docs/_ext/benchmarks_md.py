"""``.. benchmarks:: NAME``: a named section of ``BENCHMARKS.md``, included at build time.

A section is what ``BENCHMARKS.md`` holds between the lines ``<!-- NAME -->`` and
``<!-- /NAME -->``; it is converted to reStructuredText (:func:`markdown_rst.markdown_rst`), so the
documentation shows the figures of the file itself and cannot drift from it.  A name the file
does not hold stops the build.
"""

from __future__ import annotations

from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from markdown_rst import markdown_rst
from sphinx.util.nodes import nested_parse_with_titles

__all__ = ["section", "setup"]


def section(text: str, name: str) -> str | None:
    """The markdown between ``<!-- name -->`` and ``<!-- /name -->`` in ``text``, or None."""
    start, end = f"<!-- {name} -->\n", f"<!-- /{name} -->"
    if start not in text or end not in text.split(start, 1)[1]:
        return None
    return text.split(start, 1)[1].split(end, 1)[0]


class BenchmarksSection(Directive):
    required_arguments = 1
    has_content = False

    def run(self):
        env = self.state.document.settings.env
        path = Path(env.srcdir).parent / "BENCHMARKS.md"
        env.note_dependency(str(path))
        name = self.arguments[0]
        body = section(path.read_text(encoding="utf-8"), name)
        if body is None:
            raise self.error(f"BENCHMARKS.md has no section {name!r}: mark it with <!-- {name} --> and "
                             f"<!-- /{name} -->")
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(markdown_rst(body).splitlines(), source=str(path)),
                                 container)
        return container.children


def setup(app):
    app.add_directive("benchmarks", BenchmarksSection)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
