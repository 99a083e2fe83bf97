"""Swarm navigators: how the robots of a swarm plan when they fly together.

A swarm scene is flown by :func:`nanonav.planners.flight.fly_swarm`: one outcome per robot,
all robots in one simulator, touching one another when they meet. ``independent``
(:mod:`.independent`): every robot plans alone; ``prioritized`` (:mod:`.prioritized`):
space-time plans in priority order; ``orca`` (:mod:`.orca`): each robot's A* plan tracked under
reciprocal collision avoidance. :func:`~nanonav.planners.swarm.summary.swarm_summary`
(:mod:`.summary`) condenses a swarm's outcomes into its figures.
"""
