"""Reward terms on hand-computed cases, and what the paper's r_bt term pays for."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanonav.env import NanoNavEnv, PaperRewardConfig, RewardInputs, ShapedRewardConfig
from nanonav.env.rewards import (
    RewardError,
    compute_reward,
    paper_reward,
    paper_terms,
    shaped_reward,
    shaped_terms,
)
from nanonav.world.physics import Event, PhysicsParams

PHYS = PhysicsParams()


def inputs(**kw) -> RewardInputs:
    base = {
        "d_goal_prev": 50.0, "d_goal": 49.0, "d_obs": 10.0, "resistance": 0.0,
        "energy_prev": 0.9, "energy": 0.89, "infeasible": 0, "taken": 4, "event": 0,
    }
    base.update(kw)
    return RewardInputs(**{k: np.atleast_1d(np.asarray(v)) for k, v in base.items()})


def test_shaped_terms_by_hand():
    cfg = ShapedRewardConfig(gamma=0.9, distance_scale_mm=10.0, energy_cost=10.0,
                             clearance_penalty=0.5)
    t = shaped_terms(inputs(d_obs=1.0), cfg, PHYS)
    assert t["progress"][0] == pytest.approx(0.9 * (-4.9) + 5.0)
    assert t["energy"][0] == pytest.approx(-10.0 * 0.01)
    assert t["clearance"][0] == pytest.approx(-0.5 * (1 - 1.0 / 2.0))  # d_safe = 2 mm
    assert t["goal"][0] == 0 and t["collision"][0] == 0 and t["energy_out"][0] == 0
    total = shaped_reward(inputs(d_obs=1.0), cfg, PHYS)[0]
    assert total == pytest.approx(sum(v[0] for v in t.values()))


@pytest.mark.parametrize(
    ("event", "term", "value"),
    [(Event.GOAL, "goal", 10.0), (Event.COLLISION, "collision", -10.0),
     (Event.OUT_OF_BOUNDS, "collision", -10.0), (Event.ENERGY, "energy_out", -10.0)],
)
def test_shaped_event_terms(event, term, value):
    assert shaped_terms(inputs(event=int(event)), ShapedRewardConfig(), PHYS)[term][0] == value


def paper_inputs(**kw) -> RewardInputs:
    return inputs(**{"d_goal_start": 80.0, **kw})


def test_paper_dist_term_eq19_by_hand():
    cfg = PaperRewardConfig(a=2.0)
    t = paper_terms(paper_inputs(d_goal=20.0, d_goal_start=80.0), cfg, PHYS)
    assert t["dist"][0] == pytest.approx(math.exp(-2.0 * 20.0 / 80.0) - 0.5)
    # default a = ln 2: zero at the start's distance, +0.5 at the goal, -0.25 at twice it
    for d, expect in ((80.0, 0.0), (0.0, 0.5), (160.0, -0.25)):
        got = paper_terms(paper_inputs(d_goal=d), PaperRewardConfig(), PHYS)["dist"][0]
        assert got == pytest.approx(expect, abs=1e-12)


@pytest.mark.parametrize(("d_obs", "expect"), [
    (1.99, -2.0),                                   # inside d_safe = 2 mm
    (0.0, -2.0),                                    # touching
    (2.0, 0.3),                                     # at d_safe: exp(0)
    (5.0, 0.3 * math.exp(-0.5 * (2.0 - 5.0) / 2.0)),  # grows beyond d_safe, as printed
    (20.0, 0.3 * math.exp(-0.5 * (2.0 - 20.0) / 2.0)),
])
def test_paper_obs_term_eq20_by_hand(d_obs, expect):
    t = paper_terms(paper_inputs(d_obs=d_obs), PaperRewardConfig(beta=0.5), PHYS)
    assert t["obs"][0] == pytest.approx(expect)


@pytest.mark.parametrize("speed", [0.0, 0.3, 0.6, 1.0])
def test_paper_phys_term_eq22_both_forms(speed):
    rho = PHYS.k_d * speed  # pN
    f_max = PHYS.f_max_pn
    x = paper_inputs(resistance=rho)
    printed = paper_terms(x, PaperRewardConfig(lam=2.0, phys_form="printed"), PHYS)["phys"][0]
    likely = paper_terms(x, PaperRewardConfig(lam=2.0, phys_form="likely"), PHYS)["phys"][0]
    assert printed == pytest.approx(0.2 * math.exp(-2.0 * abs(rho * speed - f_max) / f_max))
    assert likely == pytest.approx(0.2 * math.exp(-2.0 * abs(rho - f_max) / f_max))
    if 0.0 < speed < 1.0:  # below v_max = 1 mm/s the printed form pays less
        assert printed < likely


def test_paper_goal_term_eq24_radius_0_1_mm():
    cfg = PaperRewardConfig()
    assert cfg.goal_radius_mm == 0.1
    g = [paper_terms(paper_inputs(d_goal=d), cfg, PHYS)["goal"][0] for d in (0.09, 0.11, 0.5)]
    assert g == [50.0, 0.0, 0.0]
    # The env (goal radius 1 mm) ended the episode at 0.5 mm: as printed, no bonus.
    ended = paper_inputs(d_goal=0.5, event=int(Event.GOAL))
    assert paper_terms(ended, cfg, PHYS)["goal"][0] == 0.0
    # With the env's radius at 0.1 mm its goal event (a step's segment passing within 0.1 mm)
    # pays, though the step ends 0.15 mm away.
    tight = PhysicsParams(goal_radius=0.1)
    passed = paper_inputs(d_goal=0.15, event=int(Event.GOAL))
    assert paper_terms(passed, cfg, tight)["goal"][0] == 50.0
    wide = PaperRewardConfig(goal_radius_mm=1.0)
    assert paper_terms(paper_inputs(d_goal=0.5), wide, PHYS)["goal"][0] == 50.0


def test_paper_bt_term_eq25_and_weighted_sum_eq18():
    cfg = PaperRewardConfig(w_dist=0.5, w_obs=2.0, w_phys=3.0, w_goal=0.1, w_bt=0.7,
                            a=1.0, beta=0.2, lam=0.5, phys_form="likely")
    x = paper_inputs(d_goal=0.05, d_goal_start=40.0, d_obs=6.0, resistance=0.65 * 0.4,
                     energy=0.63)
    t = paper_terms(x, cfg, PHYS)
    assert t["bt"][0] == pytest.approx(0.63)
    by_hand = (0.5 * (math.exp(-0.05 / 40.0) - 0.5)
               + 2.0 * 0.3 * math.exp(-0.2 * (2.0 - 6.0) / 2.0)
               + 3.0 * 0.2 * math.exp(-0.5 * abs(0.65 * 0.4 - 0.65) / 0.65)
               + 0.1 * 50.0 + 0.7 * 0.63)
    assert paper_reward(x, cfg, PHYS)[0] == pytest.approx(by_hand)
    assert compute_reward("paper", x, cfg, PHYS)[0] == pytest.approx(by_hand)


def test_paper_defaults_per_decision_effect():
    """The docstring's figures: hovering in open water at the start earns 1.81 per decision,
    flying at v_max 1.94 (r_obs at the 20 mm clip, full battery)."""
    cfg = PaperRewardConfig()
    hover = paper_inputs(d_goal=80.0, d_obs=20.0, resistance=0.0, energy=1.0)
    fly = paper_inputs(d_goal=80.0, d_obs=20.0, resistance=PHYS.f_max_pn, energy=1.0)
    assert paper_reward(hover, cfg, PHYS)[0] == pytest.approx(
        0.3 * math.exp(0.9) + 0.2 * math.exp(-1.0) + 1.0)
    # printed eq. (22) at v_max = F_max / k_d = 0.9995 mm/s: |rho v - F_max| = F_max (1 - v_max)
    phys = 0.2 * math.exp(-(1.0 - PHYS.v_max))
    assert paper_reward(fly, cfg, PHYS)[0] == pytest.approx(0.3 * math.exp(0.9) + phys + 1.0)
    assert paper_reward(fly, cfg, PHYS)[0] == pytest.approx(1.94, abs=5e-3)


def test_paper_reward_needs_start_distance():
    with pytest.raises(RewardError, match=r"^RewardInputs.d_goal_start"):
        paper_terms(inputs(), PaperRewardConfig(), PHYS)


def test_env_paper_reward_uses_start_distance(line_scene, quiet):
    """One env step under the paper reward equals eq. (18) on the env's own state: from
    (2, 5, 5) toward the goal 4 mm along +x, one step of 0.2 mm ends 2.2 mm from the x = 0 wall
    (the nearest surface) and 3.8 mm from the goal."""
    env = NanoNavEnv(scenes=[line_scene], physics=quiet, decision_interval=1, reward="paper")
    env.reset(seed=0)
    _, r, *_ = env.step(22)  # +x at 0.2 mm/s
    assert env.position == pytest.approx([2.2, 5.0, 5.0])
    cfg = PaperRewardConfig()
    b = 1.0 - (quiet.k_d * 0.2**2 + quiet.idle_power) * quiet.dt / quiet.energy_budget(10.0)
    rho, f_max = quiet.k_d * 0.2, quiet.f_max_pn
    by_hand = (math.exp(-cfg.a * 3.8 / 4.0) - 0.5
               + 0.3 * math.exp(-cfg.beta * (2.0 - 2.2) / 2.0)
               + 0.2 * math.exp(-abs(rho * 0.2 - f_max) / f_max)
               + b)
    assert r == pytest.approx(by_hand)


def _hover_return(reward: str, decisions: int, scene) -> float:
    """Return of keeping still (action 13 at rest) for ``decisions`` env steps."""
    env = NanoNavEnv(scenes=[scene], reward=reward, physics=PhysicsParams(brownian=False))
    env.reset(seed=0)
    total = 0.0
    for _ in range(decisions):
        _, r, term, _, _ = env.step(13)
        total += r
        assert not term
    return total


def test_paper_bt_term_pays_for_loitering(empty_scene):
    """r_bt = b_t is paid every decision the robot survives: hovering in free space, making
    no progress, earns a positive return that grows with the time spent hovering."""
    short, long = (_hover_return("paper", k, empty_scene) for k in (2, 8))
    assert 0 < short < long
    # ... while the shaped reward (gamma = 1) charges hovering its idle energy.
    assert _hover_return("shaped", 8, empty_scene) < 0


def test_shaped_gamma_below_one_pays_for_standing_still():
    cfg = ShapedRewardConfig(gamma=0.99, energy_cost=0.0, clearance_penalty=0.0)
    r = shaped_reward(inputs(d_goal_prev=50.0, d_goal=50.0), cfg, PHYS)[0]
    assert r == pytest.approx((1 - 0.99) * 50.0 / 10.0)  # why the default gamma is 1


def test_env_reward_matches_terms_for_one_step(line_scene, quiet):
    env = NanoNavEnv(scenes=[line_scene], physics=quiet, decision_interval=1)
    env.reset(seed=0)
    _, r, *_ = env.step(22)  # +x toward the goal: 0.2 mm of progress
    e0 = quiet.energy_budget(10.0)
    spent = (quiet.k_d * 0.2**2 + quiet.idle_power) * quiet.dt / e0
    assert r == pytest.approx(0.2 / 10.0 - 10.0 * spent)


@pytest.mark.parametrize(
    ("make", "field"),
    [(lambda: ShapedRewardConfig(gamma=1.5), "gamma"),
     (lambda: ShapedRewardConfig(distance_scale_mm=0.0), "distance_scale_mm"),
     (lambda: PaperRewardConfig(w_bt=float("nan")), "w_bt"),
     (lambda: PaperRewardConfig(a=0.0), "a"),
     (lambda: PaperRewardConfig(beta=-1.0), "beta"),
     (lambda: PaperRewardConfig(phys_form="dimensional"), "phys_form"),
     (lambda: PaperRewardConfig(goal_radius_mm=0.0), "goal_radius_mm")],
)
def test_bad_reward_config_names_field(make, field):
    with pytest.raises(RewardError, match=field):
        make()


def test_reward_name_and_config_type_checked():
    with pytest.raises(RewardError, match=r"^reward: unknown reward 'dense'"):
        compute_reward("dense", inputs(), ShapedRewardConfig(), PHYS)
    with pytest.raises(RewardError, match=r"^reward_config"):
        compute_reward("paper", paper_inputs(), ShapedRewardConfig(), PHYS)
