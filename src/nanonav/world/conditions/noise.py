"""Extra disturbance (the ``noise`` key of ``nanonav.scene/2``).

``noise.disturbance_D`` (mm^2/s) is added to the thermal diffusion of the physics
(:func:`nanonav.world.scenes.scene_physics`), so the simulator's per-step random displacement
grows; reports quote it as the Peclet number Pe = v_max * 1 mm / D. The noise itself is drawn
in the one simulator (:mod:`nanonav.world.simulator`, blocks of standard normals per robot).
A file's D is at most :data:`MAX_DISTURBANCE_D` (Pe at least :data:`MIN_PECLET`, as ``scene
generate --disturbance-pe`` takes it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from nanonav.world.physics import PhysicsParams
from nanonav.world.validate import bounded, keys

#: The scene-file keys this module reads and writes.
KEYS = ("noise",)
#: The smallest Peclet number a disturbance may have: at Pe = 0.01 a step's random
#: displacement is about 14 mm per axis, past any navigator's reach.
MIN_PECLET = 0.01
#: The largest ``disturbance_D`` (mm^2/s), v_max * 1 mm / :data:`MIN_PECLET` (as the
#: generator turns a Peclet number into D).
MAX_DISTURBANCE_D = PhysicsParams().v_max * 1.0 / MIN_PECLET


@dataclass(frozen=True)
class Noise:
    """Extra disturbance: ``disturbance_D`` (mm^2/s) is added to the thermal diffusion
    (quoted as the Peclet number v_max * 1 mm / D)."""

    disturbance_D: float = 0.0  # the file's key, as docs/design.md spells it


#: No extra disturbance: the calm default.
CALM = Noise()


def read(data: dict[str, Any], size: tuple[float, float, float]) -> dict[str, Any]:
    """The :class:`~nanonav.world.scenes.Scene` fields of ``data``'s ``noise`` key (none when
    absent)."""
    if "noise" not in data:
        return {}
    keys(data["noise"], "noise", {"disturbance_D"})
    return {"noise": Noise(bounded(data["noise"]["disturbance_D"], "noise.disturbance_D",
                                   strict=False, high=MAX_DISTURBANCE_D,
                                   hint=f"mm^2/s; the Peclet number v_max * 1 mm / D is at "
                                        f"least {MIN_PECLET:g}"))}


def write(scene: Any) -> dict[str, Any]:
    """The ``noise`` key of ``scene`` (none without extra disturbance)."""
    if scene.noise == CALM:
        return {}
    return {"noise": {"disturbance_D": scene.noise.disturbance_D}}
