"""The one flight loop: every navigator flies in the one simulator, and its flight equals a
flight of the same actions through the env."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.env import NanoNavEnv
from nanonav.env.config import EnvConfig
from nanonav.env.observations import ObservationConfig
from nanonav.planners import fly, make_planner, solve
from nanonav.planners.flight import failed_execution
from nanonav.planners.tracker import Tracker
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.geometry import path_clearance
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene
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


def test_failed_execution_stays_at_the_start(empty_scene):
    ex = failed_execution(empty_scene, "no_path")
    assert not ex.success and ex.reason == "no_path" and ex.steps == 0
    np.testing.assert_array_equal(ex.trajectory, [empty_scene.start])
