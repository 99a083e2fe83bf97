"""``greedy``: the k-step look-ahead greedy policy, the baseline beside every learned planner.

At each physics step the robot tries all 27 actions at once. For each it takes the next
velocity (clipped to the drive limit as the physics does) and checks the constant-velocity
continuation of ``horizon`` steps from the current position with the exact segment test: the
continuation is *safe* when it stays more than ``margin`` (default ``d_safe``) from every
obstacle and wall (up to where it passes through the goal, if it does); the continuation moves
at the ground velocity, the command plus the flow the robot measures where it is (its percept's
drift), so a current that would carry it into an obstacle counts. Then, in order:

1. *approach*: among the safe actions whose continuation comes closer to the goal than the
   robot is now, take the one that passes closest to it;
2. *slide*: if no safe action gets closer (an obstacle faces the robot), keep moving with the
   least change of velocity among the safe moving actions (ties: the continuation that ends
   closest to the goal), so the robot slides along a face instead of stalling in front of it;
3. *stay*: if no safe action moves, take the safe one that ends closest to the goal;
4. *fallback*: if no action is safe, take the safest (largest continuation clearance) among
   those whose next step does not collide.

Without step 2 (``slide=False``) a head-on flat face is a local minimum of the goal distance
and the textbook greedy stops in front of it; with it, the robot still has no memory and no
map, so a concave pocket (it slides round the pocket's bottom forever) or a maze defeats it.

It is a closed-loop navigator: its controller decides at every physics step of the one flight
loop (:func:`nanonav.planners.flight.fly`), under the same physics, noise, energy budget and
step limit as every other navigator, and its flight is measured exactly like theirs. It uses
only the scene's geometry near the robot (within its look-ahead, inside the sensing range),
no global map, so it may fly at every knowledge level, and it fails where local decisions
fail: it flies into concave pockets and stays at their bottom until the step limit
(``timeout``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanonav.planners.paths import ClearanceChecker
from nanonav.planners.registry import NavigatorInfo, registered
from nanonav.world.knowledge import LEVELS
from nanonav.world.physics import PhysicsParams, candidate_velocities
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Percept, Sensing, SensorSuite
from nanonav.world.validate import check_settings, flag, real, whole

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GreedyConfig:
    """Settings of the greedy look-ahead policy.

    Attributes:
        horizon: k, physics steps of constant-velocity continuation checked per action.
        margin_mm: clearance (mm) a continuation must keep to count as safe; ``None`` uses the
            physics' ``d_safe``.
        slide: when no safe action gets closer to the goal, keep moving with the least change
            of velocity (True) instead of taking the action that ends closest to the goal,
            which usually means stopping (False: the textbook greedy, which also stalls in
            front of any flat face it meets head-on).
        allow_infeasible: also try actions whose velocity exceeds the drive limit (the physics
            clips them and counts them against the feasible fraction). Off, as for the tracking
            controller: the policy never asks the drive for more than it can give.
    """

    horizon: int = whole(10, low=1)
    margin_mm: float | None = real(None, low=0.0, optional=True)
    slide: bool = flag(True)
    allow_infeasible: bool = flag(False)

    def __post_init__(self) -> None:
        check_settings(self)


#: How the policy chose an action (counted in ``PlanResult.info["modes"]``).
MODES = ("approach", "slide", "stay", "fallback")


class _Candidates(NamedTuple):
    """The 27 candidate actions evaluated at one decision (arrays over actions)."""

    velocity: FloatArray  # next velocity, clipped to v_max, (27, 3)
    usable: NDArray[np.bool_]  # within the drive limit (or infeasible actions allowed)
    goal_gap: FloatArray  # closest approach of the continuation to the goal, mm
    end_gap: FloatArray  # distance from the continuation's end to the goal, mm
    horizon_gap: FloatArray  # clearance of the continuation, mm
    step_gap: FloatArray  # clearance of the next physics step alone, mm


@dataclass
class GreedyPlanner:
    """The k-step look-ahead greedy policy as a closed-loop planner (see the module docstring).

    Attributes:
        config: the policy's settings.
        physics: the physics it flies under (the same as the executor's by default).
    """

    config: GreedyConfig = field(default_factory=GreedyConfig)
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    name: str = "greedy"
    closed_loop: bool = True
    knowledge: tuple[str, ...] = LEVELS  # it reads only what is near the robot

    @property
    def margin(self) -> float:
        """Clearance (mm) a continuation must keep to be safe."""
        return self.physics.d_safe if self.config.margin_mm is None else self.config.margin_mm

    def evaluate(
        self,
        position: FloatArray,
        velocity: FloatArray,
        goal: FloatArray,
        checker: ClearanceChecker,
        drift: FloatArray | None = None,
    ) -> _Candidates:
        """All 27 actions at once: next velocity, continuation and clearances (exact tests).
        ``drift``: the flow the robot measures where it is (mm/s), which carries every
        continuation alike (None: still water)."""
        cfg, params = self.config, self.physics
        v, feasible = candidate_velocities(velocity, params)
        p = np.broadcast_to(position, v.shape)
        ground = v if drift is None else v + drift  # what the robot's ground velocity would be
        reach = ground * (cfg.horizon * params.dt)  # each continuation's displacement
        # Closest approach of each continuation to the goal; past the goal nothing matters.
        rr = np.einsum("ak,ak->a", reach, reach)
        t = np.clip((goal - position) @ reach.T / np.where(rr > 0, rr, 1.0), 0.0, 1.0)
        closest = p + t[:, None] * reach
        goal_gap = np.linalg.norm(closest - goal, axis=-1)
        ends = np.where((goal_gap < params.goal_radius)[:, None], closest, p + reach)
        # One exact clearance test (obstacles and walls) for the 27 continuations and the 27
        # next steps together.
        gap = checker.segment_clearance(np.vstack([p, p]),
                                        np.vstack([ends, p + ground * params.dt]))
        return _Candidates(
            velocity=v,
            usable=feasible | cfg.allow_infeasible,
            goal_gap=goal_gap,
            end_gap=np.linalg.norm(ends - goal, axis=-1),
            horizon_gap=gap[: len(v)],
            step_gap=gap[len(v) :],
        )

    def choose(self, c: _Candidates, position: FloatArray, velocity: FloatArray,
               goal: FloatArray) -> tuple[int, str]:
        """The action for one robot at ``position`` with ``velocity`` given its candidates
        ``c`` (:meth:`evaluate`), and the mode that chose it (one of :data:`MODES`)."""
        safe = c.usable & (c.horizon_gap > self.margin)
        if safe.any():
            here = float(np.linalg.norm(goal - position))
            approach = safe & (c.goal_gap < here - 1e-9)
            if approach.any():  # the safe continuation that passes closest to the goal
                return int(np.argmin(np.where(approach, c.goal_gap, np.inf))), "approach"
            moving = safe & (np.linalg.norm(c.velocity, axis=-1) > 1e-12)
            if self.config.slide and moving.any():
                # Blocked: keep moving with the least change of velocity, least retreat first.
                change = np.round(np.linalg.norm(c.velocity - velocity, axis=-1), 9)
                order = np.lexsort((c.end_gap, np.where(moving, change, np.inf)))
                return int(order[0]), "slide"
            return int(np.argmin(np.where(safe, c.end_gap, np.inf))), "stay"
        # Fallback: the safest continuation among next steps that do not collide.
        params = self.physics
        step_ok = c.usable & (c.step_gap > 6.0 * params.noise_std + 1e-6)
        if step_ok.any():
            return int(np.argmax(np.where(step_ok, c.horizon_gap, -np.inf))), "fallback"
        return int(np.argmax(np.where(c.usable, c.step_gap, -np.inf))), "fallback"

    def controller(self, known: Sequence[Scene], *, physics: PhysicsParams,
                   sensing: Sensing) -> GreedyController:
        """The policy for a batch of flights under ``physics`` (for the flight loop)."""
        return GreedyController(replace(self, physics=physics), known)


class GreedyController:
    """:class:`GreedyPlanner` deciding for a batch of robots, one physics step at a time. Its
    look-ahead (``horizon`` steps, 10 mm at v_max) tests what the robot knows (the map, or at
    ``local`` the obstacles sensed so far; within the look-ahead only) and carries each
    continuation with the drift the robot measures."""

    decision_interval = 1
    timed = True
    senses = SensorSuite(drift=True)

    def __init__(self, policy: GreedyPlanner, known: Sequence[Scene]) -> None:
        self.policy = policy
        self.known = list(known)
        self.checkers = [ClearanceChecker(sc, policy.margin) for sc in known]  # per flight
        self.modes = [dict.fromkeys(MODES, 0) for _ in known]

    def act(self, percept: Percept) -> NDArray[np.int64]:
        actions = np.empty(len(percept.rows), dtype=np.int64)
        for k, i in enumerate(percept.rows):
            scene = percept.known.scenes[i]
            if scene is not self.known[i]:  # something new came into range (local)
                self.known[i] = scene
                self.checkers[i] = ClearanceChecker(scene, self.policy.margin)
            drift = None if percept.drift is None else percept.drift[k]
            pos, vel, goal = percept.position[k], percept.velocity[k], percept.goal[k]
            cand = self.policy.evaluate(pos, vel, goal, self.checkers[i], drift)
            actions[k], mode = self.policy.choose(cand, pos, vel, goal)
            self.modes[i][mode] += 1
        return actions

    def info(self, k: int) -> dict[str, Any]:
        cfg = self.policy.config
        return {"horizon": cfg.horizon, "margin_mm": self.policy.margin, "slide": cfg.slide,
                "modes": dict(self.modes[k])}


@registered(NavigatorInfo(
    "greedy", "closed-loop", "Greedy", GreedyPlanner.knowledge,
    "the k-step look-ahead greedy policy, on what its level knows near the robot"))
def make_greedy(
    *,
    horizon: int = 10,
    margin_mm: float | None = None,
    slide: bool = True,
    allow_infeasible: bool = False,
    physics: PhysicsParams | None = None,
) -> GreedyPlanner:
    """Registry factory: ``make_planner("greedy", horizon=10)`` (keywords as in
    :class:`GreedyConfig`, plus the ``physics`` to fly under)."""
    config = GreedyConfig(
        horizon=horizon, margin_mm=margin_mm, slide=slide, allow_infeasible=allow_infeasible
    )
    return GreedyPlanner(config, physics if physics is not None else PhysicsParams())
