"""Replay buffers: uniform and prioritized, pre-allocated, fed a whole batch of transitions.

A transition is ``(obs, action, reward, next_obs, terminated, truncated, discount)``, where
``reward`` is the (possibly n-step) discounted return and ``discount`` is ``gamma**k`` for the
``k`` steps it spans. The learner bootstraps with ``discount * (1 - terminated)``: a truncated
episode (time limit) still bootstraps from ``next_obs``, because a time limit is not a terminal
state. ``terminated`` and ``truncated`` are stored apart so this can be checked.

Prioritized replay (Schaul et al. 2016) keeps priorities ``p_i = (|delta_i| + eps)^alpha`` in a
float64 sum tree; sampling is stratified over the total, retrieval is vectorised over the batch,
and importance-sampling weights ``(N P(i))^-beta`` are normalised by their batch maximum.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Batch(NamedTuple):
    """A sampled minibatch (NumPy arrays, first axis the batch)."""

    obs: NDArray[np.float32]
    actions: NDArray[np.int64]
    rewards: NDArray[np.float32]
    next_obs: NDArray[np.float32]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    discounts: NDArray[np.float32]
    indices: NDArray[np.int64]  # buffer slots (for priority updates)
    weights: NDArray[np.float32]  # importance-sampling weights (all 1 for uniform replay)


class ReplayBuffer:
    """A ring buffer of ``capacity`` transitions with uniform sampling.

    Args:
        capacity: number of transitions kept (the oldest are overwritten).
        obs_dim: length of an observation.
        rng: the generator every sample draws from.
    """

    def __init__(self, capacity: int, obs_dim: int, rng: np.random.Generator) -> None:
        if capacity < 1:
            raise ValueError(f"buffer_size: must be >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.rng = rng
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.bool_)
        self.truncated = np.zeros(capacity, dtype=np.bool_)
        self.discounts = np.zeros(capacity, dtype=np.float32)
        self.pos = 0  # next slot to write
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs: ArrayLike, actions: ArrayLike, rewards: ArrayLike, next_obs: ArrayLike,
            terminated: ArrayLike, truncated: ArrayLike, discounts: ArrayLike) -> NDArray[np.int64]:
        """Store a batch of ``n`` transitions; returns the slots written."""
        actions = np.asarray(actions).reshape(-1)
        n = len(actions)
        if n > self.capacity:  # keep only the newest capacity of them
            cut = n - self.capacity
            return self.add(*(np.asarray(a)[cut:] for a in (obs, actions, rewards, next_obs,
                                                             terminated, truncated, discounts)))
        slots = (self.pos + np.arange(n)) % self.capacity
        self.obs[slots] = obs
        self.next_obs[slots] = next_obs
        self.actions[slots] = actions
        self.rewards[slots] = rewards
        self.terminated[slots] = terminated
        self.truncated[slots] = truncated
        self.discounts[slots] = discounts
        self.pos = int((self.pos + n) % self.capacity)
        self.size = min(self.size + n, self.capacity)
        return slots

    def _gather(self, idx: NDArray[np.int64], weights: NDArray[np.float32]) -> Batch:
        return Batch(self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx],
                     self.terminated[idx], self.truncated[idx], self.discounts[idx], idx, weights)

    def sample(self, batch_size: int, beta: float = 1.0) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement (``beta`` is ignored)."""
        if self.size == 0:
            raise ValueError("sample: the buffer is empty (add transitions first)")
        idx = self.rng.integers(0, self.size, size=batch_size)
        return self._gather(idx, np.ones(batch_size, dtype=np.float32))

    def update_priorities(self, indices: ArrayLike, td_errors: ArrayLike) -> None:
        """No-op for uniform replay (so the learner treats both buffers alike)."""

    # -- persistence (for --resume): plain arrays, no pickle
    def state_arrays(self) -> dict[str, np.ndarray]:
        """The stored data as named arrays (``np.savez`` with ``allow_pickle=False``)."""
        n = self.size
        return {"obs": self.obs[:n], "next_obs": self.next_obs[:n], "actions": self.actions[:n],
                "rewards": self.rewards[:n], "terminated": self.terminated[:n],
                "truncated": self.truncated[:n], "discounts": self.discounts[:n],
                "pos": np.array(self.pos), "size": np.array(self.size)}

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore from :meth:`state_arrays` (the capacity must be at least the saved size)."""
        n = int(arrays["size"])
        if n > self.capacity or arrays["obs"].shape[1:] != self.obs.shape[1:]:
            raise ValueError("replay: saved buffer does not fit this buffer's capacity/obs_dim")
        for name in ("obs", "next_obs", "actions", "rewards", "terminated", "truncated",
                     "discounts"):
            getattr(self, name)[:n] = arrays[name]
        self.size, self.pos = n, int(arrays["pos"]) % self.capacity


class SumTree:
    """A binary tree over ``capacity`` leaves where each node holds the sum of its children.

    Stored in one float64 array of ``2 * leaves`` (``leaves`` the next power of two; node 1 is
    the root, node ``i`` has children ``2i`` and ``2i + 1``). Updates and prefix-sum retrieval
    are vectorised over many leaves at once.
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = int(capacity)
        self.leaves = 1 << max(0, (self.capacity - 1).bit_length())
        self.depth = self.leaves.bit_length() - 1
        self.tree = np.zeros(2 * self.leaves, dtype=np.float64)

    @property
    def total(self) -> float:
        return float(self.tree[1])

    def get(self, indices: ArrayLike) -> NDArray[np.float64]:
        """Leaf values at ``indices``."""
        return self.tree[self.leaves + np.asarray(indices, dtype=np.int64)]

    def update(self, indices: ArrayLike, values: ArrayLike) -> None:
        """Set leaves ``indices`` to ``values`` (duplicate indices: the last value wins)."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        vals = np.broadcast_to(np.asarray(values, dtype=np.float64), idx.shape)
        if np.any(~np.isfinite(vals)) or np.any(vals < 0):
            raise ValueError("priorities: must be finite and >= 0")
        if idx.size == 0:  # nothing to set (an empty buffer restored from a checkpoint)
            return
        node = idx + self.leaves
        self.tree[node] = vals  # fancy assignment: the last duplicate wins
        node = np.unique(node // 2)
        while node[0] >= 1:  # recompute each touched parent from its two children
            self.tree[node] = self.tree[2 * node] + self.tree[2 * node + 1]
            if node[0] == 1:
                break
            node = np.unique(node // 2)

    def find(self, values: ArrayLike) -> NDArray[np.int64]:
        """For each prefix sum ``v`` in ``[0, total)``, the leaf ``i`` with
        ``sum(leaf[:i]) <= v < sum(leaf[:i+1])`` (never a zero leaf, even under rounding)."""
        v = np.asarray(values, dtype=np.float64).copy()
        node = np.ones(len(v), dtype=np.int64)
        for _ in range(self.depth):
            left = 2 * node
            left_sum = self.tree[left]
            # Go right past the left mass, unless rounding would land on an empty right side.
            right = (v >= left_sum) & (self.tree[left + 1] > 0.0)
            right |= left_sum <= 0.0
            v = np.where(right, v - left_sum, v)
            node = np.where(right, left + 1, left)
        return node - self.leaves


class PrioritizedReplayBuffer(ReplayBuffer):
    """Proportional prioritized replay.

    Args:
        capacity, obs_dim, rng: as :class:`ReplayBuffer`.
        alpha: how much priorities count (0: uniform, 1: fully proportional).
        eps: added to ``|TD error|`` so that no transition gets priority 0.
    """

    def __init__(self, capacity: int, obs_dim: int, rng: np.random.Generator,
                 alpha: float = 0.6, eps: float = 1e-3) -> None:
        super().__init__(capacity, obs_dim, rng)
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha: must be in [0, 1], got {alpha}")
        if eps <= 0:
            raise ValueError(f"priority_eps: must be > 0, got {eps}")
        self.alpha, self.eps = float(alpha), float(eps)
        self.tree = SumTree(capacity)
        self.max_priority = 1.0  # new transitions get the largest priority seen so far

    def add(self, obs: ArrayLike, actions: ArrayLike, rewards: ArrayLike, next_obs: ArrayLike,
            terminated: ArrayLike, truncated: ArrayLike, discounts: ArrayLike) -> NDArray[np.int64]:
        slots = super().add(obs, actions, rewards, next_obs, terminated, truncated, discounts)
        self.tree.update(slots, self.max_priority)
        return slots

    def sample(self, batch_size: int, beta: float = 1.0) -> Batch:
        """Stratified proportional sampling with IS weights ``(N P(i))^-beta / max``."""
        if self.size == 0:
            raise ValueError("sample: the buffer is empty (add transitions first)")
        total = self.tree.total
        bounds = np.arange(batch_size + 1, dtype=np.float64) * (total / batch_size)
        u = self.rng.uniform(bounds[:-1], bounds[1:])
        idx = np.minimum(self.tree.find(np.minimum(u, np.nextafter(total, 0.0))), self.size - 1)
        prob = self.tree.get(idx) / total
        weights = (self.size * prob) ** (-beta)
        weights /= weights.max()
        return self._gather(idx, weights.astype(np.float32))

    def update_priorities(self, indices: ArrayLike, td_errors: ArrayLike) -> None:
        """Set priorities ``(|td| + eps)^alpha`` for the sampled slots."""
        prio = (np.abs(np.asarray(td_errors, dtype=np.float64)) + self.eps) ** self.alpha
        self.tree.update(indices, prio)
        self.max_priority = max(self.max_priority, float(prio.max(initial=0.0)))

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        super().load_state_arrays(arrays)
        n = self.size
        prio = arrays.get("priorities", np.full(n, self.max_priority))
        self.tree.update(np.arange(n), prio)
        self.max_priority = float(arrays.get("max_priority", prio.max(initial=1.0)))

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = super().state_arrays()
        out["priorities"] = self.tree.get(np.arange(self.size))
        out["max_priority"] = np.array(self.max_priority)
        return out
