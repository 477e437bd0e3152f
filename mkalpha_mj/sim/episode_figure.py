"""An episode as a figure, without the viewer: matplotlib over the arena's plain geometry.

``mkalpha record ... --figure FILE.png`` writes it (docs/newcomer.md, "Figures"): the arena
seen from above (walls, prisms, the obstacles where the episode ends, fixed, moving and
loose in their own colours), the robot's path coloured by time, its start and end poses,
each collision marked where it happened, and the §4 metrics in the title. The legend
sits outside the axes so it never covers the data. The rerun recording stays the
interactive view; this is the picture for a report or a README.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from mkalpha_mj.sim.trace import EpisodeTrace

__all__ = ["episode_figure", "write_episode_figure"]

_WALL = "#8c8c99"
_FLOOR = "#f3f3ee"
_OBSTACLE = {"fixed": "#c8782a", "moving": "#9650c8", "loose": "#966e46"}
_COLLISION = "#e01e1e"


def _yaw(q: np.ndarray) -> float:
    w, x, y, z = (float(v) for v in q)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _box_corners(cx: float, cy: float, hx: float, hy: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + [cx, cy]


def write_episode_figure(trace: EpisodeTrace, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Draw ``trace`` (arena, path, collisions, start and end) to a PNG at ``path``.

    Args:
        trace: A traced episode (:func:`mkalpha_mj.sim.trace.trace_recorded_episode`).
        path: The ``.png`` to write (its directory must exist).
        dpi: Resolution.

    Returns:
        The path written.
    """
    import matplotlib.pyplot as plt

    fig = episode_figure(trace, dpi)
    out = Path(path)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out


def episode_figure(trace: EpisodeTrace, dpi: int = 120) -> Figure:
    """The figure of :func:`write_episode_figure` (one axes, its legend to the right of it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, Polygon

    arena = trace.arena
    x0, y0, x1, y1 = arena.bounds
    width, depth = x1 - x0, y1 - y0
    size = 6.0
    fig, ax = plt.subplots(figsize=(size + 2.6, size * depth / max(width, depth) + 0.9), dpi=dpi)
    ax.add_patch(
        Polygon(np.asarray(arena.boundary), closed=True, facecolor=_FLOOR, edgecolor="none", zorder=0)
    )
    for wall in arena.walls:
        corners = _box_corners(*wall.center, *wall.half_size, wall.yaw)
        ax.add_patch(Polygon(corners, closed=True, facecolor=_WALL, edgecolor="none", zorder=1))
    for prism in arena.prisms:
        ax.add_patch(
            Polygon(np.asarray(prism.vertices), closed=True, facecolor=_WALL, edgecolor="none", zorder=1)
        )
    kinds = set()
    for i, obs in enumerate(arena.obstacles):
        cx, cy = (float(v) for v in trace.obstacle_position[-1, i, :2])
        colour = _OBSTACLE[obs.motion]
        kinds.add(obs.motion)
        if obs.shape == "cylinder":
            ax.add_patch(Circle((cx, cy), obs.size[0], facecolor=colour, edgecolor="none", zorder=2))
        else:
            corners = _box_corners(cx, cy, obs.size[0], obs.size[1], _yaw(trace.obstacle_quaternion[-1, i]))
            ax.add_patch(Polygon(corners, closed=True, facecolor=colour, edgecolor="none", zorder=2))
    xy = np.asarray(trace.pose)[:, :2]
    segments = np.stack([xy[:-1], xy[1:]], axis=1)
    path_lines = LineCollection(list(segments), cmap="viridis", linewidths=1.6, zorder=3)
    path_lines.set_array(np.arange(len(segments)))
    ax.add_collection(path_lines)
    r = trace.robot.radius_m
    for k, style in ((0, "--"), (-1, "-")):
        x, y, yaw = (float(v) for v in trace.pose[k])
        ax.add_patch(
            Circle((x, y), r, fill=False, edgecolor="#1946be", linestyle=style, linewidth=1.4, zorder=4)
        )
        ax.plot(
            [x, x + r * math.cos(yaw)], [y, y + r * math.sin(yaw)], color="#1946be", linewidth=1.4, zorder=4
        )
    points = np.asarray(trace.collision_points).reshape(-1, 3)
    if len(points):
        ax.scatter(points[:, 0], points[:, 1], marker="x", s=36, color=_COLLISION, linewidths=1.6, zorder=5)
    outline = [np.asarray(arena.boundary)]
    outline += [_box_corners(*w.center, *w.half_size, w.yaw) for w in arena.walls]
    every = np.concatenate(outline)  # the walls' outer faces too, so nothing at the edge is cut
    ax.set_xlim(min(x0, every[:, 0].min()) - 0.01, max(x1, every[:, 0].max()) + 0.01)
    ax.set_ylim(min(y0, every[:, 1].min()) - 0.01, max(y1, every[:, 1].max()) + 0.01)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    m = trace.metrics
    ax.set_title(
        f"{arena.name} (seed {arena.seed}), {len(trace.commands)} decisions: area {m.area_cells} cells, "
        f"{m.collisions} collisions, fitness {m.fitness:g}",
        fontsize=10,
    )
    handles = [
        Patch(facecolor=_WALL, label="wall"),
        *[
            Patch(facecolor=_OBSTACLE[k], label=f"{k} obstacle")
            for k in ("fixed", "moving", "loose")
            if k in kinds
        ],
        Line2D([], [], color=plt.get_cmap("viridis")(0.7), linewidth=1.6, label="path (dark: early)"),
        Line2D([], [], color="#1946be", linestyle="--", label="start"),
        Line2D([], [], color="#1946be", label="end"),
        Line2D(
            [],
            [],
            color=_COLLISION,
            marker="x",
            linestyle="none",
            markersize=7,
            label=f"collision ({len(points)})",
        ),
    ]
    ax.legend(
        handles=handles,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        borderaxespad=0.0,
        fontsize=9,
        frameon=False,
    )
    fig.tight_layout()
    return fig
