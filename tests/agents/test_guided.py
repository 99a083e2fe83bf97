"""The guided navigators' parts: set-attention IDQN, the scene pool, domain randomisation,
``--device``, and the guided controller's field at every knowledge level."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from nanonav.agents.curriculum import CONDITION_MENU, Curriculum, CurriculumConfig
from nanonav.agents.dqn import resolve_device
from nanonav.agents.networks import IDQNNet, NetworkConfig, build_network
from nanonav.env.observations import ObservationConfig, observation_layout
from nanonav.world.conditions.draw import ConditionsSpec
from nanonav.world.generators import EVAL_SEED_OFFSET, ScenarioSpec
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Sensing

GUIDED_OBS = ObservationConfig(guidance=True, mover_tokens=3, flow=True, closing_speed=True)
LAYOUT = observation_layout("sensor", GUIDED_OBS)
DIM = max(s.stop for s in LAYOUT.values())


def _net(**kw) -> IDQNNet:
    torch.manual_seed(0)
    net = build_network(NetworkConfig(arch="idqn", rays_per_token=13, **kw), DIM, LAYOUT)
    assert isinstance(net, IDQNNet)
    return net.eval()


def _obs(n: int = 4, movers: int = 1) -> torch.Tensor:
    torch.manual_seed(1)
    x = torch.rand(n, DIM)
    m = x[:, LAYOUT["movers"]].view(n, 3, 8)
    m[:, :, 7] = 0.0
    m[:, :movers, 7] = 1.0
    m[:, movers:, :] = 0.0
    x[:, LAYOUT["movers"]] = m.reshape(n, -1)
    return x


def test_the_tokens_are_state_rays_guidance_and_one_per_mover():
    net = _net()
    assert net.ray_idx.shape == (2, 26)  # 2 tokens of 13 rays, each with its 13 speeds
    assert net.mover_idx.shape == (3, 8) and net.guide_idx.numel() == 5
    assert net.pos.shape[0] == 1 + 2 + 1 + 3
    cols = set(net.state_idx.tolist())
    for g in ("rays", "ray_speed", "guidance", "movers"):
        assert not cols & set(range(LAYOUT[g].start, LAYOUT[g].stop))
    assert set(range(LAYOUT["flow"].start, LAYOUT["flow"].stop)) <= cols


def test_guidance_changes_q_through_its_token():
    net = _net()
    x = _obs()
    y = x.clone()
    y[:, LAYOUT["guidance"].start:LAYOUT["guidance"].start + 3] *= -1.0
    assert not torch.allclose(net(x), net(y))


def test_the_scene_pool_is_fixed_by_the_seed_and_reuses_its_scenes():
    cfg = CurriculumConfig(enabled=False, kinds=("sphere", "maze"), difficulties=("simple",),
                           final_sizes=(50.0,), scene_pool=6, conditions_prob=0.5)
    a, b, c = Curriculum(cfg, seed=3), Curriculum(cfg, seed=3), Curriculum(cfg, seed=4)
    ra, rb = np.random.default_rng(0), np.random.default_rng(0)
    drawn = [a.sampler(ra) for _ in range(30)]
    assert all(isinstance(s, Scene) for s in drawn)
    assert len({id(s) for s in drawn}) <= 6  # at most the pool's scenes, each generated once
    assert drawn[:8] == [b.sampler(rb) for _ in range(8)]
    rc = np.random.default_rng(0)
    other = [c.sampler(rc) for _ in range(4)]
    assert other != drawn[:4]
    assert all(0 <= s.meta["seed"] < EVAL_SEED_OFFSET for s in drawn)  # training seeds


def test_domain_randomisation_draws_menu_conditions_at_its_rate():
    cfg = CurriculumConfig(enabled=False, conditions_prob=0.5)
    cur = Curriculum(cfg)
    rng = np.random.default_rng(0)
    draws = [cur.sampler(rng) for _ in range(400)]
    conditioned = [d for d in draws if isinstance(d, tuple)]
    assert 0.4 < len(conditioned) / len(draws) < 0.6
    assert all(isinstance(s, ScenarioSpec) and c in CONDITION_MENU for s, c in conditioned)
    assert len({c for _, c in conditioned}) > 10  # the whole menu, not one condition
    assert all(isinstance(d, ScenarioSpec) for d in
               (Curriculum(CurriculumConfig(enabled=False)).sampler(rng) for _ in range(50)))
    with pytest.raises(ValueError, match="conditions_prob"):
        CurriculumConfig(conditions_prob=1.5)
    with pytest.raises(ValueError, match="scene_pool"):
        CurriculumConfig(scene_pool=-1)


def test_an_env_flies_the_conditions_its_sampler_draws():
    from nanonav.agents.settings import EnvSettings, make_vector_env

    cond = ConditionsSpec(flow="uniform", flow_speed=0.5)
    spec = ScenarioSpec(size=50.0, kind="sphere", difficulty="simple")
    env = make_vector_env(EnvSettings(n_envs=2, obs_config=ObservationConfig(flow=True)), 0.98,
                          scenario_sampler=lambda rng: (spec, cond))
    obs, _ = env.reset(seed=0)
    flow = obs[:, env.observation_layout["flow"]]
    np.testing.assert_allclose(np.linalg.norm(flow, axis=1), 0.5, atol=1e-6)


def test_device_auto_is_the_cpu_here_and_cuda_says_when_absent():
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device("cpu").type == "cpu"
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="device: cuda"):
            resolve_device("cuda")
    with pytest.raises(ValueError, match="device"):
        resolve_device("tpu")


def test_a_guided_training_run_writes_a_model_that_flies_at_every_knowledge_level(tmp_path):
    """A tiny guided run (both networks) trains, saves and flies through the one flight
    loop at full, map and local knowledge, reading the guidance its knowledge allows."""
    from nanonav.agents.planner import LearnedPlanner
    from nanonav.agents.train import Budget, config_from_preset, train
    from nanonav.planners import fly
    from nanonav.world.generators import generate

    for algo in ("idqn", "dqn"):
        cfg = config_from_preset("guided", algo, 0)
        cfg = dataclasses.replace(
            cfg, env=dataclasses.replace(cfg.env, n_envs=4),
            dqn=dataclasses.replace(cfg.dqn, learning_starts=64, batch_size=32),
            curriculum=dataclasses.replace(cfg.curriculum, scene_pool=4,
                                           final_sizes=(50.0,), sizes=(50.0,)),
            checkpoint_every_s=600.0)
        train(cfg, Budget(steps=300), tmp_path / algo, progress=False)
        nav = LearnedPlanner.from_checkpoint(tmp_path / algo / "model.pt", name=f"g{algo}")
        assert nav.env_settings.obs_config.guidance
        scenes = [generate(ScenarioSpec(size=50.0, kind="maze", difficulty="simple",
                                        seed=EVAL_SEED_OFFSET + k)) for k in range(2)]
        for level in ("full", "map", "local"):
            out = fly(nav, scenes, seeds=[0, 1], sensing=Sensing(level))
            assert len(out) == 2 and all(o.execution.trajectory.shape[1] == 3 for o in out)


@pytest.mark.parametrize("name", ["gidqn", "gdqn"])
def test_a_shipped_guided_navigator_observes_what_its_training_env_observed(name):
    """Decision after decision, the controller's observation of a flight (its own cost field
    at ``map``, its own mover tokens) equals the env's for the same robot: the network meets at
    planning time exactly the input it was trained on."""
    from nanonav.env import NanoNavEnv
    from nanonav.planners import make_planner
    from nanonav.world.conditions.draw import generate_with
    from nanonav.world.physics import PhysicsParams
    from nanonav.world.sensing import Perception
    from nanonav.world.simulator import SceneEntry, Simulator

    nav = make_planner(name)
    physics = PhysicsParams(brownian=False)
    scene = generate_with(ScenarioSpec(size=50.0, kind="mixed", difficulty="difficult",
                                       seed=EVAL_SEED_OFFSET + 3),
                          ConditionsSpec(flow="abc", flow_speed=0.4, movers=3))
    env = NanoNavEnv(nav.env_settings.env_config(nav.gamma, physics), scenes=[scene])
    obs_env, _ = env.reset(seed=0)
    perception = Perception([scene], Sensing())
    ctl = nav.controller(perception.known.scenes, physics=physics, sensing=Sensing())
    entry = SceneEntry.of(scene)
    sim = Simulator(1, physics, interval=ctl.decision_interval,
                    max_counts=(entry.obstacles.n_spheres, entry.obstacles.n_boxes))
    sim.seed([np.random.default_rng(0)])
    rows = np.array([0])
    sim.start(rows, [entry])
    for _ in range(12):
        obs = ctl.observe(perception.perceive(sim, rows, ctl.senses))
        np.testing.assert_allclose(obs[0], obs_env, atol=1e-6)
        with torch.inference_mode():
            a = int(nav.network(torch.as_tensor(obs)).argmax())
        obs_env, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
        sim.advance(np.array([a]), rows)
