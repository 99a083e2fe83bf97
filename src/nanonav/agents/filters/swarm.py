"""The swarm rules of the learned navigators: what a robot makes of its sensed swarm-mates.

:func:`encounters` lists, per robot, the swarm-mates its sensors see and their closest
approach at the current velocities within :data:`CONFLICT_HORIZON_S` (the route tie-break
stands aside on a close course, :mod:`nanonav.agents.filters.route`). :class:`KeepRight` is the
rule that breaks a head-on pair's mirror symmetry: a robot head-on with the only swarm-mate it
senses passes it on the right (``right_of`` their relative position, odd in it, as ``orca``'s
side step). Mirror images of each other, the two networks would otherwise dodge to the same
side and meet again; applied to every collision course it brought fewer crowded validation
swarms home (docs/design.md), so it is kept to the isolated pair.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanonav.agents.filters.decision import Decision, prefer_lowest
from nanonav.planners.swarm.orca import right_of
from nanonav.world.sensing import SensorSuite

FloatArray = NDArray[np.float64]
#: Added to the combined radius of two robots when a prediction keeps one clear of the other,
#: mm: a swarm-mate decides too, so its constant-velocity forecast is looser than a mover's
#: (chosen on validation swarms; docs/design.md).
ROBOT_MARGIN_MM = 1.5
#: How far ahead (s) the swarm rules look for a close course with a swarm-mate (the horizon
#: of orca's velocity obstacles).
CONFLICT_HORIZON_S = 10.0
#: How head-on a pair must be for the keep-right rule: the cosine between their closing
#: velocity and their line of centres above this.
HEAD_ON_COS = 0.98


#: What the swarm rules read: the sensed swarm-mates.
SENSES = SensorSuite(robots=True)


class Encounters(NamedTuple):
    """Robots' swarm-mates in sensing range, ``(M, K)`` per robot and swarm-mate."""

    seen: NDArray[np.bool_]  # a swarm-mate in this entry
    rel: FloatArray  # (M, K, 3) its position less the robot's, mm
    t: FloatArray  # time of their closest approach, clipped to [0, horizon], s
    miss: FloatArray  # their centre distance then, mm
    contact: FloatArray  # the centre distance at which they touch, mm
    facing: NDArray[np.bool_]  # closing head-on (within HEAD_ON_COS)


def encounters(decision: Decision) -> Encounters | None:
    """Each robot's sensed swarm-mates and their closest approach at the current velocities
    within :data:`CONFLICT_HORIZON_S` (None: no robot of the decision flies in a swarm, or
    none senses a swarm-mate). Computed once per decision."""
    return decision.cached("encounters", lambda: _encounters(decision))


def _encounters(decision: Decision) -> Encounters | None:
    p = decision.percept
    if not p.in_swarm.any():
        return None
    others = p.robots
    if others is None:
        raise ValueError("encounters: the percept carries no swarm-mates (sense robots)")
    if others.radii.shape[1] == 0:
        return None
    pos, vel = p.position, p.velocity
    rel = others.centers - pos[:, None, :]
    dv = others.velocity - vel[:, None, :]
    speed2 = np.einsum("mkd,mkd->mk", dv, dv)
    t = np.clip(-np.einsum("mkd,mkd->mk", rel, dv) / np.maximum(speed2, 1e-12), 0.0,
                CONFLICT_HORIZON_S)
    miss = np.linalg.norm(rel + dv * t[..., None], axis=2)
    facing = -np.einsum("mkd,mkd->mk", rel, dv) > HEAD_ON_COS * np.sqrt(
        speed2 * np.einsum("mkd,mkd->mk", rel, rel))
    contact = np.where(others.radii > 0, others.radii + p.robot_radius[:, None], 0.0)
    return Encounters(others.radii > 0, rel, t, miss, contact, facing)


@dataclass(frozen=True)
class KeepRight:
    """The keep-right rule (module docstring): a robot head-on with a swarm-mate (closing
    along their line of centres to within :data:`HEAD_ON_COS`, their bodies touching inside
    :data:`CONFLICT_HORIZON_S` at their current velocities) that senses no other robot takes,
    among the actions within ``tolerance`` of the best, the one whose decision goes furthest
    to its right of the swarm-mate."""

    tolerance: float
    name: str = "keep right"
    senses: SensorSuite = SENSES

    def apply(self, decision: Decision) -> None:
        enc = encounters(decision)
        if enc is None:
            return
        alone = (enc.seen.sum(axis=1) == 1)[:, None]  # nothing else breaks the tie
        conflict = enc.seen & (enc.t > 0) & (enc.miss < enc.contact) & enc.facing & alone
        near = np.flatnonzero(conflict.any(axis=1))
        if len(near) == 0:
            return
        moves = decision.ends() - decision.percept.position[:, None, :]
        dist = np.where(conflict[near], np.linalg.norm(enc.rel[near], axis=2), np.inf)
        nearest = enc.rel[near, dist.argmin(axis=1)]
        side = np.stack([right_of(r) for r in nearest])
        along = np.einsum("mad,md->ma", moves[near], side)
        top = float(np.abs(along).max()) + 1.0  # keeps the ranking's cost positive
        q = np.array(decision.prefs, dtype=np.float64, copy=True)
        q[near] = prefer_lowest(q[near], top - along, self.tolerance)
        decision.prefs = q
