"""The saved form of a learned agent's environment: :class:`EnvSettings`.

Training writes these settings into every checkpoint, and inference rebuilds the same
environment from them, so this module holds what both need (and nothing of training itself:
planning with a shipped model never imports :mod:`nanonav.agents.train`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from nanonav.env.config import EnvConfig
from nanonav.env.observations import ObservationConfig
from nanonav.env.rewards import default_config
from nanonav.world.physics import PhysicsParams
from nanonav.world.validate import check_settings, real, whole

#: The observation settings old checkpoints stored flat in ``env`` (before the
#: :class:`~nanonav.env.observations.ObservationConfig` was nested as ``obs_config``), and
#: their names there: a saved model keeps loading.
LEGACY_OBSERVATION_KEYS = {"n_rays": "n_rays", "ray_set": "ray_set",
                           "sensing_range_mm": "sensing_range_mm", "flow_obs": "flow",
                           "closing_speed_obs": "closing_speed", "guidance_obs": "guidance",
                           "mover_tokens": "mover_tokens", "robot_tokens": "robot_tokens"}


@dataclass(frozen=True)
class EnvSettings:
    """How the training env is built (saved in every checkpoint so inference matches): the
    serialised :class:`~nanonav.env.config.EnvConfig` of a run, its observation settings
    nested as they are (``obs_config``), so a new observation option is one field there.

    Attributes:
        n_envs: parallel sub-envs in the vector env.
        observation: ``sensor`` or ``paper``.
        obs_config: the observation's settings (rays, sensing range, and the optional
            groups: flow, closing speeds, guidance, mover and robot tokens).
        reward: ``shaped`` or ``paper``.
        reward_overrides: fields of the reward config to change (the shaped reward's
            ``gamma`` defaults to the learner's discount).
        decision_interval: physics steps per decision (action repeat).
        drop: observation groups removed from the *policy's* input (ablations), e.g.
            ``("goal", "goal_distance")``. The env still computes them: the learned planner
            traces the path from the ``goal`` / ``position`` group and its shield reads
            ``velocity`` and ``d_obs``; the Q-network does not read their columns (its saved
            layout omits them, see :func:`policy_layout`), and derived goal features of a
            dropped ``goal`` / ``velocity`` group are left out too.
        goal_radius_mm: the training episodes' goal radius, mm (None: the physics default,
            1 mm). The ``paper`` preset sets 0.1 mm, eq. (24)'s radius, so its episodes end
            where its goal bonus is paid. Planning and evaluation use their own physics.
        swarm_size: robots per training scene (``EnvConfig.swarm_size``): K > 1 trains on
            swarms of K robots, each robot one sub-env deciding for itself with the shared
            network. ``n_envs`` must be a multiple; the curriculum draws its scenes with K
            robots.
    """

    n_envs: int = whole(64, low=1)
    observation: str = "sensor"
    obs_config: ObservationConfig = field(default_factory=ObservationConfig)
    reward: str = "shaped"
    reward_overrides: dict[str, float] = field(default_factory=dict)
    decision_interval: int = whole(4, low=1)
    drop: tuple[str, ...] = ()
    goal_radius_mm: float | None = real(None, low=0.0, low_open=True, optional=True)
    swarm_size: int = whole(1, low=1, high=1024)

    def __post_init__(self) -> None:
        from nanonav.env.observations import PAPER_GROUPS, SENSOR_GROUPS

        check_settings(self, "env.")
        if not isinstance(self.obs_config, ObservationConfig):
            raise ValueError("env.obs_config: must be an ObservationConfig")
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

    @staticmethod
    def from_dict(data: Mapping[str, Any], where: str = "env") -> EnvSettings:
        """The settings of a preset's or a checkpoint's ``env`` mapping (its ``obs_config``
        nested, or the flat keys of :data:`LEGACY_OBSERVATION_KEYS`); one line naming the key
        (``where.key``) for an unknown key or a wrong type."""
        from nanonav.agents.fields import check_values

        if not isinstance(data, Mapping):
            raise ValueError(f"{where}: must be a mapping, got {type(data).__name__}")
        values = dict(data)
        obs = values.pop("obs_config", {})
        if not isinstance(obs, Mapping):
            raise ValueError(f"{where}.obs_config: must be a mapping, got {type(obs).__name__}")
        obs = dict(obs)
        for old, new in LEGACY_OBSERVATION_KEYS.items():
            if old in values:
                obs[new] = values.pop(old)
        check_values(ObservationConfig, obs, f"{where}.obs_config")
        check_values(EnvSettings, values, where)
        fix = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
        return EnvSettings(obs_config=ObservationConfig(
            **{k: tuple(v) if isinstance(v, list) else v for k, v in obs.items()}), **fix)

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
        obs_cfg = self.obs_config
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
