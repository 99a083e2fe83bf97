"""Action filters: what a learned navigator's decision passes through after its network.

Each filter is one rule in one module, composable in any order its registration chooses
(:meth:`nanonav.agents.policy.LearnedPlanner.filters`):

* :mod:`~nanonav.agents.filters.anticipation`: later predictions add the flow the robot
  measures, and the shield keeps clear of what it senses moving;
* :mod:`~nanonav.agents.filters.goal`: the near-greedy goal tie-break;
* :mod:`~nanonav.agents.filters.route`: the guided navigators' tie-break along the cost to go;
* :mod:`~nanonav.agents.filters.swarm`: the swarm rules (encounters, keep right);
* :mod:`~nanonav.agents.filters.shield`: the collision shield, which picks the actions.

They share one :class:`~nanonav.agents.filters.decision.Decision` per decision.
"""

from nanonav.agents.filters.anticipation import Anticipation
from nanonav.agents.filters.decision import ActionFilter, Decision, displacement_after
from nanonav.agents.filters.goal import TOLERANCE_DEFAULT, GoalTieBreak, prefer_goal
from nanonav.agents.filters.route import ROUTE_TOLERANCE, RouteTieBreak
from nanonav.agents.filters.shield import SHIELD_DEFAULT, Shield
from nanonav.agents.filters.swarm import KeepRight, encounters

__all__ = [
    "ROUTE_TOLERANCE",
    "SHIELD_DEFAULT",
    "TOLERANCE_DEFAULT",
    "ActionFilter",
    "Anticipation",
    "Decision",
    "GoalTieBreak",
    "KeepRight",
    "RouteTieBreak",
    "Shield",
    "displacement_after",
    "encounters",
    "prefer_goal",
]
