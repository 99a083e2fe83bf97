"""Swarms in the environment: robot tokens, swarms of K sub-envs, waiting rows, restarts."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.env import NanoNavVectorEnv
from nanonav.env.config import EnvConfig
from nanonav.env.observations import ObservationConfig, ObservationError, observation_layout
from nanonav.env.scenes import EnvConfigError
from nanonav.world.conditions.draw import ConditionsSpec
from nanonav.world.generators import ScenarioSpec
from nanonav.world.physics import ACTION_DIRECTIONS, PhysicsParams
from nanonav.world.scenes import from_dict
from nanonav.world.simulator import SceneEntry, Simulator

PLUS_X = int(np.flatnonzero((ACTION_DIRECTIONS == [1, 0, 0]).all(axis=1))[0])
HOLD = int(np.flatnonzero((ACTION_DIRECTIONS == [0, 0, 0]).all(axis=1))[0])
TOKENS = ObservationConfig(robot_tokens=2)
CALM = PhysicsParams(brownian=False)


def swarm(robots, *, size: float = 40.0, radius: float = 0.5):
    return from_dict({
        "format": "nanonav.scene/2", "size": size, "obstacles": [],
        "start": robots[0][0], "goal": robots[0][1],
        "robots": [{"start": s, "goal": g} for s, g in robots], "robot_radius": radius})


# Robot 0 is 2 mm from its goal; robot 1 beside it, 5 mm away; robot 2 far off (30 mm).
THREE = swarm([([5.0, 20.0, 20.0], [7.0, 20.0, 20.0]), ([5.0, 25.0, 20.0], [35.0, 25.0, 20.0]),
               ([35.0, 5.0, 35.0], [5.0, 35.0, 5.0])])


def test_robots_group_comes_last_with_mover_token_bounds() -> None:
    cfg = ObservationConfig(mover_tokens=1, robot_tokens=3)
    layout = observation_layout("sensor", cfg)
    assert list(layout)[-2:] == ["movers", "robots"]
    assert layout["robots"].stop - layout["robots"].start == 24
    with pytest.raises(ObservationError, match="robot_tokens"):
        ObservationConfig(robot_tokens=-1)


def test_sensed_robots_are_the_swarm_mates_still_flying() -> None:
    sim = Simulator(3, CALM, interval=4)
    sim.start_swarm(np.arange(3), SceneEntry.of(THREE))
    seen = sim.sensed_robots(np.arange(3))
    assert seen.radii.shape == (3, 2)
    np.testing.assert_allclose(seen.centers[0], [[5.0, 25.0, 20.0], [35.0, 5.0, 35.0]])
    np.testing.assert_allclose(seen.radii, 0.5)
    sim.vel[1] = [0.2, 0.0, 0.0]
    sim.ended[2] = True  # robot 2's episode is over: it has left
    seen = sim.sensed_robots(np.array([0]))
    np.testing.assert_allclose(seen.velocity[0, 0], [0.2, 0.0, 0.0])
    assert seen.radii.tolist() == [[0.5]]  # robot 1 only
    alone = Simulator(1, CALM)
    alone.start(np.array([0]), [SceneEntry.of(THREE)])
    assert alone.sensed_robots(np.array([0])).radii.shape == (1, 0)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_robot_tokens_list_the_near_swarm_mates_nearest_first(backend: str) -> None:
    env = NanoNavVectorEnv(3, EnvConfig(obs_config=TOKENS, physics=CALM, swarm_size=3,
                                        backend=backend), scenes=[THREE])
    obs, _ = env.reset(seed=0)
    sl = env.observation_layout["robots"]
    tok = obs[:, sl].reshape(3, 2, 8)
    np.testing.assert_allclose(tok[0, 0], [0, 0.25, 0, 0, 0, 0, 0.025, 1], atol=1e-6)
    assert tok[0, 1, 7] == 0.0  # robot 2 is beyond the 20 mm sensing range
    assert tok[2].sum() == 0.0  # ... and sees no one


def test_numba_and_numpy_agree_on_a_swarm_with_robot_tokens(backends_agree) -> None:
    obs_cfg = ObservationConfig(robot_tokens=3, mover_tokens=1)
    cfg = dict(obs_config=obs_cfg, swarm_size=3,
               conditions=ConditionsSpec(robots=3, robot_layout="swap", movers=1),
               scenario=ScenarioSpec(size=50.0, difficulty="simple"))
    robots = observation_layout("sensor", obs_cfg)["robots"]
    present: list[int] = []
    envs = backends_agree(60, on_step=lambda o: present.append(
        int((o[:, robots][:, 7::8] > 0.5).sum())), **cfg)
    assert max(present) > 0  # the swarm-mates were in the tokens the backends agreed on
    assert envs[0]._batch.swarm_size == 3


def test_a_robot_that_ends_waits_until_its_swarm_restarts() -> None:
    env = NanoNavVectorEnv(3, EnvConfig(obs_config=TOKENS, physics=CALM, swarm_size=3),
                           scenes=[THREE])
    obs, _ = env.reset(seed=0)
    before = obs.copy()
    actions = np.array([PLUS_X, HOLD, HOLD])
    for _ in range(20):
        obs, reward, term, trunc, info = env.step(actions)
        if term[0]:
            break
    assert info["final_info"]["reason"][0] == "goal"
    assert info["waiting"].tolist() == [True, False, False]
    # Robot 1 no longer senses robot 0 (it left); robot 0's row stays put, unpaid.
    tok = obs[1, env.observation_layout["robots"]].reshape(2, 8)
    assert tok[:, 7].sum() == 0.0
    parked = env.positions[0].copy()
    obs2, reward, term, trunc, info = env.step(np.array([PLUS_X, HOLD, HOLD]))
    assert reward[0] == 0.0 and not term[0] and not trunc[0]
    np.testing.assert_array_equal(env.positions[0], parked)
    np.testing.assert_array_equal(obs2[0], obs[0])
    env._batch.sim.limit[1:] = env._batch.sim.steps[1:] + 1  # end the other two next step
    obs3, _, term, trunc, info = env.step(actions)
    assert (trunc[1:]).all() and not trunc[0]
    assert not info["waiting"].any()  # the swarm has restarted, all three flying
    np.testing.assert_allclose(obs3, before, atol=1e-6)


def test_swarm_envs_check_their_rows_and_scenes() -> None:
    with pytest.raises(EnvConfigError, match="swarm_size"):
        NanoNavVectorEnv(4, EnvConfig(swarm_size=3), scenes=[THREE])
    env = NanoNavVectorEnv(2, EnvConfig(swarm_size=2), scenes=[THREE])
    with pytest.raises(EnvConfigError, match="swarm_size: the env flies swarms of 2 robots"):
        env.reset(seed=0)
    env = NanoNavVectorEnv(3, EnvConfig(swarm_size=3), scenes=[THREE])
    with pytest.raises(EnvConfigError, match="expected 1 scenes"):
        env.reset(seed=0, options={"scenes": [THREE, THREE]})
    with pytest.raises(EnvConfigError, match="swarm_size: must be an integer"):
        EnvConfig(swarm_size=0)


def test_swarm_sub_envs_repeat_with_the_seed() -> None:
    def run() -> list[np.ndarray]:
        env = NanoNavVectorEnv(4, EnvConfig(obs_config=TOKENS, swarm_size=2,
                                            conditions=ConditionsSpec(robots=2)),
                               scenario=ScenarioSpec(size=50.0, difficulty="simple"))
        out = [env.reset(seed=5)[0]]
        rng = np.random.default_rng(1)
        for _ in range(30):
            out.append(env.step(rng.integers(0, 27, 4))[0])
        return out

    for a, b in zip(run(), run(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_flow_at_points_reads_each_rows_scene_there() -> None:
    from nanonav.world.conditions.draw import generate_with
    from nanonav.world.conditions.flows import flow_velocity

    scene = generate_with(ScenarioSpec(size=50.0, difficulty="simple", seed=4),
                          ConditionsSpec(flow="abc", flow_speed=0.5, robots=2))
    sim = Simulator(2, CALM, interval=4)
    sim.start_swarm(np.arange(2), SceneEntry.of(scene))
    points = np.array([[[10.0, 20.0, 30.0], [1.0, 2.0, 3.0]], [[40.0, 5.0, 5.0], [7.0, 7.0, 7.0]]])
    got = sim.flow_at(np.arange(2), points)
    want = flow_velocity(scene.flow, points.reshape(-1, 3), scene.size_array).reshape(2, 2, 3)
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_allclose(sim.flow_at(np.arange(2), sim.pos[:, None]), sim.flow_at(
        np.arange(2))[:, None], atol=1e-12)
