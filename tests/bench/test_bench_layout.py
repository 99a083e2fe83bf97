"""The bench package's layout: no import cycle between its modules, no private name imported
across modules, every suite's table layouts registered, the suites' names still importable."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import nanonav.bench
from nanonav.bench import suites, tables

BENCH = Path(nanonav.bench.__file__).parent


def _modules() -> dict[str, Path]:
    """Every module of ``nanonav.bench`` by dotted name (a package by its ``__init__``)."""
    out = {}
    for path in sorted(BENCH.rglob("*.py")):
        parts = ("nanonav", "bench", *path.relative_to(BENCH).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path) -> list[tuple[str, list[str]]]:
    """``(module, imported names)`` of every import statement in the file, at any depth
    (function-level and ``TYPE_CHECKING`` imports count too), relative ones resolved."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            out.append((base, [a.name for a in node.names]))
    return out


def _targets(importer: str, module: str, names: list[str], modules: set[str]) -> set[str]:
    """The modules of ``modules`` that ``from module import names`` (or ``import module``)
    in ``importer`` runs: the ones named, and the packages above them that are not above the
    importer too (importing ``a.b.c`` runs ``a.b``'s ``__init__`` first)."""
    targets = {f"{module}.{n}" for n in names if f"{module}.{n}" in modules}
    if len(targets) < len(names) or not names:  # names defined in ``module`` itself
        targets.add(module)
    own = {".".join(importer.split(".")[:i]) for i in range(1, importer.count(".") + 1)}
    for t in list(targets):
        parts = t.split(".")
        targets |= {".".join(parts[:i]) for i in range(1, len(parts))} - own
    return {t for t in targets if t in modules and t != importer}


def _graph() -> dict[str, set[str]]:
    """Module -> the bench modules its imports run."""
    modules = _modules()
    return {name: set().union(*(_targets(name, m, n, set(modules))
                                for m, n in _imports(name, path)))
            for name, path in modules.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt):], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_graph_sees_the_modules_and_their_imports() -> None:
    graph = _graph()
    assert "nanonav.bench.tables" in graph["nanonav.bench.suites.paper"]
    assert "nanonav.bench.suites" in graph["nanonav.bench.report"]
    assert "nanonav.bench.suites" not in graph["nanonav.bench.suites.paper"]  # its own package
    mods = {"p", "p.a", "p.s", "p.s.x", "p.s.y"}
    assert _targets("p.a", "p.s.x", ["f"], mods) == {"p.s.x", "p.s"}  # runs p.s's __init__
    assert _targets("p.s.y", "p.s.x", ["f"], mods) == {"p.s.x"}
    assert _targets("p.a", "p.s", ["x", "y"], mods) == {"p.s", "p.s.x", "p.s.y"}
    assert _targets("p.a", "p", ["f"], mods) == {"p"}
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle_between_bench_modules() -> None:
    assert _cycle(_graph()) is None


def test_no_private_name_is_imported_across_modules() -> None:
    bad = [f"{path.relative_to(BENCH)}: from {module} import {n}"
           for name, path in _modules().items() for module, names in _imports(name, path)
           for n in names if n.startswith("_") and module != "__future__"]
    assert bad == []


def test_every_suite_names_registered_table_layouts() -> None:
    for name, make in suites.SUITES.items():
        suite = make()
        assert suite.name == name
        for layout in suite.tables:
            assert callable(tables.RENDERERS.get(layout)), f"{name}: no renderer for {layout!r}"


def test_a_layout_is_rendered_by_one_function() -> None:
    before = dict(tables.RENDERERS)
    with pytest.raises(ValueError, match="kinds"):
        tables.renders("kinds")(lambda res: [])
    assert tables.RENDERERS == before
    assert tables.RENDERERS["kinds"].__module__ == "nanonav.bench.suites.paper"


def test_the_suites_names_from_before_the_split_still_import() -> None:
    names = (
        "KINDS", "LEVELS", "HARD_FAMILIES", "PlannerEntry", "Cell",
        "AblationVariant", "Ablation", "Suite", "RRT_ITERATIONS", "paper_suite",
        "quick_suite", "hard_suite", "OBSERVATION_GROUPS", "IDQN_PARTS", "ablation_suite",
        "GUIDANCE_PARTS", "guided_ablation_suite", "ROBUST_CONDITIONS", "ROBUST_FULL",
        "robust_suite", "SWARM_ROBOTS", "SWARM_FLOWS", "SWARM_LARGE_EPISODES", "swarm_suite",
        "SUITES", "get_suite",
    )
    assert [n for n in names if not hasattr(suites, n)] == []
    assert set(names) <= set(suites.__all__)
