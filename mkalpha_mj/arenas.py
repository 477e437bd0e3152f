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
  :mod:`mkalpha_mj.mjcf_arena`) and loose objects the robot can push (§6).

The environment is dynamic (§4): moving obstacles follow a triangle-wave path
that is a pure function of time, and obstacles are re-placed between episodes
by :func:`place_episode` from the episode's generator. The robot starts at a
random pose in the free area, clear of every wall, obstacle and moving path.

Everything here is deterministic given its seed or generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

__all__ = [
    "ARENA_NAMES",
    "Arena",
    "ArenaConfig",
    "EpisodePlacement",
    "ObstacleSpec",
    "Prism",
    "Wall",
    "build_arena",
    "clearance_map",
    "moving_positions",
    "open_floor",
    "place_episode",
]

ARENA_NAMES = ("maze", "box", "complex")
ROBOT_RADIUS_M = 0.05


@dataclass(frozen=True)
class Wall:
    """A static oriented box, standing on the floor.

    Attributes:
        name: Unique element name.
        center: (x, y) of its centre in metres.
        half_size: Half extents (hx, hy) along its own axes.
        height: Full height in metres.
        yaw: Rotation about +z in radians.
    """

    name: str
    center: tuple[float, float]
    half_size: tuple[float, float]
    height: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Prism:
    """A static convex polygon extruded upwards (a mesh in MJCF).

    Attributes:
        name: Unique element name.
        vertices: Counter-clockwise (x, y) corners in world coordinates.
        height: Full height in metres.
    """

    name: str
    vertices: tuple[tuple[float, float], ...]
    height: float


@dataclass(frozen=True)
class ObstacleSpec:
    """An obstacle whose position is chosen per episode.

    Attributes:
        name: Unique element name.
        shape: ``"cylinder"`` (``size[0]`` is the radius) or ``"box"`` (half sizes).
        size: Radius twice, or half sizes (hx, hy).
        height: Full height in metres.
        motion: ``fixed`` (stays put), ``moving`` (slides on a path during the
            episode) or ``loose`` (a free body the robot can push).
        mass: Mass in kg of a loose obstacle.
    """

    name: str
    shape: Literal["cylinder", "box"]
    size: tuple[float, float]
    height: float
    motion: Literal["fixed", "moving", "loose"]
    mass: float = 0.2

    @property
    def radius(self) -> float:
        """Radius of the circle that encloses the obstacle's footprint."""
        return self.size[0] if self.shape == "cylinder" else math.hypot(*self.size)


@dataclass(frozen=True)
class ArenaConfig:
    """Settings of the procedural arenas (the defaults are this project's choices;
    the paper gives only the outer sizes of box and complex).

    Attributes:
        maze_rows: labmaze grid height in cells (odd).
        maze_cols: labmaze grid width in cells (odd).
        maze_cell_m: Cell size; corridors are one cell wide.
        maze_rooms: Most rooms in the maze (3 to 5 cells a side).
        wall_height_m: Height of every wall.
        wall_thickness_m: Thickness of the box and complex arena walls.
        fixed_obstacles: Fixed obstacles in the maze's rooms.
        moving_obstacles: Obstacles sliding across the maze's rooms.
        obstacle_radius_m: Radius of the maze's cylindrical obstacles.
        obstacle_height_m: Height of obstacles (above the sensors at 5.5 cm).
        obstacle_speed_m_s: Speed of moving obstacles.
        moving_path_m: Length of a moving obstacle's path.
        loose_objects: Loose objects in the complex arena.
        start_clearance_m: Extra gap between the robot and anything at the start.
    """

    maze_rows: int = 11
    maze_cols: int = 13
    maze_cell_m: float = 0.20
    maze_rooms: int = 3
    wall_height_m: float = 0.15
    wall_thickness_m: float = 0.02
    fixed_obstacles: int = 3
    moving_obstacles: int = 2
    obstacle_radius_m: float = 0.03
    obstacle_height_m: float = 0.12
    obstacle_speed_m_s: float = 0.05
    moving_path_m: float = 0.30
    loose_objects: int = 3
    start_clearance_m: float = 0.01

    def __post_init__(self) -> None:
        for name in ("maze_rows", "maze_cols"):
            value = getattr(self, name)
            if value < 5 or value % 2 == 0:
                raise ValueError(f"{name} must be an odd number >= 5, got {value}")
        positive = (
            "maze_cell_m",
            "wall_height_m",
            "wall_thickness_m",
            "obstacle_radius_m",
            "obstacle_height_m",
            "moving_path_m",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be positive, got {value}")
        for name in ("maze_rooms", "fixed_obstacles", "moving_obstacles", "loose_objects"):
            value = getattr(self, name)
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        if self.obstacle_speed_m_s < 0 or self.start_clearance_m < 0:
            raise ValueError("obstacle_speed_m_s and start_clearance_m must be >= 0")
        if self.maze_cell_m < 2 * ROBOT_RADIUS_M + 0.02:
            raise ValueError(
                f"maze_cell_m={self.maze_cell_m} leaves no room for the 10 cm robot in a corridor"
            )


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


@dataclass(frozen=True)
class EpisodePlacement:
    """Where things are at the start of one episode.

    Attributes:
        obstacle_xy: (n, 2) start position of each obstacle, in ``Arena.obstacles`` order.
        obstacle_yaw: (n,) yaw of each obstacle.
        path_start: (n, 2) one end of each obstacle's path (equal to its start for non-moving).
        path_end: (n, 2) the other end.
        path_phase: (n,) phase in [0, 1) of the triangle wave along the path.
        robot_xy: (2,) robot centre.
        robot_yaw: Robot heading in radians.
    """

    obstacle_xy: np.ndarray
    obstacle_yaw: np.ndarray
    path_start: np.ndarray
    path_end: np.ndarray
    path_phase: np.ndarray
    robot_xy: np.ndarray
    robot_yaw: float


def hash_config(config: ArenaConfig) -> str:
    """A stable short digest of an arena config."""
    import hashlib

    text = repr(sorted(config.__dict__.items()))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


# -------------------------------------------------------------------- geometry helpers
def points_in_polygon(points: np.ndarray, polygon: Sequence[tuple[float, float]]) -> np.ndarray:
    """Even-odd test of each point against a simple polygon."""
    pts = np.atleast_2d(points)
    poly = np.asarray(polygon, dtype=float)
    x, y = pts[:, 0][:, None], pts[:, 1][:, None]
    x0, y0 = poly[:, 0][None, :], poly[:, 1][None, :]
    x1, y1 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    hit = crosses & (x < x_at)
    return np.asarray(np.count_nonzero(hit, axis=1) % 2 == 1)


def polygon_distance(points: np.ndarray, polygon: Sequence[tuple[float, float]]) -> np.ndarray:
    """Distance from each point to a polygon (0 inside)."""
    pts = np.atleast_2d(points)
    poly = np.asarray(polygon, dtype=float)
    a = poly[None, :, :]
    b = np.roll(poly, -1, axis=0)[None, :, :]
    p = pts[:, None, :]
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    dist = np.linalg.norm(p - closest, axis=-1).min(axis=1)
    return np.where(points_in_polygon(pts, polygon), 0.0, dist)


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
    w, d = 0.60, 0.80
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


# ------------------------------------------------------------------------- placement
_MAP_RES_M = 0.01


@dataclass(frozen=True)
class ClearanceMap:
    """Clearance of an arena sampled on a 1 cm raster, for fast placement checks.

    ``lookup`` returns the nearest sample minus half a cell diagonal, so it never
    claims more room than there is.
    """

    origin: np.ndarray
    values: np.ndarray

    @classmethod
    def of(cls, arena: Arena) -> ClearanceMap:
        """Sample ``arena.clearance`` at every cell centre of its bounding box."""
        xs = np.arange(arena.bounds[0], arena.bounds[2] + _MAP_RES_M, _MAP_RES_M)
        ys = np.arange(arena.bounds[1], arena.bounds[3] + _MAP_RES_M, _MAP_RES_M)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
        values = np.concatenate([arena.clearance(chunk) for chunk in np.array_split(pts, 16)])
        return cls(np.array([xs[0], ys[0]]), values.reshape(gx.shape))

    def lookup(self, points: np.ndarray) -> np.ndarray:
        """Conservative clearance at each point (any leading shape, last axis x/y)."""
        idx = np.rint((np.asarray(points) - self.origin) / _MAP_RES_M).astype(np.int64)
        ix = np.clip(idx[..., 0], 0, self.values.shape[0] - 1)
        iy = np.clip(idx[..., 1], 0, self.values.shape[1] - 1)
        inside = (idx[..., 0] == ix) & (idx[..., 1] == iy)
        return np.where(inside, self.values[ix, iy] - _MAP_RES_M * 0.7072, 0.0)


_MAPS: dict[str, ClearanceMap] = {}


def clearance_map(arena: Arena) -> ClearanceMap:
    """The arena's :class:`ClearanceMap`, computed once per process and geometry."""
    key = arena.fingerprint
    if key not in _MAPS:
        _MAPS[key] = ClearanceMap.of(arena)
    return _MAPS[key]


_BATCH = 64


def place_episode(arena: Arena, rng: np.random.Generator, max_batches: int = 200) -> EpisodePlacement:
    """Place the obstacles and the robot for one episode (§4: random start pose and heading).

    Moving obstacles go first, then the others, each drawn in a random room: a
    fixed or loose obstacle keeps 1 cm from walls; a moving obstacle's whole
    path keeps room for the robot between it and any wall (so it can never pin
    the robot); any two obstacles (paths included) leave room for the robot to
    pass between them. The robot is then drawn in the free area, 1 cm
    (``start_clearance_m``) clear of everything, every point of every moving
    path included. Candidates are drawn in batches of 64 and the first valid
    one is taken, so the result is a pure function of the generator.

    Raises:
        ValueError: If no valid placement is found (a config that crowds the arena).
    """
    cfg = arena.config
    cmap = clearance_map(arena)
    n = len(arena.obstacles)
    xy, yaw, phase = np.zeros((n, 2)), np.zeros(n), np.zeros(n)
    a_pts, b_pts = np.zeros((n, 2)), np.zeros((n, 2))
    rooms = np.asarray(arena.rooms or (arena.bounds,), dtype=float)
    placed: list[tuple[np.ndarray, float]] = []
    gap = 2 * ROBOT_RADIUS_M + 0.01
    order = sorted(range(n), key=lambda j: arena.obstacles[j].motion != "moving")
    t = np.linspace(0.0, 1.0, 9)[None, :, None]
    for i in order:
        obs = arena.obstacles[i]
        r = obs.radius
        moving = obs.motion == "moving"
        need_wall = r + (gap if moving else 0.01)
        for _ in range(max_batches):
            room = rooms[rng.integers(0, rooms.shape[0], size=_BATCH)]
            centre = rng.uniform(room[:, :2], room[:, 2:])
            heading = rng.uniform(0.0, math.pi, size=_BATCH)
            half = (cfg.moving_path_m / 2 if moving else 0.0) * np.stack(
                [np.cos(heading), np.sin(heading)], axis=1
            )
            a, b = centre - half, centre + half
            pts = a[:, None, :] * (1 - t) + b[:, None, :] * t  # (B, 9, 2)
            ok = cmap.lookup(pts).min(axis=1) >= need_wall
            for q, rq in placed:
                dist = np.linalg.norm(pts[:, :, None, :] - q[None, None, :, :], axis=-1)
                ok &= dist.reshape(_BATCH, -1).min(axis=1) >= r + rq + gap
            hits = np.flatnonzero(ok)
            if hits.size:
                k = int(hits[0])
                break
        else:
            raise ValueError(
                f"could not place {obs.name} in arena {arena.name}: the arena config crowds it "
                "(fewer or smaller obstacles, or bigger rooms)"
            )
        a_pts[i], b_pts[i] = a[k], b[k]
        phase[i] = float(rng.uniform(0.0, 1.0)) if moving else 0.0
        yaw[i] = float(rng.uniform(-math.pi, math.pi))
        xy[i] = _triangle_point(a[k], b[k], phase[i])
        placed.append((pts[k], r))
    lo, hi = np.asarray(arena.bounds[:2]), np.asarray(arena.bounds[2:])
    need = ROBOT_RADIUS_M + cfg.start_clearance_m
    for _ in range(max_batches):
        p = rng.uniform(lo, hi, size=(_BATCH, 2))
        heading = rng.uniform(-math.pi, math.pi, size=_BATCH)
        ok = cmap.lookup(p) >= need
        for q, rq in placed:
            ok &= np.linalg.norm(p[:, None, :] - q[None, :, :], axis=-1).min(axis=1) >= rq + need
        hits = np.flatnonzero(ok)
        if hits.size:
            k = int(hits[0])
            return EpisodePlacement(xy, yaw, a_pts, b_pts, phase, p[k].copy(), float(heading[k]))
    raise ValueError(f"could not find a free start pose in arena {arena.name}: the arena config crowds it")


def _triangle_point(a: np.ndarray, b: np.ndarray, phase: float) -> np.ndarray:
    u = 1.0 - abs(1.0 - 2.0 * (phase % 1.0))  # 0 -> 1 -> 0 over one period
    return np.asarray(a + (b - a) * u)


def moving_positions(arena: Arena, placement: EpisodePlacement, t: float) -> np.ndarray:
    """(n, 2) positions of the obstacles at time ``t`` (fixed and loose ones do not move here).

    A moving obstacle goes from one end of its path to the other and back at
    ``ArenaConfig.obstacle_speed_m_s``: a triangle wave, a pure function of time.
    """
    out = placement.obstacle_xy.copy()
    speed = arena.config.obstacle_speed_m_s
    for i, obs in enumerate(arena.obstacles):
        if obs.motion != "moving":
            continue
        a, b = placement.path_start[i], placement.path_end[i]
        length = float(np.linalg.norm(b - a))
        period = 2.0 * length / speed if speed > 0 else math.inf
        ph = placement.path_phase[i] + (t / period if math.isfinite(period) else 0.0)
        out[i] = _triangle_point(a, b, ph)
    return out
