"""The trained agents as registered navigators: ``dqn``, ``idqn``, the paper preset's models,
the guided ``gidqn`` / ``gdqn`` and the swarm navigator ``sgidqn``.

Each is a :class:`~nanonav.agents.policy.LearnedPlanner` of its shipped model
(:mod:`nanonav.agents.models`) with the action filters its registration combines: the
shipped ``dqn`` / ``idqn`` fly with the goal tie-break and the shield, the paper preset's
models as the paper flies them (the greedy policy alone), the guided and swarm navigators with
anticipation, the route tie-break, the swarm rules and the shield
(``make_planner("gidqn", shield=False, tolerance=0)`` is the bare network). The factories
here are what their rows of the navigator table (:mod:`nanonav.agents.navigators`) name; this
module loads torch, the table does not.
"""

from __future__ import annotations

import os
from typing import Any

from nanonav.agents.filters import ROUTE_TOLERANCE, SHIELD_DEFAULT, TOLERANCE_DEFAULT
from nanonav.agents.policy import LearnedPlanner


def _factory(name: str, shield_default: bool = SHIELD_DEFAULT,
             tolerance_default: float = TOLERANCE_DEFAULT, flow_default: bool = False) -> Any:
    def make(checkpoint: str | os.PathLike[str] | None = None, *,
             shield: bool = shield_default, tolerance: float = tolerance_default,
             anticipate: bool = flow_default, **kw: Any) -> LearnedPlanner:
        """The ``name`` navigator: a checkpoint (default: the shipped model), flown with the
        action filters its flags choose (:meth:`LearnedPlanner.filters`)."""
        return LearnedPlanner.from_checkpoint(checkpoint or name, name=name, shield=shield,
                                              tolerance=tolerance,
                                              anticipate=anticipate, **kw)

    return make


make_dqn = _factory("dqn")
make_idqn = _factory("idqn")
make_dqn_paper = _factory("dqn-paper", shield_default=False, tolerance_default=0.0)
make_idqn_paper = _factory("idqn-paper", shield_default=False, tolerance_default=0.0)
make_gidqn = _factory("gidqn", tolerance_default=ROUTE_TOLERANCE, flow_default=True)
make_gdqn = _factory("gdqn", tolerance_default=ROUTE_TOLERANCE, flow_default=True)
make_sgidqn = _factory("sgidqn", tolerance_default=ROUTE_TOLERANCE, flow_default=True)
