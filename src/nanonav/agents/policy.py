"""A trained Q-network as a closed-loop navigator: observe the percept, evaluate the network
once for the batch, pass the decision through the action filters.

Planning a scene *is* flying it: the greedy policy decides in the one flight loop
(:func:`nanonav.planners.flight.fly`), observing exactly what the env it was trained in
observes (the same :class:`~nanonav.env.config.EnvConfig`, rebuilt from the checkpoint's
settings, computed from the robots' :class:`~nanonav.world.sensing.Percept` by the env's own
:class:`~nanonav.env.core.Observer`), until the episode ends; the flight is both the plan and
its execution. The Q-values then pass through the navigator's action filters
(:mod:`nanonav.agents.filters`: anticipation, the goal or route tie-break, the swarm rules,
the shield), which its registration combines. ``planning_time_s`` is the time spent choosing
actions (perceiving, the observation, the network and the filters), shared equally by the
scenes of a batch.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from nanonav.agents.checkpoints import CheckpointError, load_checkpoint
from nanonav.agents.filters import (
    ActionFilter,
    Anticipation,
    Decision,
    GoalTieBreak,
    KeepRight,
    RouteTieBreak,
    Shield,
)
from nanonav.agents.models import check_fits, resolve_checkpoint
from nanonav.agents.navigators import LEARNED_KNOWLEDGE
from nanonav.agents.networks import DQNNet, NetworkConfig, build_network
from nanonav.agents.settings import EnvSettings, layout_from_json, policy_layout
from nanonav.env.core import Observer
from nanonav.env.observations import guidance_values, observation_layout
from nanonav.world.costfield import RowFields
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene
from nanonav.world.sensing import Percept, Sensing, SensorSuite


class LearnedPlanner:
    """A greedy Q-network policy flying the robot closed-loop.

    Args:
        name: registry name reported in results (``dqn`` / ``idqn``).
        network: the trained Q-network.
        env: the environment settings it was trained with.
        physics: the physics to fly under (default: the defaults it was trained with).
        gamma: the learner's discount (only used to rebuild the env's reward).
        threads: torch threads while planning (None: leave torch's setting). One is fastest
            here: these networks are small and the cores are shared with the simulator.
        shield: end the decision with the collision shield
            (:mod:`nanonav.agents.filters.shield`).
        anticipate: the tie-break's and the shield's predictions add the flow the robot
            measures, and the shield keeps clear of what it senses moving
            (:mod:`nanonav.agents.filters.anticipation`).
        tolerance: near-greedy tie-break (reward units; 0: plain argmax): among the actions
            within ``tolerance`` of the best Q-value, the one ending its decision lowest on
            the cost to go (a guided policy: :mod:`~nanonav.agents.filters.route`, with the
            swarm rules of :mod:`~nanonav.agents.filters.swarm`), else nearest the goal
            (:mod:`~nanonav.agents.filters.goal`).

    The flags choose the policy's action filters (:meth:`filters`), in this order:
    anticipation, the tie-break(s), the shield.
    """

    closed_loop = True
    knowledge = LEARNED_KNOWLEDGE

    def __init__(self, name: str, network: torch.nn.Module, env: EnvSettings, *,
                 physics: PhysicsParams | None = None,
                 gamma: float = 0.99, threads: int | None = 1, shield: bool = False,
                 tolerance: float = 0.0, anticipate: bool = False) -> None:
        if not (math.isfinite(tolerance) and tolerance >= 0.0):
            raise ValueError(f"tolerance: must be a finite number >= 0 (Q units), got {tolerance}")
        self.name = name
        self.tolerance = float(tolerance)
        self.anticipate = anticipate
        self.threads = threads
        self.shield = shield
        self.network = network.eval()
        self.env_settings = env
        self.physics = physics or PhysicsParams()
        self.gamma = gamma

    @staticmethod
    def from_checkpoint(spec: str | os.PathLike[str], *, name: str | None = None,
                        physics: PhysicsParams | None = None,
                        shield: bool = False, tolerance: float = 0.0,
                        anticipate: bool = False) -> LearnedPlanner:
        """Load a model (``model.pt`` or a training ``checkpoint.pt``) or a shipped name. The
        file's network must load strictly (every key and shape) and observe what its settings
        observe; under a registered ``name`` it must be the network that navigator flies
        (:data:`~nanonav.agents.models.NEEDS`), whatever the file's label says."""
        path = resolve_checkpoint(spec)
        ck = load_checkpoint(path)
        try:
            cfg = ck.config
            net_cfg = NetworkConfig(**{k: tuple(v) if isinstance(v, list) else v
                                       for k, v in cfg["network"].items()})
            env = EnvSettings.from_dict(cfg["env"])
            layout = layout_from_json(cfg["layout"])
            network = build_network(net_cfg, int(cfg["obs_dim"]), layout)
            network.load_state_dict(ck.model)  # strict: every key and shape of that network
            made = env.env_config(float(cfg.get("gamma", 0.99)))
            observed = observation_layout(made.observation, made.obs_config)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            first = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
            raise CheckpointError(f"checkpoint {str(path)!r}: does not describe a usable "
                                  f"agent ({first})") from None
        arch = "dqn" if isinstance(network, DQNNet) else "idqn"
        if (layout != policy_layout(observed, env.drop)
                or int(cfg["obs_dim"]) != max(sl.stop for sl in observed.values())):
            raise CheckpointError(f"checkpoint {str(path)!r}: its network's observation layout "
                                  "is not the one its env settings observe (an edited or "
                                  "damaged file; use the model.pt its training run wrote)")
        if name is not None:
            check_fits(path, name, arch, layout, env.observation)
        return LearnedPlanner(name or arch, network, env,
                              physics=physics, gamma=float(cfg.get("gamma", 0.99)),
                              shield=shield, tolerance=tolerance,
                              anticipate=anticipate)

    def filters(self, guided: bool) -> tuple[ActionFilter, ...]:
        """The action filters its flags choose (``guided``: the network reads the cost to go,
        so the tie-break follows the route and the swarm rules apply)."""
        chain: list[ActionFilter] = []
        if self.anticipate:
            chain.append(Anticipation())
        if self.tolerance > 0.0:
            if guided:
                chain += [RouteTieBreak(self.tolerance), KeepRight(self.tolerance)]
            else:
                chain.append(GoalTieBreak(self.tolerance))
        if self.shield:
            chain.append(Shield())
        return tuple(chain)

    @property
    def sensing_range_mm(self) -> float:
        """The reach of the sensors the network was trained with, mm."""
        return float(self.env_settings.obs_config.sensing_range_mm)

    def refuses_sensing(self, sensing: Sensing) -> str | None:
        """Why it cannot fly with ``sensing``: its observation reads range sensors of the
        reach it was trained with, and no other (None: it can)."""
        if sensing.range_mm == self.sensing_range_mm:
            return None
        return (f"{self.name} was trained with {self.sensing_range_mm:g} mm sensors, was given "
                f"{sensing.range_mm:g} mm (fly it at --sense-range {self.sensing_range_mm:g})")

    def controller(self, known: Sequence[Scene], *, physics: PhysicsParams,
                   sensing: Sensing) -> LearnedController:
        """The policy deciding for a batch of flights under ``physics`` (the flight loop's
        simulator is built with this model's decision interval)."""
        return LearnedController(self, known, physics, sensing)


class LearnedController:
    """A trained policy deciding for a batch of robots: observe the percept (the env's
    observation), evaluate the Q-network once for the batch, then the action filters.

    A guided policy (``guidance`` in its observation) reads the cost to go over what it knows:
    the obstacle map at ``full`` and ``map``; at ``local``, the obstacles sensed so far, its
    field rebuilt whenever the known scene grows. Every flood is timed with the decisions, as
    the rest of the observation is (the first at the first decision)."""

    timed = True

    def __init__(self, navigator: LearnedPlanner, known: Sequence[Scene],
                 physics: PhysicsParams, sensing: Sensing) -> None:
        settings = navigator.env_settings
        self.navigator = navigator
        self.physics = physics
        self.sensing = sensing
        self.config = settings.env_config(navigator.gamma, physics)
        self.decision_interval = self.config.decision_interval
        self.observer = Observer(self.config.observation, self.config.obs_config)
        layout = self.observer.layout
        self._d_obs = layout["d_obs"].start if "d_obs" in layout else None
        self.guided = "guidance" in layout
        self.filters = navigator.filters(self.guided)
        self.senses = _union(self.observer.senses, *(f.senses for f in self.filters))
        self.vetoed = np.zeros(len(known), dtype=np.int64)  # per flight
        self.fields: RowFields | None = None  # flooded at the first decision, inside the timing
        self._known = list(known)
        self._starts = np.stack([sc.start_array for sc in known]) if known else np.zeros((0, 3))

    def _take_in(self, percept: Percept) -> None:
        """Where a robot's known scene grew (``local``), its cost field is flooded again."""
        grown = [r for r in percept.rows.tolist()
                 if percept.known.scenes[r] is not self._known[r]]
        for r in grown:
            self._known[r] = percept.known.scenes[r]
        if grown and self.fields is not None:
            self.fields.assign(np.array(grown), [self._known[r] for r in grown])

    def _guidance(self, percept: Percept) -> NDArray[np.float64] | None:
        """The rows' ``guidance`` group over what each robot knows now."""
        if not self.guided:
            return None
        if self.fields is None:
            self.fields = RowFields(len(self._known))
            self.fields.assign(np.arange(len(self._known)), self._known, self._starts)
        rows, pos = percept.rows, percept.position
        cost, direction = self.fields.read(rows, pos)
        return guidance_values(cost, direction, self.fields.start_cost[rows], pos, percept.goal)

    def observe(self, percept: Percept) -> NDArray[np.float32]:
        """The network's input for ``percept``: the observation its training env gives, over
        what the robots know now (a grown known scene floods its cost field again)."""
        self._take_in(percept)
        return self.observer.percept(percept, self.physics.v_max, self._guidance(percept))

    def act(self, percept: Percept) -> NDArray[np.int64]:
        nav = self.navigator
        obs = self.observe(percept)
        with torch.inference_mode(), _threads(nav.threads):
            q = nav.network(torch.as_tensor(obs)).numpy()
        reach = self.sensing.range_mm
        sensed = (obs[:, self._d_obs].astype(np.float64) * reach
                  if self._d_obs is not None else None)
        decision = Decision(percept, obs, self.observer.layout, q, self.physics,
                            self.decision_interval, reach, fields=self.fields, sensed=sensed)
        for f in self.filters:
            f.apply(decision)
        if decision.replaced is not None:
            self.vetoed[decision.replaced] += 1
        if decision.actions is not None:
            return decision.actions
        return np.asarray(decision.prefs).argmax(axis=1).astype(np.int64)

    def info(self, k: int) -> dict[str, Any]:
        if not any(isinstance(f, Shield) for f in self.filters):
            return {}
        return {"shield_vetoes": int(self.vetoed[k])}


def _union(*suites: SensorSuite) -> SensorSuite:
    """The sensors any of ``suites`` asks for (the first readings spec that is set)."""
    readings = next((s.readings for s in suites if s.readings is not None), None)
    return SensorSuite(drift=any(s.drift for s in suites), movers=any(s.movers for s in suites),
                       robots=any(s.robots for s in suites),
                       robot_drift=any(s.robot_drift for s in suites), readings=readings)


@contextmanager
def _threads(n: int | None) -> Iterator[None]:
    """Run with ``n`` torch intra-op threads, restoring the previous setting afterwards."""
    if n is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)
