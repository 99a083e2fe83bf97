"""The world model: geometry, scenes and their generators, and the physics."""

from nanonav.world import families as _families  # noqa: F401  (registers extra scene families)
from nanonav.world import jitcache as _jitcache
from nanonav.world.generators import ScenarioSpec, families, generate
from nanonav.world.physics import PhysicsParams
from nanonav.world.scenes import Scene, SceneError

# Before any kernel loads (they load on first call, never on import): a compiled-kernel cache
# older than its sources is dropped (nanonav.world.jitcache).
_jitcache.clear_stale()

__all__ = ["PhysicsParams", "ScenarioSpec", "Scene", "SceneError", "families", "generate"]
