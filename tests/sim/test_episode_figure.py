"""Episode figures without the viewer (mkalpha_mj.sim.episode_figure, ``record --figure``): the
arena, the path, every collision marked where it happened, the legend outside the data."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from mkalpha_mj import cli
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.sim import trace
from mkalpha_mj.sim.episode_figure import episode_figure
from mkalpha_mj.world.config import Scene

FORWARD = Controller.from_table([0] * 16, "101000010000010")  # always forward: it hits things


@pytest.fixture(scope="module")
def bumpy() -> trace.EpisodeTrace:
    """An episode of the always-forward rule in the complex arena: it collides."""
    scene = Scene(FORWARD.layout.spec, "complex").with_decisions(150)
    tr = trace.trace_recorded_episode(FORWARD.table, scene)
    assert tr.metrics.collisions > 0
    return tr


def test_the_figure_marks_every_collision_draws_the_path_and_keeps_the_legend_outside(
    bumpy: trace.EpisodeTrace,
) -> None:
    """One axes: the path as one segment per decision, one marker per collision at its
    point, walls and obstacles as patches; the legend lies right of the axes, overlapping
    neither it nor the data; the title gives the metrics."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PathCollection

    fig = episode_figure(bumpy)
    try:
        (ax,) = fig.axes
        (path,) = [c for c in ax.collections if isinstance(c, LineCollection)]
        assert len(path.get_segments()) == len(bumpy.commands)
        (marks,) = [c for c in ax.collections if isinstance(c, PathCollection)]
        np.testing.assert_allclose(marks.get_offsets(), np.asarray(bumpy.collision_points)[:, :2])
        assert len(marks.get_offsets()) == len(bumpy.collision_steps)
        assert len(ax.patches) >= len(bumpy.arena.walls) + len(bumpy.arena.obstacles)
        fig.canvas.draw()
        legend = ax.get_legend()
        box, frame = legend.get_window_extent(), ax.get_window_extent()
        assert box.x0 > frame.x1, (box, frame)
        assert f"{bumpy.metrics.collisions} collisions" in ax.get_title()
        labels = [t.get_text() for t in legend.get_texts()]
        assert f"collision ({len(bumpy.collision_steps)})" in labels
    finally:
        plt.close(fig)


def test_record_figure_writes_a_png_without_the_viewer(tmp_path: Path) -> None:
    """`mkalpha record CONTROLLER -o FILE.rrd --figure FILE.png` writes a non-blank PNG of
    the episode (no rerun viewer, no Vulkan); a bad suffix is one line and writes nothing."""
    controller = tmp_path / "c.json"
    save_controller(FORWARD, controller)
    argv = ["-q", "record", str(controller), "--arena", "box", "--steps", "60", "-o", str(tmp_path / "e.rrd")]
    assert cli.main([*argv, "--figure", str(tmp_path / "e.png")]) == 0
    image = matplotlib.image.imread(tmp_path / "e.png")
    assert image.shape[0] > 300 and image.shape[1] > 400
    assert float(image[..., :3].std()) > 0.05  # not blank
    assert cli.main([*argv, "--figure", str(tmp_path / "e.jpg")]) == 2
    assert not (tmp_path / "e.jpg").exists()
