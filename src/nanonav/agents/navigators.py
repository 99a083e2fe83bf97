"""The learned navigators' rows of the navigator table (:mod:`nanonav.planners.registry`).

This module is the entry point ``nanonav.navigators`` names for the package's own learned
navigators: importing it registers each with its metadata and a lazy factory
(:mod:`nanonav.agents.planner`, which loads torch only when one is built), so listing the
table never imports torch and :mod:`nanonav.planners` names none of them.
"""

from __future__ import annotations

from nanonav.planners.registry import NavigatorInfo, is_registered, register

#: The levels a learned policy flies at: it reads its own state and range sensors (the shield:
#: what its known map holds within its look-ahead), so every level.
LEARNED_KNOWLEDGE = ("full", "map", "local")
_SHIELDED = ("goal tie-break", "shield")
_GUIDED = ("anticipation", "route tie-break", "keep right", "shield")

_LEARNED = (
    NavigatorInfo("dqn", "learned", "DQN", LEARNED_KNOWLEDGE,
                  "a DQN on the range sensors and the goal, with the goal tie-break and the "
                  "shield", checkpoint="dqn", preset="default", filters=_SHIELDED),
    NavigatorInfo("idqn", "learned", "IDQN", LEARNED_KNOWLEDGE,
                  "the NP-IDQN network (residual blocks, LayerNorm, attention), with the goal "
                  "tie-break and the shield", checkpoint="idqn", preset="default",
                  filters=_SHIELDED),
    NavigatorInfo("dqn-paper", "learned", "DQN paper preset", LEARNED_KNOWLEDGE,
                  "a DQN trained as the paper trains, flown as it flies (argmax)",
                  checkpoint="dqn-paper", preset="paper"),
    NavigatorInfo("idqn-paper", "learned", "IDQN paper preset", LEARNED_KNOWLEDGE,
                  "the IDQN trained as the paper trains, flown as it flies (argmax)",
                  checkpoint="idqn-paper", preset="paper"),
    NavigatorInfo("gidqn", "learned", "gidqn", LEARNED_KNOWLEDGE,
                  "IDQN reading the cost to go, trained across conditions",
                  checkpoint="gidqn", preset="guided", filters=_GUIDED),
    NavigatorInfo("gdqn", "learned", "gdqn", LEARNED_KNOWLEDGE,
                  "DQN reading the cost to go, trained across conditions",
                  checkpoint="gdqn", preset="guided", filters=_GUIDED),
    NavigatorInfo("sgidqn", "learned", "sgidqn", LEARNED_KNOWLEDGE,
                  "gidqn fine-tuned on swarms, reading its sensed swarm-mates", swarm=True,
                  checkpoint="sgidqn", preset="swarm", filters=_GUIDED),
)

for _info in _LEARNED:
    if not is_registered(_info.name):
        register(_info, f"nanonav.agents.planner:make_{_info.name.replace('-', '_')}")
