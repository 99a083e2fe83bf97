"""Training a ``dqn`` or ``idqn`` agent on :class:`~nanonav.env.NanoNavVectorEnv`.

:func:`train` reads top to bottom (CleanRL style)::

    build env (curriculum sampler), network, learner; or restore them from checkpoint.pt
    loop until the step or minute budget is spent:
        one epsilon-greedy vector step + the gradient steps now due   (learner.collect)
        finished episodes -> metrics.jsonl, curriculum.record
        every ``log_every_s``: an update-window record (loss, mean Q, epsilon, stage)
        every ``checkpoint_every_s``: checkpoint.pt (+ replay.npz), atomically
    at the end: checkpoint.pt and model.pt (weights + config only: what gets shipped)

Files in ``out``: ``config.json`` (the full :class:`TrainConfig`), ``metrics.jsonl`` (one JSON
object per line, ``"type": "episode" | "window"``), ``checkpoint.pt`` (resumable), ``replay.npz``
(the replay buffer, for ``--resume``), ``model.pt`` (inference). ``--resume`` continues the step
counters, schedules, curriculum stage, optimizer and replay; episodes that were running at the
kill restart from fresh scenes.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from nanonav.agents.checkpoints import (
    Checkpoint,
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
    warm_start,
)
from nanonav.agents.curriculum import Curriculum, CurriculumConfig
from nanonav.agents.dqn import DEVICES, DQNConfig, DQNLearner, resolve_device
from nanonav.agents.fields import check_values
from nanonav.agents.networks import NetworkConfig, build_network
from nanonav.agents.settings import (  # noqa: F401  (re-exported: the training API)
    EnvSettings,
    layout_from_json,
    layout_to_json,
    make_vector_env,
    policy_layout,
)
from nanonav.world.files import FolderLock, atomic_save, atomic_write_text, fsync_dir
from nanonav.world.seeds import resumed_env_seed, training_streams
from nanonav.world.validate import check_settings, flag, nonnegative, one_of, positive, whole

ALGOS = ("dqn", "idqn")


@dataclass(frozen=True)
class TrainConfig:
    """Everything one training run depends on.

    Attributes:
        algo: ``dqn`` or ``idqn`` (sets ``network.arch``).
        seed: master seed (env, learner, network init all derive from it).
        env, network, dqn, curriculum: component settings.
        torch_threads: intra-op threads for torch (the env shares the same cores).
        checkpoint_every_s: seconds between resumable checkpoints.
        log_every_s: seconds between update-window records.
        save_replay: keep the replay buffer with each checkpoint (needed for an exact resume).
        device: where the network learns: ``auto`` (CUDA when torch sees one, else the CPU),
            ``cpu`` or ``cuda``. The env steps on the CPU either way; models are saved with
            CPU tensors, so a model trained on a GPU plans anywhere.
        init_from: start from a trained model's weights (a shipped name such as ``gidqn``,
            or a model file) instead of a random initialisation: every tensor the two
            networks share is copied (:func:`~nanonav.agents.checkpoints.warm_start`), new
            tokens' embeddings keep their initialisation. None: train from scratch.
    """

    algo: str = one_of("idqn", ALGOS)
    seed: int = whole(0, low=0)
    env: EnvSettings = field(default_factory=EnvSettings)
    network: NetworkConfig = field(default_factory=NetworkConfig)
    dqn: DQNConfig = field(default_factory=DQNConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    torch_threads: int = whole(1, low=1, high=1024)
    checkpoint_every_s: float = positive(180.0)
    log_every_s: float = nonnegative(10.0)
    save_replay: bool = flag(True)
    device: str = one_of("auto", DEVICES)
    init_from: str | None = None

    def __post_init__(self) -> None:
        check_settings(self, "config.")
        if self.init_from is not None and (not isinstance(self.init_from, str)
                                           or not self.init_from):
            raise ValueError(f"config.init_from: must be a model name or file, got "
                             f"{self.init_from!r}")
        if self.network.arch != self.algo:
            object.__setattr__(self, "network",
                               dataclasses.replace(self.network, arch=self.algo))

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(data: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict`; unknown keys are an error naming the key."""
        sections = {"env": EnvSettings, "network": NetworkConfig, "dqn": DQNConfig,
                    "curriculum": CurriculumConfig}
        data = dict(data)
        kwargs: dict[str, Any] = {}
        for name, cls in sections.items():
            if name in data:
                kwargs[name] = (EnvSettings.from_dict(data.pop(name), "config.env")
                                if cls is EnvSettings else _build(cls, data.pop(name), name))
        top = {f.name for f in dataclasses.fields(TrainConfig)}
        for key, value in data.items():
            if key not in top:
                raise ValueError(f"config.{key}: unknown setting (known: {', '.join(sorted(top))})")
            kwargs[key] = value
        return TrainConfig(**kwargs)


def _build(cls: type, values: Any, where: str) -> Any:
    if not isinstance(values, dict):
        raise ValueError(f"config.{where}: must be a mapping, got {type(values).__name__}")
    check_values(cls, values, f"config.{where}")  # unknown keys and wrong types, one line
    fixed = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return cls(**fixed)


@dataclass(frozen=True)
class Budget:
    """When to stop: after ``steps`` env transitions or ``minutes`` of wall clock (either).

    Both count the whole run: a ``--resume`` after a kill continues towards the same totals
    (the transitions and the training time saved in the checkpoint count), so a resumed run
    ends where the uninterrupted one would have.
    """

    steps: int | None = None
    minutes: float | None = None

    def done(self, transitions: int, elapsed_s: float) -> bool:
        """Whether a run with ``transitions`` so far and ``elapsed_s`` seconds of training
        (all sessions together) has used its budget."""
        if self.steps is not None and transitions >= self.steps:
            return True
        return self.minutes is not None and elapsed_s >= 60.0 * self.minutes

    def __post_init__(self) -> None:
        if self.steps is None and self.minutes is None:
            raise ValueError("budget: give --steps or --minutes")
        steps, minutes = self.steps, self.minutes
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int)
                                  or steps < 1):
            raise ValueError(f"steps: must be an integer >= 1, got {steps!r}")
        if minutes is not None and not (isinstance(minutes, int | float)
                                        and math.isfinite(minutes) and minutes > 0):
            raise ValueError(f"minutes: must be a finite number > 0, got {minutes!r}")


# ---------------------------------------------------------------------------- presets

PRESETS_DIR = Path(__file__).with_name("presets")


def available_presets() -> list[str]:
    """Names of the shipped presets (``presets/*.yaml``)."""
    return sorted(p.stem for p in PRESETS_DIR.glob("*.yaml"))


def load_preset(name: str) -> dict[str, Any]:
    """A preset's settings: a shipped name (``default``, ``paper``) or a YAML file path."""
    import yaml

    path = PRESETS_DIR / f"{name}.yaml"
    if not path.is_file():
        path = Path(name)
        if path.suffix not in (".yaml", ".yml") or not path.is_file():
            raise ValueError(f"preset: unknown preset {name!r} "
                             f"(choose from {', '.join(available_presets())} or a .yaml file)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except UnicodeDecodeError:
        raise ValueError(f"preset {name!r}: not a UTF-8 text file") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"preset {name!r}: {_yaml_problem(exc)}") from None
    if not isinstance(data, dict):
        raise ValueError(f"preset {name!r}: must be a YAML mapping of sections")
    return data


def _yaml_problem(exc: Exception) -> str:
    """One line for a YAML error: where, and what (a refused ``!!python`` tag says so)."""
    mark = getattr(exc, "problem_mark", None)
    at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
    if "constructor for the tag" in problem:
        return (f"a YAML tag{at} asks to build an object ({problem[:120]}); presets are plain "
                "data, so tags are refused")
    return f"not valid YAML{at} ({problem[:160]})"


def config_from_preset(preset: str, algo: str, seed: int, **top: Any) -> TrainConfig:
    """The :class:`TrainConfig` of ``preset`` for ``algo`` and ``seed``.

    A preset may hold ``network_dqn`` / ``network_idqn`` sections, merged over ``network``
    for that algorithm only.
    """
    data = load_preset(preset)
    net = dict(data.pop("network", None) or {})
    for a in ALGOS:
        extra = data.pop(f"network_{a}", None) or {}
        if a == algo:
            net.update(extra)
    data["network"] = {**net, "arch": algo}
    return TrainConfig.from_dict({**data, **top, "algo": algo, "seed": seed})


# ----------------------------------------------------------------------- env building


def init_model(spec: str, algo: str, what: str = "init_from") -> Checkpoint:
    """The trained model a run of ``algo`` starts from (``init_from``: a shipped name or a
    file), or :class:`CheckpointError` naming ``what`` (``--init-from`` on the command line),
    the model, what is wrong and what would work."""
    from nanonav.agents.models import (  # shipped names resolve there
        GUIDED,
        PAPER_MODELS,
        SHIPPED,
        SWARM_MODELS,
        resolve_checkpoint,
    )

    names = ", ".join((*SHIPPED, *GUIDED, *SWARM_MODELS, *PAPER_MODELS))
    try:
        path = resolve_checkpoint(spec)
        ck = load_checkpoint(path)
    except CheckpointError as exc:
        reason = str(exc).removeprefix("checkpoint: ")
        reason = reason.removeprefix(f"checkpoint {str(spec)!r}: ")
        raise CheckpointError(f"{what}: cannot start from {spec!r}: {reason}; or give a "
                              f"shipped model name ({names})") from None
    held = ck.config.get("algo") if isinstance(ck.config, dict) else None
    if held != algo:
        raise CheckpointError(f"{what}: {spec!r} is a model trained with --algo {held}, and "
                              f"this run trains --algo {algo}: fine-tuning copies weights "
                              f"between networks of one kind (train with --algo {held}, or "
                              f"start from a model trained with --algo {algo})")
    return ck


def make_network(config: TrainConfig, obs_dim: int, layout: dict[str, slice],
                 seed: int) -> torch.nn.Module:
    """The Q-network for the env's ``layout`` (less ``config.env.drop``), initialised from
    ``seed`` without touching torch's global RNG."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return build_network(config.network, obs_dim, policy_layout(layout, config.env.drop))


def inference_config(config: TrainConfig, obs_dim: int, layout: dict[str, slice]) -> dict:
    """What a planner needs to rebuild the network and the env it was trained in. ``layout``
    is saved as the network reads it (the env's, less ``config.env.drop``)."""
    layout = policy_layout(layout, config.env.drop)
    return {"algo": config.algo, "obs_dim": obs_dim, "layout": layout_to_json(layout),
            "network": dataclasses.asdict(config.network),
            "env": dataclasses.asdict(config.env), "gamma": config.dqn.gamma,
            "train": config.to_dict()}


# ---------------------------------------------------------------------------- logging


class _Log:
    """Append-only JSONL metrics (flushed per line) and optional TensorBoard.

    ``keep_bytes``: cut the file back to that length first. A resumed run passes the length
    the log had at its checkpoint, so the episodes between that checkpoint and the kill,
    which the resumed run plays again differently, are not in the log twice.
    """

    def __init__(self, out: Path, keep_bytes: int | None = None) -> None:
        path = out / METRICS
        if keep_bytes is not None and path.exists() and path.stat().st_size > keep_bytes:
            with open(path, "rb+") as f:
                f.truncate(keep_bytes)
                os.fsync(f.fileno())
        self.fh = path.open("ab")
        self.tb = None
        try:  # TensorBoard only when installed
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(out / "tb"))
        except Exception:  # ImportError, or a broken tensorboard install
            self.tb = None

    def write(self, record: dict[str, Any], step: int) -> None:
        self.fh.write((json.dumps(record) + "\n").encode("utf-8"))
        self.fh.flush()
        if self.tb is not None and record.get("type") == "window":
            for k, v in record.items():
                if isinstance(v, int | float) and k not in ("transitions",):
                    self.tb.add_scalar(k, v, step)

    def sync(self) -> int:
        """Flush and fsync the log; its length in bytes (what a checkpoint records)."""
        self.fh.flush()
        os.fsync(self.fh.fileno())
        return self.fh.tell()

    def close(self) -> None:
        self.fh.close()
        if self.tb is not None:
            self.tb.close()


#: Files of a run folder (besides config.json and tb/).
METRICS, REPLAY, REPLAY_NEXT = "metrics.jsonl", "replay.npz", "replay.next.npz"
#: Seconds to the first periodic checkpoint (then every ``checkpoint_every_s``).
FIRST_CHECKPOINT_S = 30.0
#: Settings a resumed run may change: they decide when files are written, not what is learned.
RESUMABLE_CHANGES = ("checkpoint_every_s", "log_every_s", "device")
_FAULTS: dict[str, int] = {}


def _fault(point: str) -> None:
    """Test hook for kill tests: ``NANONAV_FAULT=point[:n]`` SIGKILLs this process the n-th
    time (default the first) it reaches ``point`` (``after_replay``, ``after_checkpoint``)."""
    spec = os.environ.get("NANONAV_FAULT")
    if not spec or spec.split(":")[0] != point:
        return
    _FAULTS[point] = _FAULTS.get(point, 0) + 1
    nth = spec.split(":")[1] if ":" in spec else "1"
    if str(_FAULTS[point]) == nth:
        os.kill(os.getpid(), signal.SIGKILL)


def config_differences(saved: TrainConfig, asked: TrainConfig) -> list[str]:
    """Dotted settings where ``asked`` differs from ``saved`` (``env.n_envs: 8 -> 16``),
    leaving out :data:`RESUMABLE_CHANGES`."""

    def flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            if isinstance(v, dict) and k != "reward_overrides":
                out.update(flat(v, f"{prefix}{k}."))
            else:
                out[f"{prefix}{k}"] = v
        return out

    a, b = flat(saved.to_dict()), flat(asked.to_dict())
    return [f"{k}: {a.get(k)!r} -> {b.get(k)!r}" for k in sorted(set(a) | set(b))
            if a.get(k) != b.get(k) and k not in RESUMABLE_CHANGES]


def saved_config(out: str | os.PathLike[str]) -> TrainConfig:
    """The :class:`TrainConfig` of the run whose checkpoint is in ``out`` (for ``--resume``)."""
    path = Path(out) / "checkpoint.pt"
    if not path.is_file():
        raise ValueError(f"--resume: {str(out)!r} holds no checkpoint.pt to resume "
                         "(start the run without --resume)")
    return TrainConfig.from_dict(load_checkpoint(path).config["train"])


def _replay_seq(path: Path) -> int | None:
    """The checkpoint number a replay file was written for (None: unreadable or older)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return int(z["checkpoint_seq"]) if "checkpoint_seq" in z.files else None
    except (OSError, ValueError, KeyError):
        return None


# ------------------------------------------------------------------------------ train


@dataclass
class TrainResult:
    """Summary of a finished run."""

    out: Path
    transitions: int
    updates: int
    episodes: int
    elapsed_s: float
    success_rate: float  # rolling, last 200 episodes
    stage: int


def train(config: TrainConfig, budget: Budget, out: str | os.PathLike[str], *,
          resume: bool = False, progress: bool = True) -> TrainResult:
    """Train an agent; see the module docstring for what is written to ``out``."""
    previous = _stop_on_sigterm()
    try:
        run = _Run(config, budget, Path(out), resume)
        try:
            return run.loop(progress)
        finally:
            run.close()
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _stop_on_sigterm() -> Any:
    """Treat SIGTERM (``kill PID``) like Ctrl-C, so the run checkpoints before it stops."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        return None


class _Run:
    """The state of one training run (kept in one place so :func:`train` stays readable)."""

    def __init__(self, config: TrainConfig, budget: Budget, out: Path, resume: bool) -> None:
        self.out, self.budget = out, budget
        self.ckpt_path = out / "checkpoint.pt"
        self.lock = FolderLock(out, "out").acquire()  # one writer per run folder
        try:
            self._setup(config, resume)
        except BaseException:
            self.lock.release()
            raise

    def _setup(self, config: TrainConfig, resume: bool) -> None:
        out = self.out
        prior: Checkpoint | None = None
        if resume:
            saved = saved_config(out)
            diffs = config_differences(saved, config)
            if diffs:
                more = f" and {len(diffs) - 3} more" if len(diffs) > 3 else ""
                raise ValueError(f"--resume: {str(out)!r} holds a run with other settings "
                                 f"({'; '.join(diffs[:3])}{more}); leave those options out "
                                 "to continue it as it was, or train into a new --out")
            prior = load_checkpoint(self.ckpt_path)
        else:
            self._check_fresh(out)
        self.config = config
        self.seq = 0  # checkpoints written by this run (all sessions), ties replay to state
        if prior is None:
            for name in (REPLAY, REPLAY_NEXT):
                (out / name).unlink(missing_ok=True)  # left by a run killed before any state
            atomic_write_text(out / "config.json", json.dumps(config.to_dict(), indent=2) + "\n")
        torch.set_num_threads(config.torch_threads)

        # Seeds: one child each for the env, the learner and the network init.
        env_ss, learner_ss, net_seed = training_streams(config.seed)
        self.curriculum = Curriculum(config.curriculum, seed=config.seed,
                                     robots=config.env.swarm_size)
        self.env = make_vector_env(config.env, config.dqn.gamma,
                                   scenario_sampler=self.curriculum.sampler)
        self.layout = dict(self.env.observation_layout)
        self.obs_dim = int(self.env.single_observation_space.shape[0])
        self.net = make_network(config, self.obs_dim, self.layout,
                                net_seed)
        if prior is None and config.init_from is not None:  # fine-tune a trained model
            self._warm_start(config.init_from)
        self.device = resolve_device(config.device)
        self.learner = DQNLearner(self.net, config.dqn, self.obs_dim, self.env.num_envs,
                                  np.random.default_rng(learner_ss), self.device)
        self.elapsed_before, self.episodes = 0.0, 0
        keep_bytes = 0  # a fresh run starts an empty log
        if prior is not None:
            keep_bytes = self._restore(prior)
        # A resumed run resets its envs from a seed that depends on how far it got.
        self.env_seed = resumed_env_seed(env_ss, self.learner.transitions)
        self.log = _Log(out, keep_bytes)
        self.t0 = time.monotonic()
        self.recent: deque[bool] = deque(maxlen=200)  # rolling success, last 200 episodes
        self.ep_return = np.zeros(self.env.num_envs)
        self._reset_window()

    def _warm_start(self, spec: str) -> None:
        warm_start(self.net, init_model(spec, self.config.algo).model)

    @staticmethod
    def _check_fresh(out: Path) -> None:
        """A new run needs a folder without another run's state or log in it."""
        metrics = out / METRICS
        if ((out / "checkpoint.pt").exists() or (out / "model.pt").exists()
                or (metrics.exists() and metrics.stat().st_size > 0)):
            raise ValueError(f"out: {str(out)!r} already holds a run "
                             "(use --resume to continue it, or a new --out)")

    def _restore(self, prior: Checkpoint) -> int | None:
        """Weights, optimizer, schedules, curriculum and replay from the last checkpoint;
        returns the length the metrics log had then (None: not recorded)."""
        state = prior.state
        self.net.load_state_dict(prior.model)
        self.learner.load(state["learner"], prior.tensors)
        self.curriculum.load_state_dict(state["curriculum"])
        self.elapsed_before = float(state.get("elapsed_s", 0.0))
        self.episodes = int(state.get("episodes", 0))
        seq = state.get("checkpoint_seq")
        self.seq = int(seq or 0)
        replay, nxt = self.out / REPLAY, self.out / REPLAY_NEXT
        if nxt.exists():  # a kill came between the replay write and its rename
            if seq is not None and _replay_seq(nxt) == seq:  # ... after the checkpoint
                os.replace(nxt, replay)
                fsync_dir(self.out)
            else:  # ... before it: that buffer is newer than the state, drop it
                nxt.unlink()
        if self.config.save_replay:
            if not replay.exists():
                raise ValueError(f"--resume: {str(replay)!r} is missing, so the run cannot "
                                 "continue exactly (restore it, or start a new --out)")
            found = _replay_seq(replay)
            if seq is not None and found != seq:
                raise ValueError(f"--resume: {str(replay)!r} belongs to checkpoint "
                                 f"{found}, checkpoint.pt is number {seq}; they disagree, "
                                 "so the run cannot continue exactly (start a new --out)")
            with np.load(replay, allow_pickle=False) as z:
                self.learner.buffer.load_state_arrays(dict(z))
        keep = state.get("metrics_bytes")
        return None if keep is None else int(keep)

    def elapsed(self) -> float:
        return self.elapsed_before + time.monotonic() - self.t0

    def _reset_window(self) -> None:
        self.window: list[dict[str, float]] = []
        self.win_eps = {"n": 0, "success": 0, "collision": 0, "reward": 0.0}

    def finished(self) -> bool:
        return self.budget.done(self.learner.transitions, self.elapsed())

    def loop(self, progress: bool) -> TrainResult:
        cfg, learner = self.config, self.learner
        obs, _ = self.env.reset(seed=self.env_seed)
        if self.seq == 0:
            self.checkpoint()  # a run killed from now on can resume
        last_ckpt = last_log = time.monotonic()
        every = min(FIRST_CHECKPOINT_S, cfg.checkpoint_every_s)  # the first one comes early
        bar = _progress_bar(progress, self.budget, learner.transitions)
        try:
            while not self.finished():
                # 1. act, step, store, learn
                obs, rewards, terminated, truncated, infos, stats = learner.collect(self.env, obs)
                self.window += stats
                self.ep_return += rewards
                # 2. book-keep finished episodes
                for i in np.flatnonzero(terminated | truncated):
                    self._episode_end(_final_info(infos, int(i)), int(i))
                # 3. periodic window record, progress bar and checkpoint
                now = time.monotonic()
                if now - last_log >= cfg.log_every_s:
                    rec = _window_record(self.window, self.win_eps, learner, self.curriculum,
                                         self.elapsed())
                    self.log.write(rec, learner.transitions)
                    _show(bar, rec, self.recent, learner)
                    self._reset_window()
                    last_log = now
                if bar is not None:
                    done = learner.transitions if self.budget.steps else round(self.elapsed())
                    bar.update(max(0, min(done, bar.total) - bar.n))
                if now - last_ckpt >= every:
                    self.checkpoint()
                    last_ckpt, every = now, cfg.checkpoint_every_s
            self.checkpoint(final=True)
        except KeyboardInterrupt:  # Ctrl-C: keep what was learned, then stop
            self.checkpoint()
            raise
        finally:
            if bar is not None:
                bar.close()
        return TrainResult(self.out, learner.transitions, learner.updates, self.episodes,
                           self.elapsed(), self.success_rate(), self.curriculum.stage)

    def success_rate(self) -> float:
        return float(np.mean(self.recent)) if self.recent else float("nan")

    def _episode_end(self, info: dict[str, Any], i: int) -> None:
        self.episodes += 1
        success = bool(info.get("success", False))
        self.recent.append(success)
        advanced = self.curriculum.record(str(info.get("kind")), str(info.get("difficulty")),
                                          success)
        w = self.win_eps
        w["n"] += 1
        w["success"] += success
        w["collision"] += info.get("reason") == "collision"
        w["reward"] += float(self.ep_return[i])
        t = self.learner.transitions
        self.log.write({"type": "episode", "episode": self.episodes, "transitions": t,
                        "time_s": round(self.elapsed(), 3),
                        "return": round(float(self.ep_return[i]), 4),
                        "stage": self.curriculum.stage,
                        **{k: _jsonable(info.get(k)) for k in _EPISODE_KEYS}}, t)
        self.ep_return[i] = 0.0
        if advanced:
            self.log.write({"type": "stage", "stage": self.curriculum.stage,
                            "name": self.curriculum.current.name, "transitions": t,
                            "time_s": round(self.elapsed(), 3)}, t)

    def checkpoint(self, final: bool = False) -> None:
        """Resumable checkpoint (+ replay) atomically; at the end also the inference model.

        The replay buffer is written first as ``replay.next.npz``, then ``checkpoint.pt``,
        then the buffer is renamed to ``replay.npz``. Both carry the checkpoint's number, so
        whichever step a kill interrupts, ``--resume`` finds a buffer and a state that agree
        (see :meth:`_restore`). The state also records the metrics log's length.
        """
        learner = self.learner
        self.seq += 1
        st = {"learner": learner.state(), "curriculum": self.curriculum.state_dict(),
              "elapsed_s": self.elapsed(), "episodes": self.episodes,
              "checkpoint_seq": self.seq, "metrics_bytes": self.log.sync()}
        cfg = inference_config(self.config, self.obs_dim, self.layout)
        if self.config.save_replay:
            arrays = {**learner.buffer.state_arrays(), "checkpoint_seq": np.array(self.seq)}
            atomic_save(self.out / REPLAY_NEXT, lambda fh: np.savez(fh, **arrays))
            _fault("after_replay")
        save_checkpoint(self.ckpt_path, Checkpoint(cfg, _on_cpu(self.net.state_dict()), st,
                                                   learner.tensors()))
        _fault("after_checkpoint")
        if self.config.save_replay:
            os.replace(self.out / REPLAY_NEXT, self.out / REPLAY)
            fsync_dir(self.out)
        if final:
            summary = {"transitions": learner.transitions, "elapsed_s": self.elapsed(),
                       "episodes": self.episodes, "success_rate": self.success_rate(),
                       "stage": self.curriculum.stage, "device": str(self.device)}
            weights = _on_cpu(self.net.state_dict())
            save_checkpoint(self.out / "model.pt", Checkpoint(cfg, weights, summary))

    def close(self) -> None:
        self.log.close()
        self.env.close()
        self.lock.release()


def _on_cpu(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    return {k: v.detach().cpu() for k, v in state.items()}


def _show(bar: Any, rec: dict[str, Any], recent: deque[bool], learner: DQNLearner) -> None:
    if bar is not None:
        bar.set_postfix(succ=f"{np.mean(recent) if recent else 0:.2f}",
                        loss=f"{rec.get('loss', float('nan')):.3f}",
                        q=f"{rec.get('q_mean', float('nan')):.2f}",
                        eps=f"{learner.epsilon:.3f}", stage=rec["stage"], refresh=False)


_EPISODE_KEYS = ("reason", "success", "path_length_mm", "straight_distance_mm", "energy_left",
                 "steps", "decisions", "feasible_fraction", "near_fraction", "min_clearance_mm",
                 "scene_seed", "kind", "difficulty", "robot_contact")


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, float):
        return round(v, 5)
    return v


def _final_info(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """The ended episode's info for sub-env ``i`` (gymnasium's dict-of-arrays layout)."""
    final = infos.get("final_info", infos)
    out = {}
    for k, v in final.items():
        if k.startswith("_"):
            continue
        try:
            out[k] = v[i]
        except (TypeError, IndexError, KeyError):
            continue
    return out


def _window_record(window: list[dict[str, float]], eps: dict[str, float], learner: DQNLearner,
                   curriculum: Curriculum, elapsed_s: float) -> dict[str, Any]:
    rec: dict[str, Any] = {"type": "window", "time_s": round(elapsed_s, 3),
                           "transitions": learner.transitions, "updates": learner.updates,
                           "epsilon": round(learner.epsilon, 5), "beta": round(learner.beta, 5),
                           "stage": curriculum.stage, "episodes": eps["n"]}
    if window:
        for k in window[0]:
            rec[k] = round(float(np.mean([w[k] for w in window])), 6)
    if eps["n"]:
        rec["success"] = round(eps["success"] / eps["n"], 4)
        rec["collision"] = round(eps["collision"] / eps["n"], 4)
        rec["reward"] = round(eps["reward"] / eps["n"], 4)
    return rec


def _progress_bar(enabled: bool, budget: Budget, initial: int) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    if budget.steps is not None:
        return tqdm(total=budget.steps, initial=min(initial, budget.steps), unit="tr",
                    dynamic_ncols=True, mininterval=1.0)
    return tqdm(total=round(60 * budget.minutes), unit="s", dynamic_ncols=True, mininterval=1.0)
