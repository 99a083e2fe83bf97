"""Rewards: the NP-IDQN paper's composite reward and a potential-based ``shaped`` reward.

Rewards are paid once per *decision* (one env step = ``decision_interval`` physics steps),
from the state after the decision, for N robots at once (:class:`RewardInputs`). With the
``paper`` training preset's ``decision_interval = 1`` that is once per physics step, as in the
paper.

**The paper reward**, eqs. (18)-(25) of NP-IDQN exactly as printed (the printed paper's facts
are restated in the package data, :mod:`nanonav.bench.paper_data`; d = ``|p_t - g|`` mm, d_0 =
``|p_0 - g|`` the start's distance, d_obs the clearance, rho_t = k_d ``|v_t|`` pN)::

    (18) r      = w1 r_dist + w2 r_obs + w3 r_phys + w4 r_goal + w5 r_bt
    (19) r_dist = exp(-a d / d_0) - 0.5
    (20) r_obs  = -2.0                                   if d_obs <  d_safe
                  0.3 exp(-beta (d_safe - d_obs) / d_safe)  if d_obs >= d_safe
    (22) r_phys = 0.2 exp(-lambda |rho_t v_t - F_max| / F_max)     (``phys_form="printed"``)
                  0.2 exp(-lambda |rho_t - F_max| / F_max)         (``phys_form="likely"``)
    (24) r_goal = 50 if d < 0.1 mm else 0
    (25) r_bt   = b_t                                     (energy left, every decision)

(21) is printed as a repeat of (20); (23) defines v_t = ``|v_t|``. Readings we had to make, and
why:

* (20): d_obs is the clearance the env measures (nearest obstacle surface *or wall*, clipped at
  the sensing range): leaving the workspace is a collision here, so a wall is an obstacle. As
  printed, the second branch grows with d_obs (its exponent is positive beyond d_safe); the
  clip at the sensing range bounds it, at ``0.3 exp(beta (range - d_safe) / d_safe)``.
  A collision earns nothing beyond the -2 of being closer than d_safe: the paper has no
  collision term.
* (22): ``rho_t v_t`` multiplies a force by a speed; we evaluate it in nanonav's units (pN
  times mm/s) as printed. Since v_max = F_max / k_d = 0.9995 mm/s here, both forms peak at
  full speed (rho = F_max), and they differ below it. v_t is recovered as rho_t / k_d (the
  definition of rho), the commanded speed after the decision.
* (24): the goal counts where the env counts it when the env's goal radius is no larger than
  the reward's (the segment of a physics step passing within the radius, so a robot at
  1 mm/s cannot step over a 0.1 mm ball); when the env ends episodes at a larger radius (1 mm
  by default) the bonus is paid only if the decision *ends* within the reward's radius, as
  printed. The ``paper`` training preset sets both radii to 0.1 mm.

**Defaults of the free coefficients** (the paper gives none):

* ``w1..w5 = 1``: equal weights, the neutral reading of (18).
* ``a = ln 2``: r_dist is 0 at the start distance, +0.5 at the goal and negative farther
  than the start (-0.25 at 2 d_0), so the sign of the term says "closer than you began".
* ``beta = 0.1``: r_obs rises from 0.3 at d_safe = 2 mm to 0.3 e^0.9 = 0.74 at the 20 mm
  sensing range. With beta = 1 it would reach 0.3 e^9 = 2431 per decision and drown every
  other term.
* ``lambda = 1``: r_phys ranges from 0.2 e^-1 = 0.074 at rest to 0.2 at full speed.

Their effect, per decision, at these defaults: a robot hovering in open water (d_obs at the
range, at rest, full battery, at its start) earns r_dist 0 + r_obs 0.74 + r_phys 0.074 +
r_bt 1.0 = 1.81; flying at v_max it earns 0.2 for r_phys instead, 1.94. With gamma = 0.95 the
discounted value of surviving is about 1.9 / 0.05 = 38 against a one-off goal bonus of 50 that
ends the episode, and the state carries no goal: the paper reward pays mostly for staying
alive and away from obstacles (``test_paper_bt_term_pays_for_loitering`` shows hovering earns
a return that grows with time).

The reconstruction that held the name ``paper`` before the equations were at hand (progress,
a resistance cost and an infeasibility cost) was not kept: nothing was trained or measured
with it, and ``shaped`` covers what it tried to do.

**Shaped reward** (potential-based progress, Ng et al. 1999)::

    r = c_p (gamma phi(s') - phi(s))        phi(s) = -d_goal(s) / l
        + c_g (gamma psi(s') - psi(s))      psi(s) = -C(s) / l   (geodesic, optional)
        + R_goal [goal] - R_col [collision] - R_energy [energy exhausted]
        - c_E (b - b')                      energy spent in the decision
        - c_clear max(0, 1 - d_obs / d_safe)

``C(s)`` is the cost to go to the goal around the obstacles (mm, the field of
:mod:`nanonav.world.costfield`), so ``psi`` pays for progress along the route and not for
flying at the goal through a wall: the Euclidean potential cannot tell the short way round an
obstacle from the long one, the geodesic one can. Both are potentials of the state, so neither
changes which policy is optimal (Ng et al. 1999); they change how fast it is found.

``phi`` is not zeroed at terminal states (zeroing it would pay ``d/l`` for crashing far from
the goal). ``gamma`` defaults to 1 (see :class:`ShapedRewardConfig` for why).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from nanonav.world.physics import Event, PhysicsParams
from nanonav.world.validate import check_settings, fraction, nonnegative, one_of, positive, real

REWARDS: tuple[str, ...] = ("shaped", "paper")
FloatArray = NDArray[np.float64]
# Plain ints: comparing arrays with IntEnum members costs an enum lookup per use.
_GOAL, _COLLISION, _OUT, _ENERGY = (
    int(Event.GOAL), int(Event.COLLISION), int(Event.OUT_OF_BOUNDS), int(Event.ENERGY)
)


class RewardError(ValueError):
    """Bad reward settings; the message names the field."""


PHYS_FORMS: tuple[str, ...] = ("printed", "likely")
#: The constants printed in eqs. (19), (20), (22) and (24).
DIST_OFFSET, OBS_PENALTY, OBS_SCALE, PHYS_SCALE, GOAL_BONUS = 0.5, 2.0, 0.3, 0.2, 50.0


@dataclass(frozen=True)
class PaperRewardConfig:
    """Free coefficients of the paper reward, eqs. (18)-(25) (defaults and their reasons in
    the module docstring; the paper gives no values).

    Attributes:
        w_dist, w_obs, w_phys, w_goal, w_bt: the weights w1..w5 of eq. (18).
        a: attenuation of r_dist, eq. (19) (dimensionless, > 0).
        beta: attenuation of r_obs, eq. (20) (dimensionless, >= 0).
        lam: lambda, attenuation of r_phys, eq. (22) (dimensionless, >= 0).
        phys_form: eq. (22) ``printed`` (``|rho v - F_max|``) or ``likely`` (``|rho - F_max|``,
            the drive force in the overdamped limit, what was probably meant).
        goal_radius_mm: the goal radius of eq. (24), mm (printed: 0.1).
    """

    w_dist: float = real(1.0)
    w_obs: float = real(1.0)
    w_phys: float = real(1.0)
    w_goal: float = real(1.0)
    w_bt: float = real(1.0)
    a: float = positive(math.log(2.0))
    beta: float = nonnegative(0.1)
    lam: float = nonnegative(1.0)
    phys_form: str = one_of("printed", PHYS_FORMS)
    goal_radius_mm: float = positive(0.1)

    def __post_init__(self) -> None:
        check_settings(self, "PaperRewardConfig.", RewardError)


@dataclass(frozen=True)
class ShapedRewardConfig:
    """Coefficients of the shaped reward (see the module docstring).

    Attributes:
        progress: c_p, scale of the potential difference.
        gamma: discount in ``gamma phi(s') - phi(s)``. The default 1 pays pure progress: with
            gamma < 1 and phi <= 0, standing still earns ``(1 - gamma) d / l > 0`` per
            decision (a loitering bonus far from the goal), which 1 avoids; set the learner's
            discount for the textbook policy-invariant form.
        distance_scale_mm: l, the distance (mm) worth one unit of potential.
        goal_bonus: R_goal, paid on reaching the goal.
        collision_penalty: R_col, on a collision or leaving the workspace.
        energy_penalty: R_energy, when the energy runs out.
        energy_cost: c_E per unit of budget spent (the whole budget costs ``energy_cost``).
        clearance_penalty: c_clear, scale of the penalty for ending closer than d_safe to an
            obstacle or wall (0 disables it).
        geodesic: c_g, scale of the geodesic potential difference (0: off; the env then
            computes no cost-to-go field for the reward).
    """

    progress: float = real(1.0)
    gamma: float = fraction(1.0)
    distance_scale_mm: float = positive(10.0)
    goal_bonus: float = real(10.0)
    collision_penalty: float = real(10.0)
    energy_penalty: float = real(10.0)
    energy_cost: float = real(10.0)
    clearance_penalty: float = real(0.1)
    geodesic: float = real(0.0)

    def __post_init__(self) -> None:
        check_settings(self, "ShapedRewardConfig.", RewardError)


class RewardInputs(NamedTuple):
    """What one decision did, for N robots (arrays of shape ``(N,)``)."""

    d_goal_prev: FloatArray  # distance to the goal before the decision, mm
    d_goal: FloatArray  # ... after it
    d_obs: FloatArray  # clearance after it (obstacles and walls, clipped at the range), mm
    resistance: FloatArray  # rho = k_d abs(v) after it, pN
    energy_prev: FloatArray  # energy before the decision (fraction)
    energy: FloatArray  # ... after it
    infeasible: NDArray[np.integer]  # proposed actions that broke the drive limit
    taken: NDArray[np.integer]  # physics steps taken (>= 1)
    event: NDArray[np.integer]  # Event code that ended the decision (NONE if running)
    d_goal_start: FloatArray | None = None  # |p_0 - g|, the episode start's distance, mm
    cost_prev: FloatArray | None = None  # cost to go around obstacles before, mm (geodesic)
    cost: FloatArray | None = None  # ... after it


def check_kind(kind: str) -> str:
    if kind not in REWARDS:
        raise RewardError(f"reward: unknown reward {kind!r} (choose from {', '.join(REWARDS)})")
    return kind


def default_config(kind: str) -> PaperRewardConfig | ShapedRewardConfig:
    return PaperRewardConfig() if check_kind(kind) == "paper" else ShapedRewardConfig()


def _collided(event: NDArray[np.integer]) -> NDArray[np.bool_]:
    return (event == _COLLISION) | (event == _OUT)


def paper_terms(
    x: RewardInputs, config: PaperRewardConfig, physics: PhysicsParams
) -> dict[str, FloatArray]:
    """The unweighted terms r_dist, r_obs, r_phys, r_goal, r_bt of eqs. (19)-(25)."""
    if x.d_goal_start is None:
        raise RewardError("RewardInputs.d_goal_start: the paper reward needs |p_0 - g| (mm)")
    d0 = np.maximum(np.asarray(x.d_goal_start, dtype=np.float64), 1e-12)
    d_safe, f_max = physics.d_safe, physics.f_max_pn
    if d_safe > 0:
        far = OBS_SCALE * np.exp(-config.beta * (d_safe - x.d_obs) / d_safe)
    else:
        far = np.full(np.shape(x.d_obs), OBS_SCALE)
    rho = np.asarray(x.resistance, dtype=np.float64)
    drive = rho * (rho / physics.k_d) if config.phys_form == "printed" else rho
    goal = x.d_goal < config.goal_radius_mm
    if physics.goal_radius <= config.goal_radius_mm:
        goal = goal | (x.event == _GOAL)
    return {
        "dist": np.exp(-config.a * x.d_goal / d0) - DIST_OFFSET,
        "obs": np.where(x.d_obs < d_safe, -OBS_PENALTY, far),
        "phys": PHYS_SCALE * np.exp(-config.lam * np.abs(drive - f_max) / f_max),
        "goal": np.where(goal, GOAL_BONUS, 0.0),
        "bt": np.asarray(x.energy, dtype=np.float64),
    }


def paper_reward(x: RewardInputs, config: PaperRewardConfig, physics: PhysicsParams) -> FloatArray:
    """Eq. (18): the weighted sum of the paper terms, ``(N,)``."""
    t = paper_terms(x, config, physics)
    return (
        config.w_dist * t["dist"]
        + config.w_obs * t["obs"]
        + config.w_phys * t["phys"]
        + config.w_goal * t["goal"]
        + config.w_bt * t["bt"]
    )


def shaped_terms(
    x: RewardInputs, config: ShapedRewardConfig, physics: PhysicsParams
) -> dict[str, FloatArray]:
    """The terms of the shaped reward (each already scaled; the reward is their sum)."""
    phi_prev = -x.d_goal_prev / config.distance_scale_mm
    phi = -x.d_goal / config.distance_scale_mm
    d_safe = physics.d_safe
    near = np.maximum(0.0, 1.0 - x.d_obs / d_safe) if d_safe > 0 else np.zeros_like(x.d_obs)
    geodesic = np.zeros_like(phi)
    if config.geodesic:
        if x.cost is None or x.cost_prev is None:
            raise RewardError("RewardInputs.cost: the geodesic term needs the cost to go (mm)")
        scale = config.distance_scale_mm
        geodesic = config.geodesic * (x.cost_prev - config.gamma * x.cost) / scale
    return {
        "progress": config.progress * (config.gamma * phi - phi_prev),
        "geodesic": geodesic,
        "goal": np.where(x.event == _GOAL, config.goal_bonus, 0.0),
        "collision": np.where(_collided(x.event), -config.collision_penalty, 0.0),
        "energy_out": np.where(x.event == _ENERGY, -config.energy_penalty, 0.0),
        "energy": -config.energy_cost * (x.energy_prev - x.energy),
        "clearance": -config.clearance_penalty * near,
    }


def shaped_reward(
    x: RewardInputs, config: ShapedRewardConfig, physics: PhysicsParams
) -> FloatArray:
    """The shaped reward, ``(N,)``."""
    return sum(shaped_terms(x, config, physics).values())  # type: ignore[return-value]


def compute_reward(
    kind: str,
    x: RewardInputs,
    config: PaperRewardConfig | ShapedRewardConfig,
    physics: PhysicsParams,
) -> FloatArray:
    """Dispatch on the reward name (``"shaped"`` or ``"paper"``)."""
    if check_kind(kind) == "paper":
        if not isinstance(config, PaperRewardConfig):
            raise RewardError("reward_config: the paper reward takes a PaperRewardConfig")
        return paper_reward(x, config, physics)
    if not isinstance(config, ShapedRewardConfig):
        raise RewardError("reward_config: the shaped reward takes a ShapedRewardConfig")
    return shaped_reward(x, config, physics)
