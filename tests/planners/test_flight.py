"""The one flight loop: every navigator flies in the one simulator, and its flight equals a
flight of the same actions through the env; the tracker flies plans under the physics."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.env import NanoNavEnv
from nanonav.env.config import EnvConfig
from nanonav.env.observations import ObservationConfig
from nanonav.planners import fly, make_planner, solve
from nanonav.planners.flight import failed_execution
from nanonav.planners.tracker import Tracker, TrackerConfig
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.geometry import path_clearance
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene, Sphere
from nanonav.world.seeds import noise_rng
from nanonav.world.sensing import Sensing

NOISY = PhysicsParams(disturbance_d=2e-3)


class Recording:
    """Wraps a navigator's controller to record every action it chose, per robot."""

    def __init__(self, navigator):
        self.inner = navigator
        self.name = navigator.name
        self.closed_loop = getattr(navigator, "closed_loop", False)
        self.knowledge = navigator.knowledge
        self.actions: dict[int, list[int]] = {}

    def plan(self, scene, *, seed=None, budget=None):
        return self.inner.plan(scene, seed=seed, budget=budget)

    def controller(self, known, *, physics, sensing):
        inner = self.inner.controller(known, physics=physics, sensing=sensing)
        outer = self

        class Rec:
            decision_interval = inner.decision_interval
            timed = inner.timed
            senses = inner.senses

            def act(self, percept):
                a = inner.act(percept)
                for r, x in zip(percept.rows, a, strict=True):
                    outer.actions.setdefault(int(r), []).append(int(x))
                return a

            def info(self, k):
                return inner.info(k)

        return Rec()


def _replay(scene: Scene, actions: list[int], seed: int, interval: int,
            physics: PhysicsParams, sensing: float = 20.0) -> np.ndarray:
    """The trajectory of ``actions`` flown through the env (one position per physics step)."""
    traj = [scene.start_array]
    env = NanoNavEnv(EnvConfig(physics=physics, decision_interval=1,
                               obs_config=ObservationConfig(sensing_range_mm=sensing)),
                     scenes=[scene])
    env.np_random = noise_rng(seed)  # the flight's noise stream
    env.reset(options={"scene": scene})
    for a in actions:
        for _ in range(interval):  # the decision's action repeat, one physics step at a time
            _, _, term, trunc, _ = env.step(a)
            traj.append(env.position)
            if term or trunc:
                return np.array(traj)
    return np.array(traj)


def _scenes() -> list[Scene]:
    return [generate(ScenarioSpec(size=50.0, kind=k, difficulty="difficult", seed=s))
            for k, s in (("mixed", 3), ("sphere", 5))]


@pytest.mark.parametrize("name", ["astar", "rrtstar", "apf", "greedy"])
def test_every_flight_equals_the_same_actions_flown_through_the_env(name):
    """The flight loop and the env run the same simulator: step for step, bit for bit."""
    kwargs = {"max_iterations": 400, "time_budget_s": None} if name == "rrtstar" else {}
    nav = Recording(make_planner(name, **kwargs))
    scenes = _scenes()
    outs = fly(nav, scenes, [11, 12], physics=NOISY)
    # A Tracker wraps geometric plans: record through the tracker instead.
    if not nav.closed_loop:
        plans = [o.plan for o in outs]
        tracker = Tracker([p.path for p in plans], np.stack([s.start_array for s in scenes]),
                          NOISY)
        nav = Recording(_FixedPlans(name, plans, tracker))
        outs = fly(nav, scenes, [11, 12], physics=NOISY)
    for k, (scene, out) in enumerate(zip(scenes, outs, strict=True)):
        if not out.plan.success:
            continue
        ref = _replay(scene, nav.actions[k], [11, 12][k], 1, NOISY)
        np.testing.assert_array_equal(out.execution.trajectory, ref)


class _FixedPlans:
    """A closed-loop navigator that tracks given plans (to record the tracker's actions)."""

    closed_loop = True
    knowledge = ("full", "map", "local")

    def __init__(self, name, plans, tracker):
        self.name, self.plans, self.tracker = name, plans, tracker

    def controller(self, known, *, physics, sensing):
        return self.tracker


def test_learned_flight_equals_the_env_with_its_decision_interval():
    pytest.importorskip("torch")
    nav = Recording(make_planner("idqn"))
    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="simple", seed=4))
    out = fly(nav, [scene], [5], physics=NOISY)[0]
    interval = nav.inner.env_settings.decision_interval
    assert interval > 1
    ref = _replay(scene, nav.actions[0], 5, interval, NOISY)
    np.testing.assert_array_equal(out.execution.trajectory, ref)


def test_two_navigators_on_one_seed_meet_the_same_noise():
    """Noise depends on the physics step alone, not on the decision interval: the same
    actions at interval 1 and 4 give the same trajectory."""
    scene = Scene((50.0,) * 3, (), (), (8.0, 10.0, 12.0), (40.0, 38.0, 30.0))
    actions = [26, 26, 13, 13, 22, 4, 13, 13] * 3
    one = _replay(scene, [a for a in actions for _ in range(4)], 7, 1, NOISY)
    four = _replay(scene, actions, 7, 4, NOISY)
    np.testing.assert_array_equal(one, four)


@pytest.mark.parametrize("name", ["astar", "apf", "greedy"])
def test_min_clearance_is_the_exact_segment_clearance_of_the_flight(name):
    for scene, out in zip(_scenes(), fly(make_planner(name), _scenes(), [0, 1]), strict=True):
        ex = out.execution
        exact = path_clearance(ex.trajectory, scene.obstacles(), scene.size_array)
        assert ex.min_clearance_mm == pytest.approx(exact, abs=1e-9)


def test_a_batch_flies_like_its_flights_alone():
    scenes = _scenes()
    together = fly(make_planner("greedy"), scenes, [3, 4], physics=NOISY)
    for scene, seed, out in zip(scenes, [3, 4], together, strict=True):
        alone = solve(make_planner("greedy"), scene, seed=seed, physics=NOISY)
        np.testing.assert_array_equal(alone.execution.trajectory, out.execution.trajectory)


def test_classical_planners_refuse_local_knowledge_and_say_why(sphere_scene):
    out = solve(make_planner("astar"), sphere_scene, seed=0, sensing=Sensing("local"))
    assert out.plan.reason == "no_path" and out.execution.reason == "no_path"
    assert "map" in out.plan.info["refused"] and "local" in out.plan.info["refused"]
    assert out.execution.steps == 0
    local = solve(make_planner("greedy"), sphere_scene, seed=0, sensing=Sensing("local"))
    assert local.execution.success
    with pytest.raises(ValueError, match="knowledge"):
        Sensing("psychic")


# ---------------------------------------------------------------------------- the tracker


class _Straight:
    name = "straight"
    closed_loop = False
    knowledge = ("full", "map")

    def plan(self, scene, *, seed=None, budget=None):
        from nanonav.planners import PlanResult

        path = np.stack([scene.start_array, scene.goal_array])
        return PlanResult(self.name, True, "goal", path, 0.0, 2, 2, {})


def test_straight_path_reaches_the_goal(empty_scene):
    ex = solve(_Straight(), empty_scene, seed=0).execution
    assert ex.success and ex.reason == "goal"
    np.testing.assert_array_equal(ex.trajectory[0], empty_scene.start)
    assert ex.steps == len(ex.trajectory) - 1 > 0
    assert np.linalg.norm(ex.trajectory[-1] - empty_scene.goal) < 2.0
    assert ex.path_length_mm <= 1.03 * empty_scene.straight_distance
    assert ex.feasible_fraction == 1.0  # the tracker never asks beyond the drive limit
    assert 0.0 < ex.energy_left < 1.0 and ex.near_fraction == 0.0
    # One physics step moves at most v_max dt (plus negligible Brownian motion).
    step = np.linalg.norm(np.diff(ex.trajectory, axis=0), axis=-1)
    assert step.max() <= PhysicsParams().v_max * 1.0 + 1e-3


def test_path_routed_through_an_obstacle_ends_in_collision():
    scene = Scene((50.0,) * 3, (Sphere((25.0, 25.0, 25.0), 5.0),), (), (8.0, 8.0, 8.0),
                  (42.0, 42.0, 42.0))
    ex = solve(_Straight(), scene, seed=0).execution
    assert not ex.success and ex.reason == "collision"
    # It stopped at the sphere, not before: the last step touches it.
    assert np.linalg.norm(ex.trajectory[-1] - 25.0) <= 5.0 + 1.0


def test_step_and_energy_limits_end_in_timeout_and_energy(empty_scene):
    short = solve(_Straight(), empty_scene, seed=0, physics=PhysicsParams(step_limit_lengths=0.2))
    assert not short.execution.success and short.execution.reason == "timeout"
    assert short.execution.steps == PhysicsParams(step_limit_lengths=0.2).step_limit(50.0)
    poor = solve(_Straight(), empty_scene, seed=0, physics=PhysicsParams(budget_lengths=0.3))
    assert poor.execution.reason == "energy" and poor.execution.energy_left == 0.0


def test_reproducible_per_seed_under_disturbance_noise(empty_scene):
    a, b, c = (solve(_Straight(), empty_scene, seed=s, physics=NOISY).execution
               for s in (3, 3, 4))
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert not np.array_equal(a.trajectory, c.trajectory)
    assert a.success and c.success


def test_astar_plans_fly_to_the_goal_at_most_3_percent_longer(generated_scenes, sphere_scene):
    planner = make_planner("astar")
    for scene in [*generated_scenes, sphere_scene]:
        out = solve(planner, scene, seed=0)
        assert out.execution.success, (scene.meta, out.execution.reason)
        assert out.execution.path_length_mm <= 1.03 * out.plan.length_mm
        assert out.execution.min_clearance_mm > 0.0


def test_failed_execution_stays_at_the_start(empty_scene):
    ex = failed_execution(empty_scene, "no_path")
    assert not ex.success and ex.reason == "no_path" and ex.steps == 0
    np.testing.assert_array_equal(ex.trajectory, [empty_scene.start])


def test_bad_tracker_config_names_the_field():
    with pytest.raises(ValueError, match="lookahead_mm"):
        TrackerConfig(lookahead_mm=0.0)
