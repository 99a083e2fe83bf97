"""A trained agent as a registered planner: ``dqn`` and ``idqn`` in the planner registry.

Planning a scene *is* flying it: the greedy policy acts in a :class:`NanoNavVectorEnv` built on
the given scenes (the same observation, physics and decision interval as in training) until the
episode ends, and the rollout is both the plan and its :class:`Execution`. ``plan_many`` flies
many scenes at once, one sub-env each, so the network runs once per decision for all of them.

The registered planners fly with the collision shield and the near-greedy goal tie-break of
:mod:`nanonav.agents.acting` (``make_planner("idqn", shield=False, tolerance=0)`` gives the
bare greedy policy).

The env is built with one physics step per env step and the chosen action is repeated for the
decision interval here, so the trajectory has one point per physics step (the robot's
position is read back from the ``goal`` or ``position`` group of the observation, float32
precision: about 1e-5 mm at L = 100 mm). ``planning_time_s`` is the time spent choosing
actions (DESIGN.md: network inference plus the tie-break and the shield), shared equally by
the scenes of a batch;
``info["rollout_time_s"]`` adds the simulation.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import torch

from nanonav.agents.acting import SHIELD_DEFAULT, TOLERANCE_DEFAULT, Shield, prefer_goal
from nanonav.agents.checkpoints import CheckpointError, load_checkpoint
from nanonav.agents.networks import NetworkConfig, build_network
from nanonav.agents.train import EnvSettings, layout_from_json, make_vector_env
from nanonav.planners.base import Execution, PlanResult, register_planner
from nanonav.world.physics import NOOP_ACTION, PhysicsParams
from nanonav.world.scenes import Scene

SHIPPED = ("dqn", "idqn")
#: The faithful runs of the ``paper`` training preset (issue 16), shipped beside them and
#: flown as the paper flies its agents: the greedy policy alone (no shield, no goal tie-break;
#: both read the goal, which the paper's state does not carry).
PAPER_MODELS = ("dqn-paper", "idqn-paper")


def shipped_model(name: str) -> Path:
    """Path of a model shipped in ``nanonav/models`` (``dqn`` or ``idqn``)."""
    return Path(str(resources.files("nanonav").joinpath("models", f"{name}.pt")))


def resolve_checkpoint(spec: str | os.PathLike[str]) -> Path:
    """A checkpoint path, or the shipped model of that name (``dqn``, ``idqn``, ``dqn-paper``,
    ``idqn-paper``)."""
    if str(spec) in SHIPPED + PAPER_MODELS and not Path(spec).exists():
        path = shipped_model(str(spec))
        if not path.is_file():
            algo, _, preset = str(spec).partition("-")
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
        tolerance: near-greedy goal tie-break (reward units; 0: plain argmax): among the
            actions within ``tolerance`` of the best Q-value, the one ending its decision
            nearest the goal (see :mod:`nanonav.agents.acting`).
    """

    closed_loop = True

    def __init__(self, name: str, network: torch.nn.Module, env: EnvSettings, *,
                 physics: PhysicsParams | None = None, max_batch: int = 256,
                 gamma: float = 0.99, threads: int | None = 1, shield: bool = False,
                 tolerance: float = 0.0) -> None:
        if not (math.isfinite(tolerance) and tolerance >= 0.0):
            raise ValueError(f"tolerance: must be a finite number >= 0 (Q units), got {tolerance}")
        self.name = name
        self.tolerance = float(tolerance)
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
                        shield: bool = False, tolerance: float = 0.0) -> LearnedPlanner:
        """Load a model (``model.pt`` or a training ``checkpoint.pt``) or a shipped name."""
        path = resolve_checkpoint(spec)
        ck = load_checkpoint(path, algo=name if name in SHIPPED else None)  # label = network
        try:
            cfg = ck.config
            net_cfg = NetworkConfig(**{k: tuple(v) if isinstance(v, list) else v
                                       for k, v in cfg["network"].items()})
            env = EnvSettings(**cfg["env"])
            network = build_network(net_cfg, int(cfg["obs_dim"]), layout_from_json(cfg["layout"]))
            network.load_state_dict(ck.model)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            first = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
            raise CheckpointError(f"checkpoint {str(path)!r}: does not describe a usable "
                                  f"agent ({first})") from None
        return LearnedPlanner(name or str(cfg.get("algo", "agent")), network, env,
                              physics=physics, gamma=float(cfg.get("gamma", 0.99)),
                              shield=shield, tolerance=tolerance)

    # ----------------------------------------------------------------- planning
    def plan(self, scene: Scene, *, seed: int | None = None,
             budget: float | None = None) -> PlanResult:
        """Fly ``scene`` greedily (``budget`` is unused: a rollout ends by itself)."""
        return self.plan_many([scene], [seed])[0]

    def plan_many(self, scenes: Sequence[Scene],
                  seeds: Sequence[int | None] | None = None) -> list[PlanResult]:
        """Fly every scene once (in batches of ``max_batch``); one result per scene."""
        seeds = list(seeds) if seeds is not None else [None] * len(scenes)
        if len(seeds) != len(scenes):
            raise ValueError(f"seeds: expected {len(scenes)} seeds, got {len(seeds)}")
        out: list[PlanResult] = []
        for lo in range(0, len(scenes), self.max_batch):
            out += self._fly(list(scenes[lo:lo + self.max_batch]), seeds[lo:lo + self.max_batch])
        return out

    def _fly(self, scenes: list[Scene], seeds: list[int | None]) -> list[PlanResult]:
        n = len(scenes)
        settings = self.env_settings
        env = make_vector_env(_one_step(settings), self.gamma, n_envs=n, scenes=scenes,
                              physics=self.physics)
        seed_list = [int(s) if s is not None else int(np.random.SeedSequence().entropy % 2**31)
                     for s in seeds]
        t_start = time.perf_counter()
        obs, _ = env.reset(seed=seed_list)
        layout = env.observation_layout
        decode = _position_decoder(layout, scenes)
        goals = np.stack([s.goal_array for s in scenes])
        d_obs = layout["d_obs"].start if "d_obs" in layout else None
        shield = (Shield(scenes, self.physics, settings.decision_interval,
                         settings.sensing_range_mm) if self.shield else None)
        vetoed = 0
        traj: list[list[np.ndarray]] = [[s.start_array] for s in scenes]
        running = np.ones(n, dtype=bool)
        infos_end: list[dict[str, Any]] = [{} for _ in range(n)]
        decisions = np.zeros(n, dtype=np.int64)
        think = 0.0
        actions = np.full(n, NOOP_ACTION, dtype=np.int64)  # ended rows idle (ignored)
        with torch.inference_mode(), _threads(self.threads):
            while running.any():
                t = time.perf_counter()
                rows = np.flatnonzero(running)  # only robots still flying need a decision
                q = self.network(torch.as_tensor(obs[rows])).numpy()
                if self.tolerance > 0.0 or shield is not None:
                    pos, vel = env.positions[rows], env.velocities[rows]
                if self.tolerance > 0.0:
                    q = prefer_goal(q, goals[rows] - pos, vel, self.physics,
                                    settings.decision_interval, self.tolerance)
                if shield is not None:
                    sensed = (obs[rows, d_obs].astype(np.float64) * settings.sensing_range_mm
                              if d_obs is not None else None)
                    actions[rows], replaced = shield.choose(rows, pos, vel, q, sensed)
                    vetoed += replaced
                else:
                    actions[rows] = q.argmax(axis=1)
                think += time.perf_counter() - t
                decisions += running
                for _ in range(settings.decision_interval):  # action repeat, one physics step
                    obs, _, term, trunc, infos = env.step(actions)
                    ended = term | trunc
                    pos = decode(obs, infos, ended)
                    for i in np.flatnonzero(running):
                        traj[i].append(pos[i])
                        if ended[i]:
                            infos_end[i] = {k: v[i] for k, v in infos["final_info"].items()
                                            if not k.startswith("_")}
                            running[i] = False
                    if not running.any():
                        break
        rollout = time.perf_counter() - t_start
        env.close()
        results = [self._result(scenes[i], np.array(traj[i]), infos_end[i], think / n,
                                rollout / n, int(decisions[i]), n) for i in range(n)]
        if shield is not None:
            for r in results:
                r.info["shield_vetoes_per_path"] = vetoed / n  # type: ignore[index]
        return results

    def _result(self, scene: Scene, traj: np.ndarray, info: dict[str, Any], think: float,
                rollout: float, decisions: int, batch: int) -> PlanResult:
        reason = str(info["reason"])
        success = bool(info["success"])
        execution = Execution(
            success=success, reason=reason, trajectory=traj,
            path_length_mm=float(info["path_length_mm"]), steps=int(info["steps"]),
            energy_left=float(info["energy_left"]),
            feasible_fraction=float(info["feasible_fraction"]),
            near_fraction=float(info["near_fraction"]),
            min_clearance_mm=float(info["min_clearance_mm"]))
        return PlanResult(
            planner=self.name, success=success, reason=reason, path=traj,
            planning_time_s=think, nodes=decisions, waypoints=count_turns(traj),
            info={"execution": execution, "rollout_time_s": rollout, "batch_size": batch,
                  "decision_interval": self.env_settings.decision_interval})


def count_turns(path: np.ndarray, tol: float = 1e-9) -> int:
    """Vertices of ``path`` after merging collinear runs (vectorised; the same count as
    :func:`nanonav.planners.base.count_waypoints` for a trajectory, about 100x faster)."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0:
        return 0
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.diff(p, axis=0) != 0.0, axis=-1)  # drop exact repeats
    p = p[keep]
    if len(p) < 3:
        return len(p)
    a, b = np.diff(p, axis=0)[:-1], np.diff(p, axis=0)[1:]
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    scale = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
    turn = (cross > tol * scale) | (np.einsum("ij,ij->i", a, b) < 0)
    return int(turn.sum()) + 2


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


def _one_step(settings: EnvSettings) -> EnvSettings:
    from dataclasses import replace

    return replace(settings, decision_interval=1)


def _position_decoder(layout: dict[str, slice], scenes: Sequence[Scene]) -> Any:
    """Recover robot positions (mm) from observations: goal - (g - p)/L * L, or p/L * L."""
    size = np.stack([s.size_array for s in scenes])
    goal = np.stack([s.goal_array for s in scenes])
    if "goal" in layout:
        sl = layout["goal"]

        def from_obs(o: np.ndarray) -> np.ndarray:
            return goal - o[:, sl].astype(np.float64) * size
    elif "position" in layout:
        sl = layout["position"]

        def from_obs(o: np.ndarray) -> np.ndarray:
            return o[:, sl].astype(np.float64) * size
    else:
        raise ValueError("observation: needs a 'goal' or 'position' group to trace the path")

    def decode(obs: np.ndarray, infos: dict[str, Any] | None = None,
               ended: np.ndarray | None = None, rows: np.ndarray | None = None) -> np.ndarray:
        o = obs
        if ended is not None and ended.any():  # an ended sub-env's obs is the next
            o = obs.copy()  # episode's start: use final_obs
            o[ended] = infos["final_obs"][ended]  # type: ignore[index]
        if rows is None:
            return from_obs(o)
        return goal_or_zero(o, rows)

    def goal_or_zero(o: np.ndarray, rows: np.ndarray) -> np.ndarray:
        if "goal" in layout:
            return goal[rows] - o[:, layout["goal"]].astype(np.float64) * size[rows]
        return o[:, layout["position"]].astype(np.float64) * size[rows]

    return decode


def _factory(name: str, shield_default: bool = SHIELD_DEFAULT,
             tolerance_default: float = TOLERANCE_DEFAULT) -> Any:
    def make(checkpoint: str | os.PathLike[str] | None = None, *,
             shield: bool = shield_default, tolerance: float = tolerance_default,
             **kw: Any) -> LearnedPlanner:
        """The ``name`` planner: a checkpoint (default: the shipped model), flown with the
        shield and the goal tie-break of :mod:`nanonav.agents.acting` (their defaults)."""
        return LearnedPlanner.from_checkpoint(checkpoint or name, name=name, shield=shield,
                                              tolerance=tolerance,
                                              **kw)

    return make


register_planner("dqn")(_factory("dqn"))
register_planner("idqn")(_factory("idqn"))
for _name in PAPER_MODELS:
    register_planner(_name)(_factory(_name, shield_default=False, tolerance_default=0.0))
