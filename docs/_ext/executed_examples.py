"""Run the examples of a documentation page, in order, and check their output.

A page's examples are its ``code-block`` directives:

* ``pycon``: a doctest (``>>>`` prompts, the output below them), run in one namespace per page
  with ``ELLIPSIS`` and ``NORMALIZE_WHITESPACE``;
* ``console``: shell commands after ``$``, each followed by the standard output it prints
  (``...`` matches anything, as in a doctest); run with ``bash`` in the page's folder, with
  CUDA hidden (``CUDA_VISIBLE_DEVICES=""``): the pages show the CPU's numbers;
* any other language with a ``:caption:`` that is a file name (``small.toml``): written to that
  file, so the commands after it can read it.

Every block runs in the page's working folder, so a file a block writes (a NetCDF result, a
figure) is there for the next one, and the page can show the figures: the Sphinx build runs the
pages listed in ``executed_examples`` in ``docs/_generated/PAGE/`` before it reads any page, and
stops on the first example whose output differs from the page. ``tests/test_docs.py`` runs the
same pages in a temporary folder, so a documented example that drifts from the code fails the
test suite too.
"""

from __future__ import annotations

import doctest
import os
import re
import shutil
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path

#: (page, line, language, seconds) of every block the last :func:`run_page` ran
TIMINGS: list[tuple[str, int, str, float]] = []
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
_DIRECTIVE = re.compile(r"^(?P<indent>\s*)\.\. code-block::\s*(?P<lang>\S+)\s*$")
_FILE_NAME = re.compile(r"^[\w.-]+\.\w+$")


@dataclass
class Block:
    lang: str
    lineno: int  # 1-based line of the first line of content in the page
    text: str
    caption: str | None = None


class ExampleFailure(AssertionError):
    """An example whose output differs from what its page shows, or that raised."""


def blocks(path: str | os.PathLike) -> list[Block]:
    """The ``code-block`` directives of a reStructuredText page, in order."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    found, i = [], 0
    while i < len(lines):
        m = _DIRECTIVE.match(lines[i])
        i += 1
        if not m:
            continue
        indent, caption = len(m["indent"]), None
        while i < len(lines) and lines[i].strip().startswith(":"):  # the directive's options
            option = lines[i].strip()
            if option.startswith(":caption:"):
                caption = option[len(":caption:"):].strip()
            i += 1
        start, body = i, []
        while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > indent):
            body.append(lines[i])
            i += 1
        text = textwrap.dedent("\n".join(body)).strip("\n") + "\n"
        found.append(Block(m["lang"], start + 1, text, caption))
    return found


def _check_output(want: str, got: str) -> bool:
    return doctest.OutputChecker().check_output(want, got, FLAGS)


def _console(block: Block, cwd: Path, name: str) -> None:
    commands: list[tuple[str, list[str], int]] = []
    for k, line in enumerate(block.text.splitlines()):
        if line.startswith("$ "):
            commands.append((line[2:], [], block.lineno + k))
        elif commands:
            commands[-1][1].append(line)
        elif line.strip():
            raise ExampleFailure(f"{name}, line {block.lineno + k}: console output before any '$ ' command")
    # the commands run on the CPU, as the pages' numbers were (a CUDA GPU would change them)
    env = dict(os.environ, TI_LOG_LEVEL="error", COLUMNS="92", MPLBACKEND="Agg", CUDA_VISIBLE_DEVICES="")
    bin_dir = str(Path(sys.executable).parent)  # the taichi-pend of this Python, first
    env["PATH"] = bin_dir + os.pathsep + env.get("PATH", "")
    for command, want_lines, lineno in commands:
        run = subprocess.run(["bash", "-c", f"set -o pipefail; {command}"], cwd=cwd, env=env,
                             capture_output=True, text=True, stdin=subprocess.DEVNULL)
        want = "\n".join(want_lines).strip("\n")
        got = run.stdout.strip("\n")
        if run.returncode != 0 or not _check_output(want + "\n", got + "\n"):
            raise ExampleFailure(
                f"{name}, line {lineno}: $ {command}\nexit status {run.returncode}\n"
                f"--- the page shows:\n{want}\n--- it printed:\n{got}\n--- stderr:\n{run.stderr[-3000:]}")


def _doctest(block: Block, globs: dict, name: str, path: str) -> None:
    test = doctest.DocTestParser().get_doctest(block.text, globs, name, path, block.lineno - 1)
    report: list[str] = []
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test, out=report.append, clear_globs=False)
    globs.update(test.globs)  # DocTest works on a copy: carry the names on to the next block
    if runner.failures:
        raise ExampleFailure("".join(report))


def run_page(path: str | os.PathLike, cwd: str | os.PathLike) -> int:
    """Run every example of the page at ``path`` in the folder ``cwd`` (made empty first).

    Returns the number of blocks run; raises :class:`ExampleFailure` at the first that fails.
    """
    path, cwd = Path(path), Path(cwd)
    if cwd.exists():
        shutil.rmtree(cwd)
    cwd.mkdir(parents=True)
    globs: dict = {"__name__": path.stem.replace("-", "_")}
    old = Path.cwd()
    n = 0
    TIMINGS.clear()
    os.chdir(cwd)
    try:
        for block in blocks(path):
            t0 = time.perf_counter()
            if block.lang == "pycon":
                _doctest(block, globs, path.name, str(path))
            elif block.lang == "console":
                _console(block, cwd, path.name)
            elif block.caption and _FILE_NAME.match(block.caption):
                (cwd / block.caption).write_text(block.text, encoding="utf-8")
            else:
                continue
            n += 1
            TIMINGS.append((path.name, block.lineno, block.lang, time.perf_counter() - t0))
    finally:
        os.chdir(old)
        import matplotlib.pyplot as plt

        plt.close("all")
    return n


def _run_pages(app) -> None:
    from sphinx.errors import ExtensionError
    from sphinx.util import logging

    log = logging.getLogger(__name__)
    for page in app.config.executed_examples:
        source = Path(app.srcdir) / f"{page}.rst"
        t0 = time.perf_counter()
        try:
            n = run_page(source, Path(app.srcdir) / "_generated" / page)
        except ExampleFailure as exc:
            raise ExtensionError(f"an example of {page}.rst does not run as shown:\n{exc}") from None
        log.info(f"executed_examples: {page}.rst, {n} blocks in {time.perf_counter() - t0:.1f} s")


def setup(app):
    app.add_config_value("executed_examples", [], "env")
    app.connect("builder-inited", _run_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
