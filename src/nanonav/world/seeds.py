"""Every seed scheme of nanonav in one place, so that training and evaluation never share seeds
and every random stream can be named from the seed that made it.

* Scene seeds: generated scenes ``[0, EVAL_SEED_OFFSET)`` are training scenes; evaluation
  (test) scenes start at ``EVAL_SEED_OFFSET``; validation scenes count down from just below
  it (inside the training range, drawn by training with negligible probability), so settings
  are compared on them and the test scenes are never tuned on (:func:`eval_seeds`).
* A benchmark run seed: every navigator on (scene, run seed) gets the same seed
  (:func:`run_seed`), so paired comparisons meet the same noise.
* A flight's noise: :func:`noise_rng` of the navigator's seed, a child stream of that seed
  (the navigator's own random choices, e.g. RRT*'s samples, draw from the seed itself).
"""

from __future__ import annotations

import numpy as np

#: First scene seed of the evaluation (test) scenes; training scenes lie below it.
EVAL_SEED_OFFSET = 1_000_000_000
#: Evaluation scene ``i`` of evaluation run ``s`` has scene seed
#: ``EVAL_SEED_OFFSET + s * SEED_STRIDE + i`` (validation: counting down from the offset).
SEED_STRIDE = 100_000
SPLITS = ("test", "validation")


def eval_seeds(episodes: int, seed: int, split: str = "test") -> list[int]:
    """Scene seeds of an evaluation: ``episodes`` scenes of run ``seed`` in ``split``."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or not (
            1 <= episodes <= SEED_STRIDE):
        raise ValueError(f"episodes: must be an integer in [1, {SEED_STRIDE}], got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    if split == "test":
        return [EVAL_SEED_OFFSET + seed * SEED_STRIDE + i for i in range(episodes)]
    if split == "validation":
        return [EVAL_SEED_OFFSET - (seed + 1) * SEED_STRIDE + i for i in range(episodes)]
    raise ValueError(f"split: unknown split {split!r} (choose from {', '.join(SPLITS)})")


def run_seed(scene_seed: int, seed: int) -> int:
    """The seed every navigator gets for (scene, run seed): the same for all (paired)."""
    return int(np.random.SeedSequence([int(scene_seed), int(seed)]).generate_state(1)[0])


def noise_rng(seed: int | None) -> np.random.Generator:
    """The generator of a flight's physics noise for navigator seed ``seed`` (None: fresh
    entropy): the first child of ``SeedSequence(seed)``, independent of the seed's own
    stream."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])


def swarm_seed(seed: int | None, robot: int) -> int | None:
    """The seed of robot ``robot`` of a swarm flown with ``seed``: the seed itself for robot 0
    (a swarm of one flies as the single robot does), a child of (seed, robot) for the others,
    so every robot plans and meets noise of its own (None: fresh entropy for all)."""
    if seed is None:
        return None
    if robot == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(robot)]).generate_state(1)[0])
