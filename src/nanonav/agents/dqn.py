"""The Double-DQN learner shared by ``dqn`` and ``idqn`` (they differ only in the network).

Per vector-env step (:meth:`DQNLearner.collect`)::

    a      = epsilon-greedy(Q(obs))               epsilon decays linearly over transitions
    obs'   = env.step(a)                          SAME_STEP autoreset: an ended sub-env's real
                                                  last obs is infos["final_obs"], never obs'
    buffer <- (obs, a, R_n, obs_{t+n}, terminated, truncated, gamma^k)   n-step, never across
                                                  an episode boundary
    every 1/updates_per_step steps:
        y    = R_n + gamma^k (1 - terminated) Q_target(obs_{t+n}, argmax_a Q(obs_{t+n}, a))
        loss = mean(w_i huber(Q(obs, a) - y))      w: importance-sampling weights (PER)
        clip grads to max_grad_norm; Adam step; priorities <- |Q(obs, a) - y|
        target <- (1 - tau) target + tau online   (soft update)

A truncated episode (time limit) still bootstraps: only ``terminated`` stops it.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from nanonav.agents.buffers import Batch, PrioritizedReplayBuffer, ReplayBuffer
from nanonav.world.validate import (
    check_settings,
    flag,
    fraction,
    nonnegative,
    positive,
    real,
    whole,
)


@dataclass(frozen=True)
class DQNConfig:
    """Learner settings (the paper preset's values are the defaults where the paper gives one).

    Attributes:
        lr: Adam learning rate.
        batch_size: transitions per gradient step.
        buffer_size: replay capacity (transitions).
        gamma: discount per decision.
        tau: soft target update rate per gradient step.
        eps_start: initial exploration rate.
        eps_end: exploration floor.
        eps_decay: transitions over which epsilon decays linearly to ``eps_end``.
        learning_starts: transitions collected before the first gradient step.
        updates_per_step: gradient steps per vector-env step (may be fractional).
        max_grad_norm: gradient clipping norm.
        huber_delta: Huber loss threshold (in reward units).
        n_step: steps in the return (1: plain one-step targets).
        double: Double-DQN targets (False: max over the target network).
        prioritized: prioritized replay (False: uniform).
        alpha: priority exponent.
        beta_start: initial IS exponent, annealed linearly to 1 over ``beta_steps``.
        beta_steps: transitions over which beta reaches 1.
        priority_eps: added to |TD error| so no transition has priority 0.
    """

    lr: float = positive(1e-4)
    batch_size: int = whole(128, low=1)
    buffer_size: int = whole(100_000, low=1)
    gamma: float = fraction(0.95)
    tau: float = real(0.01, low=0.0, high=1.0, low_open=True)
    eps_start: float = fraction(1.0)
    eps_end: float = fraction(0.01)
    eps_decay: int = whole(100_000, low=1)
    learning_starts: int = whole(2_000, low=0)
    updates_per_step: float = nonnegative(1.0)
    max_grad_norm: float = positive(10.0)
    huber_delta: float = positive(1.0)
    n_step: int = whole(1, low=1)
    double: bool = flag(True)
    prioritized: bool = flag(True)
    alpha: float = nonnegative(0.6)
    beta_start: float = fraction(0.4)
    beta_steps: int = whole(500_000, low=1)
    priority_eps: float = positive(1e-3)

    def __post_init__(self) -> None:
        check_settings(self, "dqn.")


class NStepAccumulator:
    """Turns per-step transitions of ``n_envs`` sub-envs into n-step transitions.

    Pending steps of a sub-env are flushed when its episode ends (terminated or truncated), so
    no transition ever spans two episodes.
    """

    def __init__(self, n_envs: int, obs_dim: int, n: int, gamma: float) -> None:
        self.n, self.gamma = n, gamma
        self.obs = np.zeros((n, n_envs, obs_dim), dtype=np.float32)
        self.act = np.zeros((n, n_envs), dtype=np.int64)
        self.rew = np.zeros((n, n_envs), dtype=np.float64)
        self.count = np.zeros(n_envs, dtype=np.int64)
        self.t = 0
        self.powers = gamma ** np.arange(n + 1)

    def push(self, obs: NDArray, act: NDArray, rew: NDArray, next_obs: NDArray,
             terminated: NDArray, truncated: NDArray,
             active: NDArray | None = None) -> tuple[NDArray, ...]:
        """Add one step for every sub-env; returns the transitions now complete. ``active``
        (default: all): the sub-envs whose step counts; the others (a swarm robot waiting
        for its swarm, between its episodes) add nothing."""
        n = self.n
        if n == 1:  # the common case, no bookkeeping
            if active is not None:
                obs, act, rew, next_obs, terminated, truncated = (
                    a[active] for a in (obs, act, rew, next_obs, terminated, truncated))
            disc = np.full(len(act), self.gamma, dtype=np.float32)
            return obs, act, rew, next_obs, terminated, truncated, disc
        s = self.t % n
        self.obs[s], self.act[s], self.rew[s] = obs, act, rew
        # A waiting sub-env's count stays 0 (its episode was flushed when it ended), so its
        # slots are never read; its next episode's steps are contiguous from then on.
        grow = self.count + 1 if active is None else self.count + active
        self.count = np.minimum(grow, n)
        self.t += 1
        done = terminated | truncated
        order = (self.t - n + np.arange(n)) % n  # slots oldest -> newest
        out: list[tuple[Any, ...]] = []
        ready = np.flatnonzero((self.count == n) & ~done)
        if len(ready):
            ret = self.powers[:n] @ self.rew[order][:, ready]
            out.append((self.obs[order[0], ready], self.act[order[0], ready], ret,
                        next_obs[ready], np.zeros(len(ready), bool), np.zeros(len(ready), bool),
                        np.full(len(ready), self.powers[n])))
        for i in np.flatnonzero(done):  # flush every pending start of an ended episode
            c = int(self.count[i])
            slots = order[n - c:]
            r = self.rew[slots, i]
            for j in range(c):
                ret = float(self.powers[: c - j] @ r[j:])
                out.append((self.obs[slots[j], i][None], self.act[slots[j], i][None],
                            np.array([ret]), next_obs[i][None], terminated[i][None],
                            truncated[i][None], np.array([self.powers[c - j]])))
            self.count[i] = 0
        if not out:
            dim = self.obs.shape[-1]
            empty = np.zeros(0)
            return (np.zeros((0, dim), np.float32), np.zeros(0, np.int64), empty,
                    np.zeros((0, dim), np.float32), empty.astype(bool), empty.astype(bool), empty)
        return tuple(np.concatenate([o[k] for o in out]) for k in range(7))


def real_next_obs(next_obs: NDArray, terminated: NDArray, truncated: NDArray,
                  infos: Mapping[str, Any]) -> NDArray[np.float32]:
    """``next_obs`` with ended sub-envs' rows replaced by their true last observation.

    Under SAME_STEP autoreset the obs returned for an ended sub-env is already the next
    episode's first one; bootstrapping from it would mix two episodes.
    """
    out = np.array(next_obs, dtype=np.float32, copy=True)
    done = np.flatnonzero(np.asarray(terminated) | np.asarray(truncated))
    if len(done):
        if "final_obs" not in infos:
            raise KeyError("infos['final_obs']: the vector env must use SAME_STEP autoreset")
        final = infos["final_obs"]
        for i in done:
            out[i] = final[i]
    return out


DEVICES = ("auto", "cpu", "cuda")


def resolve_device(spec: str) -> torch.device:
    """``auto``: CUDA when torch sees a GPU, else the CPU; ``cpu``; ``cuda`` (an error when
    there is none)."""
    if spec not in DEVICES:
        raise ValueError(f"device: unknown {spec!r} (choose from {', '.join(DEVICES)})")
    if spec == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: cuda asked for, but torch sees no CUDA device "
                         "(use --device auto or cpu)")
    if spec == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(spec)


class DQNLearner:
    """Double DQN with soft target updates, Huber loss, clipping and (prioritized) replay.

    Args:
        q_net: the online network (its copy becomes the target).
        config: learner settings.
        obs_dim: observation length.
        n_envs: sub-envs feeding :meth:`observe` per step.
        rng: generator for exploration and replay sampling.
    """

    def __init__(self, q_net: nn.Module, config: DQNConfig, obs_dim: int, n_envs: int,
                 rng: np.random.Generator, device: torch.device | str = "cpu") -> None:
        self.config = config
        self.device = torch.device(device)
        self.q = q_net.to(self.device)
        self.target = copy.deepcopy(q_net).requires_grad_(False)
        self.optimizer = torch.optim.Adam(self.q.parameters(), lr=config.lr)
        buf_rng, self.explore_rng = rng.spawn(2)
        if config.prioritized:
            self.buffer: ReplayBuffer = PrioritizedReplayBuffer(
                config.buffer_size, obs_dim, buf_rng, config.alpha, config.priority_eps)
        else:
            self.buffer = ReplayBuffer(config.buffer_size, obs_dim, buf_rng)
        self.nstep = NStepAccumulator(n_envs, obs_dim, config.n_step, config.gamma)
        self.n_envs = n_envs
        self.transitions = 0  # env transitions seen
        self._waiting = np.zeros(n_envs, dtype=bool)  # sub-envs whose next step is no transition
        self.updates = 0  # gradient steps taken
        self._credit = 0.0

    # ------------------------------------------------------------------ schedules
    @property
    def epsilon(self) -> float:
        c = self.config
        frac = min(1.0, self.transitions / c.eps_decay)
        return c.eps_start + frac * (c.eps_end - c.eps_start)

    @property
    def beta(self) -> float:
        c = self.config
        return min(1.0, c.beta_start + (1.0 - c.beta_start) * self.transitions / c.beta_steps)

    # ------------------------------------------------------------------- acting
    @torch.no_grad()
    def q_values(self, obs: NDArray) -> NDArray[np.float32]:
        """Online Q-values ``(B, n_actions)`` for a batch of observations."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device)
        return self.q(x).cpu().numpy()

    def act(self, obs: NDArray, epsilon: float | None = None) -> NDArray[np.int64]:
        """Epsilon-greedy actions (``epsilon`` defaults to the schedule's current value)."""
        eps = self.epsilon if epsilon is None else epsilon
        q = self.q_values(obs)
        actions = q.argmax(axis=1).astype(np.int64)
        explore = self.explore_rng.random(len(actions)) < eps
        actions[explore] = self.explore_rng.integers(0, q.shape[1], size=int(explore.sum()))
        return actions

    def observe(self, obs: NDArray, actions: NDArray, rewards: NDArray, next_obs: NDArray,
                terminated: NDArray, truncated: NDArray, infos: Mapping[str, Any]) -> None:
        """Store one vector step (see :func:`real_next_obs` for the autoreset rule)."""
        term = np.asarray(terminated, dtype=bool)
        trunc = np.asarray(truncated, dtype=bool)
        nxt = real_next_obs(next_obs, term, trunc, infos)
        active = None if not self._waiting.any() else ~self._waiting
        tr = self.nstep.push(np.asarray(obs, np.float32), np.asarray(actions, np.int64),
                             np.asarray(rewards, np.float64), nxt, term, trunc, active)
        if len(tr[1]):
            self.buffer.add(*tr)
        self.transitions += len(actions) if active is None else int(active.sum())
        # Swarm robots that left a swarm still flying wait: their next steps are no
        # transitions (the env says so; a single-robot env never does).
        waiting = infos.get("waiting")
        self._waiting = (np.asarray(waiting, dtype=bool) if waiting is not None
                         else np.zeros(self.n_envs, dtype=bool))

    def collect(self, env: Any, obs: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray,
                                                        Mapping[str, Any], list[dict[str, float]]]:
        """One epsilon-greedy vector step, stored, followed by the gradient steps now due.

        Returns ``(next_obs, rewards, terminated, truncated, infos, update_stats)``.
        """
        actions = self.act(obs)
        next_obs, rewards, terminated, truncated, infos = env.step(actions)
        self.observe(obs, actions, rewards, next_obs, terminated, truncated, infos)
        stats = []
        if self.transitions >= self.config.learning_starts and len(self.buffer) > 0:
            self._credit += self.config.updates_per_step
            while self._credit >= 1.0:
                self._credit -= 1.0
                stats.append(self.update())
        return next_obs, rewards, terminated, truncated, infos, stats

    def _tensor(self, values: Any, dtype: torch.dtype | None = None) -> torch.Tensor:
        return torch.as_tensor(values, dtype=dtype, device=self.device)

    # ------------------------------------------------------------------ learning
    def td_target(self, batch: Batch) -> torch.Tensor:
        """``R + discount (1 - terminated) Q_target(s', a*)`` (a* from the online net if
        Double DQN)."""
        nxt = self._tensor(batch.next_obs)
        with torch.no_grad():
            q_next_target = self.target(nxt)
            if self.config.double:
                a_star = self.q(nxt).argmax(dim=1, keepdim=True)
                q_next = q_next_target.gather(1, a_star).squeeze(1)
            else:
                q_next = q_next_target.max(dim=1).values
            keep = self._tensor(batch.discounts) * (1.0 - self._tensor(
                batch.terminated, dtype=torch.float32))
            return self._tensor(batch.rewards) + keep * q_next

    def update(self) -> dict[str, float]:
        """One gradient step on a sampled batch; returns loss, mean Q and mean |TD|."""
        c = self.config
        batch = self.buffer.sample(c.batch_size, beta=self.beta)
        target = self.td_target(batch)
        q_all = self.q(self._tensor(batch.obs))
        q_sa = q_all.gather(1, self._tensor(batch.actions)[:, None]).squeeze(1)
        td = q_sa - target
        loss_each = nn.functional.huber_loss(q_sa, target, reduction="none", delta=c.huber_delta)
        loss = (self._tensor(batch.weights) * loss_each).mean()
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        grad_norm = nn.utils.clip_grad_norm_(self.q.parameters(), c.max_grad_norm)
        self.optimizer.step()
        td_abs = td.detach().abs().cpu().numpy()
        self.buffer.update_priorities(batch.indices, td_abs)
        self.soft_update()
        self.updates += 1
        return {"loss": float(loss.detach()), "q_mean": float(q_sa.detach().mean()),
                "td_abs": float(td_abs.mean()), "grad_norm": float(grad_norm)}

    @torch.no_grad()
    def soft_update(self) -> None:
        """``target <- (1 - tau) target + tau online`` for every parameter and buffer."""
        tgt = list(self.target.parameters())
        src = list(self.q.parameters())
        torch._foreach_lerp_(tgt, src, self.config.tau)

    # --------------------------------------------------------------- persistence
    def state(self) -> dict[str, Any]:
        """JSON-able progress (counters and RNG states) for a resumable checkpoint."""
        return {"transitions": self.transitions, "updates": self.updates, "credit": self._credit,
                "rng_explore": self.explore_rng.bit_generator.state,
                "rng_buffer": self.buffer.rng.bit_generator.state,
                "nstep_t": self.nstep.t}

    def tensors(self) -> dict[str, Any]:
        """Tensor state beyond the online weights: target network and optimizer."""
        return {"target": self.target.state_dict(), "optimizer": self.optimizer.state_dict()}

    def load(self, state: Mapping[str, Any], tensors: Mapping[str, Any]) -> None:
        """Restore what :meth:`state` and :meth:`tensors` saved (online weights separately)."""
        self.transitions = int(state["transitions"])
        self.updates = int(state["updates"])
        self._credit = float(state.get("credit", 0.0))
        self.explore_rng.bit_generator.state = state["rng_explore"]
        self.buffer.rng.bit_generator.state = state["rng_buffer"]
        self.nstep.t = int(state.get("nstep_t", 0))
        self.target.load_state_dict(tensors["target"])
        self.optimizer.load_state_dict(tensors["optimizer"])

