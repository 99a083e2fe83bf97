"""Uncertain-world conditions, one module per kind: each owns its part of the
``nanonav.scene/2`` file (its spec, ``read`` / ``write`` of its keys, a ``check`` where it has
rules across fields), and, where the simulator needs it, its NumPy reference, its packed record
and its compiled kernel.

* :mod:`~nanonav.world.conditions.flows`: the background flow fields (``flow``);
* :mod:`~nanonav.world.conditions.noise`: extra disturbance (``noise``);
* :mod:`~nanonav.world.conditions.movers`: moving spheres and the exact contact test
  (``movers``);
* :mod:`~nanonav.world.conditions.robots`: swarm robots and robot-robot contact (``robots``,
  ``robot_radius``);
* :mod:`~nanonav.world.conditions.limits`: the episode's budget (``limits``);
* :mod:`~nanonav.world.conditions.draw`: drawing conditions for a generated scene
  (``ConditionsSpec``), and :mod:`~nanonav.world.conditions.menu`: the named conditions the
  curriculum, the suites and the demo take.

This package imports nothing itself, so a kind's module loads alone (the scene format imports
them; ``draw`` imports the generators, which import the scene format); the names it had when it
was one module (``ConditionsSpec``, ``generate_with``, ...) are loaded from their modules on
first use.
"""

#: Names this package kept from when it was one module (``from nanonav.world.conditions import
#: ConditionsSpec`` still works): each is loaded from its module on first use.
_MOVED = {"ConditionsSpec": "draw", "generate_with": "draw", "apply_conditions": "draw",
          "FLOWS": "draw", "LAYOUTS": "draw", "CONDITIONS": "menu", "pick": "menu"}


def __getattr__(name: str) -> object:
    if name in _MOVED:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_MOVED[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
