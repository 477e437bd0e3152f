"""The exported C controller compiled on the host and called from Python (docs/decisions.md D15).

:func:`load_host_controller` compiles a header written by
:func:`mkalpha_mj.export.controller.write_header` with the host's ``gcc`` and loads it
through :mod:`ctypes`, so the simulator can drive the robot with the
firmware's own C code ("firmware in the loop").
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

from mkalpha_mj.export.header import HEADER_NAME

__all__ = ["load_host_controller"]


def load_host_controller(
    header_path: str | os.PathLike[str],
    *,
    expression: bool = False,
    sanitize: bool = False,
    compiler: str | None = None,
) -> Callable[[int], int]:
    """Compile a generated header with the host C compiler and load it (ctypes).

    This lets the simulator drive the robot with the firmware's own C code
    (docs/decisions.md D15.4).

    Args:
        header_path: A ``mkalpha_controller.h`` written by :func:`write_header`.
        expression: Build the expression form (``MKALPHA_USE_EXPRESSION``)
            instead of the table.
        sanitize: Build with UBSan (``-fsanitize=undefined
            -fno-sanitize-recover=all``): undefined behaviour aborts the process.
        compiler: The C compiler (default ``$CC`` or ``gcc``).

    Returns:
        ``decide(percepts) -> command`` for percepts ``0 .. 2**N - 1``.

    Raises:
        ValueError: If the header is missing or does not compile.
    """
    src = Path(header_path)
    try:
        header = src.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read header {src}: {exc}") from None
    cc = compiler or os.environ.get("CC") or "gcc"
    if shutil.which(cc) is None:
        raise ValueError(f"C compiler {cc!r} not found (install gcc)")
    with tempfile.TemporaryDirectory(prefix="mkalpha_host_") as tmp:
        work = Path(tmp)
        (work / HEADER_NAME).write_bytes(header)
        (work / "host.c").write_text(
            f'#include "{HEADER_NAME}"\n'
            "uint8_t mkalpha_host_decide(uint8_t p);\n"
            "uint8_t mkalpha_host_decide(uint8_t p) { return mkalpha_decide(p); }\n"
            "unsigned mkalpha_host_n_sensors(void);\n"
            "unsigned mkalpha_host_n_sensors(void) { return MKALPHA_N_SENSORS; }\n",
            encoding="ascii",
        )
        lib = work / "libmkalpha_controller.so"
        cmd = [cc, "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror"]
        if expression:
            cmd.append("-DMKALPHA_USE_EXPRESSION")
        if sanitize:
            cmd += ["-fsanitize=undefined", "-fno-sanitize-recover=all"]
        cmd += ["-o", str(lib), str(work / "host.c")]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            first = (done.stderr.strip().splitlines() or ["no output"])[0]
            raise ValueError(f"header {src} does not compile: {first}")
        dll = ctypes.CDLL(str(lib))  # mapped now; the file may go with the directory
    decide_c = dll.mkalpha_host_decide
    decide_c.argtypes = [ctypes.c_uint8]
    decide_c.restype = ctypes.c_uint8
    count = dll.mkalpha_host_n_sensors
    count.argtypes = []
    count.restype = ctypes.c_uint
    n_percepts = 1 << int(count())

    def decide(percepts: int) -> int:
        """The C controller's command for one percept number."""
        p = int(percepts)
        if not 0 <= p < n_percepts:
            raise ValueError(f"percept {percepts!r} is outside 0..{n_percepts - 1}")
        return int(decide_c(p))

    decide.library = dll  # type: ignore[attr-defined]  # keeps the library loaded
    return decide
