"""A trained network as a navigator: its registration combines the action filters its flags
choose, it flies only with the sensors it was trained with, and the CLI passes its options."""

from __future__ import annotations

import json

import numpy as np
import pytest

import nanonav.agents.planner  # noqa: F401  (registers the learned navigators)
from nanonav.agents.filters import (
    TOLERANCE_DEFAULT,
    Anticipation,
    GoalTieBreak,
    KeepRight,
    RouteTieBreak,
    Shield,
)
from nanonav.agents.policy import LearnedPlanner
from nanonav.planners import make_planner, solve
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.sensing import Sensing


def _kinds(nav) -> list[type]:
    ctl = nav.controller([generate(ScenarioSpec(50.0, "sphere", "simple", 0))],
                         physics=nav.physics, sensing=Sensing())
    return [type(f) for f in ctl.filters]


def test_each_registration_combines_its_filters() -> None:
    assert _kinds(make_planner("idqn")) == [GoalTieBreak, Shield]
    assert _kinds(make_planner("idqn-paper")) == []  # as the paper flies it: argmax
    assert _kinds(make_planner("gidqn")) == [Anticipation, RouteTieBreak, KeepRight, Shield]
    assert _kinds(make_planner("sgidqn", shield=False, tolerance=0.0)) == [Anticipation]


def test_the_navigator_table_lists_the_filters_each_registration_combines() -> None:
    from nanonav.planners.registry import navigators

    learned = [info for info in navigators() if info.family == "learned"]
    assert len(learned) >= 7
    scene = generate(ScenarioSpec(50.0, "sphere", "simple", 0))
    for info in learned:
        nav = make_planner(info.name)
        ctl = nav.controller([scene], physics=nav.physics, sensing=Sensing())
        assert tuple(f.name for f in ctl.filters) == info.filters, info.name


def test_registered_planners_use_the_tie_break_and_reject_a_negative_tolerance() -> None:
    assert make_planner("idqn").tolerance == TOLERANCE_DEFAULT > 0
    assert make_planner("idqn", tolerance=0.0).tolerance == 0.0
    with pytest.raises(ValueError, match="tolerance"):
        LearnedPlanner.from_checkpoint("idqn", tolerance=-1.0)


def test_a_network_refuses_sensors_of_another_reach_than_it_was_trained_with() -> None:
    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="simple", seed=4))
    out = solve(make_planner("idqn"), scene, seed=0, sensing=Sensing("map", 10.0))
    assert out.plan.reason == "no_path" and "trained with 20 mm sensors" in \
        out.plan.info["refused"]
    assert solve(make_planner("idqn"), scene, seed=0).execution.steps > 0


def test_eval_cli_refuses_a_negative_tolerance(capsys: pytest.CaptureFixture[str]) -> None:
    from nanonav.cli import main

    assert main(["eval", "idqn", "--episodes", "1", "--tolerance", "-0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tolerance" in err[0]


def test_plan_cli_passes_the_learned_options(tmp_path, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    from nanonav.cli import main

    scene = generate(ScenarioSpec(size=50.0, kind="mixed", difficulty="simple", seed=4))
    path = tmp_path / "scene.json"
    scene.save(path)
    out = {}
    for label, flags in (("planner", []), ("bare", ["--no-shield", "--tolerance", "0"])):
        assert main(["plan", str(path), "--planner", "idqn", "--json", *flags]) == 0
        out[label] = json.loads(capsys.readouterr().out)
        assert out[label]["path"][0] == pytest.approx(list(scene.start), abs=1e-6)
    assert out["planner"]["path"] != out["bare"]["path"]  # the options reached the planner
    assert np.isfinite(out["planner"]["path_length_mm"])
