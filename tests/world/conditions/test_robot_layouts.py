"""Swarm endpoint layouts of generated scenes: ``random`` (unchanged) and ``swap`` pairs."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.cli import main
from nanonav.world.conditions.draw import ConditionsSpec, generate_with
from nanonav.world.generators import ScenarioSpec
from nanonav.world.scenes import Scene

SPEC = ScenarioSpec(size=100.0, kind="sphere", difficulty="simple", seed=5)


@pytest.mark.parametrize("k", [2, 7, 8])
def test_swap_pairs_exchange_places(k: int) -> None:
    scene = generate_with(SPEC, ConditionsSpec(robots=k, robot_layout="swap"))
    robots = scene.robots
    assert len(robots) == k
    assert (robots[0].start, robots[0].goal) == (scene.start, scene.goal)
    for j in range(0, k - 1, 2):
        assert (robots[j + 1].start, robots[j + 1].goal) == (robots[j].goal, robots[j].start)
    ends = np.array([r.start for r in robots])
    gaps = np.linalg.norm(ends[:, None] - ends[None], axis=-1) + np.eye(k) * 1e9
    assert gaps.min() >= 2 * 0.5 + 2.0  # the scene rules hold (and the file reads back)
    assert Scene.from_json(scene.to_json()) == scene


def test_random_layout_is_the_default_and_unchanged() -> None:
    a = generate_with(SPEC, ConditionsSpec(robots=6))
    b = generate_with(SPEC, ConditionsSpec(robots=6, robot_layout="random"))
    assert a == b and a.robots[1].start != a.goal  # no swap pair


def test_layout_is_validated_by_name() -> None:
    with pytest.raises(ValueError, match="robot_layout"):
        ConditionsSpec(robots=4, robot_layout="zigzag")


def test_scene_generate_takes_the_layout(tmp_path) -> None:
    out = tmp_path / "swap.json"
    assert main(["scene", "generate", "--size", "100", "--kind", "sphere", "--seed", "5",
                 "--robots", "4", "--robot-layout", "swap", "-o", str(out)]) == 0
    robots = Scene.load(out).robots
    assert (robots[1].start, robots[1].goal) == (robots[0].goal, robots[0].start)
