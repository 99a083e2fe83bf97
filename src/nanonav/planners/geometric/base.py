"""What every geometric planner shares (the ``plan(scene)`` side of
:class:`~nanonav.planners.api.Planner`): it plans on the obstacle map its knowledge level gives
it before the flight (``full`` or ``map``; at ``local`` there is no map to plan on), the path
tracker flies the plan, and it is built from its settings or their keywords."""

from __future__ import annotations

from typing import Any, ClassVar

from nanonav.planners.registry import GEOMETRIC_KNOWLEDGE


class GeometricPlanner:
    """Base of the geometric planners: ``Planner(config)`` or ``Planner(**config_fields)``.

    Class attributes:
        name: the registry name.
        Config: the frozen settings dataclass the keywords build.
    """

    name: ClassVar[str]
    Config: ClassVar[type]
    closed_loop = False
    knowledge = GEOMETRIC_KNOWLEDGE

    def __init__(self, config: Any = None, **kwargs: Any) -> None:
        self.config = config if config is not None else self.Config(**kwargs)
