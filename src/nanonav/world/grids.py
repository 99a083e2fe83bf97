"""The one inflated grid of a scene: the voxel grid whose free nodes keep a clearance.

Every grid user plans on the same grid: A* (:mod:`nanonav.planners.geometric.astar`), the
closed-loop classical navigators' grids (:class:`nanonav.planners.closed_loop.replanning.
SceneGrid`), the cost to go (:class:`nanonav.world.costfield.CostField`) and the generators'
feasibility check (:func:`nanonav.world.generators.is_feasible`). :func:`inflated_grid` voxelises
a scene (:func:`nanonav.world.geometry.occupancy_grid`) with every node closer than the
inflation to an obstacle or a wall blocked.

The inflation is A*'s rule, :func:`edge_inflation`: ``r = sqrt(d_safe^2 + 3 res^2 / 4)``. A
26-connected grid edge is at most ``sqrt(3) res`` long, so if both its ends are at least ``r``
from every point of an obstacle, every point of the edge is at least
``sqrt(r^2 - 3 res^2 / 4) = d_safe`` from it: a path along free nodes keeps ``d_safe``. The
feasibility check searches 6-connected edges and keeps its own, more conservative inflation
``d_safe + res / 2`` (passed as ``inflation``), so generated scenes stay what they are.

The compiled searches read no bounds: they need the grid's outer layer blocked
(``closed=True``, the default).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from nanonav.world.geometry import OccupancyGrid, occupancy_grid
from nanonav.world.scenes import Scene

FloatArray = NDArray[np.float64]


def edge_inflation(d_safe: float, resolution: float) -> float:
    """Node inflation (mm) that keeps every 26-connected edge of a grid of step
    ``resolution`` at least ``d_safe`` from obstacles and walls (module docstring)."""
    return math.sqrt(d_safe**2 + 0.75 * resolution**2)


def inflated_grid(scene: Scene, d_safe: float, resolution: float, *,
                  inflation: float | None = None, closed: bool = True) -> OccupancyGrid:
    """``scene``'s grid of step ``resolution`` (mm), a node blocked when it lies closer than
    ``inflation`` (default :func:`edge_inflation` of ``d_safe``) to an obstacle or a wall.

    ``closed``: block the outer layer of nodes too (what the compiled searches need).
    """
    r = edge_inflation(d_safe, resolution) if inflation is None else inflation
    grid = occupancy_grid(scene.obstacles(), scene.size, resolution, r)
    if closed:
        for axis in range(3):
            grid.blocked[(slice(None),) * axis + (0,)] = True
            grid.blocked[(slice(None),) * axis + (-1,)] = True
    return grid


def nearest_free(point: FloatArray, blocked: NDArray[np.bool_], resolution: float
                 ) -> tuple[int, int, int] | None:
    """The free node nearest ``point`` within two grid steps of its own node (ties: the
    lowest index), or None."""
    base = np.rint(point / resolution).astype(np.int64)
    offs = np.stack(np.meshgrid(*[np.arange(-2, 3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = base + offs
    idx = idx[np.all((idx >= 0) & (idx < np.array(blocked.shape)), axis=1)]
    idx = idx[~blocked[tuple(idx.T)]]
    if len(idx) == 0:
        return None
    d = np.linalg.norm(idx * resolution - point, axis=1)
    i, j, k = (int(x) for x in idx[np.lexsort((idx[:, 2], idx[:, 1], idx[:, 0], d))[0]])
    return i, j, k
