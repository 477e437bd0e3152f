"""studies/planar_walls.py (docs/decisions.md D12): a smoke run over two layouts' committed bests writes the
primitive, the evolved-controller table, the contact split, the figure and a summary."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pandas as pd
from helpers.common import STUDIES, load_study

from mkalpha_mj.world.config import TaskConfig


def test_planar_walls_study_smoke(tmp_path: Path) -> None:
    study = load_study("planar_walls")
    runs = tmp_path / "runs"
    for arm in ("gp_paper_ga", "gp_uniform"):
        for seed in (0, 1):
            src = STUDIES.parent / "logs/conclusive/runs/scale" / arm / f"seed_{seed}"
            src = src / "best_controller.json"
            dst = runs / "scale" / arm / f"seed_{seed}"
            dst.mkdir(parents=True)
            shutil.copy(src, dst)
    climb = runs / "climb_quick" / "gp_paper_ga" / "seed_0"  # a ceiling climb is not an evolved best
    climb.mkdir(parents=True)
    shutil.copy(
        STUDIES.parent / "logs/conclusive/runs/climb_quick/gp_paper_ga/seed_0/best_controller.json", climb
    )
    out = tmp_path / "w"
    assert study.main(["--budget", "smoke", "--runs", str(runs), "--out", str(out), "--workers", "1"]) == 0
    slides = pd.read_csv(out / "wall_slide.csv")
    assert set(slides["fidelity"]) == {"wheeled", "planar"}
    assert len(slides) == 2 * 3  # two angles, wheeled and two dampings
    evolved = pd.read_csv(out / "evolved.csv")
    assert len(evolved) == 4 and evolved["wheeled_fitness"].notna().all()
    assert set(evolved["budget"]) == {"scale"}
    cfg = json.loads((out / "config.json").read_text())
    chosen = cfg["chosen_lateral_damping"]
    assert cfg["collision_rule"] == TaskConfig().collision_rule  # the scored scenes' default task
    assert chosen in (0.0, 150.0)
    motion = pd.read_csv(out / "contact_motion.csv")
    assert set(motion["command"]) <= {"forward", "turn_right", "turn_left", "backward"}
    assert (motion["decisions"] > 0).all()
    summary = (out / "summary.md").read_text()
    assert "wall-slide primitive" in summary and not re.search(r"\bnan\b", summary)
    assert (out / "walls.png").read_bytes().startswith(b"\x89PNG")
