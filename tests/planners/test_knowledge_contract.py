"""Knowledge holds by construction: every navigator that acts as it flies is handed percepts
from which neither the simulator nor anything its level hides can be reached, and what its
level hides does not change a single action it takes."""

from __future__ import annotations

import gc
import types
from collections.abc import Iterator

import numpy as np
import pytest

from nanonav.planners import available_planners, fly, make_planner
from nanonav.world.conditions.movers import Mover, OscillateMotion
from nanonav.world.knowledge import View
from nanonav.world.scenes import Scene, Sphere
from nanonav.world.sensing import Perception, Sensing
from nanonav.world.simulator import SceneEntry, Simulator, SlotTable

#: A straight flight along +x; the hidden sphere lies behind the start, beyond the 20 mm
#: sensors from everywhere on the way, and the movers swing in a far corner.
BASE = Scene((60.0,) * 3, (Sphere((40.0, 36.0, 30.0), 3.0),), (), (25.0, 30.0, 30.0),
             (50.0, 30.0, 30.0))
HIDDEN = Sphere((2.5, 30.0, 30.0), 1.0)
MOVER = Mover((52.0, 54.0, 54.0), 2.0, OscillateMotion((0.0, 0.0, 2.0), 10.0, 0.0))
OTHER_LAW = Mover((52.0, 54.0, 54.0), 2.0, OscillateMotion((2.0, 0.0, 0.0), 7.0, 1.0))
FORBIDDEN = (Simulator, SlotTable, SceneEntry, View, Perception)


def _reachable(root: object) -> Iterator[object]:
    """Every object reachable from ``root`` through references (classes, modules and
    functions are not followed: they are code, not data)."""
    seen, todo = set(), [root]
    while todo:
        obj = todo.pop()
        if id(obj) in seen or isinstance(obj, type | types.ModuleType | types.FunctionType
                                         | types.BuiltinFunctionType):
            continue
        seen.add(id(obj))
        yield obj
        todo.extend(gc.get_referents(obj))


class Spy:
    """Wraps a navigator: checks every percept its controller is handed and records its
    actions."""

    def __init__(self, inner, hidden: Sphere | None = None) -> None:
        self.inner, self.name, self.hidden = inner, inner.name, hidden
        self.closed_loop = getattr(inner, "closed_loop", False)
        self.knowledge = inner.knowledge
        self.tracker = getattr(inner, "tracker", None)
        self.actions: list[list[int]] = []

    def plan(self, scene, **kw):
        return self.inner.plan(scene, **kw)

    def controller(self, known, *, physics, sensing):
        return self._wrap(self.inner.controller(known, physics=physics, sensing=sensing))

    def steer(self, tracker):
        steer = getattr(self.inner, "steer", None)
        return self._wrap(steer(tracker) if steer is not None else tracker)

    def _wrap(self, inner):
        spy = self

        class Checked:
            decision_interval = inner.decision_interval
            timed = inner.timed
            senses = inner.senses

            def act(self, percept):
                for obj in _reachable(percept):
                    assert not isinstance(obj, FORBIDDEN), type(obj).__name__
                    if spy.hidden is not None and isinstance(obj, Sphere):
                        assert obj != spy.hidden
                actions = inner.act(percept)
                spy.actions.append([int(a) for a in actions])
                return actions

            def info(self, k):
                return inner.info(k)

        return Checked()


def _navigators() -> list[str]:
    names = []
    for name in available_planners():
        nav = make_planner(name)
        if getattr(nav, "closed_loop", False) or hasattr(nav, "steer"):
            names.append(name)
    return names


CLOSED_LOOP = _navigators()


def test_the_contract_covers_every_navigator_that_acts_as_it_flies() -> None:
    assert {"greedy", "replan", "dstar", "sipp", "prioritized", "orca", "dqn", "idqn", "gidqn",
            "gdqn", "sgidqn", "dqn-paper", "idqn-paper"} <= set(CLOSED_LOOP)


@pytest.mark.parametrize("name", CLOSED_LOOP)
def test_a_controller_reaches_neither_the_simulator_nor_what_its_level_hides(name) -> None:
    """At ``local`` a sphere behind the start stays beyond the sensors: the percepts never
    hold it and the flight is the same, action for action, with it or without it. At ``map``
    a far mover's motion law is hidden: two laws, the same actions. Every percept at every
    level holds no simulator, slot table, scene entry or knowledge view."""
    nav = make_planner(name)
    for level in nav.knowledge:
        sensing = Sensing(level)
        if level == "local":
            pair = (BASE, Scene(BASE.size, (*BASE.spheres, HIDDEN), (), BASE.start, BASE.goal))
        elif level == "map":
            pair = (Scene(BASE.size, BASE.spheres, (), BASE.start, BASE.goal, movers=(MOVER,)),
                    Scene(BASE.size, BASE.spheres, (), BASE.start, BASE.goal,
                          movers=(OTHER_LAW,)))
        else:
            pair = (BASE, BASE)
        spies = [Spy(nav, HIDDEN if level == "local" else None) for _ in pair]
        outs = [fly(spy, [scene], [3], sensing=sensing)[0]
                for spy, scene in zip(spies, pair, strict=True)]
        assert spies[0].actions, f"{name} at {level} never decided"
        assert spies[0].actions == spies[1].actions
        np.testing.assert_array_equal(outs[0].execution.trajectory, outs[1].execution.trajectory)
