"""The package's layering, checked against its own source and against docs/architecture.md.

Every ``deadtime`` import in ``src/`` is read with :mod:`ast`, at module level
and inside functions alike (an import inside a function is still a
dependency: it only hides a cycle until the function runs). The test fails

* on an import cycle between modules;
* on an import that goes up the layer order, which is the order of the
  modules in the dependency table of ``docs/architecture.md``;
* on a private name (``_x``) imported from another module, and on a private
  attribute read from an object other than ``self``/``cls``;
* when the table's "depends on" column is not the set of modules each
  module really imports, so the page cannot drift from the code again.

``grading`` is one unit apart (its sub-modules import each other); it may
use only public names of the rest of the package. ``__init__`` is the
facade that re-exports the public names and is not part of the layers.
"""

import ast
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "deadtime"
DOC = ROOT / "docs" / "architecture.md"


def _unit(path):
    """The layer unit a source file belongs to: its module name, or "grading" for the sub-package."""
    rel = path.relative_to(SRC).with_suffix("")
    return "grading" if rel.parts[0] == "grading" else rel.parts[0]


def _imports(path):
    """(line, imported unit, imported names) for every deadtime import in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = ["deadtime", *path.relative_to(SRC).parent.parts]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            parts = module.split(".")
            if parts[0] != "deadtime":
                continue
            names = [a.name for a in node.names]
            if len(parts) == 1:             # from deadtime import x: modules, or names of the facade
                for name in names:
                    target = name if (SRC / f"{name}.py").exists() or (SRC / name).is_dir() else "__init__"
                    out.append((node.lineno, target, [name] if target == "__init__" else []))
            else:
                out.append((node.lineno, parts[1], names))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "deadtime":
                    out.append((node.lineno, parts[1] if len(parts) > 1 else "__init__", []))
    return out


def _sources():
    return sorted(p for p in SRC.rglob("*.py") if p.name != "__init__.py" or p.parent != SRC)


def _graph():
    """unit -> {imported unit: [(file, line, names)]}, without imports inside a unit."""
    graph = {}
    for path in _sources():
        unit = _unit(path)
        graph.setdefault(unit, {})
        for line, target, names in _imports(path):
            if target != unit:
                graph[unit].setdefault(target, []).append((path.relative_to(ROOT), line, names))
    return graph


def _doc_table():
    """The dependency table of docs/architecture.md: [(module, {deadtime modules it depends on})], in order."""
    lines = DOC.read_text(encoding="utf-8").splitlines()
    start = next(i for i, line in enumerate(lines) if re.match(r"^\|\s*module\s*\|\s*concept\s*\|\s*depends on", line))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        m = re.match(r"^\|\s*`(\w+)`\s*\|(.*)\|(.*)\|\s*$", line)
        assert m, f"unreadable row of the dependency table: {line}"
        rows.append((m.group(1), set(re.findall(r"`(\w+)`", m.group(3)))))
    return rows


def test_every_unit_is_in_the_table_once():
    units = sorted({_unit(p) for p in _sources()})
    names = [name for name, _ in _doc_table()]
    assert len(names) == len(set(names)), f"a module appears twice in the table: {names}"
    assert sorted(names) == units, (
        f"docs/architecture.md lists {sorted(set(names) - set(units))} that do not exist and misses "
        f"{sorted(set(units) - set(names))}"
    )


def test_no_import_cycle():
    graph = {u: set(t for t in deps if t in _known_units()) for u, deps in _graph().items()}
    state, stack = {}, []

    def visit(u):
        state[u] = "open"
        stack.append(u)
        for v in sorted(graph.get(u, ())):
            if state.get(v) == "open":
                cycle = stack[stack.index(v):] + [v]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if v not in state:
                visit(v)
        stack.pop()
        state[u] = "done"

    for u in sorted(graph):
        if u not in state:
            visit(u)


def _known_units():
    return {_unit(p) for p in _sources()}


def test_imports_go_down_the_layer_order():
    order = [name for name, _ in _doc_table()]
    rank = {name: i for i, name in enumerate(order)}
    wrong = []
    for unit, deps in _graph().items():
        for target, places in deps.items():
            if target == "__init__":
                wrong += [f"{f}:{line} imports the package facade (import the module that defines the name)"
                          for f, line, _ in places]
            elif rank[target] > rank[unit]:
                wrong += [f"{f}:{line}: {unit} imports {target}, which sits above it" for f, line, _ in places]
    assert not wrong, "\n".join(wrong)


def test_grading_is_apart():
    for unit, deps in _graph().items():
        if unit != "grading":
            assert "grading" not in deps, f"{unit} imports grading: {deps['grading']}"


def test_no_private_name_crosses_modules():
    wrong = []        # (inside grading too: a private name may not cross its files either)
    for path in _sources():
        for line, _, names in _imports(path):
            wrong += [f"{path.relative_to(ROOT)}:{line} imports the private name {name}"
                      for name in names if name.startswith("_") and not name.startswith("__")]
    assert not wrong, "\n".join(wrong)


def test_no_private_attribute_read_from_another_object():
    wrong = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                    and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
                wrong.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
    assert not wrong, "private attributes read from outside their object:\n" + "\n".join(wrong)


def test_table_lists_the_real_dependencies():
    graph = _graph()
    wrong = []
    for name, documented in _doc_table():
        real = {t for t in graph.get(name, {}) if t in _known_units()}
        if documented != real:
            extra, missing = sorted(documented - real), sorted(real - documented)
            wrong.append(f"{name}: the table also says {extra}, and misses {missing}")
    assert not wrong, "docs/architecture.md does not match the imports:\n" + "\n".join(wrong)
