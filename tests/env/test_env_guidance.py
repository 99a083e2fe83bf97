"""The guided observation groups (cost-to-go guidance, mover tokens) and the geodesic reward."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nanonav.env import NanoNavEnv
from nanonav.env.observations import (
    ObservationConfig,
    ObservationError,
    mover_tokens,
    observation_bounds,
    observation_layout,
)
from nanonav.env.rewards import ShapedRewardConfig
from nanonav.world.conditions.draw import ConditionsSpec
from nanonav.world.conditions.movers import LinearMotion, Mover
from nanonav.world.costfield import CostField
from nanonav.world.generators import ScenarioSpec
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Box, Scene
from nanonav.world.sensing import SensedBodies

GUIDED = ObservationConfig(guidance=True, mover_tokens=3, flow=True, closing_speed=True)
# A plate across the straight line, open on the +y side only.
WALL = Scene((40.0,) * 3, (), (Box((18.0, 0.0, 0.0), (22.0, 30.0, 40.0)),), (8.0, 10.0, 20.0),
             (32.0, 10.0, 20.0))
CALM = PhysicsParams(brownian=False)


def test_the_guided_groups_come_last_with_their_bounds():
    layout = observation_layout("sensor", GUIDED)
    assert list(layout)[-2:] == ["guidance", "movers"]
    assert layout["guidance"].stop - layout["guidance"].start == 5
    assert layout["movers"].stop - layout["movers"].start == 3 * 8
    low, high = observation_bounds("sensor", GUIDED)
    np.testing.assert_array_equal(low[layout["guidance"]], [-1, -1, -1, 0, 0])
    np.testing.assert_array_equal(high[layout["guidance"]], [1, 1, 1, 2, 1])
    assert "guidance" not in observation_layout("sensor", ObservationConfig())
    assert "movers" not in observation_layout("paper", GUIDED)
    with pytest.raises(ObservationError, match="mover_tokens"):
        ObservationConfig(mover_tokens=-1)


def test_the_env_reads_the_scenes_cost_field_at_the_robot():
    env = NanoNavEnv(scenes=[WALL], obs_config=GUIDED, physics=CALM, decision_interval=1)
    obs, _ = env.reset(seed=0)
    g = obs[env.observation_layout["guidance"]]
    field = CostField(WALL)
    cost, direction = field.read(WALL.start_array[None])
    np.testing.assert_allclose(g[:3], direction[0], atol=1e-6)
    assert g[1] > 0.5  # round the plate's open side, not straight at the goal (+x)
    assert g[3] == pytest.approx(1.0)  # at the start, all the way to go
    straight = np.linalg.norm(WALL.goal_array - WALL.start_array)
    assert g[4] == pytest.approx(1.0 - straight / cost[0], abs=1e-6)


@pytest.mark.parametrize("seed", [0, 1])
def test_numba_and_numpy_backends_agree_on_the_guided_groups(seed, backends_agree):
    seen = []
    movers = observation_layout("sensor", GUIDED)["movers"]
    backends_agree(40, n=5, seed=seed, actions_seed=seed,
                   on_step=lambda obs: seen.append(float(obs[:, movers][:, 7::8].max())),
                   scenario=ScenarioSpec(size=50.0, kind="mixed", difficulty="simple"),
                   conditions=ConditionsSpec(movers=4, mover_speed=0.5, mover_radius=3.0),
                   obs_config=GUIDED,
                   reward_config=ShapedRewardConfig(geodesic=1.0, progress=0.0))
    assert max(seen) == 1.0  # some robot sensed a mover along the way


def test_mover_tokens_list_the_nearest_movers_in_range_first():
    p = np.zeros((1, 3))
    centers = np.array([[[30.0, 0, 0], [5.0, 0, 0], [0, 12.0, 0], [100.0, 0, 0]]])
    radii = np.array([[2.0, 1.0, 1.0, 1.0]])
    vel = np.zeros((1, 4, 3))
    vel[0, 1] = [-0.2, 0.0, 0.0]
    tok = mover_tokens(p, np.zeros((1, 3)), SensedBodies(centers, radii, vel), 3, 20.0, 0.2)
    tok = tok.reshape(3, 8)
    np.testing.assert_allclose(tok[0], [0.25, 0, 0, -0.5, 0, 0, 0.05, 1.0])  # 4 mm away
    np.testing.assert_allclose(tok[1, :3], [0, 0.6, 0])  # 11 mm away
    assert not tok[2].any()  # 28 mm and 99 mm away: out of range, no token


def _straight_at_the_plate(geodesic: bool) -> float:
    """Return of decisions flown straight at the goal (into the plate's side), up to ten or
    the collision, less the collision penalty."""
    cfg = (ShapedRewardConfig(progress=0.0, geodesic=1.0, clearance_penalty=0.0,
                              energy_cost=0.0) if geodesic
           else ShapedRewardConfig(clearance_penalty=0.0, energy_cost=0.0))
    env = NanoNavEnv(scenes=[WALL], physics=CALM, decision_interval=4, reward_config=cfg)
    env.reset(seed=0)
    from nanonav.world.physics import ACTION_DIRECTIONS

    plus_x = int(np.argmax(ACTION_DIRECTIONS @ np.array([1.0, 0.0, 0.0])))
    total = 0.0
    for _ in range(10):
        _, r, terminated, _, info = env.step(plus_x)
        total += r + (cfg.collision_penalty if info.get("reason") == "collision" else 0.0)
        if terminated:
            break
    return total


def test_the_geodesic_potential_does_not_pay_for_flying_at_a_goal_behind_a_wall():
    euclid = _straight_at_the_plate(geodesic=False)
    assert euclid > 0.3  # the Euclidean potential pays for the approach to the wall
    assert _straight_at_the_plate(geodesic=True) < 0.0  # the route goes round: no pay


def test_the_geodesic_term_is_a_potential_difference_of_the_cost_to_go():
    cfg = ShapedRewardConfig(progress=0.0, geodesic=1.0, clearance_penalty=0.0, energy_cost=0.0)
    env = NanoNavEnv(scenes=[WALL], physics=CALM, decision_interval=2, reward_config=cfg)
    env.reset(seed=0)
    field = CostField(WALL)
    before = field.cost(env.unwrapped._batch.sim.pos[:1].copy())[0]
    r = env.step(22)[1]
    after = field.cost(env.unwrapped._batch.sim.pos[:1].copy())[0]
    assert r == pytest.approx((before - after) / cfg.distance_scale_mm, abs=1e-9)


def test_an_observation_with_guidance_needs_its_values():
    from nanonav.env.core import Observer
    from nanonav.world.simulator import Simulator, SimulatorError

    obs = Observer("sensor", GUIDED)
    sim = Simulator(1, PhysicsParams())
    with pytest.raises(SimulatorError, match="guidance"):
        obs(sim, np.zeros(1, dtype=np.int64))


def test_movers_scene_tokens_follow_the_mover():
    mover = Mover(center=(25.0, 15.0, 25.0), radius=2.0, motion=LinearMotion((0.0, 0.1, 0.0)))
    scene = replace(Scene((50.0,) * 3, (), (), (25.0,) * 3, (45.0, 45.0, 45.0)), movers=(mover,))
    env = NanoNavEnv(scenes=[scene], physics=CALM, decision_interval=1,
                     obs_config=ObservationConfig(mover_tokens=2))
    obs, _ = env.reset(seed=0)
    tok = obs[env.observation_layout["movers"]].reshape(2, 8)
    np.testing.assert_allclose(tok[0, :3], [0.0, -0.5, 0.0], atol=1e-6)  # 10 mm on -y, R 20
    assert tok[0, 4] == pytest.approx(0.1 / (2 * CALM.v_max), rel=1e-3) and tok[0, 7] == 1
    assert not tok[1].any()
