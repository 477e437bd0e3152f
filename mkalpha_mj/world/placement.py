"""Where things are at the start of an episode, and where moving obstacles go (paper §4).

The environment is dynamic (§4): obstacles are re-placed between episodes by
:func:`place_episode` from the episode's generator, and moving obstacles
follow a triangle-wave path that is a pure function of time
(:func:`moving_positions`). The robot starts at a random pose in the free
area, clear of every wall, obstacle and moving path. Placement checks read a
:class:`ClearanceMap`, the arena's clearance on a 1 cm raster. No MuJoCo here;
everything is deterministic given its generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mkalpha_mj.world.arenas import Arena
from mkalpha_mj.world.config import ROBOT_RADIUS_M

__all__ = ["ClearanceMap", "EpisodePlacement", "clearance_map", "moving_positions", "place_episode"]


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


def place_episode(
    arena: Arena,
    rng: np.random.Generator,
    max_batches: int = 200,
    robot_radius_m: float = ROBOT_RADIUS_M,
) -> EpisodePlacement:
    """Place the obstacles and the robot for one episode (§4: random start pose and heading).

    Moving obstacles go first, then the others, each drawn in a random room: a
    fixed or loose obstacle keeps 1 cm from walls; a moving obstacle's whole
    path keeps room for the robot between it and any wall (so it can never pin
    the robot); any two obstacles (paths included) leave room for the robot to
    pass between them. The robot is then drawn in the free area, 1 cm
    (``start_clearance_m``) clear of everything, every point of every moving
    path included. Candidates are drawn in batches of 64 and the first valid
    one is taken, so the result is a pure function of the generator.

    ``robot_radius_m`` is the robot's (MKalpha's 5 cm by default; docs/robots.md).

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
    gap = 2 * robot_radius_m + 0.01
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
    need = robot_radius_m + cfg.start_clearance_m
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
