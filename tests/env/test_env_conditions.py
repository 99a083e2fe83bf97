"""The environments under the uncertain-world conditions: flow, disturbance and movers come from
the scenes (generated with a ConditionsSpec, or a /2 file), and the sensor observation can carry
the local flow velocity."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import nanonav.env  # noqa: F401  (registers the env)
from nanonav.env import NanoNavEnv
from nanonav.env.observations import ObservationConfig
from nanonav.world.conditions.draw import ConditionsSpec
from nanonav.world.conditions.movers import LinearMotion, Mover
from nanonav.world.generators import ScenarioSpec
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


def test_numba_and_numpy_backends_agree_under_flow_and_movers(backends_agree):
    envs = backends_agree(60, scenario=SMALL, conditions=UNCERTAIN, obs_config=FLOW_OBS,
                           decision_interval=2)
    obs = envs[0]._batch.observe()
    assert np.abs(obs[:, envs[0].observation_layout["flow"]]).max() > 0.05  # it flows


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


# ------------------------------------------------------------------ closing speed per ray

SPEED_OBS = ObservationConfig(closing_speed=True)
PLUS_X = 22  # the action (+dv, 0, 0)


def _closing_env(backend: str, obstacles: tuple = (), movers: tuple = ()) -> NanoNavEnv:
    """A 50 mm cube, the robot at the centre with no noise, one step of +x (v = 0.2 mm/s)."""
    from nanonav.world.physics import PhysicsParams
    from nanonav.world.scenes import Sphere

    scene = Scene((50.0,) * 3, tuple(Sphere(c, r) for c, r in obstacles), (), (25.0,) * 3,
                  (25.0, 45.0, 45.0))
    scene = replace(scene, movers=movers)
    return NanoNavEnv(scenes=[scene], decision_interval=1, obs_config=SPEED_OBS,
                      physics=PhysicsParams(brownian=False), backend=backend)


def _ray(direction) -> int:
    return int(np.argmax(SPEED_OBS.directions() @ np.asarray(direction, dtype=float)))


def test_the_ray_speed_group_comes_last_and_is_off_by_default():
    from nanonav.env.observations import observation_bounds, observation_layout

    assert "ray_speed" not in observation_layout("sensor", ObservationConfig(flow=True))
    cfg = ObservationConfig(flow=True, closing_speed=True)
    layout = observation_layout("sensor", cfg)
    assert list(layout)[-3:] == ["rays", "flow", "ray_speed"]
    assert layout["ray_speed"].stop - layout["ray_speed"].start == cfg.n_rays
    low, high = observation_bounds("sensor", cfg)
    assert np.all(low[layout["ray_speed"]] == -1) and np.all(high[layout["ray_speed"]] == 1)
    assert "ray_speed" not in observation_layout("paper", cfg)  # a sensor group


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_mover_coming_head_on_closes_at_both_speeds(backend):
    mover = Mover((40.0, 25.0, 25.0), 2.0, LinearMotion((-0.5, 0.0, 0.0)))
    env = _closing_env(backend, movers=(mover,))
    env.reset(seed=0)
    obs, *_ = env.step(PLUS_X)
    lay = env.observation_layout
    speed, rays = obs[lay["ray_speed"]], obs[lay["rays"]]
    v_max = env.unwrapped._batch.sim.physics.v_max
    ahead = _ray((1, 0, 0))
    assert rays[ahead] < 1.0  # it sees the mover, 14.3 mm ahead
    assert speed[ahead] == pytest.approx((0.2 + 0.5) / (2 * v_max), rel=1e-5)
    # Every other ray hits nothing within the 20 mm range (the walls are 25 mm away or more).
    others = np.arange(len(rays)) != ahead
    np.testing.assert_array_equal(rays[others], 1.0)
    np.testing.assert_array_equal(speed[others], 0.0)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_a_static_obstacle_ahead_closes_at_the_robots_speed_along_the_ray(backend):
    env = _closing_env(backend, obstacles=(((35.0, 25.0, 25.0), 3.0),))
    env.reset(seed=0)
    obs, *_ = env.step(PLUS_X)
    lay = env.observation_layout
    speed, rays = obs[lay["ray_speed"]], obs[lay["rays"]]
    v_max = env.unwrapped._batch.sim.physics.v_max
    v = np.array([0.2, 0.0, 0.0])
    hit = rays < 1.0
    assert hit[_ray((1, 0, 0))] and hit.sum() >= 1
    np.testing.assert_allclose(speed[hit], SPEED_OBS.directions()[hit] @ v / (2 * v_max),
                               rtol=1e-5)
    np.testing.assert_array_equal(speed[~hit], 0.0)  # nothing in range: 0
    # Backing away from it, the same ray reads a negative closing speed.
    env.reset(seed=0)
    obs, *_ = env.step(4)  # (-dv, 0, 0)
    assert obs[lay["ray_speed"]][_ray((1, 0, 0))] == pytest.approx(-0.2 / (2 * v_max),
                                                                   rel=1e-5)


def test_numba_and_numpy_backends_agree_on_closing_speeds(backends_agree):
    cfg = ObservationConfig(flow=True, closing_speed=True)
    cond = replace(UNCERTAIN, movers=8, mover_speed=0.8, gates=2)
    envs = backends_agree(40, scenario=SMALL, conditions=cond, obs_config=cfg,
                           decision_interval=2)
    # Random states, some inside obstacles or movers or outside the workspace: the kernel
    # equals the NumPy reference, and some rays close on a mover faster than on a wall.
    batches = [e._batch for e in envs]
    rng = np.random.default_rng(5)
    state = dict(pos=rng.uniform(-1.0, 51.0, (6, 3)), vel=rng.uniform(-0.6, 0.6, (6, 3)),
                 steps=rng.integers(0, 300, 6))
    seen = []
    for _ in range(30):
        for b in batches:
            for k, v in state.items():
                getattr(b.sim, k)[:] = v
        fast, ref = (b.observe() for b in batches)
        np.testing.assert_allclose(fast, ref, atol=1e-6)
        lay = envs[0].observation_layout
        static = (state["vel"] @ cfg.directions().T) / (2 * batches[0].sim.physics.v_max)
        near = fast[:, lay["rays"]] < 1.0
        seen.append(np.abs(fast[:, lay["ray_speed"]] - static)[near].max(initial=0.0))
        state = dict(pos=rng.uniform(-1.0, 51.0, (6, 3)), vel=rng.uniform(-0.6, 0.6, (6, 3)),
                     steps=rng.integers(0, 300, 6))
    assert max(seen) > 0.05  # some ray hit a moving mover


@pytest.mark.filterwarnings("error")
def test_gymnasium_checker_passes_with_closing_speeds():
    from gymnasium.utils.env_checker import check_env

    env = gym.make("nanonav/Nav3D-v0", scenario=SMALL, conditions=UNCERTAIN,
                   obs_config=ObservationConfig(flow=True, closing_speed=True))
    check_env(env.unwrapped)
    assert "ray_speed" in env.unwrapped.observation_layout


def test_training_settings_carry_the_uncertain_world_observation_groups():
    """A model trained with the flow / closing-speed groups is rebuilt with the same layout:
    the options live in the settings its checkpoint saves."""
    from nanonav.agents.settings import EnvSettings, make_vector_env

    settings = EnvSettings(n_envs=2, obs_config=ObservationConfig(flow=True, closing_speed=True))
    cfg = settings.env_config(0.99)
    assert cfg.obs_config.flow and cfg.obs_config.closing_speed
    env = make_vector_env(settings, 0.99, scenario_sampler=None)
    assert {"flow", "ray_speed"} <= set(env.observation_layout)
    assert "flow" not in make_vector_env(EnvSettings(n_envs=1), 0.99).observation_layout
