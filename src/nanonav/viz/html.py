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
last point, the sharpest points where the path turns by more than ``turn_deg``, and evenly
spaced points, so each robot keeps at most ``max_points_per_robot`` points and each navigator
trace at most ``max_points_per_trace``), the animation has at most ``max_frames`` frames
(evenly spaced in time, each robot shown at its nearest physics step), and arrays are written
as float32 typed arrays. The exact trajectories are not changed; only the picture is thinned.

This module imports only :mod:`nanonav.world`: flights come in as data (:class:`Flight`), so
any floor above can draw what it flew.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
import plotly.io as pio
from numpy.typing import NDArray

from nanonav.viz import flights as flight_data
from nanonav.viz.flights import Flight, FlowField, MoverTrack, ViewConfig, decimate, frame_times
from nanonav.viz.traces import (
    COLORS,
    endpoint_traces,
    flow_trace,
    flown_trace,
    marker_trace,
    mesh_trace,
    mover_paths,
    mover_verts,
    obstacle_traces,
    plan_trace,
    robot_states,
    sphere_vertices,
)
from nanonav.world.files import atomic_write_text
from nanonav.world.scenes import Scene

__all__ = ["DIV_ID", "Flight", "FlowField", "MoverTrack", "View", "ViewConfig", "build_view",
           "decimate", "figure_json", "frame_times", "view_html", "write_view"]

#: plotly.js options of every view: no logo link, fits its box, the wheel zooms.
PLOTLY_CONFIG = {"displaylogo": False, "responsive": True, "scrollZoom": True}
#: plotly.js rejects the promise of an animation that a newer one interrupts (pause, or the
#: slider while playing) with no reason, and its buttons leave that uncaught; without this
#: every pause would log "Uncaught (in promise) undefined" although nothing went wrong.
INTERRUPTED_ANIMATION_JS = ("window.addEventListener('unhandledrejection', function (e) "
                            "{ if (e.reason === undefined) e.preventDefault(); });")
#: The id of the plot's ``<div>`` in a written view (the browser tests look it up).
DIV_ID = "nanonav-view"
#: Pages larger than this (bytes) open slowly in a browser; ``nanonav view`` warns on stderr.
PAGE_WARN_BYTES = 20_000_000


# ------------------------------------------------------------------ the figure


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
    #: What the page leaves out and a reader must be told (a sampled swarm, obstacles too
    #: many to draw); ``nanonav view`` prints them on stderr.
    notes: tuple[str, ...] = ()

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


def _frames(states, moved, times: NDArray[np.float64], moving: list[int]) -> tuple:
    """One frame per time: the robots' markers (and the movers' vertices, if any) there."""
    frames = []
    for k in range(len(times)):
        data: list[dict] = [{"type": "scatter3d", "x": pos[k, :, 0], "y": pos[k, :, 1],
                             "z": pos[k, :, 2], "customdata": d[k]} for pos, d in states]
        if moved is not None:
            v = moved[k]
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
    obstacles, notes = obstacle_traces(scene, cfg.sphere_res, cfg.max_obstacle_vertices)
    traces: list[go.BaseTraceType] = [*obstacles, *endpoint_traces(scene)]
    if flow is not None and (cone := flow_trace(scene, flow, cfg.flow_grid)) is not None:
        traces.append(cone)
    moving: list[int] = []  # indices of the traces that frames update
    states = []
    for i, (nav, everyone) in enumerate(groups.items()):
        color = COLORS[i % len(COLORS)]
        group = flight_data.sample_robots(everyone, cfg.robots_per_navigator)
        if len(group) < len(everyone):
            notes.append(f"{nav}: drawing {len(group)} of its {len(everyone)} robots, evenly "
                         f"sampled (a page draws at most {cfg.robots_per_navigator} per "
                         "navigator); the legend counts them all")
        traces.append(flown_trace(nav, group, scene, movers, cfg, color, everyone))
        if (plan := plan_trace(nav, group, color)) is not None:
            traces.append(plan)
        pos, data = robot_states(group, times, scene, movers)
        moving.append(len(traces))
        traces.append(marker_trace(nav, pos[0], data[0], color))
        states.append((pos, data))
    moved = None  # the movers' mesh vertices at each frame time
    if movers:
        res = max([r for r in range(flight_data.MIN_SPHERE_RES, cfg.sphere_res + 1)
                   if len(movers) * sphere_vertices(r) * len(times) <= cfg.max_mover_vertices],
                  default=flight_data.MIN_SPHERE_RES)
        moved, faces = mover_verts(movers, times, res)
        traces.append(mover_paths(movers))
        moving.append(len(traces))
        traces.append(mesh_trace(moved[0], faces, f"movers ({len(movers)})", "#7a7a7a", "mover",
                                 0.55))
    frames = _frames(states, moved, times, moving) if len(times) > 1 else ()
    layout = _layout(scene, cfg.title or _title(scene), times, cfg)
    return View(go.Figure(data=traces, layout=layout), frames, tuple(notes))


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
