"""The near-greedy goal tie-break: among near-equal Q-values, the action that ends nearest
the goal.

The shaped reward pays progress as a potential difference, so two actions that differ only in
how directly they head for the goal differ in Q by a few hundredths of a unit: less than the
network's own error. Taking the plain argmax then follows whichever of them the error favours,
and the flown paths wander. The tie-break treats every action whose Q-value is within
``tolerance`` of the best as equally good and, among those, takes the one whose decision
(predicted noise-free from the observed velocity) ends nearest the goal. It reads only the
robot's goal-relative position and velocity; where the Q-gaps are large (an obstacle ahead) the
network's choice stands. The registered ``dqn`` and ``idqn`` fly with it at
:data:`TOLERANCE_DEFAULT`, chosen on validation scenes (docs/design.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from nanonav.agents.filters.decision import Decision, displacement_after
from nanonav.world.kernels import clamp_command
from nanonav.world.physics import PhysicsParams
from nanonav.world.sensing import NO_SENSORS, SensorSuite

FloatArray = NDArray[np.float64]

#: Q tolerance of the registered ``dqn`` and ``idqn`` (reward units; chosen on validation
#: scenes, docs/design.md).
TOLERANCE_DEFAULT = 0.2


def goal_distance_after(rel: FloatArray, vel: FloatArray, params: PhysicsParams,
                        interval: int) -> FloatArray:
    """``(M, 27)``: distance to the goal (mm) after repeating each action for ``interval``
    physics steps, noise-free, from goal offsets ``rel = g - p`` and velocities ``vel``
    (``(M, 3)``, mm and mm/s). NumPy reference of the compiled :func:`prefer_goal`."""
    d = np.asarray(rel, np.float64)[:, None, :] - displacement_after(vel, params, interval)
    return np.linalg.norm(d, axis=-1)


@njit(cache=True)
def _prefer_goal(q, rel, vel, deltas, interval, v_max, dt, tolerance):  # pragma: no cover
    m, a = q.shape
    out = np.empty((m, a))
    for i in range(m):
        top = -np.inf
        for k in range(a):
            top = max(top, q[i, k])
        for k in range(a):
            if q[i, k] < top - tolerance:
                out[i, k] = q[i, k]
                continue
            v0, v1, v2 = vel[i, 0], vel[i, 1], vel[i, 2]
            d0, d1, d2 = rel[i, 0], rel[i, 1], rel[i, 2]
            for _ in range(interval):
                v0, v1, v2, _ = clamp_command(v0 + deltas[k, 0], v1 + deltas[k, 1],
                                              v2 + deltas[k, 2], v_max)
                d0 -= v0 * dt
                d1 -= v1 * dt
                d2 -= v2 * dt
            # Candidates rank above every other action, nearest the goal first.
            out[i, k] = top + 1.0 + 1.0 / (1.0 + math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
    return out


def prefer_goal(q: NDArray[np.floating], rel: FloatArray, vel: FloatArray,
                params: PhysicsParams, interval: int, tolerance: float) -> FloatArray:
    """Preferences ``(M, 27)`` whose argmax is the tie-broken action: actions within
    ``tolerance`` of the best Q rank first, nearest the goal after the decision first; the
    others keep their Q-values (so a shield falling back down the order still follows Q)."""
    return _prefer_goal(np.ascontiguousarray(q, np.float64), np.ascontiguousarray(rel, np.float64),
                        np.ascontiguousarray(vel, np.float64),
                        np.ascontiguousarray(params.action_deltas()), int(interval),
                        float(params.v_max), float(params.dt), float(tolerance))


@dataclass(frozen=True)
class GoalTieBreak:
    """The filter: :func:`prefer_goal` over the decision's preferences (``tolerance`` in
    reward units, > 0)."""

    tolerance: float = TOLERANCE_DEFAULT
    name: str = "goal tie-break"
    senses: SensorSuite = NO_SENSORS

    def apply(self, decision: Decision) -> None:
        p = decision.percept
        decision.prefs = prefer_goal(decision.prefs, p.goal - p.position, p.velocity,
                                     decision.physics, decision.interval, self.tolerance)
