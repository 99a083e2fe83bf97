"""What an interactive view draws, as data: flights, mover tracks and the view's settings, and
how a long flight is thinned for display (:func:`decimate`) and animated (:func:`frame_times`).

Imports only NumPy: flights come in as arrays, so any floor above :mod:`nanonav.world` can
describe what it flew (see :mod:`nanonav.viz.html`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from nanonav.world.validate import check_settings, positive, whole

#: A background flow: ``(n, 3)`` positions (mm) -> ``(n, 3)`` velocities (mm/s).
FlowField = Callable[[NDArray[np.float64]], ArrayLike]
#: The coarsest sphere mesh (segments round it: 4 makes an octahedron).
MIN_SPHERE_RES = 4


def _points(value: ArrayLike, name: str, *, allow_empty: bool = False) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or (len(arr) == 0 and not allow_empty):
        raise ValueError(f"{name}: must be an (n, 3) array of positions in mm, got shape "
                         f"{arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: must hold finite numbers (mm)")
    return arr


def _positive(value: float, name: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class Flight:
    """One robot's flight, as the view draws it.

    Attributes:
        navigator: who flew it; flights of one navigator share a trace, a colour and a legend
            entry (a swarm is many flights of one navigator).
        trajectory: ``(n, 3)`` mm, the flown positions, sample i at time ``i * dt`` s.
        plan: ``(m, 3)`` mm, the planned polyline (drawn on demand), or None.
        dt: seconds between trajectory samples (``PhysicsParams().dt`` for nanonav flights).
        robot: the robot's index within its navigator (swarms), shown in the hover.
        outcome: how the flight ended (``goal``, ``collision``, ...), shown in the legend.
    """

    navigator: str
    trajectory: NDArray[np.float64]
    plan: NDArray[np.float64] | None = None
    dt: float = 1.0
    robot: int = 0
    outcome: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "trajectory",
                           _points(self.trajectory, f"flight {self.navigator!r}: trajectory"))
        if self.plan is not None:
            object.__setattr__(self, "plan", _points(self.plan, f"flight {self.navigator!r}: "
                                                     "plan", allow_empty=True))
        _positive(self.dt, f"flight {self.navigator!r}: dt")

    @property
    def duration_s(self) -> float:
        return (len(self.trajectory) - 1) * self.dt


@dataclass(frozen=True)
class MoverTrack:
    """A moving sphere: its centre ``(n, 3)`` mm at times ``i * dt`` s, and its radius (mm)."""

    centers: NDArray[np.float64]
    radius: float
    dt: float = 1.0
    name: str = "mover"

    def __post_init__(self) -> None:
        object.__setattr__(self, "centers", _points(self.centers, f"mover {self.name!r}: centers"))
        _positive(self.radius, f"mover {self.name!r}: radius")
        _positive(self.dt, f"mover {self.name!r}: dt")


@dataclass(frozen=True)
class ViewConfig:
    """How a view is drawn.

    Attributes:
        max_points_per_robot: most drawn points of one robot's flown path.
        max_points_per_trace: most drawn points of one navigator's trace (all its robots).
        turn_deg: a path point where the direction turns by more than this (degrees) is kept.
        max_frames: most animation frames (time-slider positions).
        frame_ms: milliseconds per frame when playing.
        flow_grid: flow arrows per axis (a ``flow_grid ** 3`` grid of cell centres).
        sphere_res: mesh segments round each sphere (more is rounder and larger).
        max_robots: most robots drawn per navigator (path and marker); a larger swarm is
            drawn as an evenly spaced sample of its robots (robot 0 always), and
            ``max_points_per_trace // 2`` caps it too, so every drawn robot keeps its ends.
        max_obstacle_vertices: most mesh vertices of the static obstacles. Spheres are drawn
            coarser (down to :data:`MIN_SPHERE_RES` segments) to fit; when even that does
            not fit, the largest obstacles that fit are drawn and the view says so.
        max_mover_vertices: most mesh vertices of the movers summed over the frames (each
            frame carries every mover's mesh); movers are drawn coarser to fit, down to
            :data:`MIN_SPHERE_RES` segments, and never left out.
        title: the figure title (default: the scene's kind, size and obstacle count).
    """

    max_points_per_robot: int = whole(800, low=2)
    max_points_per_trace: int = whole(20000, low=2)
    turn_deg: float = positive(15.0)
    max_frames: int = whole(200, low=2)
    frame_ms: int = whole(80, low=2)
    flow_grid: int = whole(6, low=2)
    sphere_res: int = whole(16, low=MIN_SPHERE_RES)
    max_robots: int = whole(1000, low=1)
    max_obstacle_vertices: int = whole(100_000, low=1)
    max_mover_vertices: int = whole(1_000_000, low=1)
    title: str | None = None

    def __post_init__(self) -> None:
        check_settings(self, "ViewConfig.")

    @property
    def robots_per_navigator(self) -> int:
        """Most robots drawn per navigator: ``max_robots``, and no more than the trace's point
        budget can give two points each (its ends)."""
        return min(self.max_robots, self.max_points_per_trace // 2)


def sample_robots(flights: Sequence[Flight], limit: int) -> list[Flight]:
    """At most ``limit`` of one navigator's flights, evenly spaced over its robots in order
    (the first always drawn): what the page draws of a swarm too large for it."""
    if len(flights) <= limit:
        return list(flights)
    pick = np.rint(np.linspace(0, len(flights) - 1, limit)).astype(np.int64)
    return [flights[i] for i in np.unique(pick)]


def decimate(points: ArrayLike, budget: int, turn_deg: float = 15.0) -> NDArray[np.int64]:
    """Indices (sorted, unique) of at most ``budget`` points that keep the shape of a polyline.

    Kept, in this order while the budget lasts: the first point (a budget of 1 keeps it
    alone), the last; the turning points (direction change above ``turn_deg`` degrees), the
    sharpest first, at most half the budget; and evenly spaced points filling the rest. A path
    already within the budget is returned whole. Any ``budget >= 1`` works: a swarm of many
    robots shares one navigator's budget, so a robot may get only a few points.
    """
    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer) or budget < 1:
        raise ValueError(f"budget: must be an integer >= 1 point, got {budget!r}")
    if n <= budget:
        return np.arange(n, dtype=np.int64)
    if budget == 1:
        return np.zeros(1, dtype=np.int64)
    room = int(budget) - 2  # what the two ends leave
    turns = np.zeros(0, dtype=np.int64)
    if room > 0:
        seg = np.diff(p, axis=0)
        length = np.linalg.norm(seg, axis=1)
        unit = seg / np.maximum(length, 1e-12)[:, None]
        cos = np.einsum("ij,ij->i", unit[:-1], unit[1:]).clip(-1.0, 1.0)
        angle = np.degrees(np.arccos(cos))
        angle[(length[:-1] < 1e-12) | (length[1:] < 1e-12)] = 0.0  # a pause is not a turn
        turns = np.flatnonzero(angle > turn_deg) + 1
        cap = min(room, max(1, int(budget) // 2))
        if len(turns) > cap:
            turns = turns[np.argsort(-angle[turns - 1], kind="stable")[:cap]]
    even = room - len(turns)  # evenly spaced interior points for the rest
    spaced = np.rint(np.linspace(0, n - 1, even + 2)).astype(np.int64)
    return np.union1d(np.union1d(spaced, turns), [0, n - 1]).astype(np.int64)


# ------------------------------------------------------------------ time


def sample_at(times: NDArray[np.float64], dt: float, n: int) -> NDArray[np.int64]:
    """The sample index shown at each time: the nearest step, held at the last one."""
    return np.minimum(np.rint(times / dt).astype(np.int64), n - 1)


def frame_times(flights: Sequence[Flight], movers: Sequence[MoverTrack],
                max_frames: int) -> NDArray[np.float64]:
    """Times (s) of the animation frames: evenly spaced from 0 to the longest flight (or
    mover track), one per physics step when that fits in ``max_frames``."""
    tracks = [(f.duration_s, f.dt) for f in flights]
    tracks += [((len(m.centers) - 1) * m.dt, m.dt) for m in movers]
    if not tracks:
        return np.zeros(1)
    end = max(t for t, _ in tracks)
    steps = round(end / min(dt for _, dt in tracks))
    return np.linspace(0.0, end, min(max_frames, steps + 1))
