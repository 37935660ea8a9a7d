"""The figure scripts (``scripts/fig*.py``, ``scripts/table1.py``): short programs on the public
API alone that compute the same data as ``taichi-pend reproduce --only NAME`` (the same config
fingerprint, the key of the reproduction's cache) and draw their figure."""

from __future__ import annotations

import ast

import pytest
from helpers import SCRIPTS, load_script

from taichi_pend._paper import _reproduce

NAMES = sorted(_reproduce.EXPERIMENTS)


def test_every_experiment_of_the_paper_has_its_script():
    scripts = sorted(p.stem for p in SCRIPTS.glob("fig*.py")) + ["table1"]
    assert sorted(scripts) == NAMES, f"scripts/ holds {scripts}, the paper's experiments are {NAMES}"


@pytest.mark.parametrize("name", NAMES)
def test_the_script_is_a_short_program_on_the_public_api(name):
    source = (SCRIPTS / f"{name}.py").read_text(encoding="utf-8")
    assert len(source.splitlines()) <= 40, f"scripts/{name}.py has {len(source.splitlines())} lines"
    assert "sys.path" not in source, f"scripts/{name}.py edits sys.path"
    modules = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            modules |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            modules.add(node.module)
    private = sorted(m for m in modules if m.startswith("taichi_pend."))
    assert not private and "taichi_pend" in modules, f"scripts/{name}.py imports {sorted(modules)}"
    assert f'experiment_config("{name}"' in source, f"scripts/{name}.py does not take {name}'s configuration"


@pytest.mark.parametrize("name", NAMES)
def test_the_scripts_help_says_what_it_draws_in_whole_sentences(name, capsys):
    with pytest.raises(SystemExit):
        load_script(name).main(["--help"])
    help_text = capsys.readouterr().out
    description = " ".join(help_text.split("\n\n")[1].split())
    assert description.endswith("."), f"scripts/{name}.py --help stops mid-sentence: {description!r}"


@pytest.mark.parametrize("name", NAMES)
def test_the_script_computes_the_data_of_reproduce_only_name(name, tmp_path):
    out = tmp_path / (f"{name}.md" if name == "table1" else f"{name}.png")
    ds = load_script(name).main(["--quick", "--out", str(out)])
    assert out.is_file() and out.stat().st_size > 0, f"scripts/{name}.py wrote nothing to {out}"
    assert ds.attrs["config_fingerprint"] == _reproduce.cache_key(name, quick=True, model="linear"), \
        f"scripts/{name}.py computed other data than `taichi-pend reproduce --only {name} --quick`"
