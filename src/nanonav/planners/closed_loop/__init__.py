"""Closed-loop classical navigators: they decide as the robot flies.

``greedy`` (:mod:`.greedy`: the k-step look-ahead policy); the replanning machinery
(:mod:`.replanning`: a grid of what the navigator knows and a controller that replans on it
and tracks each new plan); ``replan`` (:mod:`.replan`: A* replanned from where the robot is),
``dstar`` (:mod:`.dstar`: D* Lite on the sensed grid) and ``sipp`` (:mod:`.sipp`: safe-interval
planning over the movers' known motion).
"""
