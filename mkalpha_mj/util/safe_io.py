"""The input and output boundary (docs/decisions.md D17): files read, numbers accepted, outputs written.

One place per kind of input, used by every command:

* **Files read** (:func:`read_json_file`, :func:`read_text_file`): only regular
  files (never ``/dev/zero``, a FIFO or a directory), at most ``max_bytes``,
  UTF-8; whatever the JSON parser raises on hostile text (deep nesting, a
  5,000-digit number) becomes one ``ValueError`` line naming the file.
* **Numbers** (:func:`bounded_int`): an ``argparse`` type with a stated range,
  checked before any work starts.
* **Outputs** (:func:`check_writable_output`, :func:`atomic_write_text`,
  :func:`atomic_path`): an output is tested by creating a file beside it
  before the work (``os.access`` says "writable" to root), and written under a
  temporary name that is renamed into place only on success, so a failure
  leaves the old file or nothing. The final path itself is checked too
  (:func:`check_replaceable`): a symlink there is replaced, never followed; a
  directory, a device or an immutable file there is refused before the work
  (docs/hardening.md, "Outputs").

Every message is one line; echoed values are cut to :data:`ECHO_CHARS`
characters (:func:`short`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import stat
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = [
    "ECHO_CHARS",
    "MAZE_SEED_MAX",
    "SEED_MAX",
    "atomic_path",
    "atomic_write_text",
    "bounded_int",
    "check_replaceable",
    "check_writable_output",
    "clean_leftover_temporaries",
    "one_line",
    "parse_json",
    "read_json_file",
    "read_text_file",
    "short",
    "short_path",
]

ECHO_CHARS = 40
"""Characters of a bad value echoed in an error message (then ``...``)."""
SEED_MAX = 2**32 - 1
"""Largest root seed accepted on the command line."""
MAZE_SEED_MAX = 2**31 - 1
"""Largest maze (arena) seed: labmaze takes a C ``int``."""
_TMP_SUFFIX = ".tmp"
_DECIMAL = re.compile(r"[+-]?[0-9]{1,30}")
_LINE_BREAKS = frozenset("\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")
"""What ``str.splitlines`` splits on: none may reach a one-line message."""


def short(value: Any, limit: int = ECHO_CHARS) -> str:
    """``value`` as text (``str``), cut to ``limit`` characters plus ``...``; one line."""
    text = repr(value)[1:-1] if isinstance(value, str) else repr(value)  # non-printables escaped
    return text if len(text) <= limit else text[:limit] + "..."


def short_path(path: Any, limit: int = 120) -> str:
    """A path as text (escaped as :func:`short` does), cut at the front to its last ``limit``
    characters: the file name, which a message must show, is at the end."""
    text = repr(str(path))[1:-1]
    return text if len(text) <= limit else "..." + text[-limit:]


def one_line(message: str, *, token_limit: int = 120, total_limit: int = 500) -> str:
    """A message as one line, every word longer than ``token_limit`` cut (a path or a
    value echoed whole), and the whole cut to ``total_limit`` characters."""
    words = []
    for word in "".join(" " if ch in _LINE_BREAKS else ch for ch in message).split(" "):
        words.append(word if len(word) <= token_limit else word[: token_limit - 20] + "...")
    text = " ".join(words).strip()
    return text if len(text) <= total_limit else text[: total_limit - 3] + "..."


# ------------------------------------------------------------------------ reading
def read_text_file(path: str | os.PathLike[str], max_bytes: int, what: str) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes``.

    Args:
        path: The file.
        max_bytes: Largest size accepted.
        what: What the file is, for messages (``"controller file"``).

    Raises:
        ValueError: A missing, non-regular, oversized, unreadable or non-UTF-8 file, in one line.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise ValueError(f"{what} {short_path(p)} does not exist") from None
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot read {what} {short_path(p)}: {exc.__class__.__name__}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{what} {short_path(p)} is not a regular file")
    if st.st_size > max_bytes:
        raise ValueError(f"{what} {short_path(p)} is larger than {max_bytes} bytes")
    try:
        # O_NONBLOCK: a file swapped for a FIFO after the stat still cannot block the open
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ValueError(f"{what} {short_path(p)} is not a regular file")
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f"cannot read {what} {short_path(p)}: {exc.__class__.__name__}") from None
    if len(data) > max_bytes:
        raise ValueError(f"{what} {short_path(p)} is larger than {max_bytes} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {short_path(p)} is not UTF-8 text (byte {exc.start})") from None


def parse_json(text: str, what: str) -> Any:
    """``json.loads`` whose every failure is one ``ValueError`` naming ``what``.

    Deep nesting (``RecursionError``), integers past Python's digit limit
    (``ValueError``), and whatever else the parser raises on hostile text are caught.
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} is not valid JSON (line {exc.lineno})") from None
    except RecursionError:
        raise ValueError(f"{what} is nested too deeply") from None
    except (ValueError, OverflowError, UnicodeError, MemoryError) as exc:
        raise ValueError(f"{what} is not valid JSON ({exc.__class__.__name__})") from None


def read_json_file(path: str | os.PathLike[str], max_bytes: int, what: str) -> Any:
    """The JSON content of a regular file of at most ``max_bytes`` (see :func:`read_text_file`).

    Raises:
        ValueError: One line naming ``what`` and the file.
    """
    text = read_text_file(path, max_bytes, what)
    return parse_json(text, f"{what} {short_path(path)}")


# ------------------------------------------------------------------------ numbers
def bounded_int(lo: int, hi: int) -> Callable[[str], int]:
    """An ``argparse`` type: an integer in ``lo..hi`` (ASCII decimal digits, at most 30, and a sign).

    The error names the range and echoes at most :data:`ECHO_CHARS` characters.
    """

    def parse(text: str) -> int:
        value: int | None = None
        digits = text.strip()
        if _DECIMAL.fullmatch(digits):  # not int()'s "1_000", "0x10" or non-ASCII digits
            value = int(digits, 10)
        if value is None or not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"{short(text)} is not an integer in {lo}..{hi}")
        return value

    parse.__name__ = f"integer in {lo}..{hi}"
    parse.lo = lo  # type: ignore[attr-defined]
    parse.hi = hi  # type: ignore[attr-defined]
    return parse


# ------------------------------------------------------------------------ outputs
def _probe(directory: Path, shown: str) -> None:
    """Create and remove a file in ``directory``: the only test of writability that root
    cannot pass by privilege."""
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=".mkalpha-probe.", suffix=_TMP_SUFFIX)
    except OSError as exc:
        reason = exc.strerror or exc.__class__.__name__
        raise ValueError(f"cannot write {shown}: {reason}") from None
    os.close(fd)
    os.unlink(tmp)


def check_writable_output(
    path: str | os.PathLike[str],
    *,
    directory: bool = False,
    suffix: str | None = None,
    files: Sequence[str] = (),
) -> Path:
    """Check, before any work, that ``path`` can be written; create nothing.

    Args:
        path: The output file, or with ``directory`` the output directory (which may
            not exist yet: its nearest existing ancestor must then be a writable
            directory).
        directory: ``path`` is a directory the work will fill.
        suffix: The file's required suffix (``.rrd``), case-insensitive.
        files: With ``directory``, the paths (relative to it) of the files the work will
            write there, each checked by :func:`check_replaceable` (the final file, not only
            its folder: a directory named ``history.csv`` is refused before the work).

    Returns:
        ``path`` as a :class:`Path`.

    Raises:
        ValueError: One line: a wrong suffix, a directory where a file goes or the reverse,
            a file where a directory is needed on the way, or a place that cannot be written.
    """
    out = Path(path)
    shown = short_path(out)
    if not str(path):
        raise ValueError("an empty output path")
    if "\x00" in str(path):  # pathlib's exists() and is_dir() say False to it rather than fail
        raise ValueError(f"output path {shown} holds a NUL byte")
    if suffix is not None and out.suffix.lower() != suffix:
        raise ValueError(f"output {shown} must end in {suffix}")
    try:
        if directory:
            if out.exists() and not out.is_dir():
                raise ValueError(f"output {shown} exists and is not a directory")
            target = out
        else:
            check_replaceable(out)
            target = out.parent if str(out.parent) else Path(".")
        probe = target
        while not probe.exists():
            if probe.parent == probe:
                break
            probe = probe.parent
        if not probe.is_dir():
            raise ValueError(f"cannot write {shown}: {short_path(probe)} is not a directory")
        if probe != target and not directory:
            raise ValueError(f"cannot write {shown}: directory {short_path(target)} does not exist")
    except OSError as exc:
        raise ValueError(f"cannot write {shown}: {exc.strerror or exc.__class__.__name__}") from None
    _probe(probe, shown)
    if directory:
        for name in files:
            check_replaceable(out / name)
    return out


_FS_IOC_GETFLAGS = 0x80086601
"""Linux ``FS_IOC_GETFLAGS`` (64-bit): a file's inode flags, as ``lsattr`` shows them."""
_UNREPLACEABLE_FLAGS = 0x10 | 0x20
"""``FS_IMMUTABLE_FL`` and ``FS_APPEND_FL``: a rename onto such a file fails, even as root."""


def check_replaceable(path: str | os.PathLike[str]) -> None:
    """Check that the final path of an output can be replaced by a rename (the only way
    outputs are written, :func:`atomic_path`): absent, a symlink (replaced, never followed),
    or a regular file that is not immutable or append-only (``chattr +i``/``+a``).

    Raises:
        ValueError: One line: a directory, a FIFO or device, or a file that cannot be replaced.
    """
    p = Path(path)
    shown = short_path(p)
    try:
        st = os.lstat(p)
    except (FileNotFoundError, NotADirectoryError):  # absent (its folder is the caller's to check)
        return
    except OSError as exc:
        raise ValueError(f"cannot write {shown}: {exc.strerror or exc.__class__.__name__}") from None
    if stat.S_ISLNK(st.st_mode):
        return
    if stat.S_ISDIR(st.st_mode):
        raise ValueError(f"output {shown} is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"output {shown} is not a regular file")
    flags = 0
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NOFOLLOW | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise ValueError(f"cannot write {shown}: {exc.strerror or exc.__class__.__name__}") from None
    try:
        import array
        import fcntl

        buf = array.array("l", [0])
        fcntl.ioctl(fd, _FS_IOC_GETFLAGS, buf, True)
        flags = buf[0]
    except (OSError, ImportError):  # a file system without inode flags (tmpfs): nothing to refuse
        flags = 0
    finally:
        os.close(fd)
    if flags & _UNREPLACEABLE_FLAGS:
        kind = "immutable" if flags & 0x10 else "append-only"
        raise ValueError(f"cannot write {shown}: it is {kind} (chattr)")


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary name beside ``path`` to write to; renamed onto ``path`` on success.

    On any exception (a full disk, a kill signal turned into ``KeyboardInterrupt``)
    the temporary file is removed and ``path`` keeps its old content, or stays absent.
    The file is made readable by all (0644), like one written with ``open``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=_TMP_SUFFIX)
    os.close(fd)
    try:
        os.chmod(tmp, 0o644)
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> None:
    """Write ``text`` to ``path`` so that a kill leaves either the old or the new file."""
    with atomic_path(path) as tmp, open(tmp, "w", encoding=encoding, newline="") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def clean_leftover_temporaries(directory: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files :func:`atomic_path` leaves when killed (``.NAME.*.tmp``)
    directly in ``directory``; only call it while holding the directory's lock."""
    d = Path(directory)
    removed = []
    if d.is_dir():
        for p in d.glob(".*.*" + _TMP_SUFFIX):
            if p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed
