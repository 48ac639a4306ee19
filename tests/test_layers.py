"""The layering is in the open: every import between tlsph modules sits at the top of its module (only the CLI and
the package's lazy API import inside functions), goes to the same layer or a lower one of the README's list, and
no cycle exists. The list itself is read from the README, so the docs and this test cannot disagree."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"
LAZY_ALLOWED = {"tlsph", "tlsph.cli"}  # the lazy API of the package; the CLI's start-up time


def _layers() -> dict[str, int]:
    text = (REPO / "README.md").read_text()
    block = re.search(r"<!-- layers -->\s*```\n(.*?)```", text, re.S)
    assert block, "README.md has no layers block"
    out = {}
    for line in block.group(1).strip().splitlines():
        num, _name, *mods = line.split()
        for m in mods:
            out[m] = int(num)
    return out


def _modules() -> dict[str, Path]:
    out = {}
    for f in (SRC / "tlsph").rglob("*.py"):
        parts = f.relative_to(SRC).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = f
    return out


def _imports(name: str, path: Path):
    """(imported tlsph module, line, at top level?) for every import in a module."""
    tree = ast.parse(path.read_text())
    top = set(id(n) for n in tree.body)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative imports: tlsph uses absolute ones only, so the checker can read them
                yield f"<relative import of {'.' * node.level}{node.module or ''}>", node.lineno, id(node) in top
                continue
            base = node.module or ""
            # `from tlsph import x` imports the submodule tlsph.x when there is one
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            targets = [node.args[0].value]  # importlib.import_module("tlsph.x"): an import inside a function
            for t in targets:
                if t == "tlsph" or t.startswith("tlsph."):
                    yield t, node.lineno, False
            continue
        else:
            continue
        for t in targets:
            if t == "tlsph" or t.startswith("tlsph."):
                yield t, node.lineno, id(node) in top


MODULES = _modules()
LAYERS = _layers()


def test_every_module_has_a_layer():
    missing = sorted(set(MODULES) - set(LAYERS))
    unknown = sorted(set(LAYERS) - set(MODULES))
    assert not missing, f"modules without a layer in README.md: {missing}"
    assert not unknown, f"README.md layers name modules that do not exist: {unknown}"


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_follow_the_layers(name):
    bad = []
    for target, line, at_top in _imports(name, MODULES[name]):
        if target not in LAYERS:
            bad.append(f"line {line}: {target} is not a tlsph module with a layer")
            continue
        if not at_top and name not in LAZY_ALLOWED:
            bad.append(f"line {line}: import of {target} inside a function (imports belong at the top)")
        if LAYERS[target] > LAYERS[name]:
            bad.append(f"line {line}: {name} (layer {LAYERS[name]}) imports {target} (layer {LAYERS[target]})")
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    graph = {n: {t for t, _, _ in _imports(n, p) if t in MODULES and t != n} for n, p in MODULES.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for t in sorted(graph[n]):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(t):] + [t]))
            if t not in state:
                visit(t)
        stack.pop()
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n)


def test_the_checker_sees_a_violation(tmp_path):
    """The checker itself: a function-level import, an upward import, a relative import and a literal
    import_module are all reported."""
    f = tmp_path / "m.py"
    f.write_text("from tlsph import runner\nfrom ..results import load_result\nimport importlib\n\n\ndef g():\n"
                 "    from tlsph.cli import main\n    importlib.import_module('tlsph.report')\n")
    found = list(_imports("tlsph.measures", f))
    assert ("tlsph.runner", 1, True) in found and ("tlsph.cli", 7, False) in found
    assert ("tlsph.report", 8, False) in found
    assert any(t.startswith("<relative import") for t, _, _ in found)
    assert LAYERS["tlsph.runner"] > LAYERS["tlsph.measures"]
