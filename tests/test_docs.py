"""The documentation site (docs/): its examples run as shown, its references cover the API and
the command line, and its figure copier works.

The pages whose examples the Sphinx build executes (``executed_examples`` in docs/conf.py) are run
here too, so an example that drifts from the code fails the test suite even where the docs are
not built. The full ``sphinx-build -W`` is the slow test at the end (it needs the ``docs`` extra).
"""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import taichi_pend as tp

# the docs' extensions need Sphinx and docutils: without the docs extra these tests skip
pytest.importorskip("sphinx", reason="the docs tests need the docs extra: pip install -e '.[docs]'")
pytest.importorskip("docutils", reason="the docs tests need the docs extra: pip install -e '.[docs]'")

DOCS = Path(__file__).resolve().parent.parent / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import benchmarks_md  # noqa: E402  (docs/_ext is on the path only from here)
import cli_reference  # noqa: E402
import executed_examples  # noqa: E402

sys.path.insert(0, str(DOCS))
import copy_figures  # noqa: E402


def _conf_value(name: str):
    """A literal assigned in docs/conf.py, read without running it (it imports Sphinx-free code,
    but this keeps the test independent of the build's side effects)."""
    tree = ast.parse((DOCS / "conf.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == name for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f"docs/conf.py assigns no {name}")


# ---------------------------------------------------------------- the pages' examples run as shown

@pytest.mark.parametrize("page", _conf_value("executed_examples"))
def test_page_examples_run_as_shown(page, tmp_path):
    text = (DOCS / f"{page}.rst").read_text(encoding="utf-8")
    if "dask.distributed" in text:
        pytest.importorskip("distributed")
    n = executed_examples.run_page(DOCS / f"{page}.rst", tmp_path / page)
    assert n >= 2, f"{page}.rst: only {n} example blocks found; the parser may have missed them"


def test_the_build_runs_the_tutorial_and_getting_started():
    assert {"tutorial", "getting-started"} <= set(_conf_value("executed_examples"))


def test_the_gallery_shows_every_figure_script():
    # the build runs each script of the gallery (docs/_ext/script_gallery.py); a new script must
    # join it, and the page must carry the directive
    scripts = sorted(p.stem for p in (DOCS.parent / "scripts").glob("*.py"))
    assert sorted(_conf_value("script_gallery")) == scripts
    assert ".. script-gallery::" in (DOCS / "gallery.rst").read_text(encoding="utf-8")


def _page(tmp_path, body: str) -> Path:
    path = tmp_path / "page.rst"
    path.write_text("Title\n=====\n\n" + body, encoding="utf-8")
    return path


def test_a_drifted_doctest_fails(tmp_path):
    good = _page(tmp_path, ".. code-block:: pycon\n\n   >>> 1 + 1\n   2\n")
    assert executed_examples.run_page(good, tmp_path / "run") == 1
    bad = _page(tmp_path, ".. code-block:: pycon\n\n   >>> 1 + 1\n   3\n")
    with pytest.raises(executed_examples.ExampleFailure, match="Expected"):
        executed_examples.run_page(bad, tmp_path / "run")


def test_names_carry_from_block_to_block_and_files_to_commands(tmp_path):
    page = _page(tmp_path, (
        ".. code-block:: pycon\n\n   >>> x = 41\n\n"
        "Text between.\n\n"
        ".. code-block:: pycon\n\n   >>> x + 1\n   42\n\n"
        ".. code-block:: toml\n   :caption: cfg.toml\n\n   a = 1\n\n"
        ".. code-block:: console\n\n   $ cat cfg.toml\n   a = 1\n   $ echo took 1.23 s\n   took ... s\n"))
    assert executed_examples.run_page(page, tmp_path / "run") == 4
    assert (tmp_path / "run" / "cfg.toml").read_text() == "a = 1\n"


def test_a_drifted_command_fails(tmp_path):
    wrong_output = _page(tmp_path, ".. code-block:: console\n\n   $ echo 2\n   3\n")
    with pytest.raises(executed_examples.ExampleFailure, match="it printed:\n2"):
        executed_examples.run_page(wrong_output, tmp_path / "run")
    failing = _page(tmp_path, ".. code-block:: console\n\n   $ false\n")
    with pytest.raises(executed_examples.ExampleFailure, match="exit status 1"):
        executed_examples.run_page(failing, tmp_path / "run")


# ---------------------------------------------------------------- the references cover everything

def _api_entries() -> list[str]:
    """The names the API page documents: its autosummary entries and its ``.. data::``."""
    names, in_summary = [], False
    for line in (DOCS / "api.rst").read_text(encoding="utf-8").splitlines():
        if line.startswith(".. autosummary::"):
            in_summary = True
        elif in_summary and re.match(r"^   [A-Za-z_]\w*$", line):
            names.append(line.strip())
        elif in_summary and line.strip() and not line.startswith("   "):
            in_summary = False
        if m := re.match(r"^\.\. data:: (\w+)$", line):
            names.append(m[1])
    return names


def test_api_reference_documents_every_public_name_once():
    entries = _api_entries()
    twice = sorted({e for e in entries if entries.count(e) > 1})
    assert not twice, f"docs/api.rst lists these names twice: {twice}"
    missing = sorted(set(tp.__all__) - set(entries))
    extra = sorted(set(entries) - set(tp.__all__))
    assert not missing, f"docs/api.rst lacks these names of taichi_pend.__all__: {missing}"
    assert not extra, f"docs/api.rst documents names that taichi_pend does not export: {extra}"


def test_cli_reference_has_every_subcommand_and_option():
    from taichi_pend._cli._main import build_parser

    assert ".. cli-reference::" in (DOCS / "cli.rst").read_text(encoding="utf-8")
    rst = cli_reference.reference_rst()
    sections = re.split(r"^\.\. _cli-", rst, flags=re.M)[1:]
    by_name = {s.split(":", 1)[0]: s for s in sections}
    parser = build_parser()
    (sub_action,) = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"]
    assert list(by_name) == list(sub_action.choices), "one section per subcommand, in the parser's order"
    for name, sub in sub_action.choices.items():
        assert f"taichi-pend {name}\n" in by_name[name]
        for action in sub._actions:
            for option in action.option_strings:
                assert re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", by_name[name]), \
                    f"taichi-pend {name}: {option} missing from its reference section"


def _documented_commands():
    """Every ``taichi-pend ...`` command line in the pages' bash blocks and after a console
    block's ``$``, as (page, argv)."""
    import shlex

    found = []
    for page in sorted(DOCS.glob("*.rst")):
        for block in executed_examples.blocks(page):
            if block.lang not in ("bash", "console"):
                continue
            for line in block.text.splitlines():
                if block.lang == "console":
                    if not line.startswith("$ "):
                        continue
                    line = line[2:]
                line = re.split(r"\s(?:\||>|#)\s?", line)[0] if "taichi-pend" in line else ""
                for part in re.split(r"&&", line):
                    argv = shlex.split(part.strip())
                    if argv[:1] == ["taichi-pend"]:
                        found.append((page.name, argv[1:]))
    return found


def test_every_documented_command_line_parses():
    from taichi_pend._cli._main import build_parser

    commands = _documented_commands()
    assert len(commands) >= 10, commands
    for page, argv in commands:
        try:
            build_parser().parse_args(argv)
        except SystemExit as exc:
            raise AssertionError(f"{page}: `taichi-pend {' '.join(argv)}` does not parse") from exc


# ---------------------------------------------------------------- BENCHMARKS.md on the pages

def test_every_benchmarks_section_a_page_includes_is_in_benchmarks_md():
    text = (DOCS.parent / "BENCHMARKS.md").read_text(encoding="utf-8")
    names = [(page.name, m[1]) for page in sorted(DOCS.glob("*.rst"))
             for m in re.finditer(r"^\.\. benchmarks:: (\S+)$", page.read_text(encoding="utf-8"), flags=re.M)]
    assert len(names) >= 5, names
    missing = [f"{page}: {name}" for page, name in names if benchmarks_md.section(text, name) is None]
    assert not missing, f"sections the pages include but BENCHMARKS.md does not mark: {missing}"
    assert benchmarks_md.section("<!-- a -->\n| x |\n<!-- /a -->\n", "a") == "| x |\n"
    assert benchmarks_md.section("<!-- a -->\n| x |\n", "a") is None


def test_the_readme_quotes_the_typical_times_of_benchmarks_md():
    # one set of typical times: the README's table is BENCHMARKS.md's (which the performance
    # page includes), row for row, and the pages quote no other set
    table = benchmarks_md.section((DOCS.parent / "BENCHMARKS.md").read_text(encoding="utf-8"), "typical")
    assert table is not None, "BENCHMARKS.md has no <!-- typical --> section"
    rows = [line for line in table.splitlines() if line.startswith("|")]
    readme = (DOCS.parent / "README.md").read_text(encoding="utf-8").split("## Typical times", 1)[1]
    readme_rows = [line for line in readme.split("\n## ", 1)[0].splitlines() if line.startswith("|")]
    assert len(rows) >= 6 and readme_rows == rows, f"README's typical times differ from BENCHMARKS.md's:\n{readme_rows}"
    for page in DOCS.glob("*.rst"):
        text = page.read_text(encoding="utf-8")
        quoted = re.findall(r"about \d+ (?:s|minutes?)\b", text)
        assert not quoted, f"{page.name} quotes times of its own: {quoted}; point to the typical times instead"


def test_the_reference_documents_stay_one_page_long():
    readme = (DOCS.parent / "README.md").read_bytes()
    benchmarks = (DOCS.parent / "BENCHMARKS.md").read_text(encoding="utf-8").splitlines()
    assert len(readme) <= 12 * 1024, f"README.md is {len(readme)} bytes; move detail to the docs pages"
    assert len(benchmarks) <= 300, f"BENCHMARKS.md has {len(benchmarks)} lines; replace figures, do not append"


# ---------------------------------------------------------------- copy_figures

REPORT = """# Reproduction report (quick size)

## Fig. 1 — stability diagrams (linear model)

![fig1](fig1-linear.png)

A*_r and |x| and `tp.thresholds`, **bold**, a_ trailing.

| N | p_max | best (ω_min, ω_max) | cells with \\|x − 1\\| ≤ 0.1 |
|---|---|---|---|
| 10 | 0.95 | (150, 400) | 3 of 4 |
"""


def _reproduction(tmp_path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    src = tmp_path / "results"
    src.mkdir()
    fig, ax = plt.subplots(figsize=(12, 6), dpi=100)  # 1200 x 600 pixels
    ax.plot([0, 1], [0, 1])
    fig.savefig(src / "fig1-linear.png")
    plt.close(fig)
    (src / "report.md").write_text(REPORT, encoding="utf-8")
    return src


def test_copy_figures_downsizes_and_converts_the_report(tmp_path):
    from PIL import Image

    src, dest = _reproduction(tmp_path), tmp_path / "figures"
    assert copy_figures.main([str(src), "--dest", str(dest), "--width", "300"]) == 0
    with Image.open(dest / "fig1-linear.png") as im:
        assert im.size == (300, 150)
    info = json.loads((dest / "provenance.json").read_text())
    assert info["size"] == "quick" and info["models"] == ["linear"] and info["figures"] == ["fig1-linear.png"]
    rst = (dest / "report.rst").read_text()
    assert ".. image:: /figures/fig1-linear.png" in rst
    assert ".. list-table::" in rst and "   * - 10\n     - 0.95\n     - (150, 400)\n     - 3 of 4" in rst
    assert r"     - cells with \|x − 1\| ≤ 0.1" in rst
    assert r"A\*_r and \|x\| and ``tp.thresholds``, **bold**, a\_ trailing." in rst


def test_copy_figures_report_is_valid_restructuredtext():
    import io

    docutils_core = pytest.importorskip("docutils.core")
    stream = io.StringIO()
    docutils_core.publish_doctree(copy_figures.report_rst(REPORT),
                                  settings_overrides={"report_level": 2, "warning_stream": stream})
    assert not stream.getvalue(), stream.getvalue()


def test_copy_figures_keeps_pngs_it_did_not_write_and_refuses_a_folder_without_a_report(tmp_path):
    src, dest = _reproduction(tmp_path), tmp_path / "figures"
    dest.mkdir()
    (dest / "by-hand.png").write_bytes(b"not ours")
    copy_figures.main([str(src), "--dest", str(dest)])
    (src / "fig1-linear.png").rename(src / "fig2-linear.png")
    (src / "report.md").write_text(REPORT.replace("fig1-linear", "fig2-linear"), encoding="utf-8")
    copy_figures.main([str(src), "--dest", str(dest)])
    assert sorted(p.name for p in dest.glob("*.png")) == ["by-hand.png", "fig2-linear.png"]
    with pytest.raises(SystemExit):
        copy_figures.main([str(tmp_path / "nothing-here"), "--dest", str(dest)])


# ---------------------------------------------------------------- the whole build

@pytest.mark.slow
def test_sphinx_build_passes_with_warnings_as_errors(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("pydata_sphinx_theme")
    pytest.importorskip("numpydoc")
    pytest.importorskip("distributed")
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                          "-d", str(tmp_path / "doctrees"), str(DOCS), str(tmp_path / "html")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-5000:]
    for page in ["index", "getting-started", "tutorial", "physics", "reproducing", "api", "cli", "performance"]:
        assert (tmp_path / "html" / f"{page}.html").is_file(), page


def test_without_the_docs_extra_these_tests_skip_instead_of_failing_to_collect():
    # a test environment with only the test extra: Sphinx and docutils cannot be imported
    code = textwrap.dedent("""
        import sys

        class NoDocsExtra:  # as if neither were installed
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("sphinx", "docutils"):
                    raise ModuleNotFoundError(f"No module named {name!r}", name=name)

        sys.meta_path.insert(0, NoDocsExtra())
        import pytest
        sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", "-o", "addopts=", sys.argv[1]]))
        """)
    run = subprocess.run([sys.executable, "-c", code, __file__], capture_output=True, text=True, timeout=300,
                         cwd=Path(__file__).resolve().parents[1])
    # exit status 5: nothing ran (the module skipped), where a collection error gives 2
    assert run.returncode in (0, 5) and "skipped" in run.stdout and "error" not in run.stdout.lower(), (
        f"tests/test_docs.py without Sphinx and docutils: exit {run.returncode}\n{run.stdout[-2000:]}{run.stderr[-2000:]}")


def test_the_readme_lists_every_page_of_the_docs():
    readme = (DOCS.parent / "README.md").read_text()
    missing = [page.name for page in sorted(DOCS.glob("*.rst")) if page.name != "index.rst"
               and f"(docs/{page.name})" not in readme]
    assert not missing, f"README.md's list of pages leaves out {missing}"
