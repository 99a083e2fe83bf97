"""The environments under the uncertain-world conditions: flow, disturbance and movers come from
the scenes (generated with a ConditionsSpec, or a /2 file), and the sensor observation can carry
the local flow velocity."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import nanonav.env  # noqa: F401  (registers the env)
from nanonav.env import NanoNavEnv, NanoNavVectorEnv
from nanonav.env.observations import ObservationConfig
from nanonav.world.conditions import ConditionsSpec
from nanonav.world.generators import ScenarioSpec
from nanonav.world.movers import LinearMotion, Mover
from nanonav.world.scenes import Scene

SMALL = ScenarioSpec(size=50.0, kind="mixed", difficulty="simple")
UNCERTAIN = ConditionsSpec(flow="abc", flow_speed=0.6, wavelength=25.0, movers=3,
                           mover_speed=0.5, disturbance_pe=20.0)
FLOW_OBS = ObservationConfig(flow=True)


@pytest.mark.filterwarnings("error")
def test_gymnasium_and_sb3_checkers_pass_with_conditions_and_the_flow_group():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3 import DQN

    env = gym.make("nanonav/Nav3D-v0", scenario=SMALL, conditions=UNCERTAIN,
                   obs_config=FLOW_OBS)
    check_env(env.unwrapped)
    assert "flow" in env.unwrapped.observation_layout
    model = DQN("MlpPolicy", env, learning_starts=50, train_freq=4, buffer_size=1000, seed=0,
                device="cpu")
    model.learn(200)
    assert env.action_space.contains(int(model.predict(env.reset(seed=1)[0])[0]))


def test_numba_and_numpy_backends_agree_under_flow_and_movers():
    kw = dict(scenario=SMALL, conditions=UNCERTAIN, obs_config=FLOW_OBS, decision_interval=2)
    envs = [NanoNavVectorEnv(6, backend=b, **kw) for b in ("numba", "numpy")]
    outs = [e.reset(seed=3)[0] for e in envs]
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-6)
    assert np.abs(outs[0][:, envs[0].observation_layout["flow"]]).max() > 0.05  # it flows
    rng = np.random.default_rng(2)
    for _ in range(60):
        a = rng.integers(0, 27, 6)
        (o1, r1, te1, tr1, _), (o2, r2, te2, tr2, _) = (e.step(a) for e in envs)
        np.testing.assert_allclose(o1, o2, atol=1e-5)
        np.testing.assert_allclose(r1, r2, atol=1e-6)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)


def test_the_flow_group_reads_the_flow_at_the_robot():
    env = NanoNavEnv(scenario=SMALL, conditions=ConditionsSpec(flow="uniform", flow_speed=0.5),
                     obs_config=FLOW_OBS)
    obs, _ = env.reset(seed=0)
    u = obs[env.observation_layout["flow"]]
    assert np.linalg.norm(u) == pytest.approx(0.5, abs=1e-3)  # 0.5 v_max, a uniform flow
    assert env.scene.flow is not None


def test_a_mover_collision_ends_the_episode_with_reason_collision():
    scene = Scene((50.0,) * 3, (), (), (25.0,) * 3, (45.0,) * 3)
    scene = replace(scene, movers=(Mover((5.0, 25.0, 25.0), 2.0, LinearMotion((3.0, 0.0, 0.0))),))
    env = NanoNavEnv(scenes=[scene], decision_interval=1)
    obs, _ = env.reset(seed=0)
    d0 = obs[env.observation_layout["d_obs"]][0]
    for _ in range(20):
        obs, _, terminated, truncated, info = env.step(13)  # stay: the mover comes
        if terminated or truncated:
            break
    assert terminated and info["reason"] == "collision"
    assert d0 < 1.0  # the sensors saw it coming (d_obs below the range at the start)
