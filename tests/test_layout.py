"""The package's layout rules (docs/design.md, *Layout*): a private name stays in its module,
and the classical navigators know nothing of the learned ones."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import nanonav

SRC = Path(nanonav.__file__).parent
LEARNED = re.compile(r"\b(?:dqn|idqn|gidqn|gdqn|sgidqn|dqn-paper|idqn-paper)\b|nanonav\.agents")


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _private_imports(path: Path, root: Path = SRC) -> list[str]:
    """``from nanonav... import _name`` (aliased or not), a relative import of one, and
    ``import nanonav..._name``: ``file:line: import`` each."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level == 0 and not module.startswith("nanonav"):
                continue
            for alias in node.names:
                if _private(alias.name) or any(_private(p) for p in module.split(".")):
                    found.append(f"{path.relative_to(root)}:{node.lineno}: from "
                                 f"{'.' * node.level}{module} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "nanonav" and any(_private(p) for p in parts):
                    found.append(f"{path.relative_to(root)}:{node.lineno}: import {alias.name}")
    return found


def test_no_module_imports_another_modules_private_name() -> None:
    found = [hit for path in sorted(SRC.rglob("*.py")) for hit in _private_imports(path)]
    assert not found, "private names imported across modules:\n" + "\n".join(found)


def test_the_check_sees_private_imports(tmp_path: Path) -> None:
    path = tmp_path / "probe.py"
    path.write_text("from nanonav.planners.grid import heap_less, _search as s\n"
                    "import nanonav.world._hidden\n"
                    "from ._sibling import thing\n"
                    "from numpy import _not_ours\n"
                    "from nanonav.world import families as _families\n")
    hits = _private_imports(path, tmp_path)
    assert [h.split(":")[1] for h in hits] == ["1", "2", "3"]


def test_the_classical_navigators_name_no_learned_one() -> None:
    found = [f"{path.relative_to(SRC)}:{n}: {line.strip()}"
             for path in sorted((SRC / "planners").rglob("*.py"))
             for n, line in enumerate(path.read_text().splitlines(), 1) if LEARNED.search(line)]
    assert not found, "planners/ names learned navigators:\n" + "\n".join(found)
