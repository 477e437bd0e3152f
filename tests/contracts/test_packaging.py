"""The package as a newcomer gets it: a LICENSE, an SPDX licence string, each dependency
declared once, and a wheel that builds without warnings and installs into a fresh
environment whose ``mkalpha --help`` runs (docs/newcomer.md, "Packaging")."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_the_licence_is_apache_2_as_an_spdx_string_with_its_text() -> None:
    """pyproject names the licence by its SPDX id (not the deprecated table) and LICENSE holds
    the Apache-2.0 text that README and pyproject claim."""
    assert PYPROJECT["project"]["license"] == "Apache-2.0"
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "TERMS AND CONDITIONS FOR USE, REPRODUCTION, AND DISTRIBUTION" in text


def _name(requirement: str) -> str:
    return re.split(r"[\[<>=!~;\s]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def test_each_dependency_is_declared_once() -> None:
    """No package appears twice in the dependencies, nor twice within one extra."""
    groups = {"dependencies": PYPROJECT["project"]["dependencies"]}
    groups.update(PYPROJECT["project"]["optional-dependencies"])
    for group, requirements in groups.items():
        names = [_name(r) for r in requirements]
        twice = sorted({n for n in names if names.count(n) > 1})
        assert not twice, f"{group} declares {twice} more than once"


def test_the_install_line_works_from_a_clone() -> None:
    """The README's install lines name the checkout ('.'), not a package no index has."""
    readme = (ROOT / "README.md").read_text()
    assert "pip install 'mkalpha-mj" not in readme
    assert "pip install -e '.[" in readme


def _mkdir(path: Path) -> Path:
    path.mkdir(parents=True)
    return path


def test_the_wheel_builds_and_installs_into_a_fresh_venv(tmp_path: Path) -> None:
    """``python -m build --wheel`` succeeds without setuptools warnings; the wheel carries the
    licence, the templates and py.typed; installed (without dependencies: the fresh venv sees
    this interpreter's site-packages for them, after its own) into a new venv, its own ``mkalpha --help``
    runs and imports the package from the venv, not from the checkout."""
    source = tmp_path / "source"  # a copy: setuptools writes build/ and *.egg-info beside the sources
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, source / name if source.is_dir() else _mkdir(source) / name)
    shutil.copytree(ROOT / "mkalpha_mj", source / "mkalpha_mj", ignore=shutil.ignore_patterns("__pycache__"))
    dist = tmp_path / "dist"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(source)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
        env=env,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    output = done.stdout + done.stderr
    assert "SetuptoolsDeprecationWarning" not in output, output[-3000:]
    (wheel,) = dist.glob("mkalpha_mj-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "mkalpha_mj/py.typed" in names
    assert "mkalpha_mj/export/templates/mkalpha_controller.h.in" in names
    assert any(n.endswith("licenses/LICENSE") for n in names), names[-10:]
    venv = tmp_path / "venv"
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(venv)],
        check=True,
        timeout=120,
    )
    python = venv / "bin" / "python"
    # the dependencies: this interpreter's site-packages, appended after the venv's own
    (site,) = venv.glob("lib/python*/site-packages")
    here = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib")}
    (site / "dependencies.pth").write_text("".join(f"{p}\n" for p in sorted(here)))
    done = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", wheel],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env=env,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    where = subprocess.run(
        [str(python), "-c", "import mkalpha_mj; print(mkalpha_mj.__file__)"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        env=env,
        cwd=tmp_path,
    ).stdout.strip()
    assert Path(where).is_relative_to(venv), where
    done = subprocess.run(
        [str(venv / "bin" / "mkalpha"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env=env,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage: mkalpha" in done.stdout


def test_logs_readme_has_a_row_for_every_committed_study_folder() -> None:
    """Every folder under logs/ that git keeps has its row in logs/README.md's table."""
    table = (ROOT / "logs" / "README.md").read_text()
    rows = set(re.findall(r"^\| `([\w.-]+)/?` \|", table, re.MULTILINE))
    folders = {p.name for p in (ROOT / "logs").iterdir() if p.is_dir()}
    assert "codesign" in folders
    assert folders <= rows, sorted(folders - rows)
