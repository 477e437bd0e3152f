"""README.md stays true: its Python blocks and its smoke-size commands run, its CLI table
names real commands and options, its quick start names real make targets (docs/decisions.md D16)."""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.common import require

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "PYTHONHASHSEED": "0"}


def _blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, re.MULTILINE | re.DOTALL)


PYTHON_BLOCKS = _blocks("python")
WRITES = {
    "scene.xml": "scene.xml",
    "save_controller": "controller.json",
    '"episode.rrd"': "episode.rrd",
    '"firmware_out"': "firmware_out/mkalpha_controller.h",
    '"tiny.rrd"': "tiny.rrd",
}


def test_the_python_section_has_its_blocks() -> None:
    """The 'Use it from Python' section has its blocks, one of them reading an .rrd back with
    rerun's own reader."""
    assert len(PYTHON_BLOCKS) >= 6, "the README's 'Use it from Python' section is missing"
    assert any("RrdReader" in block for block in PYTHON_BLOCKS)


@pytest.mark.parametrize("index", range(len(PYTHON_BLOCKS)), ids=lambda i: f"block{i}")
def test_each_python_block_runs_alone(index: int, tmp_path: Path) -> None:
    """Each ```python block of the README runs by itself (no name from an earlier block) in a
    fresh interpreter in an empty scratch directory, and writes the files it says."""
    code = PYTHON_BLOCKS[index]
    if "gymnasium" in code:
        have = all(importlib.util.find_spec(m) is not None for m in ("gymnasium", "shimmy", "imageio"))
        require(have, "the README's Gymnasium block needs the gym extra (make test installs it)")
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    for marker, name in WRITES.items():
        if marker in code:
            assert (tmp_path / name).is_file(), name
    assert "Warning" not in done.stderr, done.stderr[-2000:]


def test_the_smoke_size_commands_run(tmp_path: Path) -> None:
    """The README's ```sh block of commands (every command at smoke size) runs line by line,
    `mkalpha` being this checkout's CLI; evaluate --json prints one object."""
    (block,) = [b for b in _blocks("sh") if "mkalpha evolve" in b]
    lines = [line for line in block.splitlines() if line.strip() and not line.startswith("#")]
    assert len(lines) >= 7
    outputs = {}
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "mkalpha", line
        done = subprocess.run(
            [sys.executable, "-m", "mkalpha_mj.cli", *argv[1:]],
            cwd=tmp_path,
            env=ENV,
            capture_output=True,
            text=True,
            timeout=600,
            check=False,
        )
        assert done.returncode == 0, f"{line}\n{done.stderr[-2000:]}"
        outputs[argv[1]] = done.stdout
    assert json.loads(outputs["evaluate"])["runs"]
    for name in ("scene.xml", "gp.rrd", "episode.rrd", "firmware_out/mkalpha_controller.h"):
        assert (tmp_path / name).is_file(), name


def _help(*command: str) -> str:
    done = subprocess.run(
        [sys.executable, "-m", "mkalpha_mj.cli", *command, "--help"],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_cli_table_names_real_commands_and_options() -> None:
    """Each row of the README's command table that starts with `mkalpha COMMAND` names a real
    command, and every --option it shows is in that command's --help; every command of
    `mkalpha --help` has a row."""
    section = README.split("## Command line", 1)[1].split("\n## ", 1)[0]
    rows = [r for r in section.splitlines() if r.startswith("| `mkalpha ")]
    top = _help()
    commands = set(re.findall(r"^    (\w[\w-]*)\s", top, re.MULTILINE))
    assert {
        "mjcf",
        "ga",
        "evolve",
        "online",
        "gp",
        "evaluate",
        "record",
        "view",
        "export-c",
        "bench",
    } <= commands
    seen = set()
    for row in rows:
        usage = row.split("`")[1]
        name = usage.split()[1]
        assert name in commands, row
        seen.add(name)
        sub = ["gp", "table"] if name == "gp" else [name]
        if name == "evolve":  # each kind has its own options: the row's first kind
            sub = ["evolve", usage.split()[2].split("\\|")[0]]
        text = _help(*sub)
        for option in re.findall(r"(--[a-z][a-z-]*)", usage):
            assert option in text, f"{option} of `{usage}` is not in `mkalpha {' '.join(sub)} --help`"
    assert commands <= seen, commands - seen
    live = [r for r in section.splitlines() if "--connect" in r]
    assert live
    for name in ("ga", "evolve gp", "online", "record"):
        text = _help(*name.split())
        assert "--connect" in text and "--spawn" in text, name


def test_the_quick_start_names_real_make_targets() -> None:
    """Every `make TARGET` the README names is a target of the Makefile (or of firmware's)."""
    makefile = (ROOT / "Makefile").read_text() + (ROOT / "firmware" / "Makefile").read_text()
    targets = set(re.findall(r"^([\w-]+):", makefile, re.MULTILINE))
    named = set(re.findall(r"`make ([\w-]+)", README)) | set(
        re.findall(r"^make ([\w-]+)", README, re.MULTILINE)
    )
    assert {"test", "demo", "bench", "firmware", "models"} <= named
    assert named <= targets, named - targets


# written by `mkalpha export-c` into firmware/ (ignored), so absent from a clone
GENERATED = {"mkalpha_controller.h"}


@pytest.mark.parametrize("path", ["models/mkalpha/README.md", "firmware/README.md"])
def test_other_readmes_name_existing_files(path: str) -> None:
    """Every file a sub-README names in backticks (a bare name is beside the README, a path
    from the repo root or the README's folder) exists; a README naming none fails, so the
    loop cannot pass by finding nothing."""
    text = (ROOT / path).read_text()
    base = (ROOT / path).parent
    names = re.findall(r"`([\w./-]+\.(?:xml|ino|h|c|yaml|png))`", text)
    assert names, f"{path} names no file"
    for name in set(names) - GENERATED:
        found = (ROOT / name).exists() or (base / name).exists() or any(base.rglob(Path(name).name))
        assert found, f"{path} names {name}, which is missing"
