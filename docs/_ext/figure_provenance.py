"""``.. figure-provenance::``: what run the figures in ``docs/figures/`` come from
(``.. figure-provenance:: beyond``: those in ``docs/figures/beyond/``).

Reads the folder's ``provenance.json`` (written by ``docs/copy_figures.py``) and says, above the
figures, whether they are the full-size reproduction or quick-size placeholders, with the
version, commit and date; ``|figures-run|`` says the same in a few words in any caption. So a
page never presents quick-size figures as full size.
"""

from __future__ import annotations

import json
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.util.nodes import nested_parse_with_titles


def provenance_rst(path: Path) -> str:
    if not path.is_file():
        return (".. warning::\n\n   ``docs/figures/provenance.json`` is missing: run "
                "``python docs/copy_figures.py DIR`` on a reproduction.\n")
    info = json.loads(path.read_text(encoding="utf-8"))
    what = (f"taichi-pend {info['version']}, copied on {info['copied']}"
            + (f" at commit ``{info['commit']}``" if info.get("commit") else "")
            + f"; models: {', '.join(info['models'])}")
    if info["size"] == "full":
        return f".. note::\n\n   These are the figures of the full-size reproduction ({what}).\n"
    return (".. warning::\n\n"
            "   **Placeholders.** These figures and numbers come from a *quick-size* run "
            "(``taichi-pend reproduce --quick``: 5 × 5 grids, 20 runs per cell), not from the "
            f"full-size reproduction ({what}). Their numbers are far noisier than the paper's; "
            "the full-size values are in the table above.\n")


class FigureProvenance(Directive):
    has_content = False
    optional_arguments = 1

    def run(self):
        env = self.state.document.settings.env
        path = Path(env.srcdir) / "figures" / (self.arguments[0] if self.arguments else "") / "provenance.json"
        env.note_dependency(str(path))
        container = nodes.section()
        container.document = self.state.document
        from docutils.statemachine import StringList

        nested_parse_with_titles(self.state, StringList(provenance_rst(path).splitlines()), container)
        return container.children


def _size_substitution(app, config) -> None:
    """``|figures-run|``: a few words on the run the figures come from, for captions elsewhere."""
    path = Path(app.srcdir) / "figures" / "provenance.json"
    size = json.loads(path.read_text(encoding="utf-8"))["size"] if path.is_file() else None
    words = {"full": "the full-size reproduction",
             "quick": "a quick-size run (placeholders until the full-size figures are copied)"}
    text = words.get(size, "a reproduction of unknown size")
    config.rst_epilog = (config.rst_epilog or "") + f"\n.. |figures-run| replace:: {text}\n"


def setup(app):
    app.add_directive("figure-provenance", FigureProvenance)
    app.connect("config-inited", _size_substitution)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
