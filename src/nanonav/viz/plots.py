"""3D pictures of a scene: spheres, boxes, start, goal and any number of named paths.

Figures are made with :class:`matplotlib.figure.Figure` and the Agg canvas directly (no pyplot
state, no display), so plotting is safe in tests, workers and headless machines. Only
:mod:`nanonav.world` is imported (viz sits beside the other floors, not above them).
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection
from numpy.typing import ArrayLike, NDArray

from nanonav.world.files import atomic_write_bytes
from nanonav.world.scenes import Scene

PathsArg = Mapping[str, ArrayLike] | Sequence[ArrayLike] | None
_SPHERE_RES = 12  # mesh lines per sphere: enough to read as round, cheap to draw


def _box_faces(lo: Sequence[float], hi: Sequence[float]) -> list[list[tuple[float, ...]]]:
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0),
         (x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)]
    quads = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (2, 3, 7, 6), (1, 2, 6, 5), (0, 3, 7, 4)]
    return [[v[i] for i in q] for q in quads]


def _named(paths: PathsArg) -> list[tuple[str, NDArray[np.float64]]]:
    if paths is None:
        return []
    items = paths.items() if isinstance(paths, Mapping) else (
        (f"path {i}", p) for i, p in enumerate(paths))
    out = []
    for name, p in items:
        arr = np.asarray(p, dtype=np.float64).reshape(-1, 3)
        if len(arr):
            out.append((str(name), arr))
    return out


def draw_scene(ax: Axes, scene: Scene, paths: PathsArg = None, title: str | None = None) -> None:
    """Draw ``scene`` (and ``paths``: name -> (n, 3) mm) on a 3D axes."""
    u = np.linspace(0.0, 2.0 * np.pi, _SPHERE_RES)
    w = np.linspace(0.0, np.pi, _SPHERE_RES // 2 + 1)
    for s in scene.spheres:
        c, r = s.center, s.radius
        ax.plot_surface(  # type: ignore[attr-defined]
            c[0] + r * np.outer(np.cos(u), np.sin(w)),
            c[1] + r * np.outer(np.sin(u), np.sin(w)),
            c[2] + r * np.outer(np.ones_like(u), np.cos(w)),
            color="tab:blue", alpha=0.35, linewidth=0, shade=True,
        )
    faces = [f for b in scene.boxes for f in _box_faces(b.min, b.max)]
    if faces:
        ax.add_collection3d(  # type: ignore[attr-defined]
            Poly3DCollection(faces, facecolor="tab:orange", edgecolor="0.3", alpha=0.3,
                             linewidths=0.3)
        )
    for name, p in _named(paths):
        ax.plot(p[:, 0], p[:, 1], p[:, 2], linewidth=1.6, label=name)
    st, gl = scene.start, scene.goal
    ax.scatter([st[0]], [st[1]], [st[2]], color="green", s=40, marker="o", label="start")
    ax.scatter([gl[0]], [gl[1]], [gl[2]], color="red", s=60, marker="*", label="goal")
    lx, ly, lz = scene.size
    ax.set_xlim(0, lx)
    ax.set_ylim(0, ly)
    ax.set_zlim(0, lz)  # type: ignore[attr-defined]
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")  # type: ignore[attr-defined]
    ax.set_box_aspect((lx, ly, lz))  # type: ignore[arg-type]
    ax.legend(loc="upper left", fontsize="small")
    if title:
        ax.set_title(title)


def plot_scene(
    scene: Scene, paths: PathsArg = None, *, title: str | None = None, ax: Axes | None = None,
    figsize: tuple[float, float] = (7.0, 6.0),
) -> Figure:
    """A 3D figure of the scene with optional named paths (``{"astar": (n, 3) array}``)."""
    if ax is None:
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.get_figure()  # type: ignore[assignment]
    draw_scene(ax, scene, paths, title)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Write a figure as PNG atomically (temp file in the same folder, then rename)."""
    out = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write_bytes(out, buf.getvalue())
    return out


def render_rgb(
    scene: Scene, trajectory: ArrayLike | None = None, *, width: int = 480, height: int = 400,
    title: str | None = None,
) -> NDArray[np.uint8]:
    """The scene and a trajectory as an ``(height, width, 3)`` uint8 image (``rgb_array``)."""
    dpi = 80
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    paths = None if trajectory is None else {"robot": trajectory}
    draw_scene(ax, scene, paths, title)
    canvas.draw()
    rgba = np.asarray(canvas.buffer_rgba())
    return np.ascontiguousarray(rgba[..., :3])
