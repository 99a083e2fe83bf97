"""The ablation study: each variant's training config, and the Table 1 layout."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import pytest

from nanonav.bench.ablation import base_config, run_ablation, variant_config
from nanonav.bench.report import render
from nanonav.bench.suites import OBSERVATION_GROUPS, AblationVariant, get_suite


@dataclass(frozen=True)
class _Env:
    observation: str = "sensor"
    drop: tuple[str, ...] = ()


@dataclass(frozen=True)
class _Net:
    attention: bool = True
    output_norm: bool = False


@dataclass(frozen=True)
class _Cfg:
    seed: int = 0
    env: _Env = field(default_factory=_Env)
    network: _Net = field(default_factory=_Net)


def test_observation_groups_map_to_the_env_groups():
    base = _Cfg()
    cfg, note = variant_config(base, AblationVariant("p", "w/o position", "observation",
                                                     drop_obs=("position",)))
    assert note == "" and cfg.env.drop == ("goal", "goal_distance")
    cfg, _ = variant_config(_Cfg(env=_Env(observation="paper")),
                            AblationVariant("p", "w/o position", "observation",
                                            drop_obs=("position",)))
    assert cfg.env.drop == ("position",)
    cfg, _ = variant_config(base, AblationVariant("d", "w/o d", "observation",
                                                  drop_obs=("obstacle distance",)))
    assert cfg.env.drop == ("d_obs",) and cfg.network == base.network


def test_parts_switch_off_or_are_reported():
    base = _Cfg()
    cfg, note = variant_config(base, AblationVariant("a", "w/o attention", "idqn",
                                                     overrides=(("network.attention", False),)))
    assert note == "" and cfg.network.attention is False and cfg.env == base.env
    cfg, note = variant_config(base, AblationVariant("o", "w/o out norm", "idqn",
                                                     overrides=(("network.output_norm", False),)))
    assert cfg is None and "same as the full model" in note
    cfg, note = variant_config(base, AblationVariant("r", "w/o residual", "idqn",
                                                     overrides=(("network.residual", False),)))
    assert cfg is None and "network.residual" in note
    full, note = variant_config(base, AblationVariant("full", "full", "full"))
    assert full == base and note == ""


def test_ablation_suite_is_table_1():
    suite = get_suite("ablation")
    abl = suite.ablation
    assert abl is not None and abl.train_seeds == (0, 1, 2)
    obs = [v.drop_obs[0] for v in abl.variants if v.group == "observation"]
    assert obs == list(OBSERVATION_GROUPS) == [
        "position", "velocity", "resistance", "obstacle distance", "step length", "energy",
    ]
    parts = {path for v in abl.variants for path, _ in v.overrides}
    assert parts == {"network.attention", "network.residual", "network.layer_norm",
                     "network.output_norm", "dqn.prioritized", "curriculum.enabled"}
    assert abl.variants[0].group == "full"


@pytest.mark.slow
def test_ablation_trains_evaluates_and_resumes(tmp_path):
    """End to end with a tiny training budget (slow: real training; the fast tests above cover
    the configs and the Table 1 layout)."""
    suite = get_suite("ablation")
    keep = ("full", "no_per", "no_attention")
    abl = replace(suite.ablation, train_seeds=(0,),
                  variants=tuple(v for v in suite.ablation.variants if v.key in keep))
    suite = replace(suite, ablation=abl, episodes=2, training_logs=())
    summary = run_ablation(suite, tmp_path, train_steps=200, workers=1, progress=False)
    trainable = [v for v in abl.variants if variant_config(base_config(), v)[0] is not None]
    assert {v.key for v in trainable} >= {"full", "no_per"}
    assert summary.rows_written == 2 * len(trainable)  # one row per model and scene
    model = tmp_path / "models" / "full" / "seed0" / "model.pt"
    mtime = model.stat().st_mtime_ns
    again = run_ablation(suite, tmp_path, train_steps=200, workers=1, progress=False)
    assert again.rows_written == 0 and model.stat().st_mtime_ns == mtime  # nothing retrained
    assert len((tmp_path / "training.jsonl").read_text().splitlines()) == len(trainable)
    text = render(tmp_path, figures=False).read_text()
    assert "IDQN (full)" in text and "w/o prioritized replay" in text


def test_ablation_models_are_evaluated_as_bare_policies(tmp_path):
    from nanonav.bench.ablation import _plan

    suite = get_suite("ablation")
    jobs, entries, _ = _plan(suite, base_config(), 10, tmp_path)
    assert len(entries) == len(jobs) > 0
    for e in entries:
        kw = dict(e.kwargs)
        assert kw["shield"] is False and kw["tolerance"] == 0.0
        assert kw["checkpoint"].endswith("model.pt")


def test_full_model_logs_are_summarised_into_the_results_folder_and_drawn(tmp_path):
    import json

    from nanonav.bench.ablation import _summarise_full_logs
    from nanonav.bench.report import curve_figures
    from nanonav.bench.results import Results

    run = tmp_path / "models" / "full" / "seed0"
    run.mkdir(parents=True)
    recs = [{"type": "episode", "episode": i, "time_s": i, "return": i / 10,
             "success": i % 3 == 0} for i in range(1, 300)]
    recs += [{"type": "window", "transitions": 64 * i, "loss": 1 / i, "q_mean": i}
             for i in range(1, 20)]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    logs = _summarise_full_logs(tmp_path, (0, 1))
    assert logs == [(f"full seed {k}", f"logs/full_seed{k}.jsonl") for k in (0, 1)]
    assert (tmp_path / "logs" / "full_seed0.jsonl").exists()
    assert not (tmp_path / "logs" / "full_seed1.jsonl").exists()  # that model never trained
    res = Results(out=tmp_path, manifest={"training_logs": logs}, rows=[], physics=None,
                  stats={})
    figs, notes = curve_figures(res, tmp_path / "figures")
    assert len(figs) == 2 and all(p.stat().st_size > 5_000 for _, p in figs)
    assert len(notes) == 1 and "full seed 1" in notes[0]


def test_an_ablation_study_can_grow_by_a_variant_but_not_change_its_budget():
    suite = get_suite("ablation")
    abl = suite.ablation
    fewer = replace(suite, ablation=replace(abl, variants=abl.variants[:3]))
    assert fewer.config_id() == suite.config_id()  # rows of the other variants stay valid
    longer = replace(suite, ablation=replace(abl, train_steps=abl.train_steps + 1))
    assert longer.config_id() != suite.config_id()
    other_seeds = replace(suite, ablation=replace(abl, train_seeds=(0,)))
    assert other_seeds.config_id() != suite.config_id()
