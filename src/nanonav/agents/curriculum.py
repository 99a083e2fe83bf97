"""A curriculum over scene kind, difficulty and (optionally) workspace size.

Stages run from easy to hard (simple -> medium -> difficult; per kind rect -> sphere -> mixed
when ``per_kind``), then a final stage that mixes every kind, difficulty and size so the last
policy is trained on the whole distribution it is scored on. The curriculum advances when the
rolling success rate over the current stage's own episodes passes ``threshold``; with
probability ``replay_prob`` a reset draws from an earlier stage instead, so the agent does not
forget. ``enabled=False`` (the ablation) trains on the final mixture from the start.

Domain randomisation (``conditions_prob`` > 0): each drawn scene gets, with that probability,
one uncertain-world condition from :data:`CONDITION_MENU` (a flow of one of four kinds and
three strengths, movers, oscillating gates or a disturbance), drawn from the sub-env's own
generator, so a policy meets the conditions it will be scored under without being shown the
evaluation's scenes (scene seeds stay in the training range). The menu is discrete so each
sub-env's scene bank can reuse scenes per condition.

Swarms (``Curriculum(robots=K)``, set by training from ``EnvSettings.swarm_size``): every
drawn scene is a swarm of K robots, their endpoints placed by the scene generator's rules
(:class:`~nanonav.world.conditions.ConditionsSpec` ``robots``), in the ``swap`` layout (pairs
that exchange places, crossing head-on) with probability ``swap_prob``, otherwise at random.

The env calls :meth:`Curriculum.sampler` at every sub-env reset (``scenario_sampler=``); the
training loop reports finished episodes with :meth:`Curriculum.record`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from nanonav.world.conditions.draw import ConditionsSpec, generate_with
from nanonav.world.conditions.menu import pick
from nanonav.world.generators import DIFFICULTIES, EVAL_SEED_OFFSET, ScenarioSpec, generate
from nanonav.world.scenes import Scene
from nanonav.world.seeds import curriculum_pool_rng
from nanonav.world.validate import check_settings, flag, fraction, real, whole

#: The conditions domain randomisation draws from, uniformly (strengths in units of v_max):
#: its subset of the named conditions (:data:`nanonav.world.conditions.menu.CONDITIONS`). They
#: bracket the robust suite's from below and above. The order is the draw's (training seeds
#: reproduce their scenes only in it).
CONDITION_MENU: tuple[ConditionsSpec, ...] = tuple(c.spec for c in pick((
    *(f"{flow} {v}" for flow in ("uniform", "ABC", "Taylor-Green", "Poiseuille pipe")
      for v in (0.3, 0.6, 0.9)),
    "3 movers 0.3", "6 movers 0.3", "8 movers 0.5", "1 gate", "3 gates",
    "disturbance Pe 10", "disturbance Pe 20", "disturbance Pe 50")))


@dataclass(frozen=True)
class Stage:
    """A set of scene settings drawn uniformly (every combination equally likely)."""

    kinds: tuple[str, ...]
    difficulties: tuple[str, ...]
    sizes: tuple[float, ...]

    @property
    def name(self) -> str:
        sizes = "/".join(f"{s:g}" for s in self.sizes)
        return f"{'+'.join(self.kinds)}:{'+'.join(self.difficulties)}@{sizes}"

    def contains(self, kind: str, difficulty: str) -> bool:
        return kind in self.kinds and difficulty in self.difficulties


@dataclass(frozen=True)
class CurriculumConfig:
    """Curriculum settings.

    Attributes:
        enabled: False trains on the final mixture from the first step (ablation switch).
        kinds: scene kinds, easiest first.
        difficulties: difficulties, easiest first.
        sizes: workspace sizes (mm) of the staged part.
        final_sizes: sizes (mm) mixed into the final stage (empty: ``sizes``).
        per_kind: one stage per (difficulty, kind) instead of one per difficulty.
        threshold: rolling success rate that advances to the next stage.
        window: episodes of the current stage in the rolling rate.
        replay_prob: chance that a reset draws from an earlier stage.
        corridor_fraction: passed to every :class:`ScenarioSpec`.
        conditions_prob: chance that a drawn scene gets one condition of
            :data:`CONDITION_MENU` (0: calm scenes only, as before domain randomisation).
        scene_pool: when > 0, each stage draws its scenes from a fixed pool of this many
            (drawn once from the curriculum's seed, generated on first use and kept), rather
            than generating a fresh scene at almost every reset. With many kinds, sizes and
            conditions the env's per-template banks almost never refill from themselves, and
            generating a scene (its feasibility check) and flooding its cost field cost far
            more than the episode; a pool pays for each once.
        swap_prob: with swarms (``robots`` > 1), the share of scenes whose robots are placed
            in swap pairs (every pair must cross head-on) rather than at random.
        robot_radius_mm: the swarm robots' body radius, mm (the swarm suite's 0.5 mm).
    """

    enabled: bool = flag(True)
    kinds: tuple[str, ...] = ("rect", "sphere", "mixed")
    difficulties: tuple[str, ...] = ("simple", "medium", "difficult")
    sizes: tuple[float, ...] = (100.0,)
    final_sizes: tuple[float, ...] = (50.0, 100.0, 200.0)
    per_kind: bool = flag(False)
    threshold: float = fraction(0.85)
    window: int = whole(200, low=1)
    replay_prob: float = fraction(0.2)
    corridor_fraction: float = fraction(0.5)
    conditions_prob: float = fraction(0.0)
    scene_pool: int = whole(0, low=0)
    swap_prob: float = fraction(0.0)
    robot_radius_mm: float = real(0.5, low=0.0, high=5.0, low_open=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kinds", tuple(self.kinds))
        object.__setattr__(self, "difficulties", tuple(self.difficulties))
        object.__setattr__(self, "sizes", tuple(float(s) for s in self.sizes))
        object.__setattr__(self, "final_sizes", tuple(float(s) for s in self.final_sizes))
        for d in self.difficulties:
            if d not in DIFFICULTIES:
                raise ValueError(f"curriculum.difficulties: unknown {d!r} "
                                 f"(choose from {', '.join(DIFFICULTIES)})")
        if not self.kinds or not self.difficulties or not self.sizes:
            raise ValueError("curriculum: kinds, difficulties and sizes must not be empty")
        check_settings(self, "curriculum.")

    def stages(self) -> list[Stage]:
        """The stages in order; the last one is the full mixture."""
        final = Stage(self.kinds, self.difficulties, self.final_sizes or self.sizes)
        if not self.enabled:
            return [final]
        out = []
        for d in self.difficulties:
            if self.per_kind:
                out += [Stage((k,), (d,), self.sizes) for k in self.kinds]
            else:
                out.append(Stage(self.kinds, (d,), self.sizes))
        if out[-1] != final:
            out.append(final)
        return out


@dataclass
class Curriculum:
    """The running curriculum: current stage and its rolling success window."""

    config: CurriculumConfig = field(default_factory=CurriculumConfig)
    stage: int = 0
    episodes_in_stage: int = 0
    seed: int = 0  # the scene pools' seed (``scene_pool``)
    robots: int = 1  # robots per scene (> 1: every scene a swarm)

    def __post_init__(self) -> None:
        self._stages = self.config.stages()
        self._window: deque[bool] = deque(maxlen=self.config.window)
        self._pools: dict[int, list[ScenarioSpec | tuple[ScenarioSpec, ConditionsSpec]]] = {}
        self._scenes: dict[tuple[int, int], Scene] = {}

    @property
    def stages(self) -> list[Stage]:
        return list(self._stages)

    @property
    def current(self) -> Stage:
        return self._stages[self.stage]

    @property
    def success_rate(self) -> float:
        """Rolling success rate of the current stage's own episodes (nan before any)."""
        return float(np.mean(self._window)) if self._window else float("nan")

    def sampler(self, rng: np.random.Generator
                ) -> ScenarioSpec | tuple[ScenarioSpec, ConditionsSpec] | Scene:
        """Draw the next scene spec (seed in the training range ``[0, EVAL_SEED_OFFSET)``),
        with a condition of :data:`CONDITION_MENU` when domain randomisation draws one; with
        a ``scene_pool``, one scene of the stage's pool."""
        index = self.stage
        if self.stage > 0 and rng.random() < self.config.replay_prob:
            index = int(rng.integers(0, self.stage))
        n = self.config.scene_pool
        if n == 0:
            return self._draw(index, rng)
        pool = self._pools.get(index)
        if pool is None:  # the stage's pool, the same for every run with this seed
            draw = curriculum_pool_rng(self.seed, index)
            pool = self._pools[index] = [self._draw(index, draw) for _ in range(n)]
        k = int(rng.integers(n))
        scene = self._scenes.get((index, k))
        if scene is None:
            item = pool[k]
            spec, cond = item if isinstance(item, tuple) else (item, None)
            scene = generate(spec) if cond is None else generate_with(spec, cond)
            self._scenes[(index, k)] = scene
        return scene

    def _draw(self, index: int, rng: np.random.Generator
              ) -> ScenarioSpec | tuple[ScenarioSpec, ConditionsSpec]:
        st = self._stages[index]
        spec = ScenarioSpec(
            size=float(st.sizes[rng.integers(len(st.sizes))]),
            kind=st.kinds[rng.integers(len(st.kinds))],
            difficulty=st.difficulties[rng.integers(len(st.difficulties))],
            seed=int(rng.integers(0, EVAL_SEED_OFFSET)),
            corridor_fraction=self.config.corridor_fraction,
        )
        p = self.config.conditions_prob
        cond = None
        if p > 0.0 and rng.random() < p:
            cond = CONDITION_MENU[int(rng.integers(len(CONDITION_MENU)))]
        if self.robots > 1:
            layout = "swap" if rng.random() < self.config.swap_prob else "random"
            cond = replace(cond or ConditionsSpec(), robots=self.robots, robot_layout=layout,
                           robot_radius=self.config.robot_radius_mm)
        return spec if cond is None else (spec, cond)

    def record(self, kind: str, difficulty: str, success: bool) -> bool:
        """Count a finished episode; returns True when this advanced the stage."""
        if not self.current.contains(kind, difficulty):
            return False  # a replayed earlier stage: it does not count towards this one
        self._window.append(bool(success))
        self.episodes_in_stage += 1
        last = self.stage == len(self._stages) - 1
        full = len(self._window) >= self.config.window
        if not last and full and self.success_rate >= self.config.threshold:
            self.stage += 1
            self.episodes_in_stage = 0
            self._window.clear()
            return True
        return False

    def state_dict(self) -> dict[str, Any]:
        return {"stage": self.stage, "episodes_in_stage": self.episodes_in_stage,
                "window": [bool(x) for x in self._window]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.stage = min(int(state["stage"]), len(self._stages) - 1)
        self.episodes_in_stage = int(state.get("episodes_in_stage", 0))
        self._window.clear()
        self._window.extend(bool(x) for x in state.get("window", []))
