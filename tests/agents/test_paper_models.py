"""The shipped faithful models (``dqn-paper``, ``idqn-paper``): small, traceable to the run
that made them, trained with the paper preset, and flyable as registered planners."""

from __future__ import annotations

import json
from importlib.resources import files

import numpy as np
import pytest

import nanonav.agents.planner  # noqa: F401  (registers the learned planners)
from nanonav.agents.models import PAPER_MODELS, shipped_model
from nanonav.planners import make_planner, solve
from nanonav.world.generators import ScenarioSpec, generate


@pytest.mark.parametrize("name", PAPER_MODELS)
def test_shipped_paper_model_is_small_and_traceable(name):
    path = shipped_model(name)
    assert path.is_file() and path.stat().st_size < 2_000_000
    info = json.loads(files("nanonav").joinpath("models", f"{name}.json").read_text())
    assert info["algo"] == name.split("-")[0] and info["preset"] == "paper"
    assert "--preset paper" in info["command"] and info["transitions"] > 1_000_000
    assert info["train_minutes"] == 20


@pytest.mark.parametrize("name", PAPER_MODELS)
def test_paper_planner_flies_bare_with_the_paper_settings(name):
    planner = make_planner(name)
    assert planner.name == name
    assert planner.shield is False and planner.tolerance == 0.0  # the policy alone
    env = planner.env_settings
    assert (env.observation, env.reward, env.decision_interval) == ("paper", "paper", 1)
    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="simple", seed=10**9 + 7))
    out = solve(planner, scene, seed=0)
    flown = out.execution
    assert flown.reason in ("goal", "collision", "timeout", "energy")
    assert flown.success == (flown.reason == "goal")
    assert np.allclose(flown.trajectory[0], scene.start_array) and len(flown.trajectory) >= 2
    assert out.plan.planning_time_s >= 0.0
