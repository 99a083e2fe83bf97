"""The README's Python examples run as written (a stale example is a defect users meet first)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_has_python_examples() -> None:
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_a_readme_example_runs(code: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md python block", "exec"), namespace)
    if "navigator_info" in namespace:  # the block's comment says what the table holds
        assert namespace["navigator_info"]("idqn").filters == ("goal tie-break", "shield")
        assert all(o.execution.steps > 0 for o in namespace["outcomes"])
