"""The batched simulator both environments run on: N robots, one call per decision.

State lives in pre-allocated arrays over robots. Obstacle sets are padded to fixed counts
(``pack_obstacles`` style, so shapes never change while scenes do) and stored once per distinct
scene in a *slot* table; robot ``i`` flies slot ``slot[i]``, so robots sharing a scene share its
arrays (cache-friendly at batch 4096). A decision applies
each robot's action for ``decision_interval`` physics steps (collisions and the goal are checked
at every physics step), then observes. Two interchangeable back ends compute it:

* ``"numba"`` (default): the fused kernels of :mod:`nanonav.world.kernels`, with a Verlet-list
  broad phase (each robot keeps the obstacles within range + skin of where it last refreshed);
* ``"numpy"``: :func:`nanonav.world.physics.step` and the NumPy geometry; the reference the
  kernels are tested against.

**Randomness.** Robot ``i`` draws everything (scene choice, scene seeds, Brownian noise) from
its own generator ``rngs[i]``. Noise is drawn in blocks of ``max(NOISE_BLOCK,
decision_interval)`` physics steps; at the start of a decision a robot with fewer than
``decision_interval`` samples left draws a new block (the rest is dropped). The rule does not
depend on N, so sub-environment ``i`` of a vector env equals a scalar env with the same
generator, step for step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from nanonav.env import observations as obs_mod
from nanonav.env import rewards as rew_mod
from nanonav.env.scenes import EnvConfigError, SceneEntry, SceneSource
from nanonav.world import kernels
from nanonav.world.geometry import FAR, Obstacles, obstacle_distance, wall_distance
from nanonav.world.physics import N_ACTIONS, Event, PhysicsParams
from nanonav.world.physics import step as physics_step

NOISE_BLOCK = 256
PARALLEL_FROM = 512
BACKENDS = ("numba", "numpy")
_REASON = np.array([Event(e).reason for e in range(len(Event))], dtype=object)
_NONE, _GOAL, _STEP_LIMIT = int(Event.NONE), int(Event.GOAL), int(Event.STEP_LIMIT)


@dataclass(frozen=True)
class DecisionResult:
    """What one decision returns for all N robots (fresh arrays)."""

    obs: NDArray[np.float32]
    reward: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    final_obs: NDArray[np.float32] | None  # rows of ended episodes (others zero), or None
    final_info: dict[str, Any] | None  # per-episode metrics with "_key" masks, or None


class _Noise:
    """Stands in for a Generator inside :func:`physics_step`: hands out pre-drawn noise."""

    def __init__(self, values: NDArray[np.float64]) -> None:
        self.values = values

    def standard_normal(self, shape: tuple[int, ...]) -> NDArray[np.float64]:
        assert shape == self.values.shape
        return self.values


class SlotTable:
    """Padded obstacle arrays, one slot per scene in use, reference-counted and reused."""

    def __init__(self, n_spheres: int, n_boxes: int, capacity: int) -> None:
        self._alloc(n_spheres, n_boxes, max(capacity, 1))
        self._slot_of: dict[int, int] = {}  # id(entry) -> slot
        self._entry: list[SceneEntry | None] = [None] * len(self.radii)
        self._refs = [0] * len(self.radii)
        self._free = list(range(len(self.radii)))[::-1]

    def _alloc(self, s: int, b: int, m: int) -> None:
        self.centers = np.full((m, s, 3), FAR)
        self.radii = np.zeros((m, s))
        self.box_min = np.full((m, b, 3), FAR)
        self.box_max = np.full((m, b, 3), FAR)

    @property
    def width(self) -> int:
        return self.radii.shape[1] + self.box_min.shape[1]

    def _resize(self, s: int, b: int, m: int) -> None:
        old = (self.centers, self.radii, self.box_min, self.box_max)
        m0, s0, b0 = old[1].shape[0], old[1].shape[1], old[2].shape[1]
        self._alloc(s, b, m)
        self.centers[:m0, :s0], self.radii[:m0, :s0] = old[0], old[1]
        self.box_min[:m0, :b0], self.box_max[:m0, :b0] = old[2], old[3]
        self._entry += [None] * (m - m0)
        self._refs += [0] * (m - m0)
        self._free = list(range(m0, m))[::-1] + self._free

    def acquire(self, entry: SceneEntry) -> tuple[int, bool]:
        """The slot holding ``entry`` (filled on first use); True when the widths grew."""
        k = self._slot_of.get(id(entry))
        grew = False
        if k is None:
            o = entry.obstacles
            s, b = max(o.n_spheres, self.radii.shape[1]), max(o.n_boxes, self.box_min.shape[1])
            grew = (s, b) != (self.radii.shape[1], self.box_min.shape[1])
            if grew or not self._free:
                self._resize(s, b, len(self.radii) * (1 if self._free else 2))
            k = self._free.pop()
            self.centers[k], self.radii[k], self.box_min[k], self.box_max[k] = FAR, 0.0, FAR, FAR
            self.centers[k, : o.n_spheres], self.radii[k, : o.n_spheres] = o.centers, o.radii
            self.box_min[k, : o.n_boxes], self.box_max[k, : o.n_boxes] = o.box_min, o.box_max
            self._slot_of[id(entry)] = k
            self._entry[k] = entry  # holds the entry, so its id stays unique while in use
        self._refs[k] += 1
        return k, grew

    def release(self, k: int) -> None:
        self._refs[k] -= 1
        if self._refs[k] == 0:
            entry = self._entry[k]
            del self._slot_of[id(entry)]
            self._entry[k] = None
            self._free.append(k)


class RobotBatch:
    """N robots flying their own scenes; see the module docstring."""

    def __init__(
        self,
        n: int,
        source: SceneSource,
        *,
        physics: PhysicsParams,
        observation: str,
        obs_config: obs_mod.ObservationConfig,
        reward: str,
        reward_config: rew_mod.PaperRewardConfig | rew_mod.ShapedRewardConfig | None,
        decision_interval: int,
        backend: str = "numba",
        parallel: bool = False,
    ) -> None:
        di = decision_interval
        if isinstance(di, bool) or not isinstance(di, int | np.integer) or di < 1:
            raise EnvConfigError(f"decision_interval: must be an integer >= 1, got {di!r}")
        if backend not in BACKENDS:
            raise EnvConfigError(f"backend: unknown backend {backend!r} (choose numba or numpy)")
        if not isinstance(physics, PhysicsParams):
            raise EnvConfigError("physics: must be a PhysicsParams")
        if not isinstance(obs_config, obs_mod.ObservationConfig):
            raise EnvConfigError("obs_config: must be an ObservationConfig")
        self.n = n
        self.source = source
        self.physics = physics
        self.observation = obs_mod.check_kind(observation)
        self.obs_config = obs_config
        self.reward = rew_mod.check_kind(reward)
        self.reward_config = reward_config or rew_mod.default_config(reward)
        rew_mod.compute_reward(self.reward, _empty_inputs(), self.reward_config, physics)
        self.interval = int(decision_interval)
        self.backend = backend
        self.layout = obs_mod.observation_layout(self.observation, obs_config)
        self.obs_low, self.obs_high = obs_mod.observation_bounds(self.observation, obs_config)
        self.obs_dim = len(self.obs_low)
        self._offsets = obs_mod.group_offsets(self.observation, obs_config)
        self._dirs, self._inv_dirs = kernels.ray_tables(obs_config.directions())
        self._range = float(obs_config.sensing_range_mm)
        if physics.d_safe > self._range:
            raise EnvConfigError("obs_config.sensing_range_mm: must be >= physics.d_safe")
        self._skin = 0.25 * self._range
        # Parameter vectors for the kernels (PhysicsParams is frozen: compute them once).
        ph = physics
        self._phys_vec = np.array(
            [ph.dv, ph.v_max, ph.k_d, ph.dt, ph.noise_std, ph.idle_power, ph.goal_radius,
             ph.d_safe, *ph.flow], dtype=np.float64,
        )
        self._sense_vec = np.array([ph.v_max, ph.k_d, ph.f_max_pn], dtype=np.float64)
        self._k_d = ph.k_d
        self._limits: dict[float, int] = {}
        #: Batches at least this large run the kernels on all cores (numba prange). Off by
        #: default: on a machine whose cores are busy, a parallel region waits for its slowest
        #: thread and throughput falls below the serial kernels'.
        self.parallel_from = PARALLEL_FROM if parallel else np.iinfo(np.int64).max
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self._alloc(*source.max_counts())

    # ------------------------------------------------------------------ state

    def _alloc(self, n_spheres: int, n_boxes: int) -> None:
        n = self.n
        self.slots = SlotTable(n_spheres, n_boxes, capacity=min(n, 8))
        self.slot = np.zeros(n, dtype=np.int64)
        self.list_idx = np.zeros((n, self.slots.width), dtype=np.int32)
        self.list_n = np.zeros(n, dtype=np.int32)
        self.list_origin = np.full((n, 3), np.inf)
        self.entries: list[SceneEntry | None] = [None] * n
        self.pos = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.goal = np.zeros((n, 3))
        self.size = np.ones((n, 3))
        self.energy = np.ones(n)
        self.e0 = np.ones(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.limit = np.ones(n, dtype=np.int64)
        self.decisions = np.zeros(n, dtype=np.int64)
        self.path_len = np.zeros(n)
        self.infeasible = np.zeros(n, dtype=np.int64)
        self.near = np.zeros(n, dtype=np.int64)
        self.min_clear = np.full(n, np.inf)
        self.d_goal = np.zeros(n)
        self.d_start = np.zeros(n)  # |p_0 - g| of the running episode (paper reward, eq. 19)
        self.d_obs = np.zeros(n)  # clearance (obstacles and walls), clipped at the range
        self.obs_dist = np.zeros(n)  # obstacle-only distance, clipped at the range
        self.block = max(NOISE_BLOCK, self.interval)  # a decision never runs out of noise
        self.noise = np.zeros((self.block, n, 3))  # step-major: robots read one row together
        self.noise_ptr = np.full(n, self.block, dtype=np.int64)

    def obstacles(self, rows: NDArray[np.integer] | slice = slice(None)) -> Obstacles:
        """Batched obstacle sets of ``rows`` (copies, one per robot)."""
        k = self.slot[rows]
        t = self.slots
        return Obstacles(t.centers[k], t.radii[k], t.box_min[k], t.box_max[k])

    def seed(self, rngs: list[np.random.Generator], rows: list[int] | None = None) -> None:
        """Give robots new generators (all, or ``rows``); drops their noise and scene banks."""
        idx = list(range(self.n)) if rows is None else list(rows)
        for r, g in zip(idx, rngs, strict=True):
            self.rngs[r] = g
        self.noise_ptr[idx] = self.block
        self.source.restart(idx if rows is not None else None)

    def _place(self, row: int, entry: SceneEntry) -> None:
        if self.entries[row] is entry:
            return
        k, grew = self.slots.acquire(entry)
        if self.entries[row] is not None:
            self.slots.release(int(self.slot[row]))
        self.slot[row] = k
        self.entries[row] = entry
        if grew:  # lists index the old layout: widen and rebuild them
            self.list_idx = np.zeros((self.n, self.slots.width), dtype=np.int32)
            self.list_origin[:] = np.inf

    def reset_rows(self, rows: NDArray[np.integer], forced: list[SceneEntry] | None = None) -> None:
        """Start new episodes in ``rows`` (each draws its scene from its own generator)."""
        rows = np.asarray(rows, dtype=np.int64)
        for k, r in enumerate(rows):
            entry = forced[k] if forced is not None else self.source.next(int(r), self.rngs[r])
            self._place(int(r), entry)
        ents = [self.entries[r] for r in rows]
        if len(ents) == 1 or all(e is ents[0] for e in ents):  # common: one scene for all
            e = ents[0]
            self.pos[rows], self.goal[rows], self.size[rows] = e.start, e.goal, e.size
        else:
            self.pos[rows] = np.stack([e.start for e in ents])
            self.goal[rows] = np.stack([e.goal for e in ents])
            self.size[rows] = np.stack([e.size for e in ents])
        lengths = self.size[rows].max(axis=1)
        self.e0[rows] = self.physics.energy_budget(lengths)  # type: ignore[arg-type]
        self.limit[rows] = [self._step_limit(float(L)) for L in lengths]
        self.vel[rows] = 0.0
        self.energy[rows] = 1.0
        for a in (self.steps, self.decisions, self.infeasible, self.near):
            a[rows] = 0
        self.path_len[rows] = 0.0
        self.min_clear[rows] = np.inf
        self.list_origin[rows] = np.inf
        self.d_goal[rows] = np.linalg.norm(self.goal[rows] - self.pos[rows], axis=1)
        self.d_start[rows] = self.d_goal[rows]

    def _step_limit(self, length: float) -> int:
        limit = self._limits.get(length)
        if limit is None:
            limit = self._limits[length] = self.physics.step_limit(length)
        return limit

    # --------------------------------------------------------------- stepping

    def check_actions(self, actions: Any) -> NDArray[np.int64]:
        a = np.asarray(actions)
        if a.dtype == np.int64 and a.shape == (self.n,) and 0 <= a.min() and a.max() < N_ACTIONS:
            return a  # the common case, checked cheaply
        whole = np.issubdtype(a.dtype, np.floating) and bool(np.all(a == np.round(a)))
        if a.shape != (self.n,) or not (np.issubdtype(a.dtype, np.integer) or whole):
            raise EnvConfigError(
                f"action: expected {self.n} integer action(s) in [0, {N_ACTIONS - 1}], got "
                f"{actions!r}"
            )
        bad = (a < 0) | (a >= N_ACTIONS)
        if np.any(bad):
            raise EnvConfigError(
                f"action: must be an integer in [0, {N_ACTIONS - 1}], got {a[bad][0]}"
            )
        return a.astype(np.int64)

    def _ensure_noise(self) -> None:
        """Rows with fewer than ``interval`` noise samples left draw a new block."""
        if self.physics.noise_std <= 0:
            return
        need = np.flatnonzero(self.noise_ptr > self.block - self.interval)
        for r in need:
            self.noise[:, r] = self.rngs[r].standard_normal((self.block, 3))
        self.noise_ptr[need] = 0

    def observe(self, rows: NDArray[np.integer] | None = None) -> NDArray[np.float32]:
        """Observations of ``rows`` (all by default); refreshes d_obs and the broad phase."""
        idx = np.arange(self.n) if rows is None else np.asarray(rows, dtype=np.int64)
        if self.backend == "numba":
            out = np.empty((len(idx), self.obs_dim), dtype=np.float32)
            sense = kernels.sense_parallel if len(idx) >= self.parallel_from else kernels.sense
            sense(
                idx, self.pos, self.vel, self.goal, self.size, self.energy, self.steps, self.limit,
                self.slot, *self._slot_arrays(),
                self.list_idx, self.list_n, self.list_origin, self._range, self._skin,
                self._dirs, self._inv_dirs, self._offsets, self._sense_vec,
                self.obs_low, self.obs_high,
                self.obs_dist, self.d_obs, self.min_clear, out,
            )
            return out
        o = self.obstacles(idx)
        p = self.pos[idx]
        od = np.minimum(obstacle_distance(p, o), self._range)
        self.obs_dist[idx] = od
        self.d_obs[idx] = np.minimum(od, wall_distance(p, self.size[idx]))
        self.min_clear[idx] = np.minimum(self.min_clear[idx], self.d_obs[idx])
        return obs_mod.observe(
            self.observation, self.obs_config, position=p, velocity=self.vel[idx],
            goal=self.goal[idx], size=self.size[idx], energy=self.energy[idx],
            steps=self.steps[idx], step_limit=self.limit[idx], obstacles=o, physics=self.physics,
        )

    def _slot_arrays(self) -> tuple[NDArray[np.float64], ...]:
        t = self.slots
        return t.centers, t.radii, t.box_min, t.box_max

    def _advance(self, actions: NDArray[np.int64]) -> tuple[NDArray[np.int8], ...]:
        """Fly one decision; returns the ending event, infeasible proposals and steps taken."""
        self._ensure_noise()
        event = np.zeros(self.n, dtype=np.int8)
        infeasible = np.zeros(self.n, dtype=np.int64)
        taken = np.zeros(self.n, dtype=np.int64)
        if self.backend == "numba":
            fly = kernels.fly_parallel if self.n >= self.parallel_from else kernels.fly
            fly(
                actions, self.interval, self._phys_vec, self.pos, self.vel, self.energy,
                self.e0, self.steps, self.limit, self.goal, self.size,
                self.slot, *self._slot_arrays(),
                self.list_idx, self.list_n, self.list_origin, self._range, self._skin,
                self.noise, self.noise_ptr, self.obs_dist, self.path_len, self.near,
                self.min_clear, event, infeasible, taken,
            )
        else:
            self._advance_numpy(actions, event, infeasible, taken)
        self.infeasible += infeasible
        return event, infeasible, taken

    def _advance_numpy(self, actions, event, infeasible, taken) -> None:
        active = np.ones(self.n, dtype=bool)
        std = self.physics.noise_std
        for _ in range(self.interval):
            rows = np.flatnonzero(active)
            if rows.size == 0:
                break
            noise = np.zeros((rows.size, 3))
            if std > 0:
                noise = self.noise[self.noise_ptr[rows], rows]
                self.noise_ptr[rows] += 1
            o = self.obstacles(rows)
            out = physics_step(
                self.pos[rows], self.vel[rows], self.energy[rows], actions[rows], self.goal[rows],
                obstacles=o, size=self.size[rows], params=self.physics, rng=_Noise(noise),  # type: ignore[arg-type]
            )
            self.path_len[rows] += np.linalg.norm(out.position - self.pos[rows], axis=1)
            self.pos[rows], self.vel[rows] = out.position, out.velocity
            self.energy[rows] = out.energy
            self.steps[rows] += 1
            taken[rows] += 1
            infeasible[rows] += ~out.feasible
            od = np.minimum(obstacle_distance(out.position, o), self._range)
            self.obs_dist[rows] = od
            self.near[rows] += od < self.physics.d_safe
            clear = np.minimum(od, wall_distance(out.position, self.size[rows]))
            self.min_clear[rows] = np.minimum(self.min_clear[rows], clear)
            ev = out.event.copy()
            ev[(ev == Event.NONE) & (self.steps[rows] >= self.limit[rows])] = Event.STEP_LIMIT
            event[rows] = ev
            active[rows] = ev == Event.NONE

    def step(self, actions: Any, autoreset: bool = True) -> DecisionResult:
        """One decision for all robots; ended ones restart in the same step when ``autoreset``
        (their last observation is then in ``final_obs``)."""
        a = self.check_actions(actions)
        d_prev, e_prev = self.d_goal.copy(), self.energy.copy()
        event, infeasible, taken = self._advance(a)
        self.decisions += 1
        diff = self.goal - self.pos
        self.d_goal = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        obs = self.observe()
        inputs = rew_mod.RewardInputs(
            d_goal_prev=d_prev, d_goal=self.d_goal.copy(), d_obs=self.d_obs.copy(),
            resistance=self._k_d * np.sqrt(np.einsum("ij,ij->i", self.vel, self.vel)),
            energy_prev=e_prev, energy=self.energy.copy(), infeasible=infeasible, taken=taken,
            event=event, d_goal_start=self.d_start.copy(),
        )
        reward = rew_mod.compute_reward(self.reward, inputs, self.reward_config, self.physics)
        terminated = (event != _NONE) & (event != _STEP_LIMIT)
        truncated = event == _STEP_LIMIT
        done = np.flatnonzero(terminated | truncated)
        final_obs = final_info = None
        if done.size:
            final_obs = np.zeros_like(obs)
            final_obs[done] = obs[done]
            final_info = self.episode_info(done, event)
            if autoreset:
                self.reset_rows(done)
                obs[done] = self.observe(done)
        return DecisionResult(obs, reward, terminated, truncated, final_obs, final_info)

    def episode_info(self, rows: NDArray[np.int64], event: NDArray[np.int8]) -> dict[str, Any]:
        """Per-episode metrics of the ended ``rows`` as arrays over all N, with masks."""
        mask = np.zeros(self.n, dtype=bool)
        mask[rows] = True
        mask.flags.writeable = False  # one mask shared by every key
        steps = np.maximum(self.steps[rows], 1)
        ents = [self.entries[r] for r in rows]
        values: dict[str, Any] = {
            "reason": _REASON[event[rows]],
            "success": event[rows] == _GOAL,
            "path_length_mm": self.path_len[rows],
            "straight_distance_mm": np.array([e.straight_distance for e in ents]),
            "energy_left": self.energy[rows],
            "steps": self.steps[rows],
            "decisions": self.decisions[rows],
            "infeasible_actions": self.infeasible[rows],
            "feasible_fraction": 1.0 - self.infeasible[rows] / steps,
            "near_steps": self.near[rows],
            "near_fraction": self.near[rows] / steps,
            "min_clearance_mm": self.min_clear[rows],
            "position": self.pos[rows],
            "scene_seed": np.array([e.seed for e in ents], dtype=np.int64),
            "kind": np.array([e.kind for e in ents], dtype=object),
            "difficulty": np.array([e.difficulty for e in ents], dtype=object),
        }
        info: dict[str, Any] = {}
        for key, v in values.items():
            if v.dtype == object:
                full = np.full(self.n, None, dtype=object)
            else:
                full = np.zeros((self.n, *v.shape[1:]), dtype=v.dtype)
            full[rows] = v
            info[key] = full
            info[f"_{key}"] = mask
        return info


def _empty_inputs() -> rew_mod.RewardInputs:
    z = np.zeros(1)
    i = np.zeros(1, dtype=np.int64)
    return rew_mod.RewardInputs(z, z, z, z, z, z, i, i + 1, i, z + 1.0)
