"""The Gymnasium environments: API conformance, episode ends, autoreset, seeding, errors."""

from __future__ import annotations

import doctest

import gymnasium as gym
import numpy as np
import pytest

import nanonav.env
import nanonav.env.nav3d
from nanonav.env import ENV_ID, EnvConfigError, NanoNavEnv, NanoNavVectorEnv, ObservationConfig
from nanonav.world import ScenarioSpec, generate
from nanonav.world.physics import PhysicsParams

SMALL = ScenarioSpec(size=50.0, kind="mixed", difficulty="simple")


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("observation", ["sensor", "paper"])
def test_gymnasium_env_checker(observation):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, scenario=SMALL, observation=observation, reward="paper")
    check_env(env.unwrapped)  # made through gym.make, so the render-mode checks run too


@pytest.mark.filterwarnings("error")
def test_stable_baselines3_checker_and_dqn_learn():
    from stable_baselines3 import DQN
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(ENV_ID, scenario=SMALL)
    check_env(env.unwrapped)
    model = DQN("MlpPolicy", env, learning_starts=50, train_freq=4, buffer_size=1000, seed=0,
                device="cpu")
    model.learn(300)
    action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
    assert env.action_space.contains(int(action))


def test_doctest_in_the_module_docstring():
    result = doctest.testmod(nanonav.env.nav3d, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 5 and result.failed == 0


def test_make_vec_uses_the_native_vector_env():
    env = gym.make_vec(ENV_ID, num_envs=3, scenario=SMALL, decision_interval=2)
    assert isinstance(env.unwrapped, NanoNavVectorEnv)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, 37) and obs in env.observation_space
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP


def _run_scalar(seed: int, actions: np.ndarray, **kw):
    env = NanoNavEnv(**kw)
    obs, _ = env.reset(seed=seed)
    rows = []
    for a in actions:
        nxt, r, term, trunc, info = env.step(a)
        rows.append((nxt, r, term, trunc, info))
        if term or trunc:
            nxt, _ = env.reset()
        rows[-1] = (*rows[-1], nxt)
    return obs, rows


def test_vector_env_equals_scalar_env_step_by_step():
    """Sub-env i of a vector env seeded s behaves like a scalar env seeded s + i: same scenes
    (bank draws included), same noise, same rewards and episode ends."""
    kw = dict(scenario=ScenarioSpec(size=50.0, difficulty="difficult"), decision_interval=2,
              bank_size=2, fresh_scene_prob=0.5, physics=PhysicsParams(disturbance_d=1e-3))
    n, steps = 3, 120
    actions = np.random.default_rng(0).integers(0, 27, size=(steps, n))
    venv = NanoNavVectorEnv(n, **kw)
    vobs, _ = venv.reset(seed=40)
    vrows = [venv.step(actions[t]) for t in range(steps)]
    ended = 0
    for i in range(n):
        obs0, rows = _run_scalar(40 + i, actions[:, i], **kw)
        np.testing.assert_array_equal(vobs[i], obs0)
        for t, (_, r, term, trunc, info, nxt) in enumerate(rows):
            vo, vr, vterm, vtrunc, vinfo = vrows[t]
            assert (vterm[i], vtrunc[i]) == (term, trunc)
            assert vr[i] == r
            np.testing.assert_array_equal(vo[i], nxt)  # after autoreset: the next first obs
            if term or trunc:
                ended += 1
                final = vinfo["final_info"]
                assert vinfo["_final_obs"][i] and final["_reason"][i]
                np.testing.assert_array_equal(vinfo["final_obs"][i], rows[t][0])
                for key, value in info.items():
                    assert np.all(final[key][i] == value), key
    assert ended >= 3  # the comparison crossed episode boundaries


def test_numba_and_numpy_backends_agree():
    kw = dict(scenario=ScenarioSpec(size=50.0, difficulty="difficult"), decision_interval=3)
    envs = [NanoNavVectorEnv(8, backend=b, **kw) for b in ("numba", "numpy")]
    outs = [e.reset(seed=9)[0] for e in envs]
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-6)
    rng = np.random.default_rng(1)
    episodes = 0
    for _ in range(100):
        a = rng.integers(0, 27, 8)
        (o1, r1, te1, tr1, i1), (o2, r2, te2, tr2, i2) = (e.step(a) for e in envs)
        np.testing.assert_allclose(o1, o2, atol=1e-6)
        np.testing.assert_allclose(r1, r2, atol=1e-9)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)
        if "final_info" in i1:
            m = i1["_final_info"]
            episodes += int(m.sum())
            for key in ("path_length_mm", "energy_left", "min_clearance_mm", "near_fraction",
                        "feasible_fraction"):
                np.testing.assert_allclose(i1["final_info"][key][m], i2["final_info"][key][m])
            assert list(i1["final_info"]["reason"][m]) == list(i2["final_info"]["reason"][m])
    assert episodes > 0


def test_same_seed_same_episode_and_different_seed_differs():
    def episode(seed):
        env = NanoNavEnv(scenario=SMALL)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        rng = np.random.default_rng(3)
        for _ in range(30):
            obs, _, term, trunc, _ = env.step(int(rng.integers(27)))
            out.append(obs)
            if term or trunc:
                break
        return np.array(out), env.scene

    (a, sa), (b, sb), (_, sc) = episode(5), episode(5), episode(6)
    assert sa == sb and np.array_equal(a, b)
    assert sa != sc


def test_truncation_at_the_step_limit(empty_scene, quiet):
    env = NanoNavEnv(scenes=[empty_scene], physics=quiet, decision_interval=4)
    env.reset(seed=0)
    limit = quiet.step_limit(10.0)
    decisions = 0
    for _ in range(100):
        _, _, term, trunc, info = env.step(13)  # stay at rest in free space
        decisions += 1
        if term or trunc:
            break
    assert trunc and not term
    assert info["reason"] == "timeout" and info["steps"] == limit and not info["success"]
    assert info["decisions"] == decisions == -(-limit // 4)
    assert info["path_length_mm"] == 0.0 and info["feasible_fraction"] == 1.0


def _fly(scene, action, physics, **kw):
    env = NanoNavEnv(scenes=[scene], physics=physics, **kw)
    env.reset(seed=0)
    for _ in range(1000):
        _, r, term, trunc, info = env.step(action)
        if term or trunc:
            return r, term, trunc, info
    raise AssertionError("episode did not end")


def test_collision_terminates(wall_scene, quiet):
    r, term, trunc, info = _fly(wall_scene, 22, quiet)  # straight into the wall at x = 4
    assert term and not trunc and info["reason"] == "collision" and r < -5
    assert info["near_steps"] > 0 and info["min_clearance_mm"] < 2.0


def test_leaving_the_workspace_is_a_collision(line_scene, quiet):
    _, term, trunc, info = _fly(line_scene, 4, quiet)  # -x toward the wall at x = 0
    assert term and not trunc and info["reason"] == "collision"


def test_goal_terminates_with_success(line_scene, quiet):
    r, term, trunc, info = _fly(line_scene, 22, quiet)
    assert term and not trunc and info["success"] and info["reason"] == "goal" and r > 5
    assert info["path_length_mm"] == pytest.approx(3.0, abs=1.0)  # within 1 mm of the goal
    assert info["straight_distance_mm"] == pytest.approx(4.0)
    assert np.linalg.norm(info["position"] - [6.0, 5.0, 5.0]) < 1.0 + 1.0  # last step's end


def test_energy_exhaustion_terminates(empty_scene):
    phys = PhysicsParams(brownian=False, budget_lengths=0.05)
    _, term, trunc, info = _fly(empty_scene, 13, phys)
    assert term and not trunc and info["reason"] == "energy" and info["energy_left"] == 0.0


def test_infeasible_actions_are_counted(empty_scene, quiet):
    # +x+y+z from rest: |v| = 0.2 sqrt(3) k passes v_max at k = 3; every later proposal
    # overshoots and is scaled back, until the robot reaches the goal (8, 8, 8).
    _, _, _, info = _fly(empty_scene, 26, quiet, decision_interval=1)
    assert info["reason"] == "goal"
    assert info["infeasible_actions"] == info["steps"] - 2
    share = 1 - info["infeasible_actions"] / info["steps"]
    assert info["feasible_fraction"] == pytest.approx(share)


def test_autoreset_same_step_final_obs_and_info(line_scene, quiet):
    env = NanoNavVectorEnv(2, scenes=[line_scene], physics=quiet, decision_interval=1)
    obs, _ = env.reset(seed=0)
    start = obs.copy()
    # Robot 0 flies to the goal (+x), robot 1 waits.
    for _ in range(40):
        obs, _, term, trunc, info = env.step(np.array([22, 13]))
        if term[0]:
            break
    assert term[0] and not term[1] and not trunc.any()
    assert info["_final_obs"].tolist() == [True, False]
    assert info["final_info"]["reason"][0] == "goal" and info["final_info"]["_reason"][0]
    assert not info["final_info"]["_success"][1]
    np.testing.assert_array_equal(obs[0], start[0])  # already the next episode's first obs
    np.testing.assert_array_equal(env.positions[0], line_scene.start)
    np.testing.assert_array_equal(env.velocities[0], 0.0)  # the new episode starts at rest
    assert env.velocities[1].tolist() == [0.0, 0.0, 0.0]  # action 13 is "keep": still at rest
    assert info["final_info"]["position"][0][0] > 4.0
    lay = env.observation_layout
    assert info["final_obs"][0][lay["goal_distance"]][0] < 1.0 / np.sqrt(300)
    # The next step runs robot 0's new episode and carries no final info.
    obs, *_, info = env.step(np.array([22, 13]))
    assert "final_info" not in info
    assert env.velocities[0][0] > 0.0 and env.velocities[0][1:].tolist() == [0.0, 0.0]


def test_fixed_scenes_cycle_per_sub_env(empty_scene, line_scene, wall_scene, tmp_path):
    path = tmp_path / "wall.json"
    wall_scene.save(path)
    env = NanoNavVectorEnv(2, scenes=[empty_scene, line_scene, str(path)], decision_interval=1)
    env.reset(seed=0)
    assert env.scenes[0] == empty_scene and env.scenes[1] == line_scene
    single = NanoNavEnv(scenes=[empty_scene, line_scene])
    seen = []
    for _ in range(3):
        single.reset()
        seen.append(single.scene)
    assert seen == [empty_scene, line_scene, empty_scene]
    single.reset(options={"scene": str(path)})
    assert single.scene == wall_scene


def test_scene_bank_reuses_scenes_and_draws_seeds_in_range():
    env = NanoNavEnv(scenario=SMALL, bank_size=2, fresh_scene_prob=0.0, seed_offset=10**9)
    seeds = set()
    env.reset(seed=1)
    for _ in range(6):
        seeds.add(env.scene.meta["seed"])
        env.reset()
    assert len(seeds) == 1 and min(seeds) >= 10**9  # prob 0: the bank's one scene is reused


def test_curriculum_sampler_changes_between_resets():
    env = NanoNavVectorEnv(2, scenario_sampler=lambda rng: SMALL)
    env.reset(seed=0)
    assert all(s.size[0] == 50.0 for s in env.scenes)
    env.set_scenario_sampler(lambda rng: ScenarioSpec(size=100.0, difficulty="simple"))
    env.reset()
    assert all(s.size[0] == 100.0 for s in env.scenes)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"observation": "camera"}, "observation"),
        ({"reward": "dense"}, "reward"),
        ({"decision_interval": 0}, "decision_interval"),
        ({"decision_interval": 1.5}, "decision_interval"),
        ({"backend": "cuda"}, "backend"),
        ({"render_mode": "human"}, "render_mode"),
        ({"bank_size": 0}, "bank_size"),
        ({"fresh_scene_prob": 2.0}, "fresh_scene_prob"),
        ({"scenario": {"size": -5.0}}, "size"),
        ({"scenario": {"kind": "moon"}}, "kind"),
        ({"obs_config": ObservationConfig(sensing_range_mm=1.0)}, "sensing_range_mm"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        NanoNavEnv(**kwargs)


def test_scenes_and_scenario_together_rejected(empty_scene):
    with pytest.raises(EnvConfigError, match=r"^scenes:"):
        NanoNavVectorEnv(2, scenes=[empty_scene], scenario=SMALL)


@pytest.mark.parametrize("action", [27, -1, 3.5, "up", [1, 2]])
def test_action_outside_the_space_is_rejected(empty_scene, action):
    env = NanoNavEnv(scenes=[empty_scene])
    env.reset(seed=0)
    with pytest.raises(EnvConfigError, match=r"^action:"):
        env.step(action)


def test_vector_actions_checked(empty_scene):
    env = NanoNavVectorEnv(2, scenes=[empty_scene])
    env.reset(seed=0)
    with pytest.raises(EnvConfigError, match=r"^action:"):
        env.step(np.array([0, 27]))
    with pytest.raises(EnvConfigError, match=r"^action:"):
        env.step(np.array([0, 1, 2]))


def test_step_after_episode_end_requires_reset(line_scene, quiet):
    env = NanoNavEnv(scenes=[line_scene], physics=quiet)
    env.reset(seed=0)
    while True:
        *_, term, trunc, _ = env.step(22)
        if term or trunc:
            break
    with pytest.raises(EnvConfigError, match="reset"):
        env.step(13)


def test_render_rgb_array_shows_scene_and_trajectory(wall_scene):
    env = NanoNavEnv(scenes=[wall_scene], render_mode="rgb_array", decision_interval=1)
    env.reset(seed=0)
    first = env.render()
    for _ in range(3):
        env.step(22)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 10  # not blank
    assert not np.array_equal(first, img)  # the trajectory was drawn


def test_vector_render_one_frame_per_sub_env(empty_scene):
    env = NanoNavVectorEnv(2, scenes=[empty_scene], render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([22, 4]))
    frames = env.render()
    assert len(frames) == 2 and all(f.dtype == np.uint8 for f in frames)


def test_parallel_kernels_equal_serial():
    scenes = [generate(SMALL.with_seed(k)) for k in range(3)]  # fixed: no generation at reset
    kw = dict(scenes=scenes, decision_interval=2)
    a = NanoNavVectorEnv(600, **kw)
    b = NanoNavVectorEnv(600, parallel=True, **kw)
    oa, ob = a.reset(seed=2)[0], b.reset(seed=2)[0]
    np.testing.assert_array_equal(oa, ob)
    rng = np.random.default_rng(0)
    for _ in range(5):
        act = rng.integers(0, 27, 600)
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        np.testing.assert_array_equal(ra[1], rb[1])


def test_registration_has_both_entry_points():
    spec = gym.spec(ENV_ID)
    assert spec.entry_point == "nanonav.env.nav3d:NanoNavEnv"
    assert spec.vector_entry_point == "nanonav.env.nav3d:NanoNavVectorEnv"
    assert nanonav.env.ENV_ID == ENV_ID


def test_make_with_module_prefix_in_a_fresh_interpreter():
    """``gym.make("nanonav.env:nanonav/Nav3D-v0")`` imports the package that registers it."""
    import subprocess
    import sys

    code = ("import gymnasium as gym; e = gym.make('nanonav.env:nanonav/Nav3D-v0', "
            "scenario={'size': 50.0, 'difficulty': 'simple'}); print(e.reset(seed=0)[0].shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(37,)"


def test_decision_interval_longer_than_a_noise_block(empty_scene):
    env = NanoNavVectorEnv(2, scenes=[empty_scene], decision_interval=300,
                           physics=PhysicsParams(disturbance_d=1e-4))
    env.reset(seed=0)
    _, _, term, trunc, info = env.step(np.array([13, 13]))
    assert trunc.all() and not term.any()  # one decision runs into the step limit
    assert list(info["final_info"]["steps"]) == [PhysicsParams().step_limit(10.0)] * 2
