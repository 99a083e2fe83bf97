"""The collision shield: a one-decision look-ahead that keeps the robot able to stop before
any obstacle it knows or mover it senses; it replaces an unsafe choice by the best safe one.

An action is *safe* when the decision's physics steps (predicted noise-free: the Brownian
displacement is negligible at this scale), followed by the fastest braking sequence (each
velocity axis pushed towards zero), keep every predicted point half a step's length plus
``margin`` from every known obstacle, wall and sensed moving body (so the segments between the
points are clear too). The preferred action (the argmax of the decision's preferences) is kept
when safe; otherwise the safe action ranked highest replaces it (none safe: the action with
the most clearance to spare). The braking model is idealised (a real decision repeats one
action, so the robot cannot always stop exactly), so the shield makes collisions rare, not
impossible. Only robots whose sensed clearance is within the look-ahead's reach (well inside
the sensing range) are checked: it acts on what a range sensor reports.

The clearances are the one compiled clearance primitive's
(:func:`nanonav.world.kernels.point_distance` over the percept's known map); the NumPy
reference :func:`slack_reference` computes the same values with :mod:`nanonav.world.geometry`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from nanonav.agents.filters.decision import Decision
from nanonav.world.conditions.movers import surface_distance, surface_gap
from nanonav.world.geometry import obstacle_distance, wall_distance
from nanonav.world.kernels import clamp_command, point_distance, wall_gap
from nanonav.world.physics import N_ACTIONS, PhysicsParams, clamp_velocity
from nanonav.world.sensing import NO_SENSORS, KnownMap, SensedBodies, SensorSuite

FloatArray = NDArray[np.float64]

#: The registered learned navigators fly with the shield on.
SHIELD_DEFAULT = True


@dataclass(frozen=True)
class Lookahead:
    """The shield's prediction of one decision: ``interval`` steps of the action, then the
    fastest braking (``brake`` steps), at ``physics``; ``margin`` mm kept beyond half a step."""

    physics: PhysicsParams
    interval: int
    margin: float = 0.05

    @property
    def brake(self) -> int:
        return math.ceil(self.physics.v_max / self.physics.dv)

    @property
    def reach(self) -> float:
        """How far (mm) the look-ahead can take a robot: robots whose sensed clearance is
        beyond it need no check."""
        return (self.interval + self.brake) * self.physics.v_max * self.physics.dt + self.margin


def slack(look: Lookahead, known: KnownMap, idx: NDArray[np.integer], pos: FloatArray,
          vel: FloatArray, acts: NDArray[np.integer], drift: FloatArray | None = None,
          bodies: SensedBodies | None = None) -> FloatArray:
    """``(M, A)``: the smallest clearance to spare (mm) along each action's look-ahead (> 0:
    safe), for robots of flights ``idx`` at ``pos`` with velocity ``vel`` in a constant
    ``drift`` (mm/s; None: none), among the flights' known obstacles and walls and ``bodies``
    going on at their velocity (None: none)."""
    ph = look.physics
    drift = np.zeros((len(pos), 3)) if drift is None else drift
    bodies = bodies if bodies is not None else SensedBodies.none(len(pos))
    o = known.packed
    return _slack(np.asarray(idx, np.int64), np.ascontiguousarray(pos, np.float64),
                  np.ascontiguousarray(vel, np.float64), np.ascontiguousarray(acts, np.int64),
                  np.ascontiguousarray(drift, np.float64),
                  np.ascontiguousarray(bodies.centers, np.float64),
                  np.ascontiguousarray(bodies.radii, np.float64),
                  np.ascontiguousarray(bodies.velocity, np.float64),
                  o.centers, o.radii, o.box_min, o.box_max, known.sizes,
                  np.ascontiguousarray(ph.action_deltas()), look.interval, look.brake,
                  float(ph.v_max), float(ph.dv), float(ph.dt), float(look.margin))


def slack_reference(look: Lookahead, known: KnownMap, idx: NDArray[np.integer],
                    pos: FloatArray, vel: FloatArray, acts: NDArray[np.integer],
                    drift: FloatArray | None = None,
                    bodies: SensedBodies | None = None) -> FloatArray:
    """NumPy reference of :func:`slack` (the same values)."""
    ph = look.physics
    u = np.zeros((len(pos), 1, 3)) if drift is None else np.asarray(drift)[:, None, :]
    bodies = bodies if bodies is not None else SensedBodies.none(len(pos))
    v = np.repeat(vel[:, None, :], acts.shape[1], axis=1)
    p = np.repeat(pos[:, None, :], acts.shape[1], axis=1)
    delta = ph.action_deltas()[acts]
    out = np.full(acts.shape, np.inf)
    m, a = acts.shape
    for k in range(look.interval + look.brake):
        dv = delta if k < look.interval else -np.sign(v) * np.minimum(np.abs(v), ph.dv)
        v, _ = clamp_velocity(v + dv, ph.v_max)
        p = p + (v + u) * ph.dt
        need = 0.5 * np.linalg.norm(v, axis=-1) * ph.dt + look.margin
        d = np.empty((m, a))
        for i, f in enumerate(np.asarray(idx)):
            o = known.obstacles(int(f))
            if o.n_spheres or o.n_boxes:
                d[i] = obstacle_distance(p[i], o)
            else:
                d[i] = np.inf
            d[i] = np.minimum(d[i], wall_distance(p[i], known.sizes[f]))
        at = bodies.centers + bodies.velocity * ((k + 1) * ph.dt)  # (M, K, 3)
        gaps = surface_distance(p, at[:, None], bodies.radii[:, None])
        d = np.minimum(d, gaps.min(axis=-1, initial=np.inf))
        out = np.minimum(out, d - need)
    return out


@njit(cache=True)
def _slack(idx, pos, vel, acts, drift, m_centers, m_radii, m_vel, centers, radii, bmin, bmax,
           size, deltas, interval, brake, v_max, dv, dt,
           margin):  # pragma: no cover  (compiled; tested against the reference)
    m, a = acts.shape
    n_obs = radii.shape[1] + bmin.shape[1]
    out = np.full((m, a), np.inf)
    p = np.empty(3)
    v = np.empty(3)
    for i in range(m):
        si = idx[i]
        for k in range(a):
            act = acts[i, k]
            for ax in range(3):
                p[ax] = pos[i, ax]
                v[ax] = vel[i, ax]
            best = np.inf
            for step in range(interval + brake):
                for ax in range(3):
                    if step < interval:
                        v[ax] += deltas[act, ax]
                    else:  # brake: each axis towards zero by at most dv
                        v[ax] -= math.copysign(min(abs(v[ax]), dv), v[ax]) if v[ax] != 0.0 else 0.0
                v[0], v[1], v[2], _ = clamp_command(v[0], v[1], v[2], v_max)
                for ax in range(3):
                    p[ax] += (v[ax] + drift[i, ax]) * dt
                need = 0.5 * math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) * dt + margin
                d = np.inf
                for j in range(n_obs):
                    d = min(d, point_distance(p[0], p[1], p[2], j, si, centers, radii, bmin,
                                              bmax))
                d = min(d, wall_gap(p, size, si))
                t = (step + 1) * dt
                for j in range(m_radii.shape[1]):
                    d = min(d, surface_gap(p[0] - m_centers[i, j, 0] - m_vel[i, j, 0] * t,
                                           p[1] - m_centers[i, j, 1] - m_vel[i, j, 1] * t,
                                           p[2] - m_centers[i, j, 2] - m_vel[i, j, 2] * t,
                                           m_radii[i, j]))
                best = min(best, d - need)
            out[i, k] = best
    return out


@dataclass(frozen=True)
class Shield:
    """The filter (module docstring): picks ``decision.actions`` from its preferences, with
    ``margin`` mm kept beyond half a step. Counts the replaced choices per flight in
    ``decision.vetoed`` when the decision has one."""

    margin: float = 0.05
    name: str = "shield"
    senses: SensorSuite = NO_SENSORS

    def apply(self, decision: Decision) -> None:
        p = decision.percept
        look = Lookahead(decision.physics, decision.interval, self.margin)
        prefs = np.asarray(decision.prefs)
        actions = prefs.argmax(axis=1)
        decision.replaced = p.rows[:0]
        near = (np.arange(len(p.rows)) if decision.sensed is None
                else np.flatnonzero(np.asarray(decision.sensed) < look.reach))
        if len(near):
            actions = self._choose(decision, look, prefs, actions, near)
        decision.actions = actions.astype(np.int64)

    def _choose(self, decision: Decision, look: Lookahead, prefs: FloatArray,
                actions: NDArray[np.int64], near: NDArray[np.int64]) -> NDArray[np.int64]:
        p = decision.percept
        drift = (np.zeros_like(p.position) if decision.drift is None else decision.drift)
        bodies = (decision.bodies if decision.bodies is not None
                  else SensedBodies.none(len(p.rows)))
        ok = slack(look, p.known, p.rows[near], p.position[near], p.velocity[near],
                   actions[near][:, None], drift[near], bodies.take(near))[:, 0] > 0.0
        bad = np.flatnonzero(~ok)
        if len(bad) == 0:
            return actions
        b = near[bad]  # preferred action unsafe: look at all 27
        all_a = np.broadcast_to(np.arange(N_ACTIONS), (len(b), N_ACTIONS))
        spare = slack(look, p.known, p.rows[b], p.position[b], p.velocity[b], all_a, drift[b],
                      bodies.take(b))
        safe = spare > 0.0
        # The best safe action by preference; with none safe, the one farthest from harm.
        pick = np.where(safe.any(axis=1), np.where(safe, prefs[b], -np.inf).argmax(axis=1),
                        spare.argmax(axis=1))
        actions[b] = pick
        decision.replaced = p.rows[b]
        return actions

