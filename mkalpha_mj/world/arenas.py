"""The arenas of the paper as plain 2-D geometry (paper §4 and §6); no MuJoCo here.

* ``maze``: the training environment, "a large pre-defined maze-like
  environment containing strategically placed obstacles" (§4). Built with
  DeepMind's labmaze from an explicit seed (never the global numpy state):
  an 11 x 13 grid of 20 cm cells (2.2 x 2.6 m) with up to three rooms of 3 to 5 cells a side. Fixed
  obstacles stand in the rooms; moving obstacles slide back and forth across
  rooms during an episode.
* ``box``: the 60 x 80 cm rectangle, twice Nordin and Banzhaf's 30 x 40 cm (§6).
* ``complex``: 140 x 180 cm with irregular borders (walls at several angles),
  two convex pillars that are not boxes (meshes, built with trimesh in
  :mod:`mkalpha_mj.mjcf.arena`) and loose objects the robot can push (§6).

The environment is dynamic (§4): moving obstacles follow a triangle-wave path
that is a pure function of time, and obstacles are re-placed between episodes
by :func:`mkalpha_mj.world.placement.place_episode` from the episode's generator.
The robot starts at a random pose in the free area, clear of every wall,
obstacle and moving path. An arena is made of the elements of
:mod:`mkalpha_mj.world.arena_geometry`.

Everything here is deterministic given its seed or generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mkalpha_mj.world.arena_geometry import ObstacleSpec, Prism, Wall, points_in_polygon, polygon_distance
from mkalpha_mj.world.config import ArenaConfig, Scene

__all__ = [
    "ARENA_NAMES",
    "Arena",
    "build_arena",
    "open_floor",
    "scene_arena",
]

ARENA_NAMES = ("maze", "box", "complex")


@dataclass(frozen=True)
class Arena:
    """One arena as geometry: static walls and prisms, and the obstacles to place.

    Attributes:
        name: ``maze``, ``box`` or ``complex``.
        seed: The arena seed (the maze layout).
        config: The settings it was built with.
        bounds: (xmin, ymin, xmax, ymax) of the walkable region.
        walls: Static boxes.
        prisms: Static convex prisms.
        obstacles: Obstacles placed per episode, in a fixed order.
        rooms: (xmin, ymin, xmax, ymax) boxes where obstacles may go.
        boundary: Counter-clockwise polygon that encloses the free area.
    """

    name: str
    seed: int
    config: ArenaConfig
    bounds: tuple[float, float, float, float]
    walls: tuple[Wall, ...]
    prisms: tuple[Prism, ...]
    obstacles: tuple[ObstacleSpec, ...]
    rooms: tuple[tuple[float, float, float, float], ...]
    boundary: tuple[tuple[float, float], ...]
    _wall_arrays: tuple[np.ndarray, ...] = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [w.name for w in self.walls] + [p.name for p in self.prisms]
        names += [o.name for o in self.obstacles]
        if len(names) != len(set(names)):
            raise ValueError(f"arena {self.name} has duplicate element names")
        centers = np.array([w.center for w in self.walls], dtype=float).reshape(-1, 2)
        halves = np.array([w.half_size for w in self.walls], dtype=float).reshape(-1, 2)
        yaws = np.array([w.yaw for w in self.walls], dtype=float)
        object.__setattr__(self, "_wall_arrays", (centers, halves, np.cos(yaws), np.sin(yaws)))

    @property
    def fingerprint(self) -> str:
        """A short text that identifies the arena's geometry (for caches and files)."""
        return f"{self.name}:{self.seed}:{hash_config(self.config)}"

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Distance from each (x, y) point to the nearest static wall or prism.

        Points inside a wall or prism, or outside the boundary polygon, get 0.
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        best = np.full(pts.shape[0], np.inf)
        centers, halves, cos_y, sin_y = self._wall_arrays
        if centers.shape[0]:
            d = pts[:, None, :] - centers[None, :, :]
            local_x = np.abs(d[..., 0] * cos_y + d[..., 1] * sin_y) - halves[:, 0]
            local_y = np.abs(-d[..., 0] * sin_y + d[..., 1] * cos_y) - halves[:, 1]
            dist = np.hypot(np.maximum(local_x, 0.0), np.maximum(local_y, 0.0))
            best = np.minimum(best, dist.min(axis=1))
        for prism in self.prisms:
            best = np.minimum(best, polygon_distance(pts, prism.vertices))
        inside = points_in_polygon(pts, self.boundary)
        return np.where(inside, best, 0.0)


def hash_config(config: ArenaConfig) -> str:
    """A stable short digest of an arena config."""
    import hashlib

    text = repr(sorted(config.to_json().items()))  # new fields at their defaults left out
    return hashlib.sha256(text.encode()).hexdigest()[:12]


# ----------------------------------------------------------------------------- builders
def open_floor() -> Arena:
    """A wall-less 6 x 6 m floor, for measuring the motion primitives with nothing in the way."""
    return Arena(
        "box",
        0,
        ArenaConfig(),
        (-3.0, -3.0, 3.0, 3.0),
        (),
        (),
        (),
        ((-3, -3, 3, 3),),
        ((-3.0, -3.0), (3.0, -3.0), (3.0, 3.0), (-3.0, 3.0)),
    )


def build_arena(name: str, seed: int = 0, config: ArenaConfig | None = None) -> Arena:
    """Build an arena's geometry.

    Args:
        name: ``maze``, ``box`` or ``complex``.
        seed: Arena seed: the maze layout (box and complex do not depend on it).
        config: Settings; defaults to :class:`ArenaConfig`.

    Raises:
        ValueError: On an unknown name or a bad seed.
    """
    if name not in ARENA_NAMES:
        raise ValueError(f"unknown arena {name!r}; choose one of {', '.join(ARENA_NAMES)}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**31:
        raise ValueError(f"arena seed must be an integer in 0..{2**31 - 1} (labmaze's range), got {seed!r}")
    cfg = config or ArenaConfig()
    if name == "maze":
        return _maze(int(seed), cfg)
    if name == "box":
        return _box(int(seed), cfg)
    return _complex(int(seed), cfg)


def scene_arena(scene: Scene) -> Arena:
    """The geometry of ``scene``'s arena (its name, seed and settings)."""
    return build_arena(scene.arena, scene.arena_seed, scene.arena_config)


def _maze(seed: int, cfg: ArenaConfig) -> Arena:
    import labmaze

    maze = labmaze.RandomMaze(
        height=cfg.maze_rows,
        width=cfg.maze_cols,
        max_rooms=cfg.maze_rooms,
        room_min_size=3,
        room_max_size=5,
        extra_connection_probability=0.2,
        spawns_per_room=0,
        objects_per_room=0,
        random_seed=seed,
        simplify=False,
    )
    grid = np.array(maze.entity_layer) == "*"
    variations = np.array(maze.variations_layer)
    rows, cols = grid.shape
    c = cfg.maze_cell_m
    width, depth = cols * c, rows * c
    # Row r of the text grid is y = depth - (r + 0.5) * c, column k is x = (k + 0.5) * c:
    # the maze's top-left character is the arena's north-west corner, origin at south-west.
    walls: list[Wall] = []
    covered = np.zeros_like(grid)
    for r in range(rows):  # merge horizontal runs of wall cells into one box each
        k = 0
        while k < cols:
            if not grid[r, k] or covered[r, k]:
                k += 1
                continue
            end = k
            while end + 1 < cols and grid[r, end + 1]:
                end += 1
            if end == k:  # a lone cell: extend it vertically instead, if it continues
                down = r
                while down + 1 < rows and grid[down + 1, k] and not _in_run(grid, down + 1, k):
                    down += 1
                covered[r : down + 1, k] = True
                cy = depth - (r + down + 1) * c / 2
                walls.append(
                    Wall(
                        f"wall_{len(walls)}",
                        ((k + 0.5) * c, cy),
                        (c / 2, (down - r + 1) * c / 2),
                        cfg.wall_height_m,
                    )
                )
            else:
                covered[r, k : end + 1] = True
                cx = (k + end + 1) * c / 2
                walls.append(
                    Wall(
                        f"wall_{len(walls)}",
                        (cx, depth - (r + 0.5) * c),
                        ((end - k + 1) * c / 2, c / 2),
                        cfg.wall_height_m,
                    )
                )
            k = end + 1
    rooms: list[tuple[float, float, float, float]] = []
    for token in sorted(set(variations.ravel()) - {"."}):
        rr, kk = np.nonzero(variations == token)
        rooms.append((kk.min() * c, depth - (rr.max() + 1) * c, (kk.max() + 1) * c, depth - rr.min() * c))
    obstacles = [
        ObstacleSpec(
            f"obstacle_{i}",
            "cylinder",
            (cfg.obstacle_radius_m, cfg.obstacle_radius_m),
            cfg.obstacle_height_m,
            "fixed",
        )
        for i in range(cfg.fixed_obstacles)
    ] + [
        ObstacleSpec(
            f"mover_{i}",
            "cylinder",
            (cfg.obstacle_radius_m, cfg.obstacle_radius_m),
            cfg.obstacle_height_m,
            "moving",
        )
        for i in range(cfg.moving_obstacles)
    ]
    boundary = ((c, c), (width - c, c), (width - c, depth - c), (c, depth - c))
    return Arena(
        "maze",
        seed,
        cfg,
        (c, c, width - c, depth - c),
        tuple(walls),
        (),
        tuple(obstacles),
        tuple(rooms),
        boundary,
    )


def _in_run(grid: np.ndarray, r: int, k: int) -> bool:
    """Whether cell (r, k) belongs to a horizontal run of two or more wall cells."""
    left = k > 0 and grid[r, k - 1]
    right = k + 1 < grid.shape[1] and grid[r, k + 1]
    return bool(left or right)


def _border(polygon: Sequence[tuple[float, float]], cfg: ArenaConfig, prefix: str) -> list[Wall]:
    """One box wall outside each edge of a counter-clockwise polygon, overlapping at corners."""
    t = cfg.wall_thickness_m
    walls = []
    pts = list(polygon)
    for i, (a, b) in enumerate(zip(pts, pts[1:] + pts[:1], strict=True)):
        ax, ay = a
        bx, by = b
        length = math.hypot(bx - ax, by - ay)
        yaw = math.atan2(by - ay, bx - ax)
        # outward normal of a CCW polygon edge is (dy, -dx)
        nx, ny = (by - ay) / length, -(bx - ax) / length
        cx, cy = (ax + bx) / 2 + nx * t / 2, (ay + by) / 2 + ny * t / 2
        walls.append(Wall(f"{prefix}_{i}", (cx, cy), (length / 2 + t, t / 2), cfg.wall_height_m, yaw))
    return walls


def _box(seed: int, cfg: ArenaConfig) -> Arena:
    w, d = cfg.box_width_m, cfg.box_depth_m
    boundary = ((0.0, 0.0), (w, 0.0), (w, d), (0.0, d))
    return Arena(
        "box",
        seed,
        cfg,
        (0.0, 0.0, w, d),
        tuple(_border(boundary, cfg, "wall")),
        (),
        (),
        ((0.0, 0.0, w, d),),
        boundary,
    )


def _complex(seed: int, cfg: ArenaConfig) -> Arena:
    """140 x 180 cm with cut corners, a notch and two pillars (§6)."""
    boundary = (
        (0.25, 0.0),
        (1.10, 0.0),
        (1.40, 0.35),
        (1.40, 1.05),
        (1.22, 1.20),
        (1.40, 1.35),
        (1.40, 1.80),
        (0.35, 1.80),
        (0.0, 1.50),
        (0.0, 0.20),
    )
    walls = _border(boundary, cfg, "wall")
    hexagon = tuple(
        (
            0.45 + 0.09 * math.cos(math.radians(60 * i + 15)),
            1.15 + 0.09 * math.sin(math.radians(60 * i + 15)),
        )
        for i in range(6)
    )
    wedge = ((0.85, 0.45), (1.05, 0.52), (0.90, 0.62))
    prisms = (
        Prism("pillar_hex", hexagon, cfg.wall_height_m),
        Prism("pillar_wedge", wedge, cfg.wall_height_m),
    )
    sizes = [("box", (0.04, 0.03)), ("cylinder", (0.035, 0.035)), ("box", (0.03, 0.03))]
    loose = [
        ObstacleSpec(f"loose_{i}", shape, size, 0.10, "loose", mass=0.15)  # type: ignore[arg-type]
        for i, (shape, size) in enumerate(sizes * (cfg.loose_objects // len(sizes) + 1))
        if i < cfg.loose_objects
    ]
    return Arena(
        "complex",
        seed,
        cfg,
        (0.0, 0.0, 1.40, 1.80),
        tuple(walls),
        prisms,
        tuple(loose),
        ((0.0, 0.0, 1.40, 1.80),),
        boundary,
    )
