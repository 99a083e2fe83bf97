"""The one inflated grid: every 26-connected edge between free nodes keeps d_safe, the outer
layer is blocked when asked, and the nearest free node is found within two steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanonav.world.geometry import (
    occupancy_grid,
    segment_distance,
    segment_wall_clearance,
)
from nanonav.world.grids import edge_inflation, inflated_grid, nearest_free
from nanonav.world.scenes import Box, Scene, Sphere

MOVES = np.array([d for d in np.ndindex(3, 3, 3) if d != (1, 1, 1)]) - 1


def _scene(seed: int) -> Scene:
    rng = np.random.default_rng(seed)
    spheres = tuple(Sphere(tuple(rng.uniform(4, 16, 3)), float(rng.uniform(1, 3)))
                    for _ in range(3))
    lo = rng.uniform(3, 12, 3)
    boxes = (Box(tuple(lo), tuple(lo + rng.uniform(1, 4, 3))),)
    return Scene((20.0, 19.3, 20.0), spheres, boxes, (2.5, 2.5, 2.5), (17.0, 16.5, 17.0))


@pytest.mark.parametrize(("seed", "res"), [(1, 1.0), (2, 0.8), (3, 1.3)])
def test_every_edge_between_free_nodes_keeps_d_safe(seed: int, res: float) -> None:
    scene, d_safe = _scene(seed), 2.0
    grid = inflated_grid(scene, d_safe, res)
    free = np.argwhere(~grid.blocked)
    shape = np.array(grid.blocked.shape)
    a, b = [], []
    for m in MOVES:
        nb = free + m
        inside = np.all((nb >= 0) & (nb < shape), axis=1)
        ok = inside.copy()
        ok[inside] = ~grid.blocked[tuple(nb[inside].T)]
        a.append(free[ok])
        b.append(nb[ok])
    p0, p1 = grid.position(np.concatenate(a)), grid.position(np.concatenate(b))
    assert len(p0) > 1000  # the scene leaves plenty of the grid free
    gap = np.minimum(segment_distance(p0, p1, scene.obstacles()),
                     segment_wall_clearance(p0, p1, scene.size_array))
    assert gap.min() >= d_safe - 1e-9


def test_the_inflation_is_astars_rule_and_can_be_given() -> None:
    scene = _scene(4)
    assert edge_inflation(2.0, 1.0) == math.sqrt(4.0 + 0.75)
    grid = inflated_grid(scene, 2.0, 1.0)
    assert grid.inflation == edge_inflation(2.0, 1.0)
    own = inflated_grid(scene, 2.0, 0.5, inflation=2.25, closed=False)
    np.testing.assert_array_equal(
        own.blocked, occupancy_grid(scene.obstacles(), scene.size, 0.5, 2.25).blocked)


def test_closed_blocks_the_outer_layer_and_nothing_else() -> None:
    scene = Scene((10.5,) * 3, (), (), (4.0, 4.0, 4.0), (6.5, 6.5, 6.5))
    open_ = inflated_grid(scene, 0.0, 1.0, inflation=0.3, closed=False).blocked
    closed = inflated_grid(scene, 0.0, 1.0, inflation=0.3).blocked
    assert not open_[-1, 1:, 1:].any()  # the last layer lies 0.5 mm from the wall: free
    inner = (slice(1, -1),) * 3
    np.testing.assert_array_equal(closed[inner], open_[inner])
    for axis in range(3):
        assert closed.take(0, axis).all() and closed.take(-1, axis).all()


def test_nearest_free_takes_the_nearest_within_two_steps_or_none() -> None:
    blocked = np.ones((7, 7, 7), dtype=bool)
    blocked[4, 3, 3] = blocked[3, 5, 3] = False
    assert nearest_free(np.array([3.4, 3.5, 3.0]), blocked, 1.0) == (4, 3, 3)
    assert nearest_free(np.array([3.0, 4.6, 3.0]), blocked, 1.0) == (3, 5, 3)
    blocked[:] = True
    assert nearest_free(np.array([3.0, 3.0, 3.0]), blocked, 1.0) is None
