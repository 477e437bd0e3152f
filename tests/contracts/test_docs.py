"""The API reference (``make docs``, pdoc over the docstrings): it builds into an ignored
folder with no warning, and a headless browser renders its index (docs/newcomer.md)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from helpers.common import require

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``make docs`` with this interpreter (its set-up stamp taken as done), into a scratch
    folder; it must print nothing on stderr (pdoc's warnings go there)."""
    require(shutil.which("make") is not None, "make is not installed")
    out = tmp_path_factory.mktemp("docs") / "api"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
    done = subprocess.run(
        ["make", "-o", ".venv/.installed", "docs", f"BIN={Path(sys.executable).parent}", f"DOCS={out}"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stderr.strip() == "", done.stderr[-3000:]
    assert "warn" not in done.stdout.lower(), done.stdout[-3000:]
    return out


def test_make_docs_builds_every_module_without_warnings(built: Path) -> None:
    """The index and a page per module, the Google-style sections rendered (Args, Returns)."""
    assert (built / "index.html").is_file()
    pages = {p.relative_to(built).as_posix() for p in built.rglob("*.html")}
    for name in ("mkalpha_mj.html", "mkalpha_mj/world/config.html", "mkalpha_mj/controllers/scene.html"):
        assert name in pages, sorted(pages)[:20]
    text = (built / "mkalpha_mj" / "sim" / "episode_figure.html").read_text()
    assert "write_episode_figure" in text and "Returns" in text


def test_the_default_docs_folder_is_ignored() -> None:
    """make docs writes under build/, which git ignores (a newcomer's git status stays clean)."""
    makefile = (ROOT / "Makefile").read_text()
    assert "DOCS ?= build/docs" in makefile
    assert "chromium" in makefile.split("SYSTEM_PACKAGES :=", 1)[1].splitlines()[0]
    done = subprocess.run(
        ["git", "check-ignore", "-q", "build/docs/index.html"], cwd=ROOT, check=False, timeout=60
    )
    assert done.returncode == 0


def test_headless_chromium_renders_the_index(built: Path, tmp_path: Path) -> None:
    """Chromium, headless, opens index.html once and its screenshot is a rendered page: not
    blank, with text (dark pixels) on a light background. Skips without chromium unless CI."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    require(browser is not None, "chromium is not installed (make test installs it as root with apt)")
    assert browser is not None
    shot = tmp_path / "index.png"
    argv = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=1280,900",
        "--virtual-time-budget=5000",  # lets the index's redirect to the package page finish
        f"--screenshot={shot}",
        (built / "index.html").as_uri(),
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the browser and all its helpers
        proc.communicate()
        pytest.fail("chromium did not finish the screenshot in 120 s")
    assert proc.returncode == 0 and shot.is_file(), err.decode(errors="replace")[-2000:]
    image = matplotlib.image.imread(shot)[..., :3]
    assert image.shape[:2] == (900, 1280)
    grey = image.mean(axis=2)
    assert float(grey.std()) > 0.05, "the page is blank"
    dark = float(np.mean(grey < 0.4))
    assert 0.002 < dark < 0.5, f"no text drawn ({dark:.4f} of the pixels dark)"
