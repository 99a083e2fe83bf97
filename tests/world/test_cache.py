"""The identity-keyed cache behind the field cache, the scene source's held scenes and the
env's swarm problems."""

from __future__ import annotations

import gc

from nanonav.world.cache import IdentityCache


class Box:
    def __init__(self, v: int) -> None:
        self.v = v


def test_a_value_is_made_once_per_object_and_the_oldest_dropped_first() -> None:
    made = []
    cache: IdentityCache[Box, int] = IdentityCache(2)

    def make(b: Box) -> int:
        made.append(b.v)
        return 10 * b.v

    a, b, c = Box(1), Box(2), Box(3)
    assert [cache.get(x, make) for x in (a, b, a)] == [10, 20, 10] and made == [1, 2]
    assert cache.get(Box(1), make) == 10 and made == [1, 2, 1]  # an equal object is another key
    cache.get(c, make)  # a, the new Box(1), c: two kept, b and a dropped first
    assert len(cache) == 2
    cache.get(b, make)
    assert made[-1] == 2


def test_a_kept_object_keeps_its_identity_from_being_reused() -> None:
    cache: IdentityCache[Box, int] = IdentityCache(4)
    cache.get(Box(1), lambda b: b.v)  # the cache holds this Box alive
    gc.collect()
    fresh = Box(2)
    assert cache.get(fresh, lambda b: b.v) == 2  # never the held Box's value
