"""Interactive 3D views of a scene and its flights, as one self-contained HTML file.

A view shows the obstacles, start and goal, one trace per navigator with every robot it flew
(click its legend entry to hide it), each navigator's planned polyline on demand (a legend entry
that starts hidden), a time slider and a play button that move a marker per robot along its
trajectory (and move the movers' spheres), optional flow arrows on a coarse grid, and a hover
readout of position, time, speed and clearance at every drawn point.

Why plotly: it is a maintained library whose Python side writes exactly this kind of file. Its
``scatter3d``, ``mesh3d`` and ``cone`` traces, legend toggling, sliders and animation frames
are all part of plotly.js, and the whole of plotly.js (about 4.7 MB) is embedded in the file
(``include_plotlyjs=True``), so a view opens offline and fetches nothing. No hand-written WebGL.

Large inputs stay small: flown paths are decimated for display (:func:`decimate`: the first and
last point, the points where the path turns by more than ``turn_deg``, and every k-th point, k
chosen so each robot keeps at most ``max_points_per_robot`` points and each navigator trace at
most ``max_points_per_trace``), the animation has at most ``max_frames`` frames (evenly spaced
in time, each robot shown at its nearest physics step), and arrays are written as float32
typed arrays. The exact trajectories are not changed; only the picture is thinned.

This module imports only :mod:`nanonav.world`: flights come in as data (:class:`Flight`), so
any floor above can draw what it flew.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from numpy.typing import ArrayLike, NDArray

from nanonav.world.files import atomic_write_text
from nanonav.world.flows import cell_centres
from nanonav.world.geometry import clearance
from nanonav.world.scenes import Scene

#: A background flow: ``(n, 3)`` positions (mm) -> ``(n, 3)`` velocities (mm/s).
FlowField = Callable[[NDArray[np.float64]], ArrayLike]
#: plotly.js options of every view: no logo link, fits its box, the wheel zooms.
PLOTLY_CONFIG = {"displaylogo": False, "responsive": True, "scrollZoom": True}
#: plotly.js rejects the promise of an animation that a newer one interrupts (pause, or the
#: slider while playing) with no reason, and its buttons leave that uncaught; without this
#: every pause would log "Uncaught (in promise) undefined" although nothing went wrong.
INTERRUPTED_ANIMATION_JS = ("window.addEventListener('unhandledrejection', function (e) "
                            "{ if (e.reason === undefined) e.preventDefault(); });")
#: The id of the plot's ``<div>`` in a written view (the browser tests look it up).
DIV_ID = "nanonav-view"
_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#e377c2",
           "#8c564b", "#bcbd22", "#7f7f7f")
_HOVER = ("<b>%{fullData.name}</b> robot %{customdata[0]}<br>t = %{customdata[1]:.0f} s<br>"
          "x %{x:.2f}, y %{y:.2f}, z %{z:.2f} mm<br>speed %{customdata[2]:.3f} mm/s<br>"
          "clearance %{customdata[3]:.2f} mm<extra></extra>")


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
        title: the figure title (default: the scene's kind, size and obstacle count).
    """

    max_points_per_robot: int = 800
    max_points_per_trace: int = 20000
    turn_deg: float = 15.0
    max_frames: int = 200
    frame_ms: int = 80
    flow_grid: int = 6
    sphere_res: int = 16
    title: str | None = None

    def __post_init__(self) -> None:
        for name in ("max_points_per_robot", "max_points_per_trace", "max_frames", "frame_ms",
                     "flow_grid", "sphere_res"):
            v = getattr(self, name)
            if not (isinstance(v, int) and not isinstance(v, bool) and v >= 2):
                raise ValueError(f"ViewConfig.{name}: must be an integer >= 2, got {v!r}")
        _positive(self.turn_deg, "ViewConfig.turn_deg")


# ------------------------------------------------------------------ decimation


def decimate(points: ArrayLike, budget: int, turn_deg: float = 15.0) -> NDArray[np.int64]:
    """Indices (sorted) of at most ``budget`` points that keep the shape of a polyline.

    Kept: the first and last point; the turning points (direction change above ``turn_deg``
    degrees; the sharpest ones if there are more than ``budget // 2``); and every k-th point,
    k the smallest stride that fits the rest of the budget. A path already within the budget is
    returned whole.
    """
    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    if budget < 2:
        raise ValueError(f"budget: must be >= 2 points, got {budget}")
    if n <= budget:
        return np.arange(n)
    seg = np.diff(p, axis=0)
    length = np.linalg.norm(seg, axis=1)
    unit = seg / np.maximum(length, 1e-12)[:, None]
    cos = np.einsum("ij,ij->i", unit[:-1], unit[1:]).clip(-1.0, 1.0)
    angle = np.degrees(np.arccos(cos))
    angle[(length[:-1] < 1e-12) | (length[1:] < 1e-12)] = 0.0  # a pause is not a turn
    turns = np.flatnonzero(angle > turn_deg) + 1
    if len(turns) > budget // 2:
        turns = turns[np.argsort(-angle[turns - 1], kind="stable")[: budget // 2]]
    stride = math.ceil(n / (budget - len(turns) - 2))
    keep = np.union1d(np.arange(0, n, stride), turns)
    return np.union1d(keep, [0, n - 1]).astype(np.int64)


# ------------------------------------------------------------------ meshes


def _sphere_mesh(centers: NDArray[np.float64], radii: NDArray[np.float64], res: int):
    """Vertices ``(k, 3)`` and triangles ``(t, 3)`` of latitude-longitude spheres."""
    lon = np.linspace(0.0, 2.0 * np.pi, res, endpoint=False)
    lat = np.linspace(0.0, np.pi, res // 2 + 1)
    unit = np.stack([np.outer(np.sin(lat), np.cos(lon)).ravel(),
                     np.outer(np.sin(lat), np.sin(lon)).ravel(),
                     np.repeat(np.cos(lat), res)], axis=1)
    a = (np.arange(len(lat) - 1)[:, None] * res + np.arange(res)[None, :]).ravel()
    b = (a // res) * res + (a + 1) % res
    tri = np.concatenate([np.stack([a, b, a + res], 1), np.stack([b, b + res, a + res], 1)])
    verts = centers[:, None, :] + radii[:, None, None] * unit[None]
    faces = tri[None] + (np.arange(len(centers)) * len(unit))[:, None, None]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)


_BOX_CORNERS = np.array([[i >> 0 & 1, i >> 1 & 1, i >> 2 & 1] for i in range(8)], dtype=float)
_BOX_TRIS = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])


def _box_mesh(lo: NDArray[np.float64], hi: NDArray[np.float64]):
    verts = lo[:, None, :] + (hi - lo)[:, None, :] * _BOX_CORNERS[None]
    faces = _BOX_TRIS[None] + (np.arange(len(lo)) * 8)[:, None, None]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)


def _mesh(verts, faces, name: str, color: str, role: str, opacity: float = 0.4) -> go.Mesh3d:
    v = verts.astype(np.float32)
    f = faces.astype(np.int32)
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2],
                     name=name, color=color, opacity=opacity, flatshading=False,
                     hoverinfo="skip", showlegend=True, meta={"role": role})


def _obstacle_traces(scene: Scene, res: int) -> list[go.Mesh3d]:
    out = []
    if scene.spheres:
        c = np.array([s.center for s in scene.spheres])
        r = np.array([s.radius for s in scene.spheres])
        out.append(_mesh(*_sphere_mesh(c, r, res), f"spheres ({len(r)})", "#4a7fb5",
                         "obstacles"))
    if scene.boxes:
        lo = np.array([b.min for b in scene.boxes])
        hi = np.array([b.max for b in scene.boxes])
        out.append(_mesh(*_box_mesh(lo, hi), f"boxes ({len(lo)})", "#e0892b", "obstacles"))
    return out


# ------------------------------------------------------------------ flights


def _at(times: NDArray[np.float64], dt: float, n: int) -> NDArray[np.int64]:
    """The sample index shown at each time: the nearest step, held at the last one."""
    return np.minimum(np.rint(times / dt).astype(np.int64), n - 1)


def _clearance(points: NDArray[np.float64], times: NDArray[np.float64], scene: Scene,
               movers: Sequence[MoverTrack]) -> NDArray[np.float64]:
    """Distance (mm) to the nearest obstacle surface, wall or mover (at that time)."""
    d = clearance(points, scene.obstacles(), scene.size_array)
    for m in movers:
        c = m.centers[_at(times, m.dt, len(m.centers))]
        d = np.minimum(d, np.linalg.norm(points - c, axis=1) - m.radius)
    return d


def _speeds(f: Flight) -> NDArray[np.float64]:
    """Ground speed (mm/s) over the step that ends at each sample; 0 at the start."""
    step = np.linalg.norm(np.diff(f.trajectory, axis=0), axis=1) / f.dt
    return np.concatenate([[0.0], step])


def _legend_name(navigator: str, flights: Sequence[Flight]) -> str:
    if len(flights) == 1:
        return f"{navigator} ({flights[0].outcome})" if flights[0].outcome else navigator
    if all(f.outcome for f in flights):
        done = sum(f.outcome == "goal" for f in flights)
        return f"{navigator} ({done}/{len(flights)} at goal)"
    return f"{navigator} ({len(flights)} robots)"


def _joined(parts: Sequence[NDArray[np.float64]]) -> NDArray[np.float32]:
    """Polylines joined into one array with a NaN row between them (a gap in the line)."""
    gap = np.full((1, parts[0].shape[1]), np.nan)
    out = [a for p in parts for a in (p, gap)][:-1]
    return np.concatenate(out).astype(np.float32)


def _flown_trace(navigator: str, flights: Sequence[Flight], scene: Scene,
                 movers: Sequence[MoverTrack], cfg: ViewConfig, color: str) -> go.Scatter3d:
    per_robot = max(2, min(cfg.max_points_per_robot, cfg.max_points_per_trace // len(flights)))
    xyz, data = [], []
    for f in flights:
        idx = decimate(f.trajectory, per_robot, cfg.turn_deg)
        p, t = f.trajectory[idx], idx * f.dt
        xyz.append(p)
        data.append(np.column_stack([np.full(len(idx), f.robot), t, _speeds(f)[idx],
                                     _clearance(p, t, scene, movers)]))
    p, cd = _joined(xyz), _joined(data)
    return go.Scatter3d(
        x=p[:, 0], y=p[:, 1], z=p[:, 2], customdata=cd, mode="lines", connectgaps=False,
        line={"color": color, "width": 5}, name=_legend_name(navigator, flights),
        legendgroup=navigator, hovertemplate=_HOVER,
        meta={"role": "flown", "navigator": navigator, "robots": len(flights)},
    )


def _plan_trace(navigator: str, flights: Sequence[Flight], color: str) -> go.Scatter3d | None:
    plans = [f.plan for f in flights if f.plan is not None and len(f.plan)]
    if not plans:
        return None
    p = _joined(plans)
    return go.Scatter3d(
        x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines+markers", connectgaps=False,
        line={"color": color, "width": 3, "dash": "dash"}, marker={"size": 2, "color": color},
        name=f"{navigator} plan", legendgroup=f"{navigator} plan", visible="legendonly",
        hovertemplate=f"{navigator} plan<br>x %{{x:.2f}}, y %{{y:.2f}}, z %{{z:.2f}} mm"
        "<extra></extra>", meta={"role": "plan", "navigator": navigator},
    )


def _robot_states(flights: Sequence[Flight], times: NDArray[np.float64], scene: Scene,
                  movers: Sequence[MoverTrack]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Positions ``(F, R, 3)`` and hover data ``(F, R, 4)`` of R robots at F frame times."""
    pos = np.empty((len(times), len(flights), 3))
    data = np.empty((len(times), len(flights), 4))
    for j, f in enumerate(flights):
        idx = _at(times, f.dt, len(f.trajectory))
        pos[:, j] = f.trajectory[idx]
        data[:, j, 0], data[:, j, 1], data[:, j, 2] = f.robot, idx * f.dt, _speeds(f)[idx]
    data[:, :, 3] = _clearance(pos.reshape(-1, 3), data[:, :, 1].ravel(), scene,
                               movers).reshape(pos.shape[:2])
    return pos.astype(np.float32), data.astype(np.float32)


def _marker(navigator: str, pos: NDArray[np.float32], data: NDArray[np.float32],
            color: str) -> go.Scatter3d:
    """The trace of a navigator's robot markers (frames then move them)."""
    return go.Scatter3d(
        x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], customdata=data, mode="markers",
        name=f"{navigator} robots", legendgroup=navigator, showlegend=False,
        hovertemplate=_HOVER, meta={"role": "robot", "navigator": navigator},
        marker={"size": 7, "color": color, "symbol": "diamond",
                "line": {"color": "black", "width": 1}},
    )


# ------------------------------------------------------------------ movers and flow


def _mover_verts(movers: Sequence[MoverTrack], times: NDArray[np.float64], res: int):
    """Mesh vertices ``(F, k, 3)`` of every mover at each frame time, and the triangles."""
    radii = np.array([m.radius for m in movers])
    verts, faces = [], None
    for t in times:
        centers = np.array([m.centers[_at(np.array([t]), m.dt, len(m.centers))[0]]
                            for m in movers])
        v, faces = _sphere_mesh(centers, radii, res)
        verts.append(v)
    return np.asarray(verts, dtype=np.float32), faces


def _mover_paths(movers: Sequence[MoverTrack]) -> go.Scatter3d:
    p = _joined([m.centers for m in movers])
    return go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", connectgaps=False,
                        line={"color": "#7a7a7a", "width": 2}, name="mover paths",
                        legendgroup="mover paths", visible="legendonly", hoverinfo="skip",
                        meta={"role": "mover_path"})


def _flow_trace(scene: Scene, flow: FlowField, n: int) -> go.Cone | None:
    grid = cell_centres(scene.size, n)
    u = np.asarray(flow(grid), dtype=np.float64)
    if u.shape != grid.shape or not np.isfinite(u).all():
        raise ValueError(f"flow: must map (n, 3) positions to (n, 3) finite velocities in mm/s, "
                         f"got shape {u.shape} for {len(grid)} positions")
    keep = clearance(grid, scene.obstacles(), scene.size_array) > 0.0
    if not keep.any() or not np.linalg.norm(u[keep], axis=1).max() > 0.0:
        return None  # no arrow to draw (a still fluid)
    g, v = grid[keep].astype(np.float32), u[keep].astype(np.float32)
    return go.Cone(
        x=g[:, 0], y=g[:, 1], z=g[:, 2], u=v[:, 0], v=v[:, 1], w=v[:, 2], sizemode="scaled",
        sizeref=0.35, anchor="tail", colorscale="Blues", opacity=0.6, name="flow",
        showlegend=True, showscale=True, colorbar={"title": {"text": "|u| mm/s"}, "len": 0.4},
        hovertemplate="flow (%{u:.3f}, %{v:.3f}, %{w:.3f}) mm/s<extra></extra>",
        meta={"role": "flow"},
    )


# ------------------------------------------------------------------ the figure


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


def _endpoints(scene: Scene) -> list[go.Scatter3d]:
    out = []
    for name, p, color, symbol in (("start", scene.start, "#2ca02c", "circle"),
                                   ("goal", scene.goal, "#d62728", "x")):
        out.append(go.Scatter3d(
            x=[p[0]], y=[p[1]], z=[p[2]], mode="markers+text", text=[name],
            textposition="top center", marker={"size": 8, "color": color, "symbol": symbol},
            name=name, hovertemplate=f"{name}<br>x %{{x:.2f}}, y %{{y:.2f}}, z %{{z:.2f}} mm"
            "<extra></extra>", meta={"role": name},
        ))
    return out


def _controls(times: NDArray[np.float64], frame_ms: int) -> dict[str, object]:
    """The play/pause buttons and the time slider (one step per frame)."""
    still = {"mode": "immediate", "transition": {"duration": 0}}
    play = {**still, "frame": {"duration": frame_ms, "redraw": True}, "fromcurrent": True}
    pause = {**still, "frame": {"duration": 0, "redraw": False}}
    steps = [{"method": "animate", "label": f"{t:.0f}",
              "args": [[str(k)], {**still, "frame": {"duration": 0, "redraw": True}}]}
             for k, t in enumerate(times)]
    return {
        "updatemenus": [{
            "type": "buttons", "direction": "left", "showactive": False, "x": 0.0, "y": 0.0,
            "xanchor": "left", "yanchor": "top", "pad": {"t": 40, "r": 10},
            "buttons": [{"label": "play", "method": "animate", "args": [None, play]},
                        {"label": "pause", "method": "animate", "args": [[None], pause]}],
        }],
        "sliders": [{
            "active": 0, "steps": steps, "x": 0.12, "len": 0.86, "y": 0.0, "yanchor": "top",
            "pad": {"t": 30}, "ticklen": 0, "minorticklen": 0,
            "font": {"color": "rgba(0,0,0,0)"},  # one label per step is unreadable: hide them
            "currentvalue": {"prefix": "t = ", "suffix": " s", "font": {"color": "#333"}},
        }],
    }


def _layout(scene: Scene, title: str, times: NDArray[np.float64], cfg: ViewConfig) -> dict:
    size = np.asarray(scene.size)
    axis = {"showbackground": True, "backgroundcolor": "#f4f6f8", "gridcolor": "#d0d4d8"}
    layout: dict[str, object] = {
        "title": {"text": title, "x": 0.01},
        "uirevision": "nanonav",  # keep the camera while the slider or play moves the robots
        "margin": {"l": 0, "r": 0, "t": 40, "b": 90},
        "legend": {"x": 0.0, "y": 0.98, "bgcolor": "rgba(255,255,255,0.8)",
                   "title": {"text": "click to show / hide"}},
        "scene": {
            "xaxis": {**axis, "title": {"text": "x (mm)"}, "range": [0, size[0]]},
            "yaxis": {**axis, "title": {"text": "y (mm)"}, "range": [0, size[1]]},
            "zaxis": {**axis, "title": {"text": "z (mm)"}, "range": [0, size[2]]},
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", (size / size.max()).tolist(), strict=True)),
            "camera": {"eye": {"x": 1.5, "y": -1.5, "z": 1.0}},
        },
    }
    if len(times) > 1:
        layout.update(_controls(times, cfg.frame_ms))
    return layout


def _title(scene: Scene) -> str:
    meta = scene.meta or {}
    what = " ".join(str(meta[k]) for k in ("kind", "difficulty") if k in meta)
    side = "x".join(f"{s:g}" for s in sorted(set(scene.size)))
    return f"nanonav: {what + ' ' if what else ''}{side} mm, {scene.n_obstacles} obstacles"


@dataclass(frozen=True)
class View:
    """A view: the plotly figure (data and layout, validated by plotly) and its animation
    frames as plain dicts (``{"name", "data", "traces"}``, arrays as NumPy arrays; plotly's
    own frame objects validate every array and took seconds for a few hundred frames)."""

    figure: go.Figure
    frames: tuple[dict, ...] = ()

    def trace(self, role: str) -> list[go.BaseTraceType]:
        """The traces whose ``meta.role`` is ``role``, in drawing order."""
        return [t for t in self.figure.data if (t.meta or {}).get("role") == role]

    def to_dict(self) -> dict:
        """The figure dict plotly.js draws; arrays as base64 typed arrays."""
        fig = self.figure.to_dict()
        fig["frames"] = [{**f, "data": [{k: _typed(v) for k, v in d.items()} for d in f["data"]]}
                         for f in self.frames]
        return fig


def _typed(v: object) -> object:
    """A NumPy array as a plotly.js typed-array spec (dtype, base64 data, shape); else as is."""
    if not isinstance(v, np.ndarray):
        return v
    a = np.ascontiguousarray(v, dtype="<f4")
    spec = {"dtype": "f4", "bdata": base64.b64encode(a.tobytes()).decode("ascii")}
    if a.ndim > 1:
        spec["shape"] = ", ".join(map(str, a.shape))
    return spec


def _frames(states, mover_verts, times: NDArray[np.float64], moving: list[int]) -> tuple:
    frames = []
    for k in range(len(times)):
        data: list[dict] = [{"type": "scatter3d", "x": pos[k, :, 0], "y": pos[k, :, 1],
                             "z": pos[k, :, 2], "customdata": d[k]} for pos, d in states]
        if mover_verts is not None:
            v = mover_verts[k]
            data.append({"type": "mesh3d", "x": v[:, 0], "y": v[:, 1], "z": v[:, 2]})
        frames.append({"name": str(k), "data": data, "traces": moving})
    return tuple(frames)


def build_view(scene: Scene, flights: Sequence[Flight] = (), *,
               movers: Sequence[MoverTrack] = (), flow: FlowField | None = None,
               config: ViewConfig | None = None) -> View:
    """The interactive view of ``scene`` with ``flights`` (and movers, flow arrows).

    Every trace carries ``meta.role`` (``obstacles``, ``start``, ``goal``, ``flown``, ``plan``,
    ``robot``, ``mover``, ``mover_path``, ``flow``) and, for a navigator's traces,
    ``meta.navigator``, so a page script or a test can find them. Frames move the ``robot``
    and ``mover`` traces only; everything else is drawn once.
    """
    cfg = config or ViewConfig()
    groups: dict[str, list[Flight]] = {}
    for f in flights:
        groups.setdefault(f.navigator, []).append(f)
    times = frame_times(flights, movers, cfg.max_frames)
    traces: list[go.BaseTraceType] = [*_obstacle_traces(scene, cfg.sphere_res), *_endpoints(scene)]
    if flow is not None and (cone := _flow_trace(scene, flow, cfg.flow_grid)) is not None:
        traces.append(cone)
    moving: list[int] = []  # indices of the traces that frames update
    states = []
    for i, (nav, group) in enumerate(groups.items()):
        color = _COLORS[i % len(_COLORS)]
        traces.append(_flown_trace(nav, group, scene, movers, cfg, color))
        if (plan := _plan_trace(nav, group, color)) is not None:
            traces.append(plan)
        pos, data = _robot_states(group, times, scene, movers)
        moving.append(len(traces))
        traces.append(_marker(nav, pos[0], data[0], color))
        states.append((pos, data))
    mover_verts = None
    if movers:
        mover_verts, faces = _mover_verts(movers, times, cfg.sphere_res)
        traces.append(_mover_paths(movers))
        moving.append(len(traces))
        traces.append(_mesh(mover_verts[0], faces, f"movers ({len(movers)})", "#7a7a7a",
                            "mover", 0.55))
    frames = _frames(states, mover_verts, times, moving) if len(times) > 1 else ()
    layout = _layout(scene, cfg.title or _title(scene), times, cfg)
    return View(go.Figure(data=traces, layout=layout), frames)


def view_html(view: View, *, include_plotlyjs: bool = True, full_html: bool = True,
              div_id: str = DIV_ID) -> str:
    """The view as HTML; with the defaults a whole page with plotly.js embedded (offline)."""
    return pio.to_html(
        view.to_dict(), validate=False, include_plotlyjs=include_plotlyjs, full_html=full_html,
        div_id=div_id, auto_play=False, default_width="100%", default_height="92vh",
        config=PLOTLY_CONFIG, post_script=INTERRUPTED_ANIMATION_JS,
    )


def figure_json(view: View) -> str:
    """``{data, layout, frames, config}`` for ``Plotly.newPlot(div, spec)``, safe to put in a
    ``<script type="application/json">`` element (no ``</`` inside)."""
    spec = {**view.to_dict(), "config": PLOTLY_CONFIG}
    return pio.to_json(spec, validate=False).replace("</", "<\\/")


def write_view(view: View, path: str | Path) -> Path:
    """Write ``view`` as one self-contained HTML file, atomically; returns the path."""
    out = Path(path)
    atomic_write_text(out, view_html(view))
    return out
