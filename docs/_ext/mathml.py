"""Math typeset as MathML at build time (``html_math_renderer = "mathml"``).

Sphinx's default, MathJax, loads a script from a CDN when the page is opened, so the equations
stay raw TeX wherever there is no network (a cluster's login node, CI, a laptop offline).
``latex2mathml`` converts each ``:math:`` role and ``.. math::`` directive to MathML once, which
every current browser renders natively; a formula it cannot convert stops the build.
"""

from __future__ import annotations

from docutils import nodes
from sphinx.errors import ExtensionError


def _mathml(tex: str, display: str) -> str:
    from latex2mathml.converter import convert

    try:
        return convert(tex, display=display)
    except Exception as exc:  # latex2mathml raises its own exception types per construct
        raise ExtensionError(f"latex2mathml cannot convert {tex!r}: {exc}") from exc


def _visit_inline(self, node):
    self.body.append(f'<span class="math notranslate">{_mathml(node.astext(), "inline")}</span>')
    raise nodes.SkipNode


def _visit_block(self, node):
    tex = node.astext()
    parts = [p for p in tex.split("\n\n") if p.strip()] if node.get("nowrap") is not True else [tex]
    html = "".join(f'<div class="math notranslate">{_mathml(p, "block")}</div>' for p in parts)
    if node.get("number"):
        html = (f'<div class="math-numbered"><span class="eqno">({node["number"]})</span>{html}</div>')
    self.body.append(html)
    raise nodes.SkipNode


def setup(app):
    app.add_html_math_renderer("mathml", inline_renderers=(_visit_inline, None),
                               block_renderers=(_visit_block, None))
    return {"parallel_read_safe": True, "parallel_write_safe": True}
