"""Percepts: what a controller is handed is the robot's own state, its known map and only what
its sensors were asked for; ``Sensing`` is one validated value."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.world.conditions.movers import LinearMotion, Mover
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Box, Scene, Sphere
from nanonav.world.sensing import (
    DEFAULT_SENSING,
    Perception,
    Sensing,
    SensingError,
    SensorSuite,
)
from nanonav.world.simulator import SceneEntry, Simulator

SCENE = Scene((40.0,) * 3, (Sphere((20.0, 20.0, 20.0), 3.0),),
              (Box((30.0, 0.0, 0.0), (34.0, 40.0, 10.0)),), (5.0, 20.0, 20.0),
              (35.0, 20.0, 20.0),
              movers=(Mover((10.0, 30.0, 20.0), 2.0, LinearMotion((0.0, -0.5, 0.0))),
                      Mover((35.0, 35.0, 35.0), 1.0, LinearMotion((0.1, 0.0, 0.0)))))


def _flight(sensing: Sensing = DEFAULT_SENSING) -> tuple[Simulator, Perception]:
    sim = Simulator(1, PhysicsParams(), interval=4, sensing_range_mm=sensing.range_mm,
                    max_counts=(1, 1))
    sim.start(np.array([0]), [SceneEntry.of(SCENE)])
    return sim, Perception([SCENE], sensing)


def test_sensing_is_one_validated_value_with_one_default() -> None:
    assert DEFAULT_SENSING == Sensing("map", 20.0)
    with pytest.raises(SensingError, match="knowledge: unknown level 'psychic'"):
        Sensing("psychic")
    for bad in (0.0, -1.0, float("nan"), float("inf"), True):
        with pytest.raises(SensingError, match="sense_range"):
            Sensing("map", bad)


def test_a_percept_is_the_robots_state_and_only_what_its_suite_asks_for() -> None:
    sim, perception = _flight()
    rows = np.array([0])
    bare = perception.perceive(sim, rows, SensorSuite())
    np.testing.assert_array_equal(bare.position, sim.pos[rows])
    np.testing.assert_array_equal(bare.goal, sim.goal[rows])
    assert bare.drift is None and bare.movers is None and bare.robots is None
    assert bare.readings is None and bare.time_s[0] == 0.0
    full = perception.perceive(sim, rows, SensorSuite(drift=True, movers=True, robots=True))
    np.testing.assert_array_equal(full.drift, np.zeros((1, 3)))  # still fluid
    # The near mover is sensed (5.8 mm away); the far one (30 mm) is not.
    assert full.movers.radii.tolist() == [[2.0, 0.0]]
    assert full.robots.radii.shape == (1, 0)  # alone: no swarm-mates


def test_at_map_the_known_scene_has_no_movers_and_at_local_it_grows_as_the_robot_sees() -> None:
    sim, perception = _flight()
    assert perception.known.scenes[0].movers == () and perception.known.scenes[0].spheres
    sim, local = _flight(Sensing("local", 10.0))
    before = local.known
    assert before.scenes[0].spheres == () and before.scenes[0].boxes == ()
    sim.pos[0] = (14.0, 20.0, 20.0)  # 3 mm from the sphere, 16 mm from the box
    after = local.perceive(sim, np.array([0]), SensorSuite()).known
    assert after is not before and len(after.scenes[0].spheres) == 1
    assert after.scenes[0].boxes == ()
    np.testing.assert_array_equal(after.packed.radii, [[3.0]])


def test_take_selects_robots_of_a_percept() -> None:
    scenes = [SCENE, SCENE]
    sim = Simulator(2, PhysicsParams(), interval=4, max_counts=(1, 1))
    sim.start(np.arange(2), [SceneEntry.of(s) for s in scenes])
    sim.pos[1] = (8.0, 20.0, 20.0)
    percept = Perception(scenes, DEFAULT_SENSING).perceive(sim, np.arange(2),
                                                           SensorSuite(movers=True))
    one = percept.take(np.array([1]))
    assert one.rows.tolist() == [1]
    np.testing.assert_array_equal(one.position, [[8.0, 20.0, 20.0]])
    assert one.movers.radii.shape == (1, 2) and one.known is percept.known
