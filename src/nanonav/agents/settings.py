"""The saved form of a learned agent's environment: :class:`EnvSettings`.

Training writes these settings into every checkpoint, and inference rebuilds the same
environment from them, so this module holds what both need (and nothing of training itself:
planning with a shipped model never imports :mod:`nanonav.agents.train`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from nanonav.env.config import EnvConfig
from nanonav.env.observations import ObservationConfig
from nanonav.env.rewards import default_config
from nanonav.world.physics import PhysicsParams


@dataclass(frozen=True)
class EnvSettings:
    """How the training env is built (saved in every checkpoint so inference matches).

    Attributes:
        n_envs: parallel sub-envs in the vector env.
        observation: ``sensor`` or ``paper``.
        reward: ``shaped`` or ``paper``.
        decision_interval: physics steps per decision (action repeat).
        n_rays: sensing rays (sensor observation).
        ray_set: ``auto``, ``grid`` or ``fibonacci``.
        sensing_range_mm: ray length and d_obs clip, mm.
        reward_overrides: fields of the reward config to change (the shaped reward's
            ``gamma`` defaults to the learner's discount).
        drop: observation groups removed from the *policy's* input (ablations), e.g.
            ``("goal", "goal_distance")``. The env still computes them: the learned planner
            traces the path from the ``goal`` / ``position`` group and its shield reads
            ``velocity`` and ``d_obs``; the Q-network does not read their columns (its saved
            layout omits them, see :func:`policy_layout`), and derived goal features of a
            dropped ``goal`` / ``velocity`` group are left out too.
        goal_radius_mm: the training episodes' goal radius, mm (None: the physics default,
            1 mm). The ``paper`` preset sets 0.1 mm, eq. (24)'s radius, so its episodes end
            where its goal bonus is paid. Planning and evaluation use their own physics.
        flow_obs: the ``sensor`` observation carries the flow at the robot (``flow`` group).
        closing_speed_obs: ... and each ray's closing speed (``ray_speed`` group).
        guidance_obs: ... and the cost-to-go guidance (``guidance`` group; the guided
            navigators, issue 13).
        mover_tokens: ... and up to this many sensed movers as tokens (``movers`` group).
        robot_tokens: ... and up to this many of the other robots of its swarm within
            sensing range as tokens (``robots`` group; the swarm navigator, issue 14).
        swarm_size: robots per training scene (``EnvConfig.swarm_size``): K > 1 trains on
            swarms of K robots, each robot one sub-env deciding for itself with the shared
            network. ``n_envs`` must be a multiple; the curriculum draws its scenes with K
            robots.
    """

    n_envs: int = 64
    observation: str = "sensor"
    reward: str = "shaped"
    decision_interval: int = 4
    n_rays: int = 26
    ray_set: str = "auto"
    sensing_range_mm: float = 20.0
    reward_overrides: dict[str, float] = field(default_factory=dict)
    drop: tuple[str, ...] = ()
    goal_radius_mm: float | None = None
    flow_obs: bool = False
    closing_speed_obs: bool = False
    guidance_obs: bool = False
    mover_tokens: int = 0
    robot_tokens: int = 0
    swarm_size: int = 1

    def __post_init__(self) -> None:
        from nanonav.env.observations import PAPER_GROUPS, SENSOR_GROUPS

        if self.goal_radius_mm is not None and not self.goal_radius_mm > 0:
            raise ValueError(f"env.goal_radius_mm: must be > 0 mm, got {self.goal_radius_mm!r}")
        if self.reward in ("shaped", "paper") and isinstance(self.reward_overrides, dict):
            from nanonav.agents.fields import check_values  # names and types of the reward's

            check_values(type(default_config(self.reward)), self.reward_overrides,
                         "env.reward_overrides")

        if not isinstance(self.drop, list | tuple):
            raise ValueError(f"env.drop: must be a list of group names, got {self.drop!r}")
        object.__setattr__(self, "drop", tuple(self.drop))  # checkpoint JSON stores a list
        valid = {"sensor": SENSOR_GROUPS, "paper": PAPER_GROUPS}.get(self.observation)
        if valid is None:  # an unknown observation is reported when the env is built
            return
        for g in self.drop:
            if g not in valid:
                raise ValueError(f"env.drop: unknown group {g!r} of the {self.observation!r} "
                                 f"observation (valid: {', '.join(valid)})")
        if set(valid) <= set(self.drop):
            raise ValueError("env.drop: removes every group of the observation (keep one)")

    def env_config(self, gamma: float, physics: PhysicsParams | None = None) -> EnvConfig:
        """The :class:`~nanonav.env.config.EnvConfig` of these settings: the one object the
        training env and the learned navigators build their robots from. ``gamma`` is the
        learner's discount (the shaped reward's unless ``reward_overrides`` sets it);
        ``physics`` replaces the training physics (default: the defaults, with
        ``goal_radius_mm`` when set)."""
        reward_cfg = default_config(self.reward)
        overrides = dict(self.reward_overrides)
        if hasattr(reward_cfg, "gamma"):
            overrides.setdefault("gamma", gamma)  # the learner's discount unless set explicitly
        reward_cfg = dataclasses.replace(reward_cfg, **overrides)
        obs_cfg = ObservationConfig(n_rays=self.n_rays, ray_set=self.ray_set,
                                    sensing_range_mm=self.sensing_range_mm, flow=self.flow_obs,
                                    closing_speed=self.closing_speed_obs,
                                    guidance=self.guidance_obs, mover_tokens=self.mover_tokens,
                                    robot_tokens=self.robot_tokens)
        if physics is None:
            physics = (PhysicsParams() if self.goal_radius_mm is None
                       else PhysicsParams(goal_radius=self.goal_radius_mm))
        return EnvConfig(observation=self.observation, obs_config=obs_cfg, reward=self.reward,
                         reward_config=reward_cfg, physics=physics,
                         decision_interval=self.decision_interval, swarm_size=self.swarm_size)


def make_vector_env(settings: EnvSettings, gamma: float, *, n_envs: int | None = None,
                    scenes: Any = None, scenario_sampler: Any = None,
                    physics: PhysicsParams | None = None) -> Any:
    """The :class:`NanoNavVectorEnv` these settings describe (fixed ``scenes`` or a sampler)."""
    from nanonav.env import NanoNavVectorEnv

    return NanoNavVectorEnv(n_envs or settings.n_envs, settings.env_config(gamma, physics),
                            scenes=scenes, scenario_sampler=scenario_sampler)


def layout_to_json(layout: dict[str, slice]) -> dict[str, list[int]]:
    return {k: [s.start, s.stop] for k, s in layout.items()}


def layout_from_json(data: dict[str, list[int]]) -> dict[str, slice]:
    return {k: slice(int(v[0]), int(v[1])) for k, v in data.items()}


def policy_layout(layout: dict[str, slice], drop: tuple[str, ...]) -> dict[str, slice]:
    """The env's observation layout without the ``drop``-ped groups: what the Q-network reads
    (it ignores columns no group names)."""
    return {g: sl for g, sl in layout.items() if g not in drop}
