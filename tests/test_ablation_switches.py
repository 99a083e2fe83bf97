"""The ablation switches: NetworkConfig.attention / residual / layer_norm and EnvSettings.drop.

Each switch removes its part of IDQN (and nothing else), old configs without the keys load as
before, every variant of the ablation suite but the output-LayerNorm one yields a trainable
config, and short trainings with each switch run and plan.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

import nanonav.agents.planner  # noqa: F401  (registers the dqn and idqn planners)
from nanonav.agents.checkpoints import load_checkpoint
from nanonav.agents.models import shipped_model
from nanonav.agents.networks import (
    IDQN_SWITCHES,
    IDQNNet,
    NetworkConfig,
    ResidualBlock,
    TransformerBlock,
    build_network,
    count_parameters,
)
from nanonav.agents.planner import LearnedPlanner
from nanonav.agents.train import (
    Budget,
    EnvSettings,
    TrainConfig,
    config_from_preset,
    policy_layout,
    train,
)
from nanonav.bench.ablation import base_config, variant_config
from nanonav.bench.suites import ablation_suite
from nanonav.env.observations import SENSOR_GROUPS, ObservationConfig, observation_layout
from nanonav.planners import REASONS, PlanResult, make_planner, solve
from nanonav.world import ScenarioSpec, generate

#: The sensor observation's real layout (26 rays): 37 columns.
LAYOUT = observation_layout("sensor", ObservationConfig())
DIM = max(s.stop for s in LAYOUT.values())

#: A tiny training run: 4 envs, small nets and batches; a few hundred steps take < 1 s.
TINY = {
    "env": {"n_envs": 4},
    "network": {"d_model": 16, "ff": 32, "heads": 4, "rays_per_token": 13, "hidden": 32},
    "dqn": {"batch_size": 16, "buffer_size": 1000, "learning_starts": 32, "eps_decay": 200,
            "n_step": 2},
    "curriculum": {"window": 5, "threshold": 0.0},
    "log_every_s": 0.0, "checkpoint_every_s": 1000.0, "save_replay": False,
}


def _default_net(seed: int = 0, **switches: bool) -> nn.Module:
    """The default preset's IDQN (d_model 64, ff 128, 9 rays per token, approach features)."""
    net_cfg = dataclasses.replace(config_from_preset("default", "idqn", 0).network, **switches)
    torch.manual_seed(seed)
    return build_network(net_cfg, DIM, LAYOUT)


def _tiny(tmp: Path, name: str, *, network: dict | None = None, env: dict | None = None,
          steps: int = 200) -> Path:
    data = {**TINY, "algo": "idqn", "seed": 1,
            "env": {**TINY["env"], **(env or {})},
            "network": {**TINY["network"], **(network or {})}}
    out = tmp / name
    result = train(TrainConfig.from_dict(data), Budget(steps=steps), out, progress=False)
    assert result.transitions >= steps and result.updates > 0
    return out


def _types(net: nn.Module) -> list[type]:
    return [type(m) for m in net.modules()]


# ------------------------------------------------------------------------- the networks


def test_defaults_keep_every_part() -> None:
    cfg = NetworkConfig()
    assert all(getattr(cfg, s) is True for s in IDQN_SWITCHES)
    types = _types(_default_net())
    assert TransformerBlock in types and ResidualBlock in types
    assert types.count(nn.LayerNorm) == 5  # eq. (1), two in (2)-(5), (11), (14)


@pytest.mark.parametrize("switch", IDQN_SWITCHES)
def test_each_switch_removes_exactly_its_part(switch: str) -> None:
    full, ablated = _default_net(), _default_net(**{switch: False})
    assert isinstance(full, IDQNNet) and isinstance(ablated, IDQNNet)
    removed = {"attention": full.attn, "residual": full.res,
               "layer_norm": nn.ModuleList(m for m in full.modules()
                                           if isinstance(m, nn.LayerNorm))}[switch]
    assert count_parameters(full) - count_parameters(ablated) == count_parameters(removed) > 0
    types = _types(ablated)
    gone = {"attention": TransformerBlock, "residual": ResidualBlock,
            "layer_norm": nn.LayerNorm}[switch]
    assert gone not in types
    # The other parts stay.
    for other, cls in (("attention", TransformerBlock), ("residual", ResidualBlock)):
        if other != switch:
            assert cls in types
    q = ablated(torch.rand(5, DIM))
    assert q.shape == (5, 27) and torch.isfinite(q).all()


def test_without_layer_norm_the_output_norm_still_follows_output_norm() -> None:
    net = _default_net(layer_norm=False, output_norm=True)
    assert _types(net).count(nn.LayerNorm) == 1 and isinstance(net.out_norm, nn.LayerNorm)
    q = net(torch.rand(4, DIM))
    torch.testing.assert_close(q.mean(dim=1), torch.zeros(4), atol=1e-5, rtol=0)


def test_without_attention_the_rays_still_change_q() -> None:
    """The tokens are mean-pooled: the ray tokens still reach the head."""
    net = _default_net(attention=False).eval()
    obs = torch.rand(3, DIM)
    moved = obs.clone()
    moved[:, LAYOUT["rays"].start + 2] += 0.5
    assert not torch.allclose(net(obs), net(moved))


def test_single_token_idqn_takes_the_switches() -> None:
    full = build_network(NetworkConfig(tokens="single"), DIM, LAYOUT)
    for switch in IDQN_SWITCHES:
        net = build_network(NetworkConfig(tokens="single", **{switch: False}), DIM, LAYOUT)
        assert count_parameters(net) < count_parameters(full)
        assert net(torch.rand(2, DIM)).shape == (2, 27)


def test_dqn_rejects_the_idqn_switches_and_non_booleans() -> None:
    for switch in IDQN_SWITCHES:
        with pytest.raises(ValueError, match=rf"^network\.{switch}: the dqn has no"):
            NetworkConfig(arch="dqn", **{switch: False})
        with pytest.raises(ValueError, match=rf"network\.{switch}: must be true or false"):
            NetworkConfig(**{switch: "no"})
    with pytest.raises(ValueError, match=r"network\.attention"):
        TrainConfig.from_dict({"algo": "dqn", "network": {"attention": False}})


def test_same_seed_same_weights_with_a_switch_off() -> None:
    a, b = _default_net(3, residual=False), _default_net(3, residual=False)
    c = _default_net(4, residual=False)
    sa, sb, sc = a.state_dict(), b.state_dict(), c.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    assert not all(torch.equal(sa[k], sc[k]) for k in sa)


# ----------------------------------------------------------------- old configs still load


def test_configs_without_the_new_keys_load_as_before() -> None:
    full = dataclasses.asdict(NetworkConfig())
    old = {k: v for k, v in full.items() if k not in IDQN_SWITCHES}
    assert NetworkConfig(**old) == NetworkConfig()
    env_old = {k: v for k, v in dataclasses.asdict(EnvSettings()).items() if k != "drop"}
    assert EnvSettings.from_dict(env_old).drop == ()
    cfg = config_from_preset("default", "idqn", 0).to_dict()
    for k in IDQN_SWITCHES:
        cfg["network"].pop(k)
    cfg["env"].pop("drop")
    assert TrainConfig.from_dict(cfg) == config_from_preset("default", "idqn", 0)


@pytest.mark.parametrize("name", ["dqn", "idqn"])
def test_a_shipped_model_config_without_the_keys_rebuilds_its_network(name: str) -> None:
    assert shipped_model(name).is_file(), f"the {name} model must ship with the package"
    ck = load_checkpoint(shipped_model(name))
    net_cfg = {k: v for k, v in ck.config["network"].items() if k not in IDQN_SWITCHES}
    env = EnvSettings.from_dict({k: v for k, v in ck.config["env"].items() if k != "drop"})
    assert env.drop == ()
    net = build_network(NetworkConfig(**net_cfg), int(ck.config["obs_dim"]),
                        {k: slice(*v) for k, v in ck.config["layout"].items()})
    net.load_state_dict(ck.model)  # strict: the same modules as when it was trained
    planner = LearnedPlanner.from_checkpoint(name)
    x = torch.rand(6, int(ck.config["obs_dim"]), generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        torch.testing.assert_close(net.eval()(x), planner.network(x), rtol=0, atol=0)


def test_a_checkpoint_with_flat_observation_keys_loads_them_nested() -> None:
    """Models saved before ``obs_config`` was nested keep their observation settings."""
    flat = {"n_envs": 4, "n_rays": 14, "ray_set": "fibonacci", "sensing_range_mm": 15.0,
            "flow_obs": True, "closing_speed_obs": True, "guidance_obs": True,
            "mover_tokens": 2, "robot_tokens": 3, "drop": ["goal"]}
    env = EnvSettings.from_dict(flat)
    assert env.obs_config == ObservationConfig(n_rays=14, ray_set="fibonacci",
                                               sensing_range_mm=15.0, flow=True,
                                               closing_speed=True, guidance=True,
                                               mover_tokens=2, robot_tokens=3)
    assert env.n_envs == 4 and env.drop == ("goal",)
    assert EnvSettings.from_dict(dataclasses.asdict(env)) == env  # the nested form round-trips
    with pytest.raises(ValueError, match=r"env\.obs_config\.flow: must be true or false"):
        EnvSettings.from_dict({"obs_config": {"flow": 1}})
    with pytest.raises(ValueError, match=r"env\.typo: unknown setting"):
        EnvSettings.from_dict({"typo": 1})


# --------------------------------------------------------------------------- env.drop


def test_env_drop_is_validated_and_stored_as_a_tuple() -> None:
    assert EnvSettings(drop=["goal", "goal_distance"]).drop == ("goal", "goal_distance")
    with pytest.raises(ValueError, match=r"^env\.drop: unknown group 'position' of the "
                                         r"'sensor' observation \(valid: goal, goal_distance"):
        EnvSettings(drop=("position",))
    assert EnvSettings(observation="paper", drop=("position",)).drop == ("position",)
    with pytest.raises(ValueError, match=r"env\.drop: unknown group 'goal'"):
        EnvSettings(observation="paper", drop=("goal",))
    with pytest.raises(ValueError, match=r"env\.drop: must be a list"):
        EnvSettings(drop="goal")
    with pytest.raises(ValueError, match=r"env\.drop: removes every group"):
        EnvSettings(drop=SENSOR_GROUPS)
    cfg = TrainConfig(env=EnvSettings(drop=("velocity",)))
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg  # a JSON list comes back a tuple


@pytest.mark.parametrize("arch", ["dqn", "idqn"])
def test_the_network_does_not_read_dropped_groups(arch: str) -> None:
    drop = ("goal", "goal_distance")
    layout = policy_layout(LAYOUT, drop)
    assert set(layout) == set(LAYOUT) - set(drop)
    torch.manual_seed(0)
    net = build_network(NetworkConfig(arch=arch, approach_features=True), DIM, layout).eval()
    full = build_network(NetworkConfig(arch=arch, approach_features=True), DIM, LAYOUT)
    assert count_parameters(net) < count_parameters(full)
    obs = torch.rand(4, DIM)
    moved = obs.clone()
    moved[:, :4] = torch.rand(4, 4)  # goal and goal_distance columns
    torch.testing.assert_close(net(moved), net(obs), rtol=0, atol=0)
    moved[:, LAYOUT["velocity"]] += 0.3  # a kept group still counts
    assert not torch.allclose(net(moved), net(obs))


# ------------------------------------------------------------------- the ablation suite


def test_every_ablation_variant_but_the_output_layernorm_has_a_trainable_config() -> None:
    base = base_config()
    assert base.network.output_norm is False
    obs_dim = DIM
    seen = []
    for v in ablation_suite().ablation.variants:
        cfg, note = variant_config(base, v)
        if v.key == "no_output_layernorm":
            assert cfg is None and "same as the full model" in note
            continue
        assert note == "" and isinstance(cfg, TrainConfig), (v.key, note)
        assert TrainConfig.from_dict(cfg.to_dict()) == cfg  # what the training job receives
        net = build_network(cfg.network, obs_dim, policy_layout(LAYOUT, cfg.env.drop))
        assert net(torch.rand(2, obs_dim)).shape == (2, 27)
        seen.append((v.key, count_parameters(net)))
    counts = dict(seen)
    assert counts["full"] > counts["no_residual"] > counts["no_attention"]
    assert counts["full"] > counts["no_layernorm"] and counts["full"] > counts["no_position"]
    assert counts["no_per"] == counts["no_curriculum"] == counts["full"]
    cfg, _ = variant_config(base, next(v for v in ablation_suite().ablation.variants
                                       if v.key == "no_position"))
    assert cfg.env.drop == ("goal", "goal_distance")


# ------------------------------------------------------------------- short trainings


@pytest.mark.parametrize("switch", IDQN_SWITCHES)
def test_a_short_training_runs_with_each_switch_off(tmp_path: Path, switch: str) -> None:
    out = _tiny(tmp_path, switch, network={switch: False})
    ck = load_checkpoint(out / "model.pt")
    assert ck.config["network"][switch] is False
    planner = LearnedPlanner.from_checkpoint(out / "model.pt")
    gone = {"attention": TransformerBlock, "residual": ResidualBlock,
            "layer_norm": nn.LayerNorm}[switch]
    assert gone not in _types(planner.network)


def test_training_without_the_position_groups_trains_and_plans(tmp_path: Path) -> None:
    drop = ("goal", "goal_distance")
    out = _tiny(tmp_path, "no_position", env={"drop": list(drop)}, steps=300)
    ck = load_checkpoint(out / "model.pt")
    assert tuple(ck.config["env"]["drop"]) == drop
    assert not set(drop) & set(ck.config["layout"])  # the saved layout is what the net reads
    planner = make_planner("idqn", checkpoint=str(out / "model.pt"))
    assert planner.env_settings.drop == drop
    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="simple", seed=4))
    out = solve(planner, scene, seed=0)
    res = out.plan
    assert isinstance(res, PlanResult) and res.reason in REASONS
    np.testing.assert_allclose(res.path[0], scene.start_array)
    assert res.path.shape == (out.execution.steps + 1, 3)
    # The policy cannot see the goal: moving the goal columns leaves its Q-values unchanged.
    obs = torch.rand(3, int(ck.config["obs_dim"]))
    moved = obs.clone()
    moved[:, LAYOUT["goal"]] = -obs[:, LAYOUT["goal"]]
    with torch.no_grad():
        torch.testing.assert_close(planner.network(moved), planner.network(obs), rtol=0, atol=0)
