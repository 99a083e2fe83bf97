"""Where each sub-environment's next scene comes from: fixed scenes, a scenario, or a curriculum.

Generating a scene costs far more than an env step, so with a scenario the environment does
not regenerate at every reset. Each sub-environment keeps a
*bank* of up to ``bank_size`` generated scenes per scenario template. At a reset it draws
``u ~ U(0, 1)`` from its own generator; when the bank is empty or ``u < fresh_scene_prob`` it
draws a fresh scene seed in ``[seed_offset, seed_offset + EVAL_SEED_OFFSET)``, generates that
scene and adds it to the bank (replacing a random entry once full); otherwise it reuses a bank
entry chosen uniformly. Every draw comes from the sub-environment's generator, so a vector
env's sub-environment ``i`` and a scalar env seeded alike see the same scenes. A small cache
shared by the sub-environments avoids regenerating a seed seen before (e.g. after re-seeding).

With ``conditions`` (a :class:`~nanonav.world.conditions.ConditionsSpec`), every generated
scene gets that flow, disturbance and movers, drawn from the scene seed's own child stream. A
sampler may instead return ``(spec, conditions)`` per draw (the curriculum's domain
randomisation); banks and the cache are then kept per condition. A sampler may also return a
``Scene`` it holds (a fixed training pool): that scene is flown as it is, no bank involved.

With fixed ``scenes``, episode ``k`` of sub-environment ``i`` (of ``n``) uses
``scenes[(i + k n) % len(scenes)]``: ``n`` sub-environments over ``n`` scenes each keep one,
and a scalar env cycles through them. No generation happens.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from nanonav.world.cache import IdentityCache
from nanonav.world.conditions.draw import ConditionsSpec, generate_with
from nanonav.world.generators import DIFFICULTIES, EVAL_SEED_OFFSET, ScenarioSpec, generate
from nanonav.world.scenes import Scene
from nanonav.world.simulator import SceneEntry

#: Draws the next scenario: a spec, a spec with the conditions its scene gets, or a scene.
ScenarioSampler = Callable[[np.random.Generator],
                           "ScenarioSpec | tuple[ScenarioSpec, ConditionsSpec] | Scene"]


class EnvConfigError(ValueError):
    """Bad environment arguments; the message names the argument and the fix."""


def as_scene(value: Scene | str | os.PathLike[str], name: str) -> Scene:
    """A scene, or a scene file path loaded and validated."""
    if isinstance(value, Scene):
        return value
    if isinstance(value, str | os.PathLike):
        return Scene.load(value)
    raise EnvConfigError(
        f"{name}: expected a Scene or a scene file path, got {type(value).__name__}"
    )


def as_spec(value: ScenarioSpec | dict | None) -> ScenarioSpec | None:
    if value is None or isinstance(value, ScenarioSpec):
        return value
    if isinstance(value, dict):
        try:
            return ScenarioSpec(**value)
        except TypeError as exc:
            raise EnvConfigError(f"scenario: {exc}") from None
    raise EnvConfigError(f"scenario: expected a ScenarioSpec or a dict, got {type(value).__name__}")


class SceneSource:
    """Chooses the next scene of each of ``n`` sub-environments (see the module docstring)."""

    def __init__(
        self,
        n: int,
        *,
        scenario: ScenarioSpec | dict | None,
        scenes: Sequence[Scene | str | os.PathLike[str]] | Scene | str | None,
        scenario_sampler: ScenarioSampler | None,
        bank_size: int,
        fresh_scene_prob: float,
        seed_offset: int,
        conditions: ConditionsSpec | None = None,
        cache_size: int = 256,
    ) -> None:
        spec = as_spec(scenario)
        if conditions is not None and not isinstance(conditions, ConditionsSpec):
            raise EnvConfigError("conditions: must be a ConditionsSpec")
        self.conditions = conditions
        if scenes is not None and (spec is not None or scenario_sampler is not None):
            raise EnvConfigError(
                "scenes: give either scenes or scenario/scenario_sampler, not both"
            )
        if not isinstance(bank_size, int) or bank_size < 1:
            raise EnvConfigError(f"bank_size: must be an integer >= 1, got {bank_size!r}")
        if not (math.isfinite(fresh_scene_prob) and 0.0 <= fresh_scene_prob <= 1.0):
            raise EnvConfigError(f"fresh_scene_prob: must be in [0, 1], got {fresh_scene_prob}")
        if not isinstance(seed_offset, int | np.integer) or seed_offset < 0:
            raise EnvConfigError(
                f"seed_offset: must be a non-negative integer, got {seed_offset!r}"
            )
        if scenario_sampler is not None and not callable(scenario_sampler):
            raise EnvConfigError("scenario_sampler: must be callable(rng) -> ScenarioSpec")
        self.n = n
        self.fixed: list[SceneEntry] | None = None
        if scenes is not None:
            items = [scenes] if isinstance(scenes, Scene | str | os.PathLike) else list(scenes)
            if not items:
                raise EnvConfigError("scenes: must hold at least one scene")
            self.fixed = [SceneEntry.of(as_scene(s, f"scenes[{i}]")) for i, s in enumerate(items)]
        self.spec = spec if spec is not None or self.fixed is not None else ScenarioSpec()
        self.sampler = scenario_sampler
        self.bank_size = bank_size
        self.fresh_scene_prob = float(fresh_scene_prob)
        self.seed_offset = int(seed_offset)
        self._cache: OrderedDict[tuple[ScenarioSpec, ConditionsSpec | None], SceneEntry] = (
            OrderedDict())
        self._cache_size = cache_size
        self._held: IdentityCache[Scene, SceneEntry] = IdentityCache(cache_size)
        self.restart()

    def restart(self, rows: Sequence[int] | None = None) -> None:
        """Forget the banks and episode counters (on re-seeding), for ``rows`` or all."""
        if rows is None:
            self._banks: list[dict[tuple, list[SceneEntry]]] = [{} for _ in range(self.n)]
            self._episodes = [0] * self.n
            return
        for r in rows:
            self._banks[r] = {}
            self._episodes[r] = 0

    def set_sampler(self, sampler: ScenarioSampler | None) -> None:
        if self.fixed is not None:
            raise EnvConfigError("scenario_sampler: this env runs fixed scenes")
        if sampler is not None and not callable(sampler):
            raise EnvConfigError("scenario_sampler: must be callable(rng) -> ScenarioSpec")
        self.sampler = sampler

    def max_counts(self) -> tuple[int, int]:
        """Padded sphere and box counts that keep array shapes fixed."""
        if self.fixed is not None:
            return (
                max(e.obstacles.n_spheres for e in self.fixed),
                max(e.obstacles.n_boxes for e in self.fixed),
            )
        top = max(hi for _, hi in DIFFICULTIES.values())
        return top, top

    def next(self, row: int, rng: np.random.Generator) -> SceneEntry:
        """The scene of the next episode of sub-environment ``row``."""
        if self.fixed is not None:
            k = self._episodes[row]
            self._episodes[row] += 1
            return self.fixed[(row + k * self.n) % len(self.fixed)]
        spec, cond = self.spec, self.conditions
        if self.sampler is not None:
            spec = self.sampler(rng)
            if isinstance(spec, Scene):
                return self._entry_of(spec)
            if isinstance(spec, tuple) and len(spec) == 2 and isinstance(spec[1], ConditionsSpec):
                spec, cond = spec
            if not isinstance(spec, ScenarioSpec):
                raise EnvConfigError("scenario_sampler: must return a ScenarioSpec or "
                                     f"(ScenarioSpec, ConditionsSpec), got {type(spec).__name__}")
        template = replace(spec, seed=0)
        bank = self._banks[row].setdefault((template, cond), [])
        u = rng.random()
        if bank and u >= self.fresh_scene_prob:
            return bank[int(rng.integers(len(bank)))]
        seed = self.seed_offset + int(rng.integers(EVAL_SEED_OFFSET))
        entry = self._generate(template.with_seed(seed), cond)
        if len(bank) < self.bank_size:
            bank.append(entry)
        else:
            bank[int(rng.integers(self.bank_size))] = entry
        return entry

    def _entry_of(self, scene: Scene) -> SceneEntry:
        """The entry of a scene a sampler holds (the most recent ``cache_size`` kept, so a
        pool's arrays are built once and a sampler of ever new scenes holds no memory)."""
        return self._held.get(scene, SceneEntry.of)

    def _generate(self, spec: ScenarioSpec, cond: ConditionsSpec | None) -> SceneEntry:
        key = (spec, cond)
        entry = self._cache.get(key)
        if entry is not None:
            self._cache.move_to_end(key)
            return entry
        entry = SceneEntry.of(generate(spec) if cond is None else generate_with(spec, cond))
        self._cache[key] = entry
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return entry
