"""``.. script-gallery::``: every figure script of ``scripts/`` beside the figure it draws.

At ``builder-inited`` the build runs each script named in the ``script_gallery`` setting at its
quick size (``--quick --out docs/_generated/gallery/NAME.png``; ``table1``'s ``.md``), all of
them in one fresh Python process (one Taichi start), and stops on the first that fails.  The
directive then writes, per script, a section with the first paragraph of its docstring, its
figure (or its table) and its source, so that the page shows what a physicist copies and what
it draws.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import time
from pathlib import Path

from docutils.parsers.rst import Directive
from sphinx.util.nodes import nested_parse_with_titles

#: What the child process runs: each script's ``main`` as ``python scripts/NAME.py`` would.
_CHILD = """
import runpy, sys
for path, out in zip(sys.argv[1::2], sys.argv[2::2]):
    sys.argv = [path, "--quick", "--out", out]
    runpy.run_path(path, run_name="__main__")
    print("drew", out, flush=True)
"""


def _paths(app):
    scripts = Path(app.srcdir).parent / "scripts"
    out = Path(app.srcdir) / "_generated" / "gallery"
    return scripts, out


def _output(out: Path, name: str) -> Path:
    return out / (f"{name}.md" if name == "table1" else f"{name}.png")


def _run_scripts(app) -> None:
    from sphinx.errors import ExtensionError
    from sphinx.util import logging

    names = app.config.script_gallery
    if not names:
        return
    scripts, out = _paths(app)
    out.mkdir(parents=True, exist_ok=True)
    args = [str(a) for name in names for a in (scripts / f"{name}.py", _output(out, name))]
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", _CHILD, *args], capture_output=True, text=True, cwd=out)
    if proc.returncode:
        raise ExtensionError(f"a figure script of the gallery failed:\n{proc.stderr[-3000:]}")
    logging.getLogger(__name__).info(f"script_gallery: {len(names)} scripts in {time.perf_counter() - t0:.1f} s")


def _summary(path: Path) -> str:
    """The first paragraph of the script's docstring, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return " ".join(doc.split("\n\n")[0].split())


class ScriptGallery(Directive):
    has_content = False

    def run(self):
        from docutils import nodes
        from docutils.statemachine import StringList
        from markdown_rst import markdown_rst

        env = self.state.document.settings.env
        scripts, out = _paths(env.app)
        lines = []
        for name in env.config.script_gallery:
            path = scripts / f"{name}.py"
            env.note_dependency(str(path))
            title = f"scripts/{name}.py"
            lines += [title, "-" * len(title), "", _summary(path), ""]
            drawn = _output(out, name)
            if drawn.suffix == ".md":
                lines += markdown_rst(drawn.read_text(encoding="utf-8")).splitlines() + [""]
            else:
                lines += [f".. image:: /_generated/gallery/{drawn.name}", f"   :alt: what scripts/{name}.py draws",
                          "   :width: 75%", ""]
            lines += [f".. literalinclude:: /../scripts/{name}.py", "   :language: python", ""]
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines), container)
        return container.children


def setup(app):
    app.add_config_value("script_gallery", [], "env")
    app.add_directive("script-gallery", ScriptGallery)
    app.connect("builder-inited", _run_scripts)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
