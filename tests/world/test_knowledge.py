"""Knowledge views: map strips what is felt but not known, local holds only what was sensed."""

from __future__ import annotations

import numpy as np
import pytest

from nanonav.world import knowledge
from nanonav.world.generators import ScenarioSpec, generate
from nanonav.world.geometry import obstacle_distance


def test_local_view_never_holds_an_obstacle_beyond_the_range_of_every_visited_point():
    scene = generate(ScenarioSpec(size=100.0, kind="mixed", difficulty="difficult", seed=5))
    v = knowledge.view(scene, "local", sense_range_mm=15.0)
    rng = np.random.default_rng(0)
    visited = [scene.start_array]
    for p in rng.uniform(5, 95, (30, 3)):
        before = v.scene
        after = v.sense(p)
        visited.append(p)
        assert len(after.spheres) + len(after.boxes) >= len(before.spheres) + len(before.boxes)
        seen = after.obstacles()
        if seen.n_spheres + seen.n_boxes == 0:
            continue
        # every seen obstacle is within the range of some visited point
        for j in range(seen.n_spheres):
            one = type(seen).build(seen.centers[j:j + 1], seen.radii[j:j + 1],
                                   np.zeros((0, 3)), np.zeros((0, 3)))
            assert obstacle_distance(np.array(visited), one).min() <= 15.0
        for j in range(seen.n_boxes):
            one = type(seen).build(np.zeros((0, 3)), np.zeros(0), seen.box_min[j:j + 1],
                                   seen.box_max[j:j + 1])
            assert obstacle_distance(np.array(visited), one).min() <= 15.0
    assert 0 < len(v.scene.spheres) + len(v.scene.boxes) <= scene.n_obstacles
    # nothing new in range: the same object (navigators rebuild their maps only on change)
    assert v.sense(visited[-1]) is v.scene


def test_map_view_keeps_obstacles_and_drops_flow_and_movers():
    from nanonav.world.conditions.draw import ConditionsSpec, generate_with

    scene = generate_with(ScenarioSpec(size=100.0, kind="mixed", difficulty="simple", seed=2),
                          ConditionsSpec(flow="abc", flow_speed=0.6, movers=3))
    assert scene.flow is not None and scene.movers
    m = knowledge.view(scene, "map")
    assert m.scene.flow is None and m.scene.movers == ()
    assert m.scene.spheres == scene.spheres and m.scene.boxes == scene.boxes
    assert knowledge.view(scene, "full").scene is scene
    with pytest.raises(ValueError, match="knowledge"):
        knowledge.view(scene, "oracle")
