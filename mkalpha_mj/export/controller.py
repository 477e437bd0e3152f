"""C code from a controller, for the MKalpha's ATmega328P (paper §2 and §4).

The paper puts on the robot "the set of motor control decisions for all
possible sensor trigger sequences" (§4): with N digital sensors, a table of
2**N commands. :func:`write_header` turns a controller of the library's one
model (:class:`~mkalpha_mj.controllers.files.Controller`, kind ``gp``, ``nn``
or ``table``; :func:`export_c` also reads a controller file) into a
self-contained C99 header ``mkalpha_controller.h`` that provides::

    uint8_t mkalpha_decide(uint8_t percepts);   /* bit k = sensor k; 0..3 */

in two forms, chosen when the header is compiled:

* the table (default): 2**N bytes, in flash (``PROGMEM``, ``pgm_read_byte``)
  on AVR and plain ``static const`` memory elsewhere;
* the expression (``#define MKALPHA_USE_EXPRESSION``, GP trees only): the
  equation tree as straight-line C over int16-safe helpers, one statement per
  operator, generated from ``Tree.nodes`` (never from the user's text).

This module holds the file output only; the C text (filled into the templates
of ``mkalpha_mj/export/templates``), its int16-safe helpers and the comment
sanitising are :mod:`mkalpha_mj.export.header`'s, the host loader for
firmware-in-the-loop :mod:`mkalpha_mj.export.host`'s. Files are written atomically
(a temporary file renamed into place): on any error nothing is written.
"""

from __future__ import annotations

import os
from pathlib import Path

from mkalpha_mj.controllers.files import Controller, load_controller
from mkalpha_mj.export.header import HEADER_NAME, render_header
from mkalpha_mj.util.safe_io import atomic_write_text

__all__ = ["export_c", "write_header"]


def write_header(controller: Controller, out_dir: str | os.PathLike[str]) -> Path:
    """Write ``out_dir/mkalpha_controller.h`` for a controller atomically (paper §4).

    The text is rendered first (:func:`mkalpha_mj.export.header.render_header`,
    which checks that the controller can be exported), then written to a
    temporary file in ``out_dir`` and renamed over the target, so an error
    leaves nothing behind (and an old header intact).

    Args:
        controller: Any kind; ``gp`` also gets the expression form.
        out_dir: The directory to write into (created if missing).

    Returns:
        The header's path.

    Raises:
        ValueError: On a controller that cannot be exported; nothing is written then.
    """
    text = render_header(controller)
    directory = Path(out_dir)
    directory.mkdir(parents=True, exist_ok=True)
    target = directory / HEADER_NAME
    atomic_write_text(target, text, encoding="ascii")
    return target


def export_c(controller: Controller | str | os.PathLike[str], out_dir: str | os.PathLike[str]) -> Path:
    """Export a controller, or the controller file at a path, as ``out_dir/mkalpha_controller.h``.

    A path is read and validated by
    :func:`~mkalpha_mj.controllers.files.load_controller` (docs/design.md
    "Controller file"); the header is then :func:`write_header`'s.

    Raises:
        ValueError: One line, for a missing or invalid controller file or a
            controller that cannot be exported; nothing is written then.
    """
    ctl = controller if isinstance(controller, Controller) else load_controller(controller)
    return write_header(ctl, out_dir)
