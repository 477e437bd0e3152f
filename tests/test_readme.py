"""README.md stays true: its Python blocks and its smoke-size commands run, its CLI table
names real commands and options, its quick start names real make targets (issue 15)."""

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
from conftest import require

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl", "PYTHONHASHSEED": "0"}


def _blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, re.MULTILINE | re.DOTALL)


def test_the_python_section_runs_as_written(tmp_path: Path) -> None:
    """Every ```python block of the README, concatenated in order, runs in a fresh interpreter
    in a scratch directory and writes the files it says (scene, controller, recording, header)."""
    blocks = _blocks("python")
    assert len(blocks) >= 5, "the README's 'Use it from Python' section is missing"
    code = "\n".join(blocks)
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
    for name in ("scene.xml", "controller.json", "episode.rrd", "firmware_out/mkalpha_controller.h"):
        assert (tmp_path / name).is_file(), name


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
        text = _help(*sub)
        for option in re.findall(r"(--[a-z][a-z-]*)", usage):
            assert option in text, f"{option} of `{usage}` is not in `mkalpha {' '.join(sub)} --help`"
    assert commands <= seen, commands - seen
    live = [r for r in section.splitlines() if "--connect" in r]
    assert live
    for name in ("ga", "evolve", "online", "record"):
        text = _help(name)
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
