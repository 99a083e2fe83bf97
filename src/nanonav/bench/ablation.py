"""The ablation study (the paper's Table 1): retrain IDQN without one part at a time.

For each :class:`~nanonav.bench.grid.AblationVariant` and training seed the full IDQN
training config is changed by the variant (an observation group dropped, or one of IDQN's
parts switched off) and trained with :func:`nanonav.agents.train.train` for the budget given
on the command line, into ``OUT/models/<variant>/seed<k>/``. Each trained model is then
evaluated like any other planner: one row per model x scene, through :func:`run_suite`, so the
ablation rows are paired, resumable and rendered by the same report (TAR, PFR, CR as mean and
spread over the training seeds).

Both steps resume: a model whose ``model.pt`` exists is not retrained, one with only a
``checkpoint.pt`` continues from it, and finished evaluation rows are skipped.

Every variant of :func:`~nanonav.bench.suites.ablation_suite` maps onto a training setting:
an observation group onto ``EnvSettings.drop`` (removed from the policy's input; the env still
computes it, so the planner can trace the path), attention / residual block / LayerNorm onto
``NetworkConfig.attention`` / ``residual`` / ``layer_norm``, prioritized replay onto
``DQNConfig.prioritized``, the curriculum onto ``CurriculumConfig.enabled``. One is not
trained: the output LayerNorm (eq. (17)) is already off in the full model (``output_norm``
defaults to False), so that variant's config equals the full model's and the manifest and the
report say so. A variant naming a setting the configs lack (a suite written for other agents)
is not trained either; its note names the missing setting.

The models are evaluated as bare greedy policies (:data:`BARE_POLICY`: no shield, no goal
tie-break): those plan-time rules read the goal and the velocity from the env, so they would
lend "w/o position" and "w/o velocity" what the variant took away, and the shield would hide
the collision rate (CR) the table compares.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from nanonav.bench.grid import AblationVariant, PlannerEntry, Suite
from nanonav.bench.run import RunSummary, executor_for, run_suite
from nanonav.world.files import FolderLock

#: The paper's observation groups -> the env's group names, per observation kind. Our agents
#: see the goal-relative position (the ``sensor`` observation), the paper's the absolute one.
ENV_GROUPS = {
    "position": {"paper": ("position",), "sensor": ("goal", "goal_distance")},
    "velocity": {"paper": ("velocity",), "sensor": ("velocity",)},
    "resistance": {"paper": ("resistance",), "sensor": ("resistance",)},
    "obstacle distance": {"paper": ("d_obs",), "sensor": ("d_obs",)},
    "step length": {"paper": ("step",), "sensor": ("step",)},
    "energy": {"paper": ("energy",), "sensor": ("energy",)},
}


#: Planner settings of the evaluated models: the policy alone (see the module docstring).
BARE_POLICY: tuple[tuple[str, Any], ...] = (("shield", False), ("tolerance", 0.0))


@dataclass(frozen=True)
class TrainJob:
    """One model to train: a variant's config with one training seed."""

    variant: str
    train_seed: int
    config: Mapping[str, Any]  # TrainConfig.to_dict()
    steps: int
    out: str


def base_config(algo: str = "idqn", preset: str = "default") -> Any:
    """The full model's training config: the agents' ``preset`` for ``algo`` (``default`` is
    what the shipped models are trained with)."""
    from nanonav.agents.train import config_from_preset

    return config_from_preset(preset, algo, 0)


def variant_config(base: Any, variant: AblationVariant) -> tuple[Any | None, str]:
    """``(config, note)``: the variant's training config, or ``(None, why)`` when it equals
    the full model's or the configs have no setting for the part it removes."""
    cfg = base
    if variant.drop_obs:
        env = cfg.env
        if "drop" not in {f.name for f in dataclasses.fields(env)}:
            return None, "not trained: the training env settings have no `drop` field"
        groups = tuple(g for name in variant.drop_obs
                       for g in ENV_GROUPS[name][env.observation])
        added = tuple(g for g in groups if g not in env.drop)
        cfg = replace(cfg, env=replace(env, drop=tuple(env.drop) + added))
    for path, value in variant.overrides:
        changed = _replaced(cfg, path.split("."), value)
        if changed is None:
            return None, f"not trained: the training config has no `{path}` setting"
        cfg = changed
    if variant.group != "full" and cfg == base:
        return None, "same as the full model (that part is already off in it)"
    return cfg, ""


def _replaced(cfg: Any, path: list[str], value: Any) -> Any | None:
    """``cfg`` (nested frozen dataclasses) with the setting at ``path`` (``env.obs_config.
    guidance``) set to ``value``; None when it has no such setting."""
    name = path[0]
    if not dataclasses.is_dataclass(cfg) or name not in {f.name for f in dataclasses.fields(cfg)}:
        return None
    if len(path) == 1:
        return replace(cfg, **{name: value})
    inner = _replaced(getattr(cfg, name), path[1:], value)
    return None if inner is None else replace(cfg, **{name: inner})


def train_job(job: TrainJob) -> dict[str, Any]:
    """Train (or finish training) one model; returns a small summary (run in a worker)."""
    from nanonav.agents.train import Budget, TrainConfig, train

    out = Path(job.out)
    if (out / "model.pt").exists():
        return {"variant": job.variant, "train_seed": job.train_seed, "status": "exists"}
    resume = (out / "checkpoint.pt").exists()
    result = train(TrainConfig.from_dict(dict(job.config)), Budget(steps=job.steps), out,
                   resume=resume, progress=False)
    return {"variant": job.variant, "train_seed": job.train_seed, "status": "trained",
            "transitions": result.transitions, "elapsed_s": result.elapsed_s,
            "train_success_rate": result.success_rate}


def run_ablation(
    suite: Suite,
    out: str | os.PathLike[str],
    *,
    train_steps: int | None = None,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> RunSummary:
    """Train every variant x seed (resuming), then evaluate the models into ``out``."""
    if suite.ablation is None:
        raise ValueError(f"suite: {suite.name!r} is not an ablation suite")
    abl = suite.ablation
    steps = int(train_steps if train_steps is not None else abl.train_steps)
    if steps < 1:
        raise ValueError(f"--train-steps: must be >= 1, got {steps}")
    out = Path(out)
    workers = workers if workers is not None else (os.cpu_count() or 1)
    with FolderLock(out, "out"):  # the whole study: training and evaluation
        return _run_ablation(suite, out, steps, executor, workers, address, progress)


def _run_ablation(suite: Suite, out: Path, steps: int, executor: str, workers: int,
                  address: str | None, progress: bool) -> RunSummary:
    abl = suite.ablation
    assert abl is not None
    t0 = time.perf_counter()
    base = base_config(abl.algo, abl.preset)
    jobs, entries, notes = _plan(suite, base, steps, out)
    pending = [j for j in jobs if not (Path(j.out) / "model.pt").exists()]
    for summary in _progress_iter(executor_for(executor, pending, workers, address, train_job),
                                  len(pending), progress):
        _log_training(out, summary)
    evaluated = replace(suite, planners=tuple(entries),
                        ablation=replace(abl, train_steps=steps))
    logs = _summarise_full_logs(out, abl.train_seeds)
    extra = {"variants": [v.key for v in abl.variants], "variant_notes": notes,
             "variant_labels": {v.key: v.label for v in abl.variants}, "train_steps": steps,
             "training_logs": logs}
    summary = run_suite(evaluated, out, executor=executor, workers=workers, address=address,
                        progress=progress, extra=extra, lock=False)
    return replace(summary, elapsed_s=time.perf_counter() - t0)


def _plan(suite: Suite, base: Any, steps: int, out: Path
          ) -> tuple[list[TrainJob], list[PlannerEntry], dict[str, str]]:
    """Training jobs, the evaluation entries (one per model) and the per-variant notes."""
    assert suite.ablation is not None
    jobs, entries, notes = [], [], {}
    for v in suite.ablation.variants:
        cfg, note = variant_config(base, v)
        if cfg is None:
            notes[v.key] = note
            continue
        for k in suite.ablation.train_seeds:
            folder = out / "models" / v.key / f"seed{k}"
            jobs.append(TrainJob(v.key, k, replace(cfg, seed=k).to_dict(), steps, str(folder)))
            entries.append(PlannerEntry(
                suite.ablation.algo, kwargs=(("checkpoint", str(folder / "model.pt")),
                                             *BARE_POLICY),
                alias=f"{v.key}/seed{k}",
                tags=(("variant", v.key), ("variant_label", v.label), ("train_seed", k)),
            ))
    return jobs, entries, notes


def _summarise_full_logs(out: Path, seeds: tuple[int, ...]) -> list[tuple[str, str]]:
    """Small summaries of the full model's training logs in ``OUT/logs/`` (the curves of the
    report; the run folders under ``OUT/models`` hold tens of MB and need not be kept), as
    ``(label, path relative to OUT)``."""
    from nanonav.viz.curves import read_log, summarise_log, write_log

    logs = []
    for k in seeds:
        src = out / "models" / "full" / f"seed{k}" / "metrics.jsonl"
        rel = f"logs/full_seed{k}.jsonl"
        if src.exists():
            (out / "logs").mkdir(parents=True, exist_ok=True)
            write_log(summarise_log(read_log(src)), out / rel)
        logs.append((f"full seed {k}", rel))
    return logs


def _log_training(out: Path, summary: Mapping[str, Any]) -> None:
    path = out / "training.jsonl"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", encoding="utf-8") as f:
        f.write(json.dumps(dict(summary)) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _progress_iter(it: Any, total: int, enabled: bool) -> Any:
    if not enabled or not total:
        yield from it
        return
    import sys

    from tqdm import tqdm

    with tqdm(total=total, desc="ablation: training", unit="model", file=sys.stderr) as bar:
        for x in it:
            bar.update(1)
            yield x
