"""studies/fidelity.py (docs/decisions.md D5): a smoke run writes the validation's tables, figure and
summary."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
from helpers.common import load_study

from mkalpha_mj.world.config import TaskConfig


def test_fidelity_study_smoke(tmp_path: Path) -> None:
    """--budget smoke in two arenas: controllers.csv holds every controller in both fidelities
    and the retest, agreement.csv has a row per comparison, arena and metric with Spearman in
    [-1, 1], the timestep sweep has the default first, and a rerun reuses every part."""
    study = load_study("fidelity")
    out = tmp_path / "fid"
    argv = ["--budget", "smoke", "--arenas", "maze", "box", "--out", str(out), "--backend", "serial"]
    assert study.main(argv) == 0
    ctl = pd.read_csv(out / "controllers.csv", dtype={"table": str})
    n = len(study.controllers("smoke"))
    assert len(ctl) == n * 2 * 3  # 2 arenas x (wheeled A, planar A, wheeled B)
    agree = pd.read_csv(out / "agreement.csv")
    assert set(agree.comparison) == {"planar_vs_wheeled", "wheeled_retest"}
    assert len(agree) == 2 * 2 * 3
    spearman = agree.spearman.dropna()
    assert len(spearman) > 0, "every Spearman correlation is NaN"
    assert spearman.between(-1, 1).all()
    sweep = pd.read_csv(out / "timestep_sweep.csv")
    assert list(sweep.timestep_s) == [0.05, *study.SWEEP_TIMESTEPS]
    summary = (out / "summary.md").read_text()
    assert "Spearman" in summary and not re.search(r"\bnan\b", summary)
    assert (out / "fidelity.png").read_bytes().startswith(b"\x89PNG")
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["budget"] == "smoke" and cfg["fidelities"]["reference"] == "wheeled"
    assert cfg["collision_rule"] == TaskConfig().collision_rule  # its episodes' task: the library's
    before = {p.name: p.stat().st_mtime_ns for p in (out / "parts").iterdir()}
    assert study.main(argv) == 0  # resumes: every part is reused, none rewritten
    assert {p.name: p.stat().st_mtime_ns for p in (out / "parts").iterdir()} == before
