"""Geometric planners: ``plan(scene)`` returns a polyline, which the path tracker then flies.

``astar`` and ``astar-ff`` (:mod:`.astar`: A* on the inflated grid, then exact shortcutting),
``rrtstar`` (:mod:`.rrt_star`: informed RRT* in continuous space) and ``apf`` (:mod:`.apf`:
an artificial potential field with seeded escapes from local minima).
"""
