"""Rerun recordings of explore episodes and of evolution runs; the only package that imports rerun.

* :mod:`~mkalpha_mj.recording.episode_log`: an episode as an ``.rrd`` file (timelines and
  entity paths are documented there);
* :mod:`~mkalpha_mj.recording.evolution_log`: fitness curves and the best's episode of a run,
  and :class:`RunRecording`, the subscriber that ``--record`` attaches to a run (``evolve``,
  ``ga``, ``online``: :mod:`mkalpha_mj.evolve.loop.observers`);
* :mod:`~mkalpha_mj.recording.blueprints`: the view layouts stored in each file;
* :mod:`~mkalpha_mj.recording.streams`: recording streams saving to a file (and a live viewer);
* :mod:`~mkalpha_mj.recording.viewer`: the viewer process (``mkalpha view``, ``--connect``/
  ``--spawn``, ``rerun rrd verify``);
* :mod:`~mkalpha_mj.recording.screenshots`: PNGs from the headless viewer.

The names below are the package's public API.
"""

from mkalpha_mj.recording import _env  # noqa: F401  (sets RUST_LOG before rerun is imported)
from mkalpha_mj.recording.blueprints import APP_ID, episode_blueprint, evolution_blueprint
from mkalpha_mj.recording.episode_log import trajectory_every, write_episode
from mkalpha_mj.recording.evolution_log import EvolutionRecorder, RunRecording
from mkalpha_mj.recording.screenshots import ScreenshotResult, screenshot
from mkalpha_mj.recording.streams import check_output
from mkalpha_mj.recording.viewer import DEFAULT_LIVE_URL, live_url, verify_rrd, view, viewer_binary

__all__ = [
    "APP_ID",
    "DEFAULT_LIVE_URL",
    "EvolutionRecorder",
    "RunRecording",
    "ScreenshotResult",
    "check_output",
    "episode_blueprint",
    "evolution_blueprint",
    "live_url",
    "screenshot",
    "trajectory_every",
    "verify_rrd",
    "view",
    "viewer_binary",
    "write_episode",
]
