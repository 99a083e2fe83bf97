"""Percepts for the action-filter tests: built by the world's own :class:`Perception` from a
small simulator whose robots are put where a test wants them."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pytest

from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene
from nanonav.world.sensing import DEFAULT_SENSING, Percept, Perception, Sensing, SensorSuite
from nanonav.world.simulator import SceneEntry, Simulator

EVERYTHING = SensorSuite(drift=True, movers=True, robots=True, robot_drift=True)
PH = PhysicsParams(brownian=False)


def build(scenes: Sequence[Scene], positions: np.ndarray, velocities: np.ndarray | None = None,
          *, sensing: Sensing = DEFAULT_SENSING, senses: SensorSuite = EVERYTHING,
          swarm: Scene | None = None) -> tuple[Percept, Perception, Simulator]:
    """The percept of robots at ``positions`` (one per scene, or one per robot of ``swarm``),
    moving at ``velocities``; also the perception and simulator it came from."""
    problems = list(scenes)
    entries = [SceneEntry.of(s) for s in problems]
    sim = Simulator(len(problems), PH, interval=4, sensing_range_mm=sensing.range_mm,
                    max_counts=(max(e.obstacles.n_spheres for e in entries),
                                max(e.obstacles.n_boxes for e in entries)))
    rows = np.arange(len(problems))
    if swarm is not None:
        sim.start_swarm(rows, SceneEntry.of(swarm))
    else:
        sim.start(rows, entries)
    sim.pos[:] = positions
    sim.vel[:] = 0.0 if velocities is None else velocities
    perception = Perception(problems, sensing)
    return perception.perceive(sim, rows, senses), perception, sim


@pytest.fixture
def percept_of() -> Callable[..., Percept]:
    """``percept_of(scenes, positions, velocities=None, **options)``: see :func:`build`."""
    return lambda *a, **k: build(*a, **k)[0]
