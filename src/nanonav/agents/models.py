"""The learned navigators' shipped models (``nanonav/models``) and how a name or path
resolves to a checkpoint file."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from nanonav.agents.checkpoints import CheckpointError

SHIPPED = ("dqn", "idqn")
#: The faithful runs of the ``paper`` training preset (issue 16), shipped beside them and
#: flown as the paper flies its agents: the greedy policy alone (no shield, no goal tie-break;
#: both read the goal, which the paper's state does not carry).
PAPER_MODELS = ("dqn-paper", "idqn-paper")
#: The guided navigators (issue 13, the ``guided`` preset): IDQN and DQN networks that read the
#: cost to go over what they know (``guidance``) and were trained across conditions. Flown
#: with the shield and the route tie-break (:mod:`nanonav.agents.filters.route`:
#: among near-greedy actions the one ending lowest on the cost to go, while no mover is in
#: sensing range), both predicting the robot's motion with the drift it measures and the
#: shield the sensed movers' (``anticipate``); ``make_planner("gidqn", shield=False,
#: tolerance=0)`` is the bare network.
GUIDED = {"gidqn": "idqn", "gdqn": "dqn"}
#: The decentralised swarm navigator (issue 14, the ``swarm`` preset): ``gidqn`` fine-tuned on
#: swarms with the other robots within sensing range as tokens (``robots``); every robot runs
#: the same network on its own observation. Flown like ``gidqn``, its shield also keeping
#: clear of the sensed robots going on at their velocity.
SWARM_MODELS = {"sgidqn": "idqn"}
#: What each registered navigator flies, whatever a checkpoint's ``algo`` label says: the type
#: of the network its weights load into (strictly: every key and shape), the observation
#: groups that network must read, and for the paper's faithful runs the paper's observation.
NEEDS: dict[str, tuple[str, tuple[str, ...], str | None]] = {
    "dqn": ("dqn", (), None), "idqn": ("idqn", (), None),
    "dqn-paper": ("dqn", (), "paper"), "idqn-paper": ("idqn", (), "paper"),
    "gdqn": ("dqn", ("guidance",), None), "gidqn": ("idqn", ("guidance",), None),
    "sgidqn": ("idqn", ("guidance", "robots"), None),
}


def check_fits(path: Path, name: str, arch: str, layout: dict[str, slice],
               observation: str) -> None:
    """Refuse a checkpoint whose network is not what navigator ``name`` flies (:data:`NEEDS`):
    results must never carry one network under another's name."""
    if name not in NEEDS:
        return

    def fits(n: str) -> bool:
        want, groups, obs = NEEDS[n]
        return want == arch and set(groups) <= set(layout) and obs in (None, observation)

    if fits(name):
        return
    want, groups, obs = NEEDS[name]
    lacks = [g for g in groups if g not in layout]
    held = " and".join(([f" that reads no {' or '.join(lacks)} group"] if lacks else [])
                       + ([f" of the {observation!r} observation"]
                          if obs not in (None, observation) else []))
    needs = (f" that reads {' and '.join(groups)}" if groups else "") + (
        f" of the {obs!r} observation" if obs else "")
    others = [n for n in NEEDS if fits(n)]
    fly = f"fly it with --planner {' or '.join(others)}, or " if others else ""
    raise CheckpointError(f"checkpoint {str(path)!r}: holds {_a(arch)} {arch} network{held}; "
                          f"{name} flies {_a(want)} {want} network{needs} ({fly}give "
                          f"{_a(name)} {name} checkpoint)")


def _a(name: str) -> str:
    """The article before a navigator's name read out letter by letter (an idqn, a dqn)."""
    return "an" if name[:1] in ("i", "s") else "a"


def shipped_model(name: str) -> Path:
    """Path of a model shipped in ``nanonav/models`` (``dqn``, ``idqn``, ``gidqn`` ...)."""
    return Path(str(resources.files("nanonav").joinpath("models", f"{name}.pt")))


def resolve_checkpoint(spec: str | os.PathLike[str]) -> Path:
    """A checkpoint path, or the shipped model of that name (``dqn``, ``idqn``, ``dqn-paper``,
    ``idqn-paper``, ``gidqn``, ``gdqn``, ``sgidqn``)."""
    if str(spec) in (*SHIPPED, *PAPER_MODELS, *GUIDED, *SWARM_MODELS) and not Path(spec).exists():
        path = shipped_model(str(spec))
        if not path.is_file():
            algo, _, preset = str(spec).partition("-")
            if str(spec) in GUIDED:
                algo, preset = GUIDED[str(spec)], "guided"
            if str(spec) in SWARM_MODELS:
                algo, preset = SWARM_MODELS[str(spec)], "swarm"
            how = f"--algo {algo}" + (f" --preset {preset}" if preset else "")
            raise CheckpointError(f"checkpoint: no shipped {spec!r} model in this install "
                                  f"(train one with `nanonav train {how}`)")
        return path
    return Path(spec)
