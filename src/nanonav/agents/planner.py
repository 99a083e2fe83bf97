"""A trained agent as a registered navigator: ``dqn`` and ``idqn`` in the planner registry.

Planning a scene *is* flying it: the greedy policy decides in the one flight loop
(:func:`nanonav.planners.flight.fly`), observing exactly what the env it was trained in
observes (the same :class:`~nanonav.env.config.EnvConfig`, rebuilt from the checkpoint's
settings), until the episode ends; the flight is both the plan and its execution. A batch of
scenes flies at once, so the network runs once per decision for all of them.

The registered planners fly with the collision shield and the near-greedy goal tie-break of
:mod:`nanonav.agents.acting` (``make_planner("idqn", shield=False, tolerance=0)`` gives the
bare greedy policy). ``planning_time_s`` is the time spent choosing actions (observation,
network inference, the tie-break and the shield), shared equally by the scenes of a batch.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from numpy.typing import NDArray

from nanonav.agents.acting import (
    ROUTE_TOLERANCE,
    SHIELD_DEFAULT,
    TOLERANCE_DEFAULT,
    Shield,
    displacement_after,
    prefer_goal,
    prefer_route,
)
from nanonav.agents.checkpoints import CheckpointError, load_checkpoint
from nanonav.agents.networks import DQNNet, NetworkConfig, build_network
from nanonav.agents.settings import EnvSettings, layout_from_json, policy_layout
from nanonav.env.core import Observer
from nanonav.env.observations import MOVER_TOKEN, guidance_values, observation_layout
from nanonav.planners.api import register_planner
from nanonav.planners.orca import right_of
from nanonav.world.costfield import RowFields
from nanonav.world.knowledge import View
from nanonav.world.physics import PhysicsParams
from nanonav.world.simulator import SensedMovers, Simulator

SHIPPED = ("dqn", "idqn")
#: The faithful runs of the ``paper`` training preset (issue 16), shipped beside them and
#: flown as the paper flies its agents: the greedy policy alone (no shield, no goal tie-break;
#: both read the goal, which the paper's state does not carry).
PAPER_MODELS = ("dqn-paper", "idqn-paper")
#: The guided navigators (issue 13, the ``guided`` preset): IDQN and DQN networks that read the
#: cost to go over what they know (``guidance``) and were trained across conditions. Flown
#: with the shield and the route tie-break (:func:`~nanonav.agents.acting.prefer_route`:
#: among near-greedy actions the one ending lowest on the cost to go, while no mover is in
#: sensing range), both predicting the robot's motion with the drift it measures and the
#: shield the sensed movers' (``anticipate``); ``make_planner("gidqn", shield=False,
#: tolerance=0)`` is the bare network.
GUIDED = {"gidqn": "idqn", "gdqn": "dqn"}
#: Added to the combined radius of two robots when the anticipating shield keeps one clear of
#: the other, mm: a swarm-mate decides too, so its constant-velocity forecast is looser than
#: a mover's (chosen on validation swarms; docs/design.md).
ROBOT_MARGIN_MM = 1.5
#: How far ahead (s) the swarm rules look for a close course with a swarm-mate (the horizon
#: of orca's velocity obstacles).
CONFLICT_HORIZON_S = 10.0
#: How head-on a pair must be for the keep-right rule: the cosine between their closing
#: velocity and their line of centres above this.
HEAD_ON_COS = 0.98
#: The route tie-break stands aside while a swarm-mate's closest approach within the horizon
#: is under the shield's combined radius plus this, mm: standing aside whenever a robot is
#: sensed made swarms fly far beyond their A* paths, only on collision courses lost robots
#: (chosen on validation swarms; docs/design.md).
ROUTE_CLEARANCE_MM = 6.0
#: The decentralised swarm navigator (issue 14, the ``swarm`` preset): ``gidqn`` fine-tuned on
#: swarms with the other robots within sensing range as tokens (``robots``); every robot runs
#: the same network on its own observation. Flown like ``gidqn``, its shield also keeping
#: clear of the sensed robots going on at their velocity.
SWARM_MODELS = {"sgidqn": "idqn"}


#: What each registered navigator flies, whatever a checkpoint's ``algo`` label says: the type
#: of the network its weights load into (strictly: every key and shape), the observation
#: groups that network must read, and for the paper's faithful runs the paper's observation.
NEEDS: dict[str, tuple[str, tuple[str, ...], str | None]] = {
    "dqn": ("dqn", (), None), "idqn": ("idqn", (), None),
    "dqn-paper": ("dqn", (), "paper"), "idqn-paper": ("idqn", (), "paper"),
    "gdqn": ("dqn", ("guidance",), None), "gidqn": ("idqn", ("guidance",), None),
    "sgidqn": ("idqn", ("guidance", "robots"), None),
}


def _check_fits(path: Path, name: str, arch: str, layout: dict[str, slice],
                observation: str) -> None:
    """Refuse a checkpoint whose network is not what navigator ``name`` flies (:data:`NEEDS`):
    results must never carry one network under another's name."""
    if name not in NEEDS:
        return

    def fits(n: str) -> bool:
        want, groups, obs = NEEDS[n]
        return want == arch and set(groups) <= set(layout) and obs in (None, observation)

    if fits(name):
        return
    want, groups, obs = NEEDS[name]
    lacks = [g for g in groups if g not in layout]
    held = " and".join(([f" that reads no {' or '.join(lacks)} group"] if lacks else [])
                       + ([f" of the {observation!r} observation"]
                          if obs not in (None, observation) else []))
    needs = (f" that reads {' and '.join(groups)}" if groups else "") + (
        f" of the {obs!r} observation" if obs else "")
    others = [n for n in NEEDS if fits(n)]
    fly = f"fly it with --planner {' or '.join(others)}, or " if others else ""
    raise CheckpointError(f"checkpoint {str(path)!r}: holds {_a(arch)} {arch} network{held}; "
                          f"{name} flies {_a(want)} {want} network{needs} ({fly}give "
                          f"{_a(name)} {name} checkpoint)")


def _a(name: str) -> str:
    """The article before a navigator's name read out letter by letter (an idqn, a dqn)."""
    return "an" if name[:1] in ("i", "s") else "a"


def shipped_model(name: str) -> Path:
    """Path of a model shipped in ``nanonav/models`` (``dqn``, ``idqn``, ``gidqn`` ...)."""
    return Path(str(resources.files("nanonav").joinpath("models", f"{name}.pt")))


def resolve_checkpoint(spec: str | os.PathLike[str]) -> Path:
    """A checkpoint path, or the shipped model of that name (``dqn``, ``idqn``, ``dqn-paper``,
    ``idqn-paper``, ``gidqn``, ``gdqn``, ``sgidqn``)."""
    if str(spec) in (*SHIPPED, *PAPER_MODELS, *GUIDED, *SWARM_MODELS) and not Path(spec).exists():
        path = shipped_model(str(spec))
        if not path.is_file():
            algo, _, preset = str(spec).partition("-")
            if str(spec) in GUIDED:
                algo, preset = GUIDED[str(spec)], "guided"
            if str(spec) in SWARM_MODELS:
                algo, preset = SWARM_MODELS[str(spec)], "swarm"
            how = f"--algo {algo}" + (f" --preset {preset}" if preset else "")
            raise CheckpointError(f"checkpoint: no shipped {spec!r} model in this install "
                                  f"(train one with `nanonav train {how}`)")
        return path
    return Path(spec)


class LearnedPlanner:
    """A greedy Q-network policy flying the robot closed-loop.

    Args:
        name: registry name reported in results (``dqn`` / ``idqn``).
        network: the trained Q-network.
        env: the environment settings it was trained with.
        physics: the physics to fly under (default: the defaults it was trained with).
        max_batch: scenes flown at once by :meth:`plan_many`.
        gamma: the learner's discount (only used to rebuild the env's reward).
        threads: torch threads while planning (None: leave torch's setting). One is fastest
            here: these networks are small and the cores are shared with the simulator.
        shield: veto actions after which the robot could not avoid a collision (see
            :class:`~nanonav.agents.acting.Shield`); the policy's own choice among the
            remaining ones.
        anticipate: the tie-break's and the shield's predictions add the flow the robot
            measures where it is (``Simulator.flow_at``: a drift it can feel), and the shield
            moves the movers the robot senses on at their sensed velocity.
        tolerance: near-greedy tie-break (reward units; 0: plain argmax): among the
            actions within ``tolerance`` of the best Q-value, the one ending its decision
            lowest on the cost to go (a guided policy, while no mover is sensed), else
            nearest the goal (see :mod:`nanonav.agents.acting`).
    """

    closed_loop = True
    #: The policy reads only its own state and range sensors (the shield: what a perfect
    #: range sensor reports), so it may fly at every level.
    knowledge = ("full", "map", "local")

    def __init__(self, name: str, network: torch.nn.Module, env: EnvSettings, *,
                 physics: PhysicsParams | None = None, max_batch: int = 256,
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
        self.max_batch = max_batch
        self.gamma = gamma

    @staticmethod
    def from_checkpoint(spec: str | os.PathLike[str], *, name: str | None = None,
                        physics: PhysicsParams | None = None,
                        shield: bool = False, tolerance: float = 0.0,
                        anticipate: bool = False) -> LearnedPlanner:
        """Load a model (``model.pt`` or a training ``checkpoint.pt``) or a shipped name."""
        path = resolve_checkpoint(spec)
        ck = load_checkpoint(path)
        try:
            cfg = ck.config
            net_cfg = NetworkConfig(**{k: tuple(v) if isinstance(v, list) else v
                                       for k, v in cfg["network"].items()})
            env = EnvSettings(**cfg["env"])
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
            _check_fits(path, name, arch, layout, env.observation)
        return LearnedPlanner(name or arch, network, env,
                              physics=physics, gamma=float(cfg.get("gamma", 0.99)),
                              shield=shield, tolerance=tolerance,
                              anticipate=anticipate)

    def controller(self, views: Sequence[View], *, physics: PhysicsParams) -> LearnedController:
        """The policy deciding for a batch of flights under ``physics`` (the flight loop's
        simulator is built with this model's sensing range and decision interval). The
        policy reads its range sensors; the shield reads the view's map within its look-ahead
        (about 9 mm, inside the sensing range)."""
        return LearnedController(self, views, physics)


class LearnedController:
    """A trained policy deciding for a batch of robots: observe (the env's observation, from
    the simulator), evaluate the Q-network once for the batch, then the tie-break and the
    shield when they are on.

    A guided policy (``guidance`` in its observation) reads the cost to go over what its
    view knows: the obstacle map at ``full`` and ``map``; at ``local``, the obstacles sensed so
    far, its field rebuilt whenever the sensed scene grows. Every flood is timed with the
    decisions, as the rest of the observation is (the first at the first decision)."""

    timed = True

    def __init__(self, navigator: LearnedPlanner, views: Sequence[View],
                 physics: PhysicsParams) -> None:
        scenes = [v.scene for v in views]
        settings = navigator.env_settings
        self.navigator = navigator
        self.physics = physics
        self.config = settings.env_config(navigator.gamma, physics)
        self.decision_interval = self.config.decision_interval
        self.sensing_range_mm = float(settings.sensing_range_mm)
        self.observer = Observer(self.config.observation, self.config.obs_config)
        layout = self.observer.layout
        self._d_obs = layout["d_obs"].start if "d_obs" in layout else None
        self.shield = (Shield(scenes, physics, self.decision_interval, self.sensing_range_mm)
                       if navigator.shield else None)
        self.vetoed = np.zeros(len(scenes), dtype=np.int64)  # per flight
        self.views = list(views)
        self.local = any(v.level == "local" for v in self.views)
        self.anticipate = navigator.anticipate
        self.guided = "guidance" in layout
        self.fields: RowFields | None = None  # flooded at the first decision, inside the timing
        self._known = list(scenes)

    def _sense(self, sim: Simulator, rows: NDArray[np.int64]) -> None:
        """At ``local``: take in what each robot's sensors see now; where a robot's known
        scene grew, its cost field is flooded again and the shield reads the new obstacles
        (its look-ahead lies inside the sensing range, so that is all it needs)."""
        if not self.local:
            return
        grown = []
        for k, r in enumerate(rows.tolist()):
            seen = self.views[r].sense(sim.pos[rows[k]])
            if seen is not self._known[r]:
                self._known[r] = seen
                grown.append(r)
        if not grown:
            return
        if self.fields is not None:
            self.fields.assign(np.array(grown), [self._known[r] for r in grown])
        if self.shield is not None:
            self.shield = Shield(self._known, self.physics, self.decision_interval,
                                 self.sensing_range_mm)

    def _guidance(self, sim: Simulator, rows: NDArray[np.int64]) -> NDArray[np.float64] | None:
        """The rows' ``guidance`` group over what each view knows now."""
        if not self.guided:
            return None
        if self.fields is None:
            self.fields = RowFields(len(self.views))
            every = np.arange(len(self.views))
            self.fields.assign(every, self._known, np.stack([v.scene.start_array
                                                             for v in self.views]))
        pos, goal = sim.pos[rows], sim.goal[rows]
        cost, direction = self.fields.read(rows, pos)
        return guidance_values(cost, direction, self.fields.start_cost[rows], pos, goal)

    def _mover_seen(self, obs: NDArray[np.float32]) -> NDArray[np.bool_]:
        """Per robot: whether a mover token of its observation is present."""
        sl = self.observer.layout.get("movers")
        if sl is None:
            return np.zeros(len(obs), dtype=bool)
        return (obs[:, sl][:, MOVER_TOKEN - 1::MOVER_TOKEN] > 0.5).any(axis=1)

    def _encounters(self, sim: Simulator, rows: NDArray[np.int64], pos: NDArray[np.float64],
                    vel: NDArray[np.float64]) -> Encounters | None:
        """Each robot's swarm-mates within sensing range and their closest approach at the
        current velocities within :data:`CONFLICT_HORIZON_S` (None: no swarm robot here)."""
        if not (sim.group[rows] >= 0).any():
            return None
        others = sim.sensed_robots(rows).within(pos, self.sensing_range_mm)
        if others.radii.shape[1] == 0:
            return None
        rel = others.centers - pos[:, None, :]
        dv = others.velocity - vel[:, None, :]
        speed2 = np.einsum("mkd,mkd->mk", dv, dv)
        t = np.clip(-np.einsum("mkd,mkd->mk", rel, dv) / np.maximum(speed2, 1e-12), 0.0,
                    CONFLICT_HORIZON_S)
        miss = np.linalg.norm(rel + dv * t[..., None], axis=2)
        facing = -np.einsum("mkd,mkd->mk", rel, dv) > HEAD_ON_COS * np.sqrt(
            speed2 * np.einsum("mkd,mkd->mk", rel, rel))
        contact = np.where(others.radii > 0, others.radii
                           + sim.slots.robot_radius[sim.slot[rows]][:, None], 0.0)
        return Encounters(others.radii > 0, rel, t, miss, contact, facing)

    def _keep_right(self, enc: Encounters, moves: NDArray[np.float64],
                    q: NDArray[np.floating]) -> NDArray[np.floating]:
        """In a swarm, the tie-break's other rule, which breaks the mirror symmetry of a pair:
        a robot head-on with a swarm-mate (closing along their line of centres to within
        :data:`HEAD_ON_COS`, their bodies touching inside :data:`CONFLICT_HORIZON_S` at their
        current velocities) that senses no other robot passes it on the right (``right_of``
        their relative position, odd in it): among the actions within the tolerance of the
        best Q, the one whose decision ``moves`` (``(M, 27, 3)`` mm) goes furthest that way.
        Mirror images of each other, the two would otherwise dodge to the same side and meet
        again. With more robots near, the others break the symmetry; applied there too, it
        brought fewer 128-robot validation swarms home (docs/design.md)."""
        alone = (enc.seen.sum(axis=1) == 1)[:, None]  # nothing else breaks the tie
        conflict = enc.seen & (enc.t > 0) & (enc.miss < enc.contact) & enc.facing & alone
        near = np.flatnonzero(conflict.any(axis=1))
        if len(near) == 0:
            return q
        dist = np.where(conflict[near], np.linalg.norm(enc.rel[near], axis=2), np.inf)
        nearest = enc.rel[near, dist.argmin(axis=1)]
        side = np.stack([right_of(r) for r in nearest])
        along = np.einsum("mad,md->ma", moves[near], side)
        top = float(np.abs(along).max()) + 1.0  # keeps the tie-break's cost positive
        q = np.array(q, dtype=np.float64, copy=True)
        q[near] = prefer_route(q[near], top - along, self.navigator.tolerance)
        return q

    def _moving(self, sim: Simulator, rows: NDArray[np.int64], pos: NDArray[np.float64],
                sensed: NDArray[np.float64] | None
                ) -> tuple[SensedMovers, NDArray[np.float64] | None]:
        """What the anticipating shield keeps clear of, and the clearance that decides whom
        it checks: the sensed movers, and in a swarm the other robots within sensing range as
        spheres of the two bodies' combined radius plus :data:`ROBOT_MARGIN_MM` (they decide
        too, so a constant-velocity forecast of them is looser than a mover's), each going on
        at its velocity and the flow where it is."""
        reach = self.sensing_range_mm
        movers = sim.sensed_movers(rows).within(pos, reach)
        if not (sim.group[rows] >= 0).any():
            return movers, sensed
        others = sim.sensed_robots(rows)
        own = sim.slots.robot_radius[sim.slot[rows]]
        seen = others.radii > 0
        drift = sim.flow_at(rows, others.centers) if others.radii.shape[1] else 0.0
        others = SensedMovers(
            others.centers, np.where(seen, others.radii + own[:, None] + ROBOT_MARGIN_MM, 0.0),
            np.where(seen[..., None], others.velocity + drift, 0.0))
        others = others.within(pos, reach)
        both = SensedMovers(*(np.concatenate([a, b], axis=1) for a, b in zip(movers, others,
                                                                             strict=True)))
        if sensed is not None and others.radii.shape[1]:
            gap = np.linalg.norm(others.centers - pos[:, None], axis=2) - others.radii
            sensed = np.minimum(sensed, np.where(others.radii > 0, gap, np.inf).min(axis=1))
        return both, sensed

    def act(self, sim: Simulator, rows: NDArray[np.int64]) -> NDArray[np.int64]:
        nav = self.navigator
        self._sense(sim, rows)
        obs = self.observer(sim, rows, self._guidance(sim, rows))
        with torch.inference_mode(), _threads(nav.threads):
            q = nav.network(torch.as_tensor(obs)).numpy()
        pos, vel = sim.pos[rows], sim.vel[rows]
        drift = sim.flow_at(rows) if self.anticipate else None  # the flow it measures
        if nav.tolerance > 0.0 and self.fields is not None:  # guided: along the route
            ends = pos[:, None, :] + displacement_after(vel, self.physics, self.decision_interval)
            if drift is not None:  # the drift carries every candidate alike
                ends = ends + drift[:, None, :] * (self.physics.dt * self.decision_interval)
            cost, _ = self.fields.read(np.repeat(rows, ends.shape[1]), ends.reshape(-1, 3))
            routed = prefer_route(q, cost.reshape(len(rows), -1), nav.tolerance)
            # With a mover in sensing range the network's own choice stands: the route is
            # the static map's, and a gate or mover is what the Q-values are for. So it
            # stands near a swarm-mate on a course to pass within ROUTE_CLEARANCE_MM.
            calm = ~self._mover_seen(obs)
            enc = self._encounters(sim, rows, pos, vel)
            if enc is not None:
                close = enc.contact + ROBOT_MARGIN_MM + ROUTE_CLEARANCE_MM
                calm &= ~(enc.seen & (enc.miss < close)).any(axis=1)
            q = np.where(calm[:, None], routed, q)
            if enc is not None:
                q = self._keep_right(enc, ends - pos[:, None, :], q)
        elif nav.tolerance > 0.0:
            q = prefer_goal(q, sim.goal[rows] - pos, vel, self.physics, self.decision_interval,
                            nav.tolerance)
        if self.shield is None:
            return q.argmax(axis=1).astype(np.int64)
        sensed = (obs[:, self._d_obs].astype(np.float64) * self.sensing_range_mm
                  if self._d_obs is not None else None)
        movers = None
        if self.anticipate:  # what its range sensors report, and the swarm-mates near it
            movers, sensed = self._moving(sim, rows, pos, sensed)
        actions, _ = self.shield.choose(rows, pos, vel, q, sensed, drift, movers)
        self.vetoed[self.shield.replaced] += 1
        return actions.astype(np.int64)

    def info(self, k: int) -> dict[str, Any]:
        if self.shield is None:
            return {}
        return {"shield_vetoes": int(self.vetoed[k])}


class Encounters(NamedTuple):
    """Robots' swarm-mates in sensing range, ``(M, K)`` per robot and swarm-mate."""

    seen: NDArray[np.bool_]  # a swarm-mate in this entry
    rel: NDArray[np.float64]  # (M, K, 3) its position less the robot's, mm
    t: NDArray[np.float64]  # time of their closest approach, clipped to [0, horizon], s
    miss: NDArray[np.float64]  # their centre distance then, mm
    contact: NDArray[np.float64]  # the centre distance at which they touch, mm
    facing: NDArray[np.bool_]  # closing head-on (within HEAD_ON_COS)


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


def _factory(name: str, shield_default: bool = SHIELD_DEFAULT,
             tolerance_default: float = TOLERANCE_DEFAULT, flow_default: bool = False) -> Any:
    def make(checkpoint: str | os.PathLike[str] | None = None, *,
             shield: bool = shield_default, tolerance: float = tolerance_default,
             anticipate: bool = flow_default, **kw: Any) -> LearnedPlanner:
        """The ``name`` planner: a checkpoint (default: the shipped model), flown with the
        shield and the tie-break of :mod:`nanonav.agents.acting` (their defaults)."""
        return LearnedPlanner.from_checkpoint(checkpoint or name, name=name, shield=shield,
                                              tolerance=tolerance,
                                              anticipate=anticipate, **kw)

    return make


register_planner("dqn")(_factory("dqn"))
register_planner("idqn")(_factory("idqn"))
for _name in PAPER_MODELS:
    register_planner(_name)(_factory(_name, shield_default=False, tolerance_default=0.0))
for _name in (*GUIDED, *SWARM_MODELS):
    register_planner(_name)(_factory(_name, tolerance_default=ROUTE_TOLERANCE, flow_default=True))
