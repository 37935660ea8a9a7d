"""The package's layers hold, as the README's architecture tree draws them.

Read from the source with ``ast`` (nothing is imported): every import of a ``taichi_pend`` module
points to the importer's own layer or one below it in the tree, the modules import each other
without a circle, every such import sits at a module's top level (none inside a function, where
it could hide a circle), and no module imports another module's private name.
"""

from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import taichi_pend._config as config

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "taichi_pend"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _layer_names() -> list[str]:
    """The entries of the README's architecture tree, top to bottom (``_cli``, ``_config`` ...)."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Architecture", 1)[1]
    block = section.split("```", 2)[1]
    names = re.findall(r"^  (_{0,2}\w+)(?:/|\.py)\s", block, flags=re.M)
    assert names, "README.md: no tree of taichi_pend/ under '## Architecture'"
    return names


def _layer(module: str, layers: list[str]) -> int:
    parts = module.split(".")
    top = "__init__" if len(parts) == 1 else parts[1]
    return layers.index(top)


def _imports(module: str):
    """(target module, names taken from it, line, at module level) of every import of a
    ``taichi_pend`` module in ``module``; a name that is itself a module is a target of its own."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if _is_package(module) else module.rsplit(".", 1)[0]
    top = set()
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            top.add(id(node))
        elif isinstance(node, (ast.If, ast.Try)):
            top |= {id(n) for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "taichi_pend":
                    yield alias.name, [], node.lineno, id(node) in top
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "taichi_pend":
                continue
            plain = []
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in MODULES:
                    yield sub, [], node.lineno, id(node) in top
                else:
                    plain.append(alias.name)
            if plain:
                yield target, plain, node.lineno, id(node) in top


EDGES = {m: list(_imports(m)) for m in MODULES}


def test_the_readme_tree_names_every_layer_of_the_package():
    layers = _layer_names()
    present = {"__init__" if len(m.split(".")) == 1 else m.split(".")[1] for m in MODULES}
    assert sorted(layers) == sorted(present), (
        f"README.md's architecture tree lists {layers}; taichi_pend/ holds {sorted(present)}")


def test_imports_point_down_the_layers():
    layers = _layer_names()
    upward = [f"{m}:{line} imports {target} ({layers[_layer(m, layers)]} -> {layers[_layer(target, layers)]})"
              for m, edges in EDGES.items() for target, _, line, _ in edges
              if _layer(target, layers) < _layer(m, layers)]
    assert not upward, "imports that point up the README's tree of layers:\n" + "\n".join(upward)


def test_no_import_inside_a_function():
    nested = [f"{m}:{line} imports {target}" for m, edges in EDGES.items()
              for target, _, line, at_top in edges if not at_top]
    assert not nested, "package imports below a module's top level (they can hide a circle):\n" + "\n".join(nested)


def test_the_modules_import_each_other_without_a_circle():
    graph = {m: sorted({t for t, _, _, _ in edges if t != m}) for m, edges in EDGES.items()}
    state, path, circles = {}, [], []

    def visit(m):
        state[m] = "open"
        path.append(m)
        for t in graph[m]:
            if state.get(t) == "open":
                circles.append(" -> ".join(path[path.index(t):] + [t]))
            elif t not in state:
                visit(t)
        path.pop()
        state[m] = "done"

    for m in graph:
        if m not in state:
            visit(m)
    assert not circles, "import circles:\n" + "\n".join(circles)


def test_no_private_name_is_imported_from_another_module():
    private = [f"{m}:{line} imports {name} from {target}" for m, edges in EDGES.items()
               for target, names, line, _ in edges for name in names
               if name.startswith("_") and not name.startswith("__") and target != m]
    assert not private, "private names imported from another module:\n" + "\n".join(private)


def test_the_readme_names_every_configuration_dataclass():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    line = next(line for line in text.split("## Architecture", 1)[1].splitlines() if "_config/" in line)
    classes = [name for name, obj in vars(config).items()
               if isinstance(obj, type) and dataclasses.is_dataclass(obj) and obj.__module__.startswith(config.__name__)]
    assert classes and all(name in line for name in classes), f"README.md's _config/ line: {line!r}; {classes}"


#: Spellings the package does not use as names, and the name it uses for each quantity instead
#: (the field names of ``Grid`` and ``Numerics``; inside a kernel, the value of one member, row
#: or lane read from such an array carries ``_m``: ``omega0_sq_m``).
OLD_SPELLINGS = {"nsin": "n_sines", "gamma": "damping", "wmin": "omega_min", "wmax": "omega_max",
                 "w0": "omega0_sq"}


def _names(tree):
    """(name, line) of every name the module binds or reads: variables, arguments, attributes,
    keywords, functions and classes (f-string expressions included; prose is not a name)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            yield node.id, node.lineno
        elif isinstance(node, ast.arg):
            yield node.arg, node.lineno
        elif isinstance(node, ast.Attribute):
            yield node.attr, node.lineno
        elif isinstance(node, ast.keyword) and node.arg:
            yield node.arg, node.lineno
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield node.name, node.lineno


def test_one_spelling_per_quantity():
    found = [f"{path.relative_to(ROOT)}:{line}: {name} (use {OLD_SPELLINGS[name]})"
             for path in MODULES.values()
             for name, line in _names(ast.parse(path.read_text(encoding="utf-8")))
             if name in OLD_SPELLINGS]
    assert not found, "old spellings of a quantity used as names:\n" + "\n".join(sorted(found))
    # the check sees names in code and in f-strings, and not in prose
    probe = ast.parse('def f(gamma):\n    """gamma in 1/s"""\n    return f"{w0}"')
    assert {name for name, _ in _names(probe)} & set(OLD_SPELLINGS) == {"gamma", "w0"}


#: Names that one module defines for the whole package (the threshold result's status codes and
#: its resampling block in ``_analysis/_bracket.py``).
DEFINED_ONCE = {"BELOW", "INSIDE", "ABOVE", "NOT_COMPUTED", "RESAMPLE_BLOCK", "_BLOCK"}
#: Rules written out once, as code that spells them: a member's censored threshold and whether it
#: stands at A (every other module calls ``censored`` and ``stands``), a cell's draws
#: (``draw_cells``), a member's inverse-square sum (``inverse_square_sum``), and the checks of
#: damping, the amplitude exponent and the band (``_validation``), and a report's table
#: (``_paper._tables.markdown_table``).
RULES = {"the censored threshold": re.compile(r"BELOW,\s*-np\.inf"),
         "stands at A": re.compile(r"==\s*BELOW\)\s*\|\s*\("),
         "a cell's draws (redrawn once per distinct cell)": re.compile(r"\bdraw_cell\("),
         "a member's sum of c_i^2 / omega_i^2 (its own A_c,r)": re.compile(r"/\s*(np\.where\([^)]*\)|omega)\s*\*\*\s*2"),
         "damping >= 0": re.compile(r"damping must be >= 0"),
         "the amplitude exponent's bound": re.compile(r"abs\([^)]*\)\s*>\s*(10\b|MAX_AMPLITUDE_EXPONENT)"),
         "omega_min < omega_max": re.compile(r">=\s*omega_max="),
         "a Markdown table's rule (markdown_table)": re.compile(r"---\|")}


def test_each_rule_and_constant_is_defined_once():
    where = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
                node, ast.AnnAssign) else []
            for target in targets:
                for name in ast.walk(target):
                    if isinstance(name, ast.Name) and name.id in DEFINED_ONCE:
                        where.setdefault(name.id, set()).add(module)
    twice = {name: sorted(mods) for name, mods in where.items() if len(mods) > 1}
    assert not twice, f"defined in more than one module: {twice}"
    for rule, pattern in RULES.items():
        spelled = [m for m, p in MODULES.items() if pattern.search(p.read_text(encoding="utf-8"))]
        assert len(spelled) == 1, f"{rule} is written out in {spelled}; call the one function that does it"


#: Most lines of a module of the package, and of the engine's dispatcher (which picks a layout
#: and drives it: what a layout does lives in its own subpackage).
MAX_LINES = 400
MAX_DISPATCHER_LINES = 150


def test_modules_stay_small():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES}
    assert not long, f"modules above {MAX_LINES} lines (split them by what they do): {long}"
    dispatcher = len(MODULES["taichi_pend._engine._driver"].read_text(encoding="utf-8").splitlines())
    assert dispatcher < MAX_DISPATCHER_LINES, f"_engine/_driver.py has {dispatcher} lines"
