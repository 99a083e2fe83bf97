"""The plotly traces of a view: obstacle meshes, start and goal, each navigator's flown path,
plan and robot markers, the movers and the flow arrows (:mod:`nanonav.viz.html` puts them
together into a figure and its animation frames).

Each trace carries ``meta.role`` and, for a navigator's traces, ``meta.navigator``; hover
readouts come from ``customdata`` rows ``(robot, time s, speed mm/s, clearance mm)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go
from numpy.typing import NDArray

from nanonav.viz.flights import (
    MIN_SPHERE_RES,
    Flight,
    FlowField,
    MoverTrack,
    ViewConfig,
    decimate,
    sample_at,
)
from nanonav.world.conditions.flows import cell_centres
from nanonav.world.conditions.movers import surface_distance
from nanonav.world.geometry import clearance
from nanonav.world.scenes import Scene

#: Navigator colours, in order.
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#e377c2",
          "#8c564b", "#bcbd22", "#7f7f7f")
_HOVER = ("<b>%{fullData.name}</b> robot %{customdata[0]}<br>t = %{customdata[1]:.0f} s<br>"
          "x %{x:.2f}, y %{y:.2f}, z %{z:.2f} mm<br>speed %{customdata[2]:.3f} mm/s<br>"
          "clearance %{customdata[3]:.2f} mm<extra></extra>")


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


def mesh_trace(verts, faces, name: str, color: str, role: str, opacity: float = 0.4) -> go.Mesh3d:
    v = verts.astype(np.float32)
    f = faces.astype(np.int32)
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2],
                     name=name, color=color, opacity=opacity, flatshading=False,
                     hoverinfo="skip", showlegend=True, meta={"role": role})


def sphere_vertices(res: int) -> int:
    """Mesh vertices of one sphere drawn with ``res`` segments (:func:`_sphere_mesh`)."""
    return res * (res // 2 + 1)


def _largest(sizes: NDArray[np.float64], keep: int) -> NDArray[np.int64]:
    """Indices (in scene order) of the ``keep`` largest of ``sizes`` (ties: the first)."""
    return np.sort(np.argsort(-sizes, kind="stable")[:keep])


def obstacle_traces(scene: Scene, res: int, max_vertices: int) -> tuple[list[go.Mesh3d],
                                                                        list[str]]:
    """One mesh trace per kind (spheres, boxes) and the notes a reader must see.

    The meshes hold at most ``max_vertices`` vertices (the page's size grows with them):
    spheres get the most segments up to ``res`` that fit, down to :data:`MIN_SPHERE_RES`;
    if even that does not fit, the largest obstacles that fit are drawn (sphere radius, box
    half-diagonal, in mm, compared across kinds), the legend says how many of how many, and a
    note says so."""
    centers = np.array([s.center for s in scene.spheres]).reshape(-1, 3)
    radii = np.array([s.radius for s in scene.spheres], dtype=np.float64)
    lo = np.array([b.min for b in scene.boxes]).reshape(-1, 3)
    hi = np.array([b.max for b in scene.boxes]).reshape(-1, 3)
    n_s, n_b = len(radii), len(lo)
    notes: list[str] = []
    fits = [r for r in range(res, MIN_SPHERE_RES - 1, -1)
            if n_s * sphere_vertices(r) + 8 * n_b <= max_vertices]
    res = fits[0] if fits else MIN_SPHERE_RES
    keep_s, keep_b = np.arange(n_s), np.arange(n_b)
    if not fits:  # the largest obstacles that fit at the coarsest mesh
        sizes = np.concatenate([radii, 0.5 * np.linalg.norm(hi - lo, axis=1)])
        cost = np.concatenate([np.full(n_s, sphere_vertices(res)), np.full(n_b, 8)])
        order = np.argsort(-sizes, kind="stable")
        taken = order[np.cumsum(cost[order]) <= max_vertices]
        keep_s, keep_b = np.sort(taken[taken < n_s]), np.sort(taken[taken >= n_s] - n_s)
        notes.append(f"drawing the {len(keep_s) + len(keep_b)} largest of the scene's "
                     f"{n_s + n_b} obstacles (the page holds at most {max_vertices} obstacle "
                     "mesh vertices); the flights and the hover's clearance count them all")
    out = []
    for kind, keep, total, mesh, color in (
            ("spheres", keep_s, n_s, lambda k: _sphere_mesh(centers[k], radii[k], res),
             "#4a7fb5"),
            ("boxes", keep_b, n_b, lambda k: _box_mesh(lo[k], hi[k]), "#e0892b")):
        if len(keep):
            count = f"{len(keep)}" if len(keep) == total else f"{len(keep)} of {total}, largest"
            out.append(mesh_trace(*mesh(keep), f"{kind} ({count})", color, "obstacles"))
    return out, notes


# ------------------------------------------------------------------ flights


#: Point-obstacle pairs measured at once by :func:`_clearance` (its memory is a few arrays of
#: this many float64: bounded however many obstacles a scene has).
CLEARANCE_PAIRS = 2_000_000


def _clearance(points: NDArray[np.float64], times: NDArray[np.float64], scene: Scene,
               movers: Sequence[MoverTrack]) -> NDArray[np.float64]:
    """Distance (mm) to the nearest obstacle surface, wall or mover (at that time)."""
    obstacles = scene.obstacles()
    chunk = max(1, CLEARANCE_PAIRS // max(1, scene.n_obstacles))
    d = np.concatenate([clearance(points[i:i + chunk], obstacles, scene.size_array)
                        for i in range(0, len(points), chunk)] or [np.zeros(0)])
    for m in movers:
        c = m.centers[sample_at(times, m.dt, len(m.centers))]
        d = np.minimum(d, surface_distance(points, c[:, None, :], m.radius)[:, 0])
    return d


def _speeds(f: Flight) -> NDArray[np.float64]:
    """Ground speed (mm/s) over the step that ends at each sample; 0 at the start."""
    step = np.linalg.norm(np.diff(f.trajectory, axis=0), axis=1) / f.dt
    return np.concatenate([[0.0], step])


def _legend_name(navigator: str, flights: Sequence[Flight], drawn: int) -> str:
    """The navigator, how its robots ended (all of them) and, for a sampled swarm, how many
    are drawn."""
    shown = "" if drawn == len(flights) else f", {drawn} drawn"
    if len(flights) == 1:
        return f"{navigator} ({flights[0].outcome})" if flights[0].outcome else navigator
    if all(f.outcome for f in flights):
        done = sum(f.outcome == "goal" for f in flights)
        return f"{navigator} ({done}/{len(flights)} at goal{shown})"
    return f"{navigator} ({len(flights)} robots{shown})"


def _joined(parts: Sequence[NDArray[np.float64]]) -> NDArray[np.float32]:
    """Polylines joined into one array with a NaN row between them (a gap in the line)."""
    gap = np.full((1, parts[0].shape[1]), np.nan)
    out = [a for p in parts for a in (p, gap)][:-1]
    return np.concatenate(out).astype(np.float32)


def flown_trace(navigator: str, flights: Sequence[Flight], scene: Scene,
                movers: Sequence[MoverTrack], cfg: ViewConfig, color: str,
                everyone: Sequence[Flight] | None = None) -> go.Scatter3d:
    """The flown paths of a navigator's drawn ``flights`` in one trace; ``everyone``: all its
    flights (the legend counts them), when only a sample is drawn."""
    everyone = flights if everyone is None else everyone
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
        line={"color": color, "width": 5}, name=_legend_name(navigator, everyone, len(flights)),
        legendgroup=navigator, hovertemplate=_HOVER,
        meta={"role": "flown", "navigator": navigator, "robots": len(everyone),
              "drawn": len(flights)},
    )


def plan_trace(navigator: str, flights: Sequence[Flight], color: str) -> go.Scatter3d | None:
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


def robot_states(flights: Sequence[Flight], times: NDArray[np.float64], scene: Scene,
                  movers: Sequence[MoverTrack]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Positions ``(F, R, 3)`` and hover data ``(F, R, 4)`` of R robots at F frame times. A
    robot whose flight has ended rests where it ended (speed 0, its own end time)."""
    pos = np.empty((len(times), len(flights), 3))
    data = np.empty((len(times), len(flights), 4))
    for j, f in enumerate(flights):
        idx = sample_at(times, f.dt, len(f.trajectory))
        pos[:, j] = f.trajectory[idx]
        speed = np.where(times > f.duration_s + 0.5 * f.dt, 0.0, _speeds(f)[idx])
        data[:, j, 0], data[:, j, 1], data[:, j, 2] = f.robot, idx * f.dt, speed
    data[:, :, 3] = _clearance(pos.reshape(-1, 3), data[:, :, 1].ravel(), scene,
                               movers).reshape(pos.shape[:2])
    return pos.astype(np.float32), data.astype(np.float32)


def marker_trace(navigator: str, pos: NDArray[np.float32], data: NDArray[np.float32],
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


def mover_verts(movers: Sequence[MoverTrack], times: NDArray[np.float64], res: int):
    """Mesh vertices ``(F, k, 3)`` of every mover at each frame time, and the triangles."""
    radii = np.array([m.radius for m in movers])
    verts, faces = [], None
    for t in times:
        centers = np.array([m.centers[sample_at(np.array([t]), m.dt, len(m.centers))[0]]
                            for m in movers])
        v, faces = _sphere_mesh(centers, radii, res)
        verts.append(v)
    return np.asarray(verts, dtype=np.float32), faces


def mover_paths(movers: Sequence[MoverTrack]) -> go.Scatter3d:
    p = _joined([m.centers for m in movers])
    return go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", connectgaps=False,
                        line={"color": "#7a7a7a", "width": 2}, name="mover paths",
                        legendgroup="mover paths", visible="legendonly", hoverinfo="skip",
                        meta={"role": "mover_path"})


def flow_trace(scene: Scene, flow: FlowField, n: int) -> go.Cone | None:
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


# ------------------------------------------------------------------ start and goal


def endpoint_traces(scene: Scene) -> list[go.Scatter3d]:
    """Start and goal (the first robot's), and a swarm scene's other starts and goals."""
    others = scene.robots[1:]
    points = [("start", [scene.start], "#2ca02c", "circle", 8, True),
              ("goal", [scene.goal], "#d62728", "x", 8, True)]
    if others:
        points += [(f"other starts ({len(others)})", [r.start for r in others], "#2ca02c",
                    "circle-open", 5, False),
                   (f"other goals ({len(others)})", [r.goal for r in others], "#d62728",
                    "x", 5, False)]
    out = []
    for name, pts, color, symbol, size, label in points:
        p = np.asarray(pts, dtype=np.float64)
        out.append(go.Scatter3d(
            x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="markers+text" if label else "markers",
            text=[name] * len(p) if label else None, textposition="top center",
            marker={"size": size, "color": color, "symbol": symbol}, name=name,
            hovertemplate=f"{name}<br>x %{{x:.2f}}, y %{{y:.2f}}, z %{{z:.2f}} mm<extra></extra>",
            meta={"role": name.split(" ")[0] if label else name.split(" (")[0]},
        ))
    return out
