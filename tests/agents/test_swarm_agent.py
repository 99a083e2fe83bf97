"""The learned swarm navigator's parts: robot tokens in the network, waiting swarm rows in the
learner, swarms in the curriculum, warm starts, the robot-aware shield and ``sgidqn``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from nanonav.agents.checkpoints import CheckpointError, warm_start
from nanonav.agents.curriculum import Curriculum, CurriculumConfig
from nanonav.agents.dqn import DQNConfig, DQNLearner, NStepAccumulator
from nanonav.agents.networks import IDQNNet, NetworkConfig, build_network
from nanonav.env.observations import ObservationConfig, observation_layout
from nanonav.world.generators import EVAL_SEED_OFFSET, ScenarioSpec
from nanonav.world.scenes import from_dict

OBS = ObservationConfig(guidance=True, mover_tokens=2, robot_tokens=3)
LAYOUT = observation_layout("sensor", OBS)
DIM = max(s.stop for s in LAYOUT.values())


def _net(layout=LAYOUT, dim=DIM, seed: int = 0, **kw) -> IDQNNet:
    torch.manual_seed(seed)
    net = build_network(NetworkConfig(arch="idqn", rays_per_token=13, **kw), dim, layout)
    assert isinstance(net, IDQNNet)
    return net.eval()


def _obs(n: int = 4, robots: int = 1, movers: int = 0) -> torch.Tensor:
    torch.manual_seed(1)
    x = torch.rand(n, DIM)
    for group, present in (("movers", movers), ("robots", robots)):
        m = x[:, LAYOUT[group]].view(n, -1, 8)
        m[:, :, 7] = 0.0
        m[:, :present, 7] = 1.0
        m[:, present:, :] = 0.0
        x[:, LAYOUT[group]] = m.reshape(n, -1)
    return x


def test_the_set_tokens_are_one_per_mover_and_one_per_robot():
    net = _net()
    assert net.mover_idx.shape == (2, 8) and net.robot_idx.shape == (3, 8)
    assert net.pos.shape[0] == 1 + 2 + 1 + 2 + 3  # state, 2 ray tokens, guidance, sets
    cols = set(net.state_idx.tolist())
    assert not cols & set(range(LAYOUT["movers"].start, LAYOUT["robots"].stop))


@pytest.mark.parametrize("group", ["movers", "robots"])
@pytest.mark.parametrize("attention", [True, False])
def test_absent_set_tokens_change_nothing_and_present_ones_do(attention, group):
    net = _net(attention=attention)
    x = _obs(robots=1, movers=1)
    q = net(x)
    junk = x.clone()
    m = junk[:, LAYOUT[group]].view(4, -1, 8)
    m[:, 1:, :7] = torch.randn(4, m.shape[1] - 1, 7)  # values behind a 0 "present" flag
    junk[:, LAYOUT[group]] = m.reshape(4, -1)
    torch.testing.assert_close(net(junk), q)
    moved = x.clone()
    moved[:, LAYOUT[group].start] += 0.5  # the present one moved
    assert not torch.allclose(net(moved), q)


def test_warm_start_keeps_the_old_network_and_adds_the_robot_tokens():
    old_obs = ObservationConfig(guidance=True, mover_tokens=2)
    old_layout = observation_layout("sensor", old_obs)
    old = _net(old_layout, max(s.stop for s in old_layout.values()), seed=3)
    new = _net(seed=4)
    fresh_robot = new.robot_embed.weight.detach().clone()
    fresh_pos = new.pos.detach().clone()
    copied = warm_start(new, old.state_dict())
    assert "state_embed.weight" in copied and "pos" in copied
    assert not any(k.startswith("robot_embed") for k in copied)
    torch.testing.assert_close(new.robot_embed.weight, fresh_robot)
    n_old = old.pos.shape[0]
    torch.testing.assert_close(new.pos[:n_old], old.pos)
    torch.testing.assert_close(new.pos[n_old:], fresh_pos[n_old:])
    # With no robot in sight the warm-started network is the old one.
    x = _obs(robots=0)
    cols = [i for g, sl in LAYOUT.items() if g != "robots" for i in range(sl.start, sl.stop)]
    torch.testing.assert_close(new(x), old(x[:, cols]))
    dqn = build_network(NetworkConfig(arch="dqn"), DIM, LAYOUT)
    with pytest.raises(CheckpointError, match="init_from"):
        warm_start(dqn, {"nothing.weight": torch.zeros(2)})


def test_a_waiting_row_adds_no_transition_and_its_next_episode_is_whole():
    """Row 0 ends, waits three steps (its slots then hold junk rewards of 9), flies again:
    its next 2-step transition holds its own two rewards only. Row 1 flies throughout."""
    acc = NStepAccumulator(2, 1, 2, 0.5)
    no = np.zeros(2, bool)

    def push(step, rew, term=(False, False), active=None):
        obs = np.array([[step], [100 + step]], np.float32)  # row 1's obs are 100 + step
        out = acc.push(obs, np.array([step, step]), np.array(rew, float), obs + 1,
                       np.array(term), no, active)
        return ({int(o): r for o, r in zip(out[0][:, 0], out[2], strict=True) if o < 100},
                int((out[0][:, 0] >= 100).sum()))

    push(0, [1.0, 1.0])
    row0, _ = push(1, [2.0, 2.0], term=(True, False))  # row 0's episode ends: both flushed
    assert row0 == {0: 1.0 + 0.5 * 2.0, 1: 2.0}
    for step in (2, 3, 4):  # row 0 waits for its swarm
        row0, row1 = push(step, [9.0, 1.0], active=np.array([False, True]))
        assert row0 == {} and row1 == 1
    row0, _ = push(5, [3.0, 1.0])  # row 0 flies again: one step pending, no junk window
    assert row0 == {}
    row0, _ = push(6, [4.0, 1.0])
    assert row0 == {5: 3.0 + 0.5 * 4.0}  # its own two rewards, none of the 9s


def test_the_learner_skips_rows_the_env_said_were_waiting():
    net = torch.nn.Linear(3, 27)
    learner = DQNLearner(net, DQNConfig(n_step=1, learning_starts=10**6), 3, 2,
                         np.random.default_rng(0))
    obs = np.zeros((2, 3), np.float32)
    step = (obs, np.zeros(2, np.int64), np.zeros(2), obs, np.zeros(2, bool), np.zeros(2, bool))
    learner.observe(*step, {"waiting": np.array([True, False])})
    assert len(learner.buffer) == 2  # both acted before the env said row 0 now waits
    learner.observe(*step, {"waiting": np.array([True, False])})
    assert len(learner.buffer) == 3 and learner.transitions == 3
    learner.observe(*step, {})
    assert len(learner.buffer) == 4


def test_the_curriculum_draws_swarms_with_swap_pairs_at_their_rate():
    cur = Curriculum(CurriculumConfig(enabled=False, kinds=("sphere",), sizes=(50.0,),
                                      final_sizes=(50.0,), swap_prob=0.5,
                                      robot_radius_mm=0.4), robots=4)
    rng = np.random.default_rng(0)
    draws = [cur.sampler(rng) for _ in range(200)]
    assert all(isinstance(d, tuple) and d[1].robots == 4 and d[1].robot_radius == 0.4
               for d in draws)
    swap = np.mean([d[1].robot_layout == "swap" for d in draws])
    assert 0.4 < swap < 0.6
    one = Curriculum(CurriculumConfig(enabled=False), robots=1)
    assert isinstance(one.sampler(np.random.default_rng(0)), ScenarioSpec)
    with pytest.raises(ValueError, match="swap_prob"):
        CurriculumConfig(swap_prob=2.0)


def test_a_swarm_training_run_fine_tunes_and_its_model_flies_a_swarm(tmp_path):
    """A tiny ``swarm`` preset run starts from the shipped gidqn, trains on swarms of 2 and
    saves a model whose network reads robot tokens; it flies a swarm through fly_swarm."""
    from nanonav.agents.planner import LearnedPlanner
    from nanonav.agents.train import Budget, config_from_preset, train
    from nanonav.planners.flight import fly_swarm
    from nanonav.world.conditions.draw import ConditionsSpec, generate_with

    cfg = config_from_preset("swarm", "idqn", 0)
    assert cfg.init_from == "gidqn"
    cfg = dataclasses.replace(
        cfg, env=dataclasses.replace(cfg.env, n_envs=4, swarm_size=2),
        dqn=dataclasses.replace(cfg.dqn, learning_starts=64, batch_size=32),
        curriculum=dataclasses.replace(cfg.curriculum, scene_pool=3, sizes=(50.0,),
                                       final_sizes=(50.0,), swap_prob=1.0),
        checkpoint_every_s=600.0)
    res = train(cfg, Budget(steps=300), tmp_path / "run", progress=False)
    assert res.transitions >= 300
    nav = LearnedPlanner.from_checkpoint(tmp_path / "run" / "model.pt", name="sgidqn",
                                         shield=True, anticipate=True)
    assert nav.env_settings.obs_config.robot_tokens == 4 and nav.network.robot_embed is not None
    scene = generate_with(ScenarioSpec(size=50.0, kind="sphere", difficulty="simple",
                                       seed=EVAL_SEED_OFFSET + 1),
                          ConditionsSpec(robots=3, robot_layout="swap"))
    out = fly_swarm(nav, scene, seed=0)
    assert [o.plan.info["robot"] for o in out] == [0, 1, 2]
    assert all(o.execution.reason in ("goal", "collision", "timeout", "energy") for o in out)


HEAD_ON = from_dict({
    "format": "nanonav.scene/2", "size": 40.0, "obstacles": [],
    "start": [5.0, 20.0, 20.0], "goal": [35.0, 20.0, 20.0],
    "robots": [{"start": [5.0, 20.0, 20.0], "goal": [35.0, 20.0, 20.0]},
               {"start": [35.0, 20.0, 20.0], "goal": [5.0, 20.0, 20.0]}],
    "robot_radius": 0.5})


def test_the_shipped_swarm_navigator_passes_a_head_on_pair_untouched():
    from nanonav.planners import make_planner
    from nanonav.planners.flight import fly_swarm

    for seed in range(3):
        out = fly_swarm(make_planner("sgidqn"), HEAD_ON, seed=seed)
        assert [o.execution.reason for o in out] == ["goal", "goal"]
        assert all(o.plan.info["robot_contact"] is None for o in out)


def test_the_robot_aware_shield_keeps_a_bare_head_on_pair_apart():
    """The network alone (no shield) may fly into its swarm-mate; with the anticipating
    shield, which keeps clear of the sensed robots going on at their velocity, it does not."""
    from nanonav.planners import make_planner
    from nanonav.planners.flight import fly_swarm

    shielded = make_planner("gidqn")  # no robot tokens: the shield alone avoids
    for seed in range(3):
        out = fly_swarm(shielded, HEAD_ON, seed=seed)
        assert all(o.plan.info["robot_contact"] is None for o in out)
        assert all(o.execution.reason == "goal" for o in out)


def test_a_shipped_swarm_navigator_observes_what_its_training_env_observed():
    """In a swarm, decision after decision, each robot's observation in the flight loop
    (its own cost field, its swarm-mates as tokens) equals its sub-env's in the training env."""
    from nanonav.env import NanoNavVectorEnv
    from nanonav.planners import make_planner
    from nanonav.world.conditions.draw import ConditionsSpec, generate_with
    from nanonav.world.conditions.robots import robot_scene
    from nanonav.world.physics import PhysicsParams
    from nanonav.world.sensing import Perception, Sensing
    from nanonav.world.simulator import SceneEntry, Simulator

    nav = make_planner("sgidqn")
    k = nav.env_settings.swarm_size
    physics = PhysicsParams(brownian=False)
    scene = generate_with(ScenarioSpec(size=50.0, kind="sphere", difficulty="simple",
                                       seed=EVAL_SEED_OFFSET + 7),
                          ConditionsSpec(robots=k, robot_layout="swap", flow="abc",
                                         flow_speed=0.3))
    env = NanoNavVectorEnv(k, nav.env_settings.env_config(nav.gamma, physics), scenes=[scene])
    obs_env, _ = env.reset(seed=0)
    perception = Perception([robot_scene(scene, j) for j in range(k)], Sensing())
    ctl = nav.controller(perception.known.scenes, physics=physics, sensing=Sensing())
    sim = Simulator(k, physics, interval=ctl.decision_interval, max_counts=(64, 64))
    sim.seed([np.random.default_rng(j) for j in range(k)])
    sim.start_swarm(np.arange(k), SceneEntry.of(scene))
    rows = np.arange(k)
    assert (obs_env[:, env.observation_layout["robots"]] != 0).any()  # swap pairs see each other
    for _ in range(10):
        obs = ctl.observe(perception.perceive(sim, rows, ctl.senses))
        np.testing.assert_allclose(obs, obs_env[rows], atol=1e-6)
        with torch.inference_mode():
            a = nav.network(torch.as_tensor(obs)).argmax(dim=1).numpy().astype(np.int64)
        full = np.full(k, 13, dtype=np.int64)
        full[rows] = a
        obs_env = env.step(full)[0]
        adv = sim.advance(a, rows)
        rows = rows[adv.event == 0]
        if rows.size == 0:
            break


def test_train_refuses_a_warm_start_it_cannot_use(tmp_path, capsys):
    from nanonav.cli import main

    assert main(["train", "--preset", "swarm", "--steps", "10", "--out", str(tmp_path / "a"),
                 "--init-from", str(tmp_path / "none.pt")]) == 2
    assert (f"--init-from: cannot start from {str(tmp_path / 'none.pt')!r}: no such file "
            "(a nanonav checkpoint is the model.pt") in capsys.readouterr().err
    assert main(["train", "--preset", "swarm", "--algo", "dqn", "--steps", "10",
                 "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip()
    assert ("init_from (of preset swarm): 'gidqn' is a model trained with --algo idqn, and "
            "this run trains --algo dqn" in err and len(err.splitlines()) == 1)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()

