"""studies/fidelity_evolved.py: the fast model validated on bests evolved in each fidelity."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from helpers.common import load_study
from scipy.stats import spearmanr


def _scores(planar: list[float], wheeled: list[float], evolved: str) -> list[dict]:
    """Hand-built score rows: bests of seeds 0.. of paper_ga then uniform (half each)."""
    half = len(planar) // 2
    rows = []
    for k, (p, w) in enumerate(zip(planar, wheeled, strict=True)):
        arm, seed = ("paper_ga", k) if k < half else ("uniform", k - half)
        for scored, f in (("planar", p), ("wheeled", w)):
            rows.append(
                {
                    "evolved": evolved,
                    "arm": arm,
                    "seed": seed,
                    "scored": scored,
                    "fitness": f,
                    "label": "avoider",
                }
            )
    return rows


def test_agreement_and_layout_cells_by_hand() -> None:
    """Invariant: Spearman over the bests, mean |gap| and its share of the mean |wheeled| are the
    hand-computed figures; each {evolved} x {scored} cell judges paper_ga > uniform paired by seed,
    and ``same_verdict`` compares it with the evolution model's own cell."""
    study = load_study("fidelity_evolved")
    planar = [110.0, 120.0, 130.0, 60.0, 70.0, 80.0]
    wheeled = [100.0, 125.0, 120.0, 50.0, 90.0, 70.0]
    rows = _scores(planar, wheeled, "planar") + _scores(wheeled, wheeled, "wheeled")
    scores = pd.DataFrame(rows)
    agree = study.agreement(scores).set_index("evolved")
    gaps = [abs(p - w) for p, w in zip(planar, wheeled, strict=True)]
    assert agree.loc["planar", "mean_abs_gap"] == pytest.approx(sum(gaps) / 6)
    assert agree.loc["planar", "mean_rel_gap"] == pytest.approx(sum(gaps) / sum(wheeled))
    assert agree.loc["planar", "spearman"] == pytest.approx(spearmanr(planar, wheeled).statistic)
    assert agree.loc["wheeled", "mean_abs_gap"] == 0 and agree.loc["wheeled", "meets_targets"]
    assert not agree.loc["planar", "meets_targets"]
    cells = study.layout_cells(scores)
    assert len(cells) == 4 and (cells["n"] == 3).all()
    own = cells[(cells.evolved == "planar") & (cells.scored == "planar")].iloc[0]
    assert own.difference == pytest.approx(50.0) and own.verdict == "agrees"  # 50, 50, 50: t [50, 50]
    assert cells["same_verdict"].all()


def test_fidelity_evolved_smoke(tmp_path: Path) -> None:
    """--budget smoke: 2 seeds x 2 layouts evolved in each fidelity under the study's rule, every
    best scored in both fidelities (scores.csv: 16 rows with descriptors and labels), the agreement
    and layout tables recomputed from scores.csv, and a rerun reuses the runs."""
    study = load_study("fidelity_evolved")
    out = tmp_path / "fe"
    argv = ["--budget", "smoke", "--out", str(out), "--backend", "serial"]
    assert study.main(argv) == 0
    scores = pd.read_csv(out / "scores.csv", dtype={"table": str})
    assert len(scores) == 2 * 2 * 2 * 2 and set(scores.collision_rule) == {"blocked"}
    assert {"contact_share", "blocked_share", "label"} <= set(scores.columns)
    run = json.loads((out / "runs" / "planar" / "smoke" / "uniform" / "seed_1" / "config.json").read_text())
    assert run["config"]["scene"]["task"]["collision_rule"] == "blocked"
    assert run["config"]["scene"]["fidelity"] == "planar"
    cfg = json.loads((out / "config.json").read_text())  # the rule its runs' config.json name
    assert list(cfg)[3:5] == ["seeds", "collision_rule"] and list(cfg).count("collision_rule") == 1
    assert cfg["collision_rule"] == run["config"]["scene"]["task"]["collision_rule"] == "blocked"
    agree = pd.read_csv(out / "agreement.csv")
    pd.testing.assert_frame_equal(agree, study.agreement(scores), check_dtype=False, atol=1e-4)
    cells = pd.read_csv(out / "layout.csv")
    assert len(cells) == 4 and set(cells.verdict) <= {"agrees", "disagrees", "inconclusive"}
    assert (cells.verdict_from == "t").all()  # n = 2 < 6: the wider interval decides
    summary = (out / "summary.md").read_text()
    assert "The layout claim in each cell" in summary and "blocked" in summary
    before = (out / "scores.csv").read_bytes()
    assert study.main(argv) == 0
    assert (out / "scores.csv").read_bytes() == before
