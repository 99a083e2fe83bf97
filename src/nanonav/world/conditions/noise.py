"""Extra disturbance (the ``noise`` key of ``nanonav.scene/2``).

``noise.disturbance_D`` (mm^2/s) is added to the thermal diffusion of the physics
(:func:`nanonav.world.scenes.scene_physics`), so the simulator's per-step random displacement
grows; reports quote it as the Peclet number Pe = v_max * 1 mm / D. The noise itself is drawn
in the one simulator (:mod:`nanonav.world.simulator`, blocks of standard normals per robot).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from nanonav.world.validate import bounded, keys

#: The scene-file keys this module reads and writes.
KEYS = ("noise",)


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
                                   strict=False))}


def write(scene: Any) -> dict[str, Any]:
    """The ``noise`` key of ``scene`` (none without extra disturbance)."""
    if scene.noise == CALM:
        return {}
    return {"noise": {"disturbance_D": scene.noise.disturbance_D}}
