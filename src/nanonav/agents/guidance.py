"""Guidance for a learned navigator: the cost to go to the goal over what the navigator knows.

The NP-IDQN paper names its own next step: feed A*'s heuristic information into the network.
:class:`Guidance` holds the cost-to-go field of one scene view on A*'s inflated grid (the
Dial flood of :mod:`nanonav.planners.astar`, from the goal over every free node) and reads it at
the robot as two features:

* ``direction``: the direction of steepest descent of the cost to go at the robot's node, a
  unit vector from the field's central differences along each axis (one-sided next to a
  blocked node; the cheapest free neighbour where the differences cancel); zero at the goal's
  node or where the goal cannot be reached. Differences rather than the best neighbour: on the
  26-connected grid many neighbours tie, and the differences recover the direction between
  them (within about 25 degrees of the straight line in open water);
* ``remaining``: the cost to go at the robot's node over the cost to go at the start's node
  (1 at the start, 0 at the goal, above 1 when the robot went the wrong way round; 1 where the
  goal cannot be reached).

The field is computed from the view the navigator is given (:mod:`nanonav.world.knowledge`):
the obstacle map at ``full`` and ``map``; at ``local``, only what the sensors have seen, unseen
cells taken as free, recomputed when the sensed scene changes (:meth:`Guidance.refresh`). A
distance on the grid, it separates the short way round an obstacle from the long one, which a
Euclidean progress term cannot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nanonav.planners.astar import MOVES, AStarConfig, _goal_field
from nanonav.planners.replanning import SceneGrid
from nanonav.world.knowledge import View

FloatArray = NDArray[np.float64]
#: Integer cost of one grid step along 1, 2 or 3 axes in the flood's units (astar's weights).
_STEP = {1: 999, 2: 1414, 3: 1732}


class Guidance:
    """The cost-to-go field of one view and its features at a position (module docstring).

    Args:
        view: the scene as the navigator may know it.
        config: A*'s grid settings (resolution, inflation), so the field is A*'s own.
    """

    def __init__(self, view: View, config: AStarConfig | None = None) -> None:
        self.view = view
        self.config = config if config is not None else AStarConfig()
        self._known = view.scene
        self._build(view.scene)

    def _build(self, scene) -> None:
        self.grid = SceneGrid(scene, self.config)
        blocked = self.grid.grid.blocked
        self.shape = blocked.shape
        goal = self.grid.goal_node
        if goal is None:  # the goal itself is blocked on this grid: no guidance
            self.field = np.full(blocked.size, -1, dtype=np.int64)
        else:
            self.field = _goal_field(~blocked, int(np.ravel_multi_index(goal, self.shape)))
        self.start_cost = self._cost(self.grid.node(scene.start_array))

    def _cost(self, node: tuple[int, int, int] | None) -> int:
        if node is None:
            return -1
        return int(self.field[np.ravel_multi_index(node, self.shape)])

    def _gradient(self, node: NDArray[np.int64]) -> FloatArray:
        """Central differences of the field at ``node`` (one-sided beside a blocked node)."""
        here = self.field[np.ravel_multi_index(tuple(node), self.shape)]
        grad = np.zeros(3)
        for axis in range(3):
            vals = []
            for side in (-1, 1):
                n = node.copy()
                n[axis] += side
                inside = 0 <= n[axis] < self.shape[axis]
                c = self.field[np.ravel_multi_index(tuple(n), self.shape)] if inside else -1
                vals.append(c if c >= 0 else None)
            lo, hi = vals
            if lo is not None and hi is not None:
                grad[axis] = (hi - lo) / 2.0
            elif hi is not None:
                grad[axis] = hi - here
            elif lo is not None:
                grad[axis] = here - lo
        return grad

    def refresh(self, position: FloatArray) -> bool:
        """At ``local``: take in what the sensors see from ``position`` and rebuild the field
        when the sensed scene changed; True when it did (never at ``full`` and ``map``)."""
        scene = self.view.sense(position)
        if scene is self._known:
            return False
        self._known = scene
        start_cost = self.start_cost
        self._build(scene)
        self.start_cost = start_cost  # progress is measured against the first estimate
        return True

    def features(self, position: FloatArray) -> tuple[FloatArray, float]:
        """(``direction`` (3,), ``remaining``) at ``position`` (mm)."""
        node = self.grid.node(np.asarray(position, dtype=np.float64))
        here = self._cost(node)
        if node is None or here <= 0 or self.start_cost <= 0:
            return np.zeros(3), (0.0 if here == 0 else 1.0)
        grad = self._gradient(np.asarray(node))
        if np.linalg.norm(grad) > 0:
            return -grad / np.linalg.norm(grad), here / self.start_cost
        nbr = np.asarray(node) + MOVES
        inside = np.all((nbr >= 0) & (nbr < np.array(self.shape)), axis=1)
        nbr, moves = nbr[inside], MOVES[inside]
        cost = self.field[np.ravel_multi_index(tuple(nbr.T), self.shape)]
        ok = cost >= 0
        if not ok.any():
            return np.zeros(3), here / self.start_cost
        # The cheapest free neighbour, per unit of step length (the flood's units).
        step = np.array([_STEP[int(n)] for n in np.abs(moves).sum(axis=1)])
        slope = np.where(ok, (here - cost) / step, -np.inf)
        best = moves[int(np.argmax(slope))].astype(np.float64)
        return best / np.linalg.norm(best), here / self.start_cost
