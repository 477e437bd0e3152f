"""The default blueprints (view layouts) stored in every recording, and its entity paths."""

from __future__ import annotations

from typing import Any

import rerun.blueprint as rrb

__all__ = ["APP_ID", "episode_blueprint", "evolution_blueprint"]

APP_ID = "mkalpha"

WORLD = "world"
FLOOR = "world/arena/floor"
WALLS = "world/arena/walls"
PRISMS = "world/arena/prisms"
OBSTACLES = "world/obstacles"
ROBOT = "world/robot"
ROBOT_BODY = "world/robot/body"
ROBOT_HEADING = "world/robot/heading"
RAYS = "world/rays"
TRAJECTORY = "world/trajectory"
COLLISIONS = "world/collisions"
EVENTS = "log/events"
METRICS = "metrics"
DECISIONS = "decisions"
EVOLUTION = "evolution"


def _eye(bounds: tuple[float, float, float, float] | None) -> rrb.EyeControls3D | None:
    if bounds is None:
        return None
    x0, y0, x1, y1 = bounds
    cx, cy, span = (x0 + x1) / 2, (y0 + y1) / 2, max(x1 - x0, y1 - y0)
    return rrb.EyeControls3D(
        position=(cx, cy - 0.75 * span, 1.05 * span), look_target=(cx, cy, 0.0), eye_up=(0, 0, 1)
    )


def _episode_views(
    bounds: tuple[float, float, float, float] | None,
) -> tuple[rrb.Spatial3DView, list[rrb.View]]:
    """The 3D arena, and the side views: metrics, command and percept, events."""
    arena = rrb.Spatial3DView(origin=WORLD, name="arena", eye_controls=_eye(bounds))
    side: list[rrb.View] = [
        rrb.TimeSeriesView(origin=METRICS, name="metrics (§4)"),
        rrb.TimeSeriesView(
            origin=DECISIONS,
            name="command and percept",
            axis_y=rrb.ScalarAxis(range=(-0.5, 15.5)),
        ),
        rrb.TextLogView(origin="log", name="events"),
    ]
    return arena, side


def _panels(timeline: str) -> list[Any]:
    return [
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=timeline),
    ]


def episode_blueprint(bounds: tuple[float, float, float, float] | None = None) -> rrb.Blueprint:
    """The default layout of an episode file: the 3D arena beside metrics, commands and events."""
    arena, side = _episode_views(bounds)
    return rrb.Blueprint(rrb.Horizontal(arena, rrb.Vertical(*side), column_shares=[3, 2]), *_panels("step"))


def evolution_blueprint() -> rrb.Blueprint:
    """The default layout of an evolution file: the best episode's arena beside the fitness
    curves, its metrics, commands and events."""
    arena, side = _episode_views(None)
    return rrb.Blueprint(
        rrb.Horizontal(
            arena,
            rrb.Vertical(rrb.TimeSeriesView(origin=EVOLUTION, name="evolution"), *side),
            column_shares=[3, 2],
        ),
        *_panels("generation"),
    )
