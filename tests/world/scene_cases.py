"""Helpers shared by the scene-file tests: edit one field of a scene dict, assert a rejection."""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest

from nanonav.world.scenes import Scene, SceneError, from_dict


def edit(base: dict[str, Any], path: str, value: Any = None, *,
         delete: bool = False) -> dict[str, Any]:
    """A deep copy of ``base`` with one field (``a.b[2].c`` style path) replaced or removed."""
    data = copy.deepcopy(base)
    keys: list[Any] = [int(k) if k.isdigit() else k
                       for k in path.replace("]", "").replace("[", ".").split(".")]
    target = data
    for k in keys[:-1]:
        target = target[k]
    if delete:
        del target[keys[-1]]
    else:
        target[keys[-1]] = value
    return data


def rejects(data: Any, field: str) -> str:
    """Assert the data is rejected with one line that starts with ``field:``, from a dict and
    from JSON text alike; return the message."""
    with pytest.raises(SceneError) as info:
        from_dict(data)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{field}:"), msg
    with pytest.raises(SceneError, match="^" + re.escape(msg) + "$"):
        Scene.from_json(json.dumps(data))
    return msg
