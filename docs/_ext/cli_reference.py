"""The command-line reference, generated from the argparse parser of ``taichi-pend``.

``.. cli-reference::`` writes one section per subcommand, in the parser's order: its one-line
help, then ``taichi-pend SUBCOMMAND --help`` exactly as ``format_help`` prints it. Nothing is
written by hand, so a new option or subcommand appears in the reference at the next build.
"""

from __future__ import annotations

import argparse
import os
import textwrap

from docutils.parsers.rst import Directive
from sphinx.util.nodes import nested_parse_with_titles

#: Width of the help text (argparse reads COLUMNS), so the reference does not depend on the terminal
HELP_WIDTH = 92


def build_parser() -> argparse.ArgumentParser:
    from taichi_pend._cli._main import build_parser as build

    return build()


def subcommands(parser: argparse.ArgumentParser | None = None):
    """``[(name, help, subparser), ...]`` of the ``taichi-pend`` parser, in its order."""
    parser = parser or build_parser()
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {choice.dest: choice.help for choice in action._choices_actions}
    return [(name, helps.get(name, ""), sub) for name, sub in action.choices.items()]


def format_help(parser: argparse.ArgumentParser) -> str:
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(HELP_WIDTH)
    try:
        return parser.format_help()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def reference_rst() -> str:
    """The reStructuredText of the whole reference: the top-level help and one section per
    subcommand."""
    parser = build_parser()
    out = ["``taichi-pend --help``:", "", ".. code-block:: text", "",
           textwrap.indent(format_help(parser).rstrip(), "   "), ""]
    for name, help_, sub in subcommands(parser):
        title = f"taichi-pend {name}"
        out += [f".. _cli-{name}:", "", title, "-" * len(title), ""]
        if help_:
            out += [help_[0].upper() + help_[1:] + ".", ""]
        out += [".. code-block:: text", "", textwrap.indent(format_help(sub).rstrip(), "   "), ""]
    return "\n".join(out)


class CliReference(Directive):
    has_content = False

    def run(self):
        from docutils import nodes
        from docutils.statemachine import StringList

        container = nodes.section()
        container.document = self.state.document
        lines = StringList(reference_rst().splitlines(), source="taichi-pend parser")
        nested_parse_with_titles(self.state, lines, container)
        return container.children


def setup(app):
    app.add_directive("cli-reference", CliReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
