"""Rerun recording streams that save to a file (and a live viewer), opened and closed with one-line errors."""

from __future__ import annotations

from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

from mkalpha_mj.recording.blueprints import APP_ID
from mkalpha_mj.util.safe_io import check_writable_output, one_line

__all__ = ["check_output", "close_stream", "open_stream"]


def check_output(path: str | Path, suffix: str = ".rrd") -> Path:
    """Check that ``path`` can be written as a file ending in ``suffix``; return it.

    The test creates (and removes) a file beside it (:func:`mkalpha_mj.util.safe_io.check_writable_output`),
    so it holds for root too.

    Raises:
        ValueError: If it has another suffix, is a directory, or its directory is missing
            or not writable (one line naming the path).
    """
    return check_writable_output(path, suffix=suffix)


def open_stream(
    path: Path, blueprint: rrb.Blueprint, recording_id: str | None, live: str | None = None
) -> rr.RecordingStream:
    """A recording stream saving to ``path`` (a temporary name: see :func:`atomic_path`), and
    to the viewer at ``live`` too when given."""
    try:
        rec = rr.RecordingStream(APP_ID, recording_id=recording_id, send_properties=False)
        if live is None:
            rec.save(path, default_blueprint=blueprint)
        else:  # two sinks: the file and the viewer, each gets everything as it is logged
            rec.set_sinks(rr.FileSink(str(path)), rr.GrpcSink(live), default_blueprint=blueprint)
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
    except RuntimeError as exc:
        raise OSError(f"rerun cannot write {path}: {one_line(str(exc), total_limit=200)}") from None
    return rec


def close_stream(rec: rr.RecordingStream, path: Path, shown: Path) -> None:
    """Flush ``rec`` (writing to ``path``, a temporary name for ``shown``) and end it."""
    try:
        rec.flush(timeout_sec=60.0)
        rec.disconnect()
    except RuntimeError as exc:
        raise OSError(f"rerun could not write {shown}: {one_line(str(exc), total_limit=200)}") from None
    if not Path(path).is_file() or Path(path).stat().st_size == 0:
        raise OSError(f"rerun did not write {shown}")
