"""One small cache keyed by object identity: :class:`IdentityCache`.

Scenes are frozen dataclasses holding arrays, so hashing them by value is slow and comparing
them is ambiguous; what a cache of "this scene's cost field" or "this scene's arrays" needs is
the object itself. An identity key is only sound while the object lives (a freed object's
``id`` is reused), so the cache holds the key object beside its value and drops the least
recently used pair beyond ``size``.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from typing import Generic, TypeVar

K = TypeVar("K")
V = TypeVar("V")


class IdentityCache(Generic[K, V]):
    """``make(key)`` computed once per key object, the ``size`` most recently used kept."""

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._items: OrderedDict[int, tuple[K, V]] = OrderedDict()

    def get(self, key: K, make: Callable[[K], V]) -> V:
        """The value of ``key`` (built by ``make`` on first use, or after it was dropped)."""
        hit = self._items.get(id(key))
        if hit is not None and hit[0] is key:
            self._items.move_to_end(id(key))
            return hit[1]
        value = make(key)
        self._items[id(key)] = (key, value)
        if len(self._items) > self.size:
            self._items.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._items)
