"""Arena geometry and per-episode placement (paper §4, §6)."""

from __future__ import annotations

import numpy as np
import pytest

from mkalpha_mj.world.arenas import ARENA_NAMES, build_arena
from mkalpha_mj.world.config import ROBOT_RADIUS_M, ArenaConfig, RobotConfig, Scene
from mkalpha_mj.world.placement import clearance_map, moving_positions, place_episode


def test_outer_sizes_are_the_papers() -> None:
    """box is 60 x 80 cm and complex 140 x 180 cm (twice Nordin and Banzhaf's, §6)."""
    box = build_arena("box")
    assert box.bounds == (0.0, 0.0, 0.60, 0.80)
    cpx = build_arena("complex")
    assert cpx.bounds == (0.0, 0.0, 1.40, 1.80)
    assert len(cpx.prisms) == 2 and any(abs(w.yaw % (np.pi / 2)) > 1e-6 for w in cpx.walls)
    assert {o.motion for o in cpx.obstacles} == {"loose"}


def test_maze_is_a_function_of_its_seed() -> None:
    """The same arena seed gives the same maze; another seed another maze."""
    a, b, c = build_arena("maze", 3), build_arena("maze", 3), build_arena("maze", 4)
    assert a.walls == b.walls
    assert a.walls != c.walls
    assert {o.motion for o in a.obstacles} == {"fixed", "moving"}


def test_clearance_of_points() -> None:
    """Clearance is the distance to the nearest wall, 0 inside a wall or outside the border."""
    box = build_arena("box")
    got = box.clearance(np.array([[0.30, 0.40], [0.05, 0.40], [-0.1, 0.4]]))
    np.testing.assert_allclose(got, [0.30, 0.05, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", ARENA_NAMES)
def test_placements_are_deterministic_and_clear(name: str) -> None:
    """The same generator gives the same placement; the robot starts clear of everything."""
    arena = build_arena(name, 0)
    p1 = place_episode(arena, np.random.default_rng(11))
    p2 = place_episode(arena, np.random.default_rng(11))
    p3 = place_episode(arena, np.random.default_rng(12))
    np.testing.assert_array_equal(p1.robot_xy, p2.robot_xy)
    np.testing.assert_array_equal(p1.obstacle_xy, p2.obstacle_xy)
    assert not np.array_equal(p1.robot_xy, p3.robot_xy)
    for p in (p1, p3):
        assert arena.clearance(p.robot_xy[None])[0] >= ROBOT_RADIUS_M
        for i, obs in enumerate(arena.obstacles):
            gap = np.linalg.norm(p.robot_xy - p.obstacle_xy[i]) - obs.radius - ROBOT_RADIUS_M
            assert gap > 0


def test_obstacles_are_replaced_between_episodes() -> None:
    """Two episodes of the maze place the obstacles differently (§4: a dynamic environment)."""
    arena = build_arena("maze", 0)
    rng = np.random.default_rng(0)
    a, b = place_episode(arena, rng), place_episode(arena, rng)
    assert not np.allclose(a.obstacle_xy, b.obstacle_xy)


def test_moving_obstacles_move_on_their_path_and_come_back() -> None:
    """A mover is a triangle wave in time: it moves, stays on its segment, and is periodic."""
    arena = build_arena("maze", 0)
    p = place_episode(arena, np.random.default_rng(5))
    movers = [i for i, o in enumerate(arena.obstacles) if o.motion == "moving"]
    fixed = [i for i, o in enumerate(arena.obstacles) if o.motion == "fixed"]
    x0, x1 = moving_positions(arena, p, 0.0), moving_positions(arena, p, 2.0)
    period = 2 * arena.config.moving_path_m / arena.config.obstacle_speed_m_s
    x2 = moving_positions(arena, p, period)
    for i in movers:
        assert np.linalg.norm(x1[i] - x0[i]) > 0.05
        np.testing.assert_allclose(x2[i], x0[i], atol=1e-9)
        a, b = p.path_start[i], p.path_end[i]
        t = np.dot(x1[i] - a, b - a) / np.dot(b - a, b - a)
        assert -1e-9 <= t <= 1 + 1e-9
    np.testing.assert_array_equal(x1[fixed], x0[fixed])


def test_clearance_map_is_conservative() -> None:
    """The raster never claims more room than the exact geometry."""
    arena = build_arena("maze", 0)
    pts = np.random.default_rng(0).uniform(arena.bounds[:2], arena.bounds[2:], size=(500, 2))
    assert np.all(clearance_map(arena).lookup(pts) <= arena.clearance(pts) + 1e-12)


def test_bad_names_and_configs() -> None:
    """An unknown arena, a negative seed or an impossible config is a ValueError naming it."""
    with pytest.raises(ValueError, match="unknown arena 'kitchen'"):
        build_arena("kitchen")
    with pytest.raises(ValueError, match="seed"):
        build_arena("maze", -1)
    with pytest.raises(ValueError, match="maze_rows"):
        ArenaConfig(maze_rows=10)
    # a corridor or box too small for the scene's robot (docs/robots.md: the check takes its diameter)
    with pytest.raises(ValueError, match=r"maze_cell_m=0.1 leaves no room for the 0.1 m robot"):
        Scene(arena_config=ArenaConfig(maze_cell_m=0.10))
    with pytest.raises(ValueError, match=r"maze_cell_m=0.15 leaves no room for the 0.14 m robot"):
        Scene("1" + "0" * 20, robot=RobotConfig(diameter_m=0.14), arena_config=ArenaConfig(maze_cell_m=0.15))
    with pytest.raises(ValueError, match=r"box_width_m=0.1 leaves no room"):
        Scene(arena_config=ArenaConfig(box_width_m=0.10))


def test_a_crowded_arena_is_a_clear_error() -> None:
    """More obstacles than the rooms can hold is a ValueError naming the obstacle, not a crash."""
    crowded = build_arena("maze", 0, ArenaConfig(fixed_obstacles=40))
    with pytest.raises(ValueError, match="crowds it"):
        place_episode(crowded, np.random.default_rng(0), max_batches=20)


def test_box_size_and_robot_radius_are_settings() -> None:
    """The box's size comes from ArenaConfig (60 x 80 cm by default, as before), and a start
    pose keeps the given robot's radius plus the clearance from every wall (docs/robots.md)."""
    assert build_arena("box").bounds == (0.0, 0.0, 0.60, 0.80)
    box = build_arena("box", 0, ArenaConfig(box_width_m=0.9, box_depth_m=1.2))
    assert box.bounds == (0.0, 0.0, 0.9, 1.2)
    assert ArenaConfig().to_json() == ArenaConfig(box_width_m=0.6).to_json()
    assert "box_width_m" in ArenaConfig(box_width_m=0.9).to_json()
    for arena, radius in ((build_arena("maze", 0), 0.06), (box, 0.2)):
        for seed in range(5):
            start = place_episode(arena, np.random.default_rng(seed), robot_radius_m=radius).robot_xy
            gap = clearance_map(arena).lookup(np.asarray([start]))[0]
            assert gap >= radius + arena.config.start_clearance_m
