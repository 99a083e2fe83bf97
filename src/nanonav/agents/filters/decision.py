"""One decision of a learned navigator as it passes through its action filters.

The policy (:mod:`nanonav.agents.policy`) observes the robots' percept, evaluates its network
and hands a :class:`Decision` down its chain of filters. Each filter reads what the decision
holds and rewrites ``prefs``, the ``(M, 27)`` preference order over the actions (the Q-values
at first; a tie-break ranks its candidates above the rest), or, for the last one, picks the
``actions``. What more than one filter needs (where each action's decision ends, the robot's
swarm-mates on a close course) is computed once, on first use, and kept here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from nanonav.world.costfield import RowFields
from nanonav.world.physics import N_ACTIONS, PhysicsParams, clamp_velocity
from nanonav.world.sensing import Percept, SensedBodies, SensorSuite

FloatArray = NDArray[np.float64]


def displacement_after(vel: FloatArray, params: PhysicsParams, interval: int) -> FloatArray:
    """``(M, 27, 3)``: where each action takes a robot (mm, relative to where it is) when
    repeated for ``interval`` physics steps, noise-free, from velocities ``vel`` ``(M, 3)``
    (mm/s)."""
    v = np.repeat(np.asarray(vel, np.float64)[:, None, :], N_ACTIONS, axis=1)
    moved = np.zeros_like(v)
    deltas = params.action_deltas()[None]
    for _ in range(interval):
        v, _ = clamp_velocity(v + deltas, params.v_max)
        moved = moved + v * params.dt
    return moved


@dataclass
class Decision:
    """What a learned navigator's filters see and change at one decision.

    Attributes:
        percept: the robots' percept.
        obs: ``(M, dim)`` the observation the network read.
        layout: the observation's groups and their columns.
        prefs: ``(M, 27)`` the preference order (argmax: the action taken).
        physics: the physics the robots fly under.
        interval: physics steps per decision.
        range_mm: the sensors' reach, mm.
        fields: the cost to go of each flight's known scene (guided navigators), or None.
        drift: ``(M, 3)`` the flow each robot measures, when a filter predicts with it
            (:class:`~nanonav.agents.filters.anticipation.Anticipation`), else None.
        bodies: the moving spheres a prediction keeps clear of (sensed movers and
            swarm-mates, each going on at its velocity), or None.
        sensed: ``(M,)`` each robot's sensed clearance, mm (the observation's ``d_obs``,
            lowered by the swarm-mates in ``bodies``), or None.
        actions: ``(M,)`` the actions, once the last filter has picked them.
        replaced: the flights whose preferred action the shield replaced, or None.
    """

    percept: Percept
    obs: NDArray[np.float32]
    layout: Mapping[str, slice]
    prefs: FloatArray
    physics: PhysicsParams
    interval: int
    range_mm: float
    fields: RowFields | None = None
    drift: FloatArray | None = None
    bodies: SensedBodies | None = None
    sensed: FloatArray | None = None
    actions: NDArray[np.int64] | None = None
    replaced: NDArray[np.int64] | None = None
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    def ends(self) -> FloatArray:
        """``(M, 27, 3)``: where each action's decision ends each robot (mm, noise-free), the
        drift added when the decision predicts with it."""
        if "ends" not in self._cache:
            p = self.percept
            ends = p.position[:, None, :] + displacement_after(p.velocity, self.physics,
                                                               self.interval)
            if self.drift is not None:  # the drift carries every candidate alike
                ends = ends + self.drift[:, None, :] * (self.physics.dt * self.interval)
            self._cache["ends"] = ends
        return self._cache["ends"]

    def cached(self, key: str, make: Any) -> Any:
        """A value shared by filters (``make()`` on first use)."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]


def prefer_lowest(q: NDArray[np.floating], cost: FloatArray, tolerance: float) -> FloatArray:
    """Preferences ``(M, 27)`` whose argmax is the tie-broken action: the candidates within
    ``tolerance`` of the best of ``q`` rank above every other action, lowest ``cost`` first
    (``(M, 27)``, >= 0; inf ranks last among them); the others keep their values of ``q``, so
    a filter falling back down the order still follows Q."""
    q = np.asarray(q, np.float64)
    top = q.max(axis=1, keepdims=True)
    rank = top + 1.0 + 1.0 / (1.0 + np.asarray(cost, np.float64))
    return np.where(q >= top - tolerance, rank, q)


class ActionFilter(Protocol):
    """One step of a learned navigator's decision after the network. ``senses``: what it
    needs in the percept beyond the observation; ``apply`` rewrites ``decision.prefs`` (or
    sets ``decision.actions``)."""

    name: str
    senses: SensorSuite

    def apply(self, decision: Decision) -> None: ...

