"""Swarm scenes: the robots of one scene as single-robot problems, and robot-robot contact.

A swarm scene (``robots`` in ``nanonav.scene/2``) puts K robots in one workspace, robot ``k``
from ``robots[k].start`` to ``robots[k].goal``. The simulator flies them in lockstep (see
:class:`~nanonav.world.simulator.Simulator`, *swarms*) and after every physics step tests each
pair of robots still flying: both moved linearly within the step, so their smallest centre
distance over the step is the minimum of a quadratic
(:func:`~nanonav.world.movers.closest_approach`), and a distance below ``2 * robot_radius`` is a
contact, a ``collision`` for both. :func:`robot_contacts` is the NumPy reference of the compiled
test (:func:`nanonav.world.kernels.robot_contacts`), tested equal.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.world.movers import closest_approach
from nanonav.world.scenes import Robot, Scene


def swarm_robots(scene: Scene) -> tuple[Robot, ...]:
    """The robots of ``scene``: its ``robots``, or the one robot at its start and goal."""
    return scene.robots or (Robot(scene.start, scene.goal),)


def robot_scene(scene: Scene, k: int) -> Scene:
    """Robot ``k``'s own problem: ``scene`` with its start and goal and no other robots (what a
    navigator that ignores the others plans on; the obstacles, conditions and robot radius are
    the swarm's)."""
    robots = swarm_robots(scene)
    if not 0 <= k < len(robots):
        raise ValueError(f"robot: must be in [0, {len(robots) - 1}], got {k}")
    r = robots[k]
    return replace(scene, start=r.start, goal=r.goal, robots=())


def robot_contacts(group: ArrayLike, start: ArrayLike, end: ArrayLike,
                   radius: ArrayLike) -> NDArray[np.int64]:
    """For robots flying ``start[i] -> end[i]`` (``(M, 3)`` mm) through one physics step: the
    index of the first robot (lowest index) of the same ``group[i]`` whose centre comes closer
    than ``2 * radius[i]`` (mm) during the step, -1 for none. Robots of group -1 fly alone."""
    g = np.asarray(group, dtype=np.int64)
    a = np.asarray(start, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(end, dtype=np.float64).reshape(-1, 3)
    r = np.asarray(radius, dtype=np.float64).reshape(-1)
    dist = closest_approach(a[:, None], b[:, None], a[None], b[None])
    touch = (dist < 2.0 * r[:, None]) & (g[:, None] == g[None]) & (g[:, None] >= 0)
    np.fill_diagonal(touch, False)
    return np.where(touch.any(axis=1), touch.argmax(axis=1), -1).astype(np.int64)
