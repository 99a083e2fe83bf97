"""The ``paper`` training preset: the paper's settings, shown by ``--print-config``, and the
env it builds (paper state, paper reward as printed, 0.1 mm goal radius, one physics step)."""

from __future__ import annotations

import json

import pytest

from nanonav.agents.train import config_from_preset, make_vector_env
from nanonav.cli import main
from nanonav.env.rewards import PaperRewardConfig


@pytest.mark.parametrize("algo", ["dqn", "idqn"])
def test_print_config_shows_the_papers_settings(algo, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--algo", algo, "--preset", "paper", "--print-config",
                 "--out", str(out)]) == 0
    cfg = json.loads(capsys.readouterr().out)
    assert not out.exists()  # printing trains nothing and writes nothing
    assert cfg["preset"] == "paper" and cfg["algo"] == algo
    d = cfg["dqn"]
    assert (d["lr"], d["batch_size"], d["gamma"], d["tau"], d["eps_end"]) == (
        1e-4, 128, 0.95, 0.01, 0.01)
    assert d["buffer_size"] == 100_000  # the printed "0.00001" read as 1e5
    assert cfg["network"]["heads"] == 8 and cfg["network"]["output_norm"] is True
    env = cfg["env"]
    assert (env["observation"], env["reward"], env["decision_interval"]) == ("paper", "paper", 1)
    assert env["goal_radius_mm"] == 0.1
    assert env["reward_overrides"]["phys_form"] == "printed"


def test_print_config_needs_no_budget_but_training_does(tmp_path, capsys):
    assert main(["train", "--preset", "paper", "--out", str(tmp_path / "r")]) == 2
    assert "--steps" in capsys.readouterr().err


def test_paper_preset_env_uses_the_paper_reward_and_goal_radius():
    cfg = config_from_preset("paper", "idqn", 0)
    env = make_vector_env(cfg.env, cfg.dqn.gamma, n_envs=2)
    try:
        batch = env._batch  # the robots behind the vector env
        assert batch.sim.physics.goal_radius == 0.1
        assert batch.reward == "paper" and batch.observation == "paper"
        assert batch.reward_config == PaperRewardConfig(phys_form="printed", goal_radius_mm=0.1)
        assert batch.sim.interval == 1
        assert env.single_observation_space.shape == (10,)  # the paper's 10-value state
    finally:
        env.close()
