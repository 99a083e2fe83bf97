"""Observations: layout, bounds, hand-computed values, and the NumPy reference vs the kernels."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.env import NanoNavEnv, NanoNavVectorEnv, ObservationConfig
from nanonav.env.observations import (
    ObservationError,
    grid_directions,
    observation_bounds,
    observation_layout,
    observe,
)
from nanonav.world import ScenarioSpec, generate
from nanonav.world.physics import ACTION_DIRECTIONS, PhysicsParams


def test_sensor_layout_groups_tile_the_vector():
    layout = observation_layout("sensor", ObservationConfig())
    assert list(layout) == ["goal", "goal_distance", "velocity", "resistance", "d_obs", "step",
                            "energy", "rays"]
    stops = [0] + [s.stop for s in layout.values()]
    assert all(s.start == stops[k] for k, s in enumerate(layout.values()))
    assert layout["rays"].stop - layout["rays"].start == 26
    assert stops[-1] == 37


def test_paper_observation_is_the_ten_values():
    layout = observation_layout("paper", ObservationConfig())
    sizes = {g: s.stop - s.start for g, s in layout.items()}
    assert sizes == {"position": 3, "velocity": 3, "resistance": 1, "d_obs": 1, "step": 1,
                     "energy": 1}


def test_drop_removes_groups_and_bounds_follow():
    cfg = ObservationConfig(drop=("rays", "goal_distance"))
    layout = observation_layout("sensor", cfg)
    assert "rays" not in layout and "goal_distance" not in layout
    low, high = observation_bounds("sensor", cfg)
    assert len(low) == 10
    assert np.all(low[layout["goal"]] == -1) and np.all(low[layout["energy"]] == 0)
    assert np.all(high == 1)


def test_grid_directions_are_the_26_unit_moves():
    d = grid_directions()
    assert d.shape == (26, 3)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    moves = ACTION_DIRECTIONS[np.any(ACTION_DIRECTIONS != 0, axis=1)]
    np.testing.assert_allclose(d, moves / np.linalg.norm(moves, axis=1, keepdims=True))


def test_fibonacci_ray_set_for_other_counts():
    assert ObservationConfig(n_rays=14).directions().shape == (14, 3)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"n_rays": 0}, "n_rays"),
        ({"ray_set": "grid", "n_rays": 10}, "n_rays"),
        ({"ray_set": "spiral"}, "ray_set"),
        ({"sensing_range_mm": -1.0}, "sensing_range_mm"),
        ({"drop": ("wings",)}, "drop"),
        ({"drop": "rays"}, "drop"),
    ],
)
def test_bad_config_names_the_field(kwargs, field):
    with pytest.raises(ObservationError, match=f"^{field}:"):
        ObservationConfig(**kwargs)


def test_sensor_values_by_hand(empty_scene):
    env = NanoNavEnv(scenes=[empty_scene])
    obs, _ = env.reset(seed=0)
    lay = env.observation_layout
    np.testing.assert_allclose(obs[lay["goal"]], [0.6, 0.6, 0.6], rtol=1e-6)
    np.testing.assert_allclose(obs[lay["goal_distance"]], [0.6], rtol=1e-6)
    np.testing.assert_allclose(obs[lay["velocity"]], 0.0)
    np.testing.assert_allclose(obs[lay["d_obs"]], [2.0 / 20.0], rtol=1e-6)  # nearest wall 2 mm
    np.testing.assert_allclose(obs[lay["energy"]], [1.0])
    rays = obs[lay["rays"]]
    d = grid_directions()
    # From (2, 2, 2) in a 10 mm cube: along +x the wall is 8 mm away, along -x 2 mm.
    assert rays[np.argmax(d @ [1, 0, 0])] == pytest.approx(8.0 / 20.0)
    assert rays[np.argmax(d @ [-1, 0, 0])] == pytest.approx(2.0 / 20.0)
    diag = np.argmax(d @ np.ones(3))
    assert rays[diag] == pytest.approx(min(8.0 * np.sqrt(3.0), 20.0) / 20.0)


def test_paper_values_by_hand(empty_scene):
    phys = PhysicsParams(brownian=False)
    env = NanoNavEnv(scenes=[empty_scene], observation="paper", physics=phys, decision_interval=1)
    env.reset(seed=0)
    obs, *_ = env.step(22)  # +x: v = (0.2, 0, 0) mm/s
    lay = env.observation_layout
    v = 0.2 / phys.v_max  # v_max = F_max / k_d is 0.9995 mm/s for the defaults
    np.testing.assert_allclose(obs[lay["position"]], [0.22, 0.2, 0.2], rtol=1e-6)
    np.testing.assert_allclose(obs[lay["velocity"]], [v, 0.0, 0.0], rtol=1e-6)
    np.testing.assert_allclose(obs[lay["resistance"]], [v], rtol=1e-6)  # rho/F_max = v/v_max
    np.testing.assert_allclose(obs[lay["step"]], [1.0 / phys.step_limit(10.0)], rtol=1e-6)


def test_observations_inside_bounds_over_random_episodes():
    env = NanoNavVectorEnv(32, scenario=ScenarioSpec(size=50.0, difficulty="difficult"))
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(80):
        assert obs.dtype == np.float32 and obs in env.observation_space
        obs, _, _, _, info = env.step(rng.integers(0, 27, 32))
        if "final_obs" in info:
            final = info["final_obs"][info["_final_obs"]]
            assert np.all(final >= env.single_observation_space.low)
            assert np.all(final <= env.single_observation_space.high)


@pytest.mark.parametrize("kind", ["sensor", "paper"])
def test_kernel_observations_equal_numpy_reference(kind):
    """The numba sense kernel against observations.observe on many random robot states."""
    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="difficult", seed=4))
    cfg = ObservationConfig(sensing_range_mm=12.0)
    env = NanoNavVectorEnv(64, scenes=[scene], observation=kind, obs_config=cfg)
    env.reset(seed=0)
    b = env._batch.sim
    rng = np.random.default_rng(5)
    b.pos[:] = rng.uniform(-1.0, 51.0, size=(64, 3))  # some inside obstacles, some outside
    b.vel[:] = rng.uniform(-0.5, 0.5, size=(64, 3))
    b.energy[:] = rng.uniform(0, 1, 64)
    b.steps[:] = rng.integers(0, 200, 64)
    fast = env._batch.observe()
    ref = observe(kind, cfg, position=b.pos, velocity=b.vel, goal=b.goal, size=b.size,
                  energy=b.energy, steps=b.steps, step_limit=b.limit, obstacles=b.obstacles(),
                  physics=b.physics)
    np.testing.assert_allclose(fast, ref, atol=1e-6)
