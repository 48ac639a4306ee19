"""The layering is in the open: the packages of ``src/tlsph`` are the layers of the README's list, lowest first, and
inside a package its modules are listed in order. Every import between tlsph modules sits at the top of its module
(only the CLI and the package's lazy API import inside functions) and goes to a lower layer or to a module listed
earlier in its own package; two packages of the same rank (sph and fe) import nothing of each other; no cycle
exists. The list itself is read from the README, so the docs and this test cannot disagree."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "src"
LAZY_ALLOWED = {"tlsph", "tlsph.cli.main"}  # the lazy API of the package; the CLI's start-up time
BASE = "base"  # the layer of the package's top-level modules (tlsph, errors, log, _numba)


def _table() -> list[tuple[int, str, list[str]]]:
    """(rank, package, modules in order) per line of the README's layers block."""
    text = (REPO / "README.md").read_text()
    block = re.search(r"<!-- layers -->\s*```\n(.*?)```", text, re.S)
    assert block, "README.md has no layers block"
    out = []
    for line in block.group(1).strip().splitlines():
        num, name, *mods = line.split()
        out.append((int(num), name, mods))
    return out


def _layers() -> dict[str, int]:
    return {m: num for num, _name, mods in TABLE for m in mods}


def _position() -> dict[str, tuple[int, int]]:
    """module -> (line of the block, place in that line)."""
    return {m: (i, k) for i, (_n, _name, mods) in enumerate(TABLE) for k, m in enumerate(mods)}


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
TABLE = _table()
LAYERS = _layers()
POSITION = _position()


def test_every_module_has_a_layer():
    missing = sorted(set(MODULES) - set(LAYERS))
    unknown = sorted(set(LAYERS) - set(MODULES))
    assert not missing, f"modules without a layer in README.md: {missing}"
    assert not unknown, f"README.md layers name modules that do not exist: {unknown}"


def _violations(name: str, path: Path) -> list[str]:
    """What module ``name`` (its source at ``path``) does against the layers, one line per import."""
    bad = []
    for target, line, at_top in _imports(name, path):
        if target not in LAYERS:
            bad.append(f"line {line}: {target} is not a tlsph module with a layer")
            continue
        if not at_top and name not in LAZY_ALLOWED:
            bad.append(f"line {line}: import of {target} inside a function (imports belong at the top)")
        if LAYERS[target] > LAYERS[name]:
            bad.append(f"line {line}: {name} (layer {LAYERS[name]}) imports {target} (layer {LAYERS[target]})")
        elif LAYERS[target] == LAYERS[name] and target != name:
            (row, k), (trow, tk) = POSITION[name], POSITION[target]
            if row != trow:
                bad.append(f"line {line}: {name} ({TABLE[row][1]}) imports {target} ({TABLE[trow][1]}), a package of "
                           f"the same rank: siblings import nothing of each other")
            elif tk > k:
                bad.append(f"line {line}: {name} imports {target}, listed after it in package {TABLE[row][1]} "
                           f"(the README lists a package's modules in the order they may import each other)")
    return bad


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_follow_the_layers(name):
    bad = _violations(name, MODULES[name])
    assert not bad, "\n".join(bad)


def test_packages_are_the_layers():
    """Each line of the block is one package and holds only its modules (the base line: the top-level modules), and
    the top of src/tlsph holds nothing but the base modules, ``__main__`` and the packages of the block, so that
    ``ls src/tlsph`` shows the architecture."""
    bad = []
    for _num, name, mods in TABLE:
        for m in mods:
            if name == BASE:
                ok = m == "tlsph" or m.count(".") == 1
            else:
                ok = m == f"tlsph.{name}" or m.startswith(f"tlsph.{name}.") or m == "tlsph.__main__"
            if not ok:
                bad.append(f"{m} is listed in layer {name!r}, which is not its package")
    packages = {name for _n, name, _m in TABLE if name != BASE}
    for entry in sorted((SRC / "tlsph").iterdir()):
        if entry.name.startswith((".", "__pycache__")) or entry.suffix in {".typed"}:
            continue
        if entry.is_dir():
            if (entry / "__init__.py").exists() and entry.name not in packages:
                bad.append(f"package tlsph.{entry.name} has no line in README.md's layers block")
        elif (entry.suffix == ".py" and entry.stem not in {"__init__", "__main__"}
              and LAYERS.get(f"tlsph.{entry.stem}") != LAYERS["tlsph"]):
            bad.append(f"top-level module tlsph.{entry.stem} outside the base layer: it belongs in a package")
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
    f.write_text("from tlsph.driver import runner\nfrom ..results import load_result\nimport importlib\n\n\ndef g():\n"
                 "    from tlsph.cli.main import main\n    importlib.import_module('tlsph.paper.report')\n")
    found = list(_imports("tlsph.problem.measures", f))
    assert ("tlsph.driver.runner", 1, True) in found and ("tlsph.cli.main", 7, False) in found
    assert ("tlsph.paper.report", 8, False) in found
    assert any(t.startswith("<relative import") for t, _, _ in found)
    assert LAYERS["tlsph.driver.runner"] > LAYERS["tlsph.problem.measures"]


def test_the_order_inside_a_package_is_checked(tmp_path):
    """The checker itself: a module importing one listed after it in its own package, or a package of the same rank,
    is reported; one listed before it, or a lower layer, is not."""
    f = tmp_path / "m.py"
    f.write_text("from tlsph.sph import solver\nfrom tlsph.fe import solver as fe\nfrom tlsph.sph import kernels\n"
                 "from tlsph.config import load_config\n")
    bad = _violations("tlsph.sph.neighbours", f)
    assert len(bad) == 2, bad
    assert bad[0].startswith("line 1: tlsph.sph.neighbours imports tlsph.sph.solver, listed after it"), bad
    assert bad[1].startswith("line 2: tlsph.sph.neighbours (sph) imports tlsph.fe.solver (fe), a package of the same "
                             "rank")
    assert len(_violations("tlsph.sph.solver", f)) == 1  # solver is listed last in sph: only fe is refused


METHOD_TEST = re.compile(r"\bmethod\s*[!=]=|\bhasattr\((self\.|sim\.)?model\b|\bisinstance\((self\.|sim\.)?model\b")
METHOD_TEST_ALLOWED = ("tlsph/config/", "tlsph/problem/methods.py")  # the config's validation and the registry


def test_no_module_tells_the_methods_apart_by_name():
    """Only the config's validation and the method registry test a method's name or a model's type; everything
    else asks tlsph.problem.methods / tlsph.driver.runner.KINDS, so a third method touches those two."""
    bad = []
    for name, path in sorted(MODULES.items()):
        rel = path.relative_to(SRC).as_posix()
        if rel.startswith(METHOD_TEST_ALLOWED):
            continue
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if METHOD_TEST.search(line.split("#")[0]):
                bad.append(f"{rel}:{k}: {line.strip()}")
    assert not bad, "\n".join(bad)
    assert METHOD_TEST.search('if cfg.solver.method == "sph":') and METHOD_TEST.search("hasattr(model, 'lat')")
    assert METHOD_TEST.search("isinstance(self.model, FEModel)") and not METHOD_TEST.search("method_of(m).point")


KIND_TEST = re.compile(r"\bis_bar\b|\.body\s+is\s+(not\s+)?None\b")
KIND_TEST_FILES = ("tlsph/driver/runner.py", "tlsph/driver/study.py")  # they ask runner.KINDS


def test_the_runner_tells_the_kinds_apart_by_the_registry():
    """The runner and the study driver build, size and summarise a run through the kind registry
    (tlsph.driver.runner.KINDS: the bar, a body), never by testing which kind a config or problem holds, so a new
    kind of problem adds one entry there. (Presentation that differs by kind, in cli/, viz/ and paper/, asks the
    config; docs/architecture.md lists it.)"""
    bad = []
    for rel in KIND_TEST_FILES:
        for k, line in enumerate((SRC / rel).read_text().splitlines(), 1):
            if KIND_TEST.search(line.split("#")[0]):
                bad.append(f"{rel}:{k}: {line.strip()}")
    assert not bad, "\n".join(bad)
    assert KIND_TEST.search("if not cfg.is_bar:") and KIND_TEST.search("if p.body is not None:")
    assert KIND_TEST.search("x = problem.body is None") and not KIND_TEST.search("body_params(cfg)")
