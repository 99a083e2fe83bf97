"""The guided navigators in the suites, and the guidance ablation's variants."""

from __future__ import annotations

from nanonav.bench.ablation import base_config, variant_config
from nanonav.bench.suites import get_suite


def test_the_paper_hard_and_robust_suites_fly_the_guided_navigators_and_their_bare_networks():
    for name in ("paper", "hard", "robust"):
        keys = {p.key: p for p in get_suite(name).planners}
        assert {"gidqn", "gdqn", "gidqn-bare", "gdqn-bare"} <= set(keys)
        assert dict(keys["gidqn-bare"].kwargs) == {"shield": False, "tolerance": 0.0}
        assert keys["gidqn"].kwargs == ()  # as registered: shield on


def test_the_guidance_ablation_moves_the_cost_to_go_between_observation_and_reward():
    suite = get_suite("guided-ablation")
    abl = suite.ablation
    assert abl.algo == "dqn" and abl.preset == "guided" and abl.train_seeds == (0, 1, 2)
    base = base_config(abl.algo, abl.preset)
    assert base.env.obs_config.guidance and base.env.reward_overrides["geodesic"] == 1.0
    configs = {v.key: variant_config(base, v)[0] for v in abl.variants}
    assert configs["full"] == base
    obs_only, reward_only, neither = configs["obs_only"], configs["reward_only"], configs["neither"]
    assert obs_only.env.obs_config.guidance and obs_only.env.reward_overrides["geodesic"] == 0.0
    assert obs_only.env.reward_overrides["progress"] == 1.0
    assert not reward_only.env.obs_config.guidance
    assert reward_only.env.reward_overrides == base.env.reward_overrides
    assert not neither.env.obs_config.guidance and neither.env.reward_overrides["geodesic"] == 0.0
    # Everything else is the guided recipe: the same network, curriculum and conditions.
    for cfg in (obs_only, reward_only, neither):
        assert cfg.network == base.network and cfg.curriculum == base.curriculum
