"""Benchmark suites as data: planners x scene settings x episodes x seeds.

A :class:`Suite` names what to run and nothing about how: which registered planners (with
their factory keywords and per-scene budgets), which scene settings (:class:`Cell`, a
:class:`~nanonav.world.generators.ScenarioSpec` template without a seed), how many scenes per
setting and how many run seeds per scene. The runner turns it into one row per
planner x scene x seed; the report lays the rows out as the tables named in ``tables``.

Pairing: scene ``i`` of a cell has seed ``seed_base + i`` for every planner, and every planner
gets the same run seed on it, so planners are compared on identical scenes and identical noise.
``seed_base`` defaults to :data:`~nanonav.world.generators.EVAL_SEED_OFFSET`: evaluation scenes
never overlap the training scenes (drawn below it). Cells share the seeds too, so in the
paper's families scene ``i`` has the same start and goal at every difficulty of one size (the
generator draws the endpoints first): difficulties are compared on paired endpoints as well.

Suites:
    ``paper``: Tables 3-5 of the NP-IDQN paper (A*, RRT*, DQN, IDQN, APF on rect, sphere and
        mixed obstacles at simple, medium and difficult levels, 100 mm) and Table 6 (difficult
        mixed at 50, 100 and 200 mm). Sized for ``make bench``: 100 episodes per cell.
    ``quick``: the same planners plus greedy, a few scenes on a few cells, for CI and smoke runs.
    ``hard``: every planner on the issue-6 families (porous, fibre, maze, trap) at 100 mm.
    ``robust``: every navigator under flow, disturbance and moving obstacles, and mazes with
        ``local`` knowledge (issue 11).
    ``swarm``: the swarm navigators on swarms of 2 to 128 robots (issue 14).
    ``ablation``: Table 1 of the paper: IDQN retrained without one observation group or one of
        its own parts at a time, 3 training seeds each (see :class:`Ablation`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from nanonav.world.generators import EVAL_SEED_OFFSET, ScenarioSpec
from nanonav.world.physics import PhysicsParams

#: Display names of the registered planners, as the tables print them.
PLANNER_LABELS = {
    "astar": "A*",
    "rrtstar": "RRT*",
    "apf": "APF",
    "greedy": "Greedy",
    "dqn": "DQN",
    "idqn": "IDQN",
    "dqn-argmax": "DQN argmax",
    "idqn-argmax": "IDQN argmax",
    "astar-ff": "A* (flow-comp.)",
    "replan": "Replan A*",
    "dstar": "D* Lite",
    "sipp": "SIPP",
    "dqn-paper": "DQN paper preset",
    "idqn-paper": "IDQN paper preset",
}

KINDS = ("rect", "sphere", "mixed")
LEVELS = ("simple", "medium", "difficult")
HARD_FAMILIES = ("porous", "fibre", "maze", "trap")


@dataclass(frozen=True)
class PlannerEntry:
    """One planner of a suite.

    Attributes:
        name: registry name (``make_planner(name, **kwargs)``).
        kwargs: factory keywords as ``(key, value)`` pairs (hashable, JSON-safe values).
        budget: planning budget per scene in seconds for anytime planners, or None for the
            planner's own default. A wall-clock budget makes rows timing dependent; the suites
            bound RRT* by iterations through ``kwargs`` instead, so reruns give identical rows.
        alias: the ``planner`` field of its rows (default ``name``): two entries of the same
            planner (e.g. one per trained model) need different aliases.
        tags: extra ``(field, value)`` pairs copied into every row (e.g. the ablation variant).
    """

    name: str
    kwargs: tuple[tuple[str, Any], ...] = ()
    budget: float | None = None
    alias: str | None = None
    tags: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> str:
        """The ``planner`` field of this entry's rows."""
        return self.alias or self.name

    @property
    def label(self) -> str:
        return PLANNER_LABELS.get(self.name, self.name) if self.alias is None else self.alias

    def config_id(self) -> str:
        """Short hash of what shapes this planner's rows (name, keywords, budget)."""
        return _hash({"name": self.name, "kwargs": self.kwargs, "budget": self.budget})


@dataclass(frozen=True)
class Cell:
    """One scene setting: a scenario template whose seed the runner fills in per episode.

    Attributes:
        kind: scene family (``rect``, ``sphere``, ``mixed``, ``porous``, ...).
        difficulty: ``simple``, ``medium`` or ``difficult``.
        size: workspace side L, mm.
        options: extra :class:`ScenarioSpec` fields as ``(key, value)`` pairs.
        conditions: :class:`~nanonav.world.conditions.ConditionsSpec` fields as ``(key,
            value)`` pairs: the flow, disturbance and movers added to every scene of the cell.
        knowledge: what the navigators may know on this cell (None: the suite's level).
        label: the cell's name in the report (None: the key).
        episodes: at most this many scenes of this cell (None: the suite's count), for cells
            too costly to fly as often as the rest (the swarm suite's 128-robot cells).
    """

    kind: str
    difficulty: str = "difficult"
    size: float = 100.0
    options: tuple[tuple[str, Any], ...] = ()
    conditions: tuple[tuple[str, Any], ...] = ()
    knowledge: str | None = None
    label: str | None = None
    episodes: int | None = None

    @property
    def key(self) -> str:
        """Stable name of the cell, e.g. ``mixed/difficult/100`` (options, conditions and a
        knowledge level other than the suite's appended if any)."""
        opts = "".join(f",{k}={v}" for k, v in self.options)
        cond = "".join(f"+{k}={v}" for k, v in self.conditions)
        know = f"@{self.knowledge}" if self.knowledge else ""
        return f"{self.kind}/{self.difficulty}/{self.size:g}{opts}{cond}{know}"

    def conditions_spec(self) -> Any:
        """The cell's :class:`~nanonav.world.conditions.ConditionsSpec` (None: calm)."""
        if not self.conditions:
            return None
        from nanonav.world.conditions import ConditionsSpec

        return ConditionsSpec(**dict(self.conditions))

    def spec(self, seed: int) -> ScenarioSpec:
        """The scenario of scene ``seed`` (raises ValueError for an unregistered kind)."""
        return ScenarioSpec(
            size=float(self.size), kind=self.kind, difficulty=self.difficulty, seed=int(seed),
            **dict(self.options),
        )


@dataclass(frozen=True)
class AblationVariant:
    """One retrained model of the ablation study.

    Attributes:
        key: short identifier (file names, row ``planner`` field).
        label: as the table prints it, e.g. ``w/o velocity``.
        group: ``full``, ``observation`` (paper Table 1) or ``idqn`` (IDQN's own parts).
        drop_obs: observation groups removed (the paper's names: position, velocity,
            resistance, obstacle distance, step length, energy).
        overrides: training-config settings changed, as ``("section.field", value)`` pairs
            (e.g. ``("dqn.prioritized", False)``).
    """

    key: str
    label: str
    group: str
    drop_obs: tuple[str, ...] = ()
    overrides: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class Ablation:
    """The ablation study: variants x training seeds, each evaluated on the suite's cells.

    Attributes:
        algo: agent to retrain (``idqn``).
        variants: the full model and one variant per removed part.
        train_seeds: training seeds per variant; tables show mean and spread over them.
        train_steps: default training budget (environment steps); the CLI overrides it.
            800,000 is what the shipped IDQN collected in its 10 minutes on 2 cores, so the full
            variant matches it; every model costs about that much again.
        preset: the agents' training preset of the full model (``default``: as shipped).
    """

    algo: str = "idqn"
    preset: str = "default"
    variants: tuple[AblationVariant, ...] = ()
    train_seeds: tuple[int, ...] = (0, 1, 2)
    train_steps: int = 800_000


@dataclass(frozen=True)
class Suite:
    """A benchmark grid (see the module docstring).

    Attributes:
        name: suite name (``paper``, ``quick``, ``hard``, ``ablation``).
        description: one line for the report.
        planners: the planners to run.
        cells: the scene settings.
        episodes: scenes per cell (the CLI's ``--episodes`` overrides it).
        seeds: run seeds per scene (planner randomness and physics noise).
        seed_base: scene ``i`` of a cell has seed ``seed_base + i``.
        physics: the physics every planner is executed under.
        split: ``test`` (scene seeds from ``EVAL_SEED_OFFSET`` up: report these) or
            ``validation`` (seeds below it, for comparing settings: never report these).
        sense_range_mm: the sensors' reach at ``local`` knowledge, mm.
        knowledge: what the navigators may know (``full``, ``map``, ``local``;
            docs/design.md): a navigator that cannot use it refuses (``no_path``).
        tables: table layouts the report renders (``kinds``, ``scales``, ``hard``,
            ``ablation``, ``cells``).
        figure_episodes: the first this many scenes of each cell keep their trajectories in
            the rows, for the path figures.
        chunk: scenes per runner task (a task runs all planners on its scenes).
        training_logs: training logs for the curves, ``(label, file in nanonav/models)``.
        ablation: the ablation study, for ``ablation`` only.
    """

    name: str
    description: str
    planners: tuple[PlannerEntry, ...]
    cells: tuple[Cell, ...]
    episodes: int = 100
    seeds: tuple[int, ...] = (0,)
    seed_base: int = EVAL_SEED_OFFSET
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    knowledge: str = "map"
    sense_range_mm: float = 20.0
    split: str = "test"
    tables: tuple[str, ...] = ("cells",)
    figure_episodes: int = 1
    chunk: int = 10
    training_logs: tuple[tuple[str, str], ...] = (
        ("DQN", "dqn.train.jsonl"),
        ("IDQN", "idqn.train.jsonl"),
    )
    ablation: Ablation | None = None

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ValueError(f"episodes: must be >= 1, got {self.episodes}")
        if not self.seeds:
            raise ValueError("seeds: a suite needs at least one run seed")
        if self.split not in ("test", "validation"):
            raise ValueError(f"split: must be test or validation, got {self.split!r}")
        if self.seed_base < EVAL_SEED_OFFSET and self.split == "test":
            raise ValueError(
                f"seed_base: evaluation scenes must use seeds >= EVAL_SEED_OFFSET "
                f"({EVAL_SEED_OFFSET}), got {self.seed_base}"
            )
        if self.chunk < 1:
            raise ValueError(f"chunk: must be >= 1, got {self.chunk}")
        if self.knowledge not in ("full", "map", "local"):
            raise ValueError(f"knowledge: must be full, map or local, got {self.knowledge!r}")

    def scene_seeds(self, episodes: int | None = None) -> range:
        """Scene seeds of every cell (the same for every planner: paired)."""
        n = self.episodes if episodes is None else episodes
        return range(self.seed_base, self.seed_base + n)

    def with_options(
        self, *, episodes: int | None = None, planners: list[str] | None = None,
        knowledge: str | None = None, sense_range_mm: float | None = None,
    ) -> Suite:
        """The suite with another episode count, a subset of its planners, or another
        knowledge level or sensing range."""
        out = self
        if episodes is not None:
            out = replace(out, episodes=int(episodes))
        if knowledge is not None:
            out = replace(out, knowledge=knowledge)
        if sense_range_mm is not None:
            out = replace(out, sense_range_mm=float(sense_range_mm))
        if planners is not None:
            known = {p.key for p in self.planners}
            bad = [p for p in planners if p not in known]
            if bad:
                raise ValueError(
                    f"planners: {', '.join(bad)} not in suite {self.name!r} "
                    f"(choose from {', '.join(sorted(known))})"
                )
            out = replace(out, planners=tuple(p for p in self.planners if p.key in planners))
        return out

    def config(self) -> dict[str, Any]:
        """The settings every row of the suite shares (JSON-safe).

        Left out: the episode count, the planners and the cells, which rows carry themselves
        (scene seed, ``planner`` with its ``planner_config``, ``cell``), so a folder can grow
        by more episodes, planners or cells; and what only groups the work or shapes the
        report (``chunk``, ``tables``, ``training_logs``), so changing those keeps the rows.
        An ablation's variant list is left out for the same reason as the planners (each
        variant is its own planner entries, and rows carry their ``variant``), so a study can
        grow by a variant; its training budget and seeds stay in.
        """
        data = asdict(self)
        for key, default in (("knowledge", "map"), ("split", "test"), ("sense_range_mm", 20.0)):
            if data[key] == default:  # configurations from before these fields keep their id
                data.pop(key)
        for key in ("episodes", "description", "planners", "cells", "chunk", "tables",
                    "training_logs"):
            data.pop(key)
        if data.get("ablation"):
            data["ablation"].pop("variants")
        return json.loads(json.dumps(data, default=str))

    def config_id(self) -> str:
        """Short hash of :meth:`config`: rows of different configurations never mix."""
        return _hash(self.config())


def _hash(data: Any) -> str:
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


# ------------------------------------------------------------------ the suites

#: RRT* is bounded by iterations (deterministic) rather than wall-clock time; 1000 iterations
#: (tens of ms on a difficult 100 mm scene here) solve every paper scene we tried.
RRT_ITERATIONS = 1000


def _classical(rrt_iterations: int = RRT_ITERATIONS) -> tuple[PlannerEntry, ...]:
    return (
        PlannerEntry("astar"),
        PlannerEntry("rrtstar", kwargs=(("max_iterations", rrt_iterations),
                                        ("time_budget_s", None))),
        PlannerEntry("apf"),
    )


def _learned() -> tuple[PlannerEntry, ...]:
    return (PlannerEntry("dqn"), PlannerEntry("idqn"))


def _guided() -> tuple[PlannerEntry, ...]:
    """The guided navigators (issue 13) as registered (shield and route tie-break on) and as
    bare networks (neither: the greedy policy alone, its collisions its own)."""
    return (PlannerEntry("gidqn"), PlannerEntry("gdqn"),
            *(PlannerEntry(n, kwargs=(("shield", False), ("tolerance", 0.0)), alias=f"{n}-bare")
              for n in ("gidqn", "gdqn")))


def _faithful() -> tuple[PlannerEntry, ...]:
    """The ``paper`` training preset's models (issue 16), flown bare as the paper flies its
    agents (their registered defaults: no shield, no goal tie-break)."""
    return (PlannerEntry("dqn-paper"), PlannerEntry("idqn-paper"))


def _argmax() -> tuple[PlannerEntry, ...]:
    """The learned planners without the goal tie-break (plain argmax, shield on): heading for
    the goal among near-greedy actions shortens paths but walks into traps."""
    return tuple(PlannerEntry(n, kwargs=(("tolerance", 0.0),), alias=f"{n}-argmax")
                 for n in ("dqn", "idqn"))


def paper_suite() -> Suite:
    """Tables 3-6 of the NP-IDQN paper."""
    cells = tuple(Cell(kind, level, 100.0) for kind in KINDS for level in LEVELS)
    cells += (Cell("mixed", "difficult", 50.0), Cell("mixed", "difficult", 200.0))
    astar, rrt, apf = _classical()
    dqn, idqn = _learned()
    return Suite(
        name="paper",
        description="NP-IDQN paper, Tables 3-6: the paper's planners, ours and the paper "
                    "preset's models, on the paper's scene families",
        planners=(astar, rrt, dqn, idqn, *_faithful(), apf, *_guided()),
        cells=cells,
        episodes=100,
        tables=("kinds", "scales"),
    )


def quick_suite() -> Suite:
    """A few scenes per cell: the paper's layout in seconds, for CI and smoke runs."""
    cells = (
        Cell("rect", "simple", 100.0),
        Cell("sphere", "medium", 100.0),
        Cell("mixed", "difficult", 100.0),
        Cell("mixed", "difficult", 50.0),
    )
    astar, rrt, apf = _classical(rrt_iterations=400)
    dqn, idqn = _learned()
    return Suite(
        name="quick",
        description="smoke run: a few scenes per cell",
        planners=(astar, rrt, dqn, idqn, apf, PlannerEntry("greedy")),
        cells=cells,
        episodes=3,
        tables=("kinds", "scales"),
        chunk=3,
    )




def hard_suite() -> Suite:
    """Issue 6: scenes where local decisions fail, every planner, length over the best path.

    The default physics: a maze's detour (several times the straight line) and a trap's escape
    do not fit the paper's budget (4 L of steps, 3 L of energy), so maze and trap scenes carry
    their own ``limits`` (10 L of both) in the scene file, and any navigator flying one gets
    that budget.
    """
    astar, rrt, apf = _classical()
    dqn, idqn = _learned()
    return Suite(
        name="hard",
        description="issue 6: porous, fibre, maze and trap scenes that separate planners",
        planners=(astar, rrt, apf, PlannerEntry("greedy"), dqn, idqn, *_argmax(), *_guided()),
        cells=tuple(Cell(family, "difficult", 100.0) for family in HARD_FAMILIES),
        episodes=50,
        tables=("hard",),
        chunk=5,
    )


#: The paper's Table 1 observation groups, in its order.
OBSERVATION_GROUPS = (
    "position",
    "velocity",
    "resistance",
    "obstacle distance",
    "step length",
    "energy",
)

#: IDQN's own parts, each as the training-config setting (``section.field``) that removes it.
IDQN_PARTS = (
    ("no_attention", "w/o attention", (("network.attention", False),)),
    ("no_residual", "w/o residual block", (("network.residual", False),)),
    ("no_layernorm", "w/o LayerNorm", (("network.layer_norm", False),)),
    ("no_output_layernorm", "w/o output LayerNorm", (("network.output_norm", False),)),
    # The full model has no output LayerNorm (eq. (17) is optional), so its removal is the
    # full model; the variant that adds it measures the choice instead.
    ("with_output_layernorm", "with output LayerNorm", (("network.output_norm", True),)),
    ("no_per", "w/o prioritized replay", (("dqn.prioritized", False),)),
    ("no_curriculum", "w/o curriculum", (("curriculum.enabled", False),)),
)


def ablation_suite() -> Suite:
    """Table 1 of the paper plus IDQN's parts removed one at a time."""
    variants = [AblationVariant("full", "IDQN (full)", "full")]
    variants += [
        AblationVariant(f"no_{g.replace(' ', '_')}", f"w/o {g}", "observation", drop_obs=(g,))
        for g in OBSERVATION_GROUPS
    ]
    variants += [AblationVariant(k, lab, "idqn", overrides=o) for k, lab, o in IDQN_PARTS]
    return Suite(
        name="ablation",
        description="NP-IDQN paper, Table 1: retrained without one part at a time, 3 seeds",
        planners=(PlannerEntry("idqn"),),
        cells=(Cell("mixed", "difficult", 100.0),),
        episodes=50,
        tables=("ablation",),
        chunk=25,
        ablation=Ablation(variants=tuple(variants)),
    )


#: What the guided ablation changes in the ``guided`` preset (issue 13): where the cost to go
#: reaches the learner. The paper names the two options (its reward or its state).
_EUCLIDEAN = {"gamma": 1.0, "clearance_penalty": 1.0, "progress": 1.0, "geodesic": 0.0}
GUIDANCE_PARTS = (
    ("obs_only", "guidance in the observation only", (("env.reward_overrides", _EUCLIDEAN),)),
    ("reward_only", "guidance in the reward only", (("env.guidance_obs", False),)),
    ("neither", "no guidance (Euclidean progress)", (("env.reward_overrides", _EUCLIDEAN),
                                                     ("env.guidance_obs", False))),
)


def guided_ablation_suite() -> Suite:
    """Issue 13: the guided recipe with the cost to go in the observation only, in the reward
    only, in both and in neither, 3 training seeds each, on the scenes where it should matter
    (mazes, traps) and two uncertain conditions. The DQN network (``gdqn``), which trains about
    three times as many transitions per minute here as IDQN's, so the study fits its budget."""
    variants = [AblationVariant("full", "guidance in both (gdqn)", "full")]
    variants += [AblationVariant(k, lab, "guidance", overrides=o) for k, lab, o in GUIDANCE_PARTS]
    conditions = dict(ROBUST_CONDITIONS)
    return Suite(
        name="guided-ablation",
        description="issue 13: where the cost to go reaches the learner, 3 seeds each",
        planners=(PlannerEntry("gdqn"),),
        cells=(Cell("maze", "difficult", 100.0), Cell("trap", "difficult", 100.0),
               Cell("mixed", "difficult", 100.0, conditions=conditions["3 gates"],
                    label="3 gates"),
               Cell("mixed", "difficult", 100.0, conditions=conditions["Taylor-Green 0.8"],
                    label="Taylor-Green 0.8")),
        episodes=50,
        tables=("guided_ablation",),
        chunk=25,
        ablation=Ablation(algo="dqn", preset="guided", variants=tuple(variants),
                          train_steps=400_000),
    )


#: The robust suite's conditions (issue 11), each ``(label, ConditionsSpec fields)``. Flow
#: strengths are in units of v_max; uniform and Poiseuille flow run across the start-goal line.
ROBUST_CONDITIONS: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = (
    ("calm", ()),
    ("uniform 0.5", (("flow", "uniform"), ("flow_speed", 0.5))),
    ("ABC 0.6", (("flow", "abc"), ("flow_speed", 0.6))),
    ("Taylor-Green 0.8", (("flow", "taylor_green"), ("flow_speed", 0.8))),
    ("Poiseuille pipe 0.8", (("flow", "poiseuille"), ("flow_speed", 0.8))),
    ("disturbance Pe 20", (("disturbance_pe", 20.0),)),
    ("6 movers 0.3", (("movers", 6), ("mover_speed", 0.3))),
    ("3 gates", (("gates", 3),)),
)


#: Conditions the robust suite also flies at ``full`` knowledge.
ROBUST_FULL = ("Taylor-Green 0.8", "6 movers 0.3", "3 gates")


def robust_suite() -> Suite:
    """Issue 11: every navigator under each uncertain-world condition on the paper's difficult
    mixed 100 mm scenes, and the maze family flown with ``local`` knowledge. Navigators know
    the ``map`` (what a user has): flow and movers are felt, not known."""
    cells = tuple(Cell("mixed", "difficult", 100.0, conditions=cond, label=name)
                  for name, cond in ROBUST_CONDITIONS)
    # Where knowing more can win (issue 12): the flow's routes and the movers' motion laws.
    known = tuple(Cell("mixed", "difficult", 100.0, conditions=cond, knowledge="full",
                       label=f"{name}, full knowledge")
                  for name, cond in ROBUST_CONDITIONS if name in ROBUST_FULL)
    maze = Cell("maze", "difficult", 100.0, knowledge="local", label="maze, local knowledge")
    return Suite(
        name="robust",
        description="Success by condition: flow, disturbance and moving obstacles on difficult "
                    "mixed 100 mm scenes, and mazes with local knowledge",
        planners=(*_classical(), PlannerEntry("astar-ff"), PlannerEntry("replan"),
                  PlannerEntry("dstar"), PlannerEntry("sipp"), PlannerEntry("greedy"),
                  *_learned(), *_guided()),
        cells=(*cells, *known, maze),
        episodes=100,
        tables=("robust",),
        chunk=10,
    )


#: The swarm suite's swarm sizes, flows (``(label, ConditionsSpec fields)``) and the scenes of
#: its 128-robot cells (a 128-robot scene costs about 12 s for the three navigators on one
#: core, so 100 of each would take over two hours alone).
SWARM_ROBOTS = (2, 8, 32, 128)
SWARM_FLOWS: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = (
    ("calm", ()),
    ("ABC 0.3", (("flow", "abc"), ("flow_speed", 0.3))),
)
SWARM_LARGE_EPISODES = 20


def swarm_suite() -> Suite:
    """Issue 14: ``independent``, ``prioritized``, ``orca`` and the learned decentralised
    ``sgidqn`` (registered, and its bare network), with ``gidqn`` (no robot tokens; its
    anticipating shield still keeps clear of the robots it senses) on swarms of 2, 8, 32 and
    128 robots on simple and difficult sphere 100 mm scenes, calm and in ABC flow at 0.3
    v_max, with random endpoints, and calm in the ``swap`` layout (pairs exchange places, so
    every pair must cross). One row per swarm scene (:mod:`nanonav.bench.swarm`)."""
    cells = []
    for k in SWARM_ROBOTS:
        for level in ("simple", "difficult"):
            for layout, flows in (("random", SWARM_FLOWS), ("swap", SWARM_FLOWS[:1])):
                for flow, cond in flows:
                    cells.append(Cell(
                        "sphere", level, 100.0,
                        conditions=(("robots", k), ("robot_layout", layout), *cond),
                        label=f"K={k} {layout}, {level}, {flow}",
                        episodes=SWARM_LARGE_EPISODES if k >= 128 else None))
    return Suite(
        name="swarm",
        description="Swarms of 2 to 128 robots: all reached, robot-robot collisions, makespan, "
                    "flown length over the single-robot A* lengths, compute per decision",
        planners=(PlannerEntry("independent"), PlannerEntry("prioritized"),
                  PlannerEntry("orca"), PlannerEntry("sgidqn"),
                  PlannerEntry("sgidqn", kwargs=(("shield", False), ("tolerance", 0.0)),
                               alias="sgidqn-bare"),
                  PlannerEntry("gidqn")),
        cells=tuple(cells),
        episodes=100,
        tables=("swarm",),
        figure_episodes=0,  # a swarm row keeps no trajectories (benchmarks/swarm_figures.py)
        chunk=10,
        training_logs=(("sgidqn", "sgidqn.train.jsonl"),),
    )


SUITES = {
    "paper": paper_suite,
    "quick": quick_suite,
    "hard": hard_suite,
    "ablation": ablation_suite,
    "robust": robust_suite,
    "guided-ablation": guided_ablation_suite,
    "swarm": swarm_suite,
}


def get_suite(name: str) -> Suite:
    """The suite called ``name``; ValueError naming the choices otherwise."""
    if name not in SUITES:
        raise ValueError(f"suite: unknown suite {name!r} (choose from {', '.join(SUITES)})")
    return SUITES[name]()
