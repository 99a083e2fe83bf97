"""Small scenes for the environment tests (hand-made, so expected values can be computed)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Box, Scene, Sphere


@pytest.fixture
def empty_scene() -> Scene:
    """A 10 mm cube with no obstacles, start (2, 2, 2), goal (8, 8, 8)."""
    return Scene(size=(10.0, 10.0, 10.0), spheres=(), boxes=(), start=(2.0, 2.0, 2.0),
                 goal=(8.0, 8.0, 8.0), meta={"kind": "test", "difficulty": "none", "seed": 3})


@pytest.fixture
def wall_scene() -> Scene:
    """A box wall across x in [4, 5] between start (2, 5, 5) and goal (8, 5, 5), plus a sphere."""
    return Scene(size=(10.0, 10.0, 10.0), spheres=(Sphere((8.0, 1.5, 8.0), 1.0),),
                 boxes=(Box((4.0, 0.0, 0.0), (5.0, 10.0, 10.0)),), start=(2.0, 5.0, 5.0),
                 goal=(8.0, 5.0, 5.0))


@pytest.fixture
def line_scene() -> Scene:
    """No obstacles; the goal 4 mm along +x from the start."""
    return Scene(size=(10.0, 10.0, 10.0), spheres=(), boxes=(), start=(2.0, 5.0, 5.0),
                 goal=(6.0, 5.0, 5.0))


@pytest.fixture
def quiet() -> PhysicsParams:
    """Default physics without Brownian noise, for exact hand computations."""
    return PhysicsParams(brownian=False)


def _backends_agree(steps: int, *, n: int = 6, seed: int = 3, actions_seed: int = 2,
                    on_step: Callable[[np.ndarray], None] | None = None, **kw) -> list:
    """The numba and numpy vector envs built with ``kw`` give the same observations, rewards
    and episode ends for ``steps`` random decisions (``on_step`` sees each numba observation);
    returns the two envs."""
    from nanonav.env import NanoNavVectorEnv

    envs = [NanoNavVectorEnv(n, backend=b, **kw) for b in ("numba", "numpy")]
    outs = [e.reset(seed=seed)[0] for e in envs]
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-5)
    rng = np.random.default_rng(actions_seed)
    for _ in range(steps):
        a = rng.integers(0, 27, n)
        (o1, r1, te1, tr1, _), (o2, r2, te2, tr2, _) = (e.step(a) for e in envs)
        np.testing.assert_allclose(o1, o2, atol=1e-5)
        np.testing.assert_allclose(r1, r2, atol=1e-6)
        np.testing.assert_array_equal(te1, te2)
        np.testing.assert_array_equal(tr1, tr2)
        if on_step is not None:
            on_step(o1)
    return envs


@pytest.fixture
def backends_agree() -> Callable[..., list]:
    """:func:`_backends_agree`: numba and numpy envs step for step alike."""
    return _backends_agree
