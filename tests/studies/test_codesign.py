"""studies/codesign_landscape.py (docs/decisions.md D13): a smoke run writes the landscape, and a killed run
resumes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
from helpers.common import load_study

from mkalpha_mj.evolve.controllers.run import load_config


def test_codesign_landscape_smoke_and_resume(tmp_path: Path) -> None:
    """--budget smoke: layouts.csv has one row per layout with formula (1) under every variant,
    screened and held-out fitness and a rank; compare.csv holds both arms; the figures and a summary
    without NaN are written. A study cut mid-screening (its journal truncated, a half-written line
    at the end) continues where it stopped: the layouts already done are not redone, and the
    results are those of the uninterrupted run. The future-work variants (--failures: every sensor
    stuck at 0 and at 1 for the top layouts; --sensor-counts: other counts screened) write their
    tables and summary sections, as does --analog (thresholds searched against a digital control
    at equal evaluations)."""
    study = load_study("codesign_landscape")
    out = tmp_path / "land"
    argv = ["--budget", "smoke", "--out", str(out), "--backend", "serial"]
    assert study.main(argv) == 0
    frame = pd.read_csv(
        out / "layouts.csv", dtype={"genome": str, "refined_table": str, "screened_table": str}
    )
    n = study.BUDGETS["smoke"]["layouts"]
    assert len(frame) == n and frame["genome"].str.count("1").eq(4).all()
    for variant in ("literal", "fixed_count", "sensor_cost", "redundancy"):
        assert frame[f"formula_{variant}"].notna().all()
    assert list(frame["rank"]) == list(
        frame["screened_heldout"].rank(ascending=False, method="min").astype(int)
    )
    refined = frame.dropna(subset=["refined_heldout"])
    assert len(refined) >= study.BUDGETS["smoke"]["top_k"] + study.BUDGETS["smoke"]["sample"]
    assert frame["selected"].sum() == study.BUDGETS["smoke"]["top_k"]
    assert frame["sampled"].sum() == study.BUDGETS["smoke"]["sample"]
    assert (refined["refined_table"].str.len() == 16).all() and (
        frame["screened_table"].str.len() == 16
    ).all()
    assert refined["wheeled_heldout"].notna().sum() >= study.BUDGETS["smoke"]["wheeled_top"]
    journal_phases = [
        json.loads(x)["phase"] for x in (out / "work" / "journal.jsonl").read_text().splitlines()
    ]
    assert {"screen", "refine", "wheeled", "confirm_planar", "confirm_wheeled", "compare"} <= set(
        journal_phases
    )
    compare = pd.read_csv(out / "compare.csv")
    assert set(compare["arm"]) == {"sequential", "codesign", "codesign_table"}
    for name in ("ranked", "slots_polar", "screen_vs_refined"):
        assert (out / f"{name}.png").read_bytes().startswith(b"\x89PNG")
    summary = (out / "summary.md").read_text()
    assert "Spearman" in summary and "rank" in summary and not re.search(r"\bnan\b", summary)
    assert "confirmation" in summary and "verdict" in summary and "## Cost" in summary
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["study_budget"] == "smoke" and cfg["fidelity"] == "planar"
    sequential, _ = load_config(out / "work" / "runs" / "sequential" / "seed_0")  # the rule of its runs
    assert cfg["collision_rule"] == sequential.scene.task.collision_rule == "onset"

    journal = out / "work" / "journal.jsonl"
    lines = journal.read_text().splitlines(keepends=True)
    screened = [json.loads(x) for x in lines if json.loads(x)["phase"] == "screen"]
    keep = lines[:3]
    journal.write_text("".join(keep) + lines[3][: len(lines[3]) // 2])  # killed mid-write
    before = pd.read_csv(out / "layouts.csv", dtype=str).drop(columns=["screen_wall_s"])
    (out / "layouts.csv").unlink()
    # the resumed invocation also runs the future-work variants (their phases are new journal work)
    variants = ["--failures", "--robustness", "--motion", "--analog", "--sensor-counts", "1,2,4,5"]
    assert study.main([*argv, *variants]) == 0
    after = pd.read_csv(out / "layouts.csv", dtype=str)
    kept = {json.loads(x)["layout"]: json.loads(x)["wall_s"] for x in keep}
    walls = dict(zip(after["genome"], after["screen_wall_s"].astype(float), strict=True))
    for genome, wall in kept.items():
        assert abs(walls[genome] - wall) < 1e-3, "a finished layout was screened again"
    pd.testing.assert_frame_equal(after.drop(columns=["screen_wall_s"]), before)
    assert len(screened) >= n
    fail = pd.read_csv(out / "failures.csv", dtype={"genome": str})
    assert set(fail["stuck_at"]) == {0, 1} and (fail.groupby("genome").size() == 8).all()
    counts = pd.read_csv(out / "counts.csv", dtype={"best_genome": str})
    assert list(counts["sensors"]) == [1, 2, 4, 5]
    assert (counts["best_genome"].str.count("1") == counts["sensors"]).all()
    robust = pd.read_csv(out / "robustness.csv", dtype={"layout": str})
    assert set(robust["setting"]) == set(study.ROBUSTNESS)
    assert (
        robust.groupby("layout")["default"].sum() == len(study.ROBUSTNESS)
    ).all()  # scored once, listed 4x
    one = robust[robust["default"]].groupby("layout")["fitness"].nunique()
    assert (one == 1).all()
    assert robust.groupby(["layout", "setting"])["fitness"].nunique().max() > 1  # the settings matter
    motion = pd.read_csv(out / "motion.csv", dtype={"layout": str, "table": str})
    assert len(motion) == motion["layout"].nunique() * len(study.MOTION_STEPS_M) * len(study.MOTION_TURNS_DEG)
    analog = pd.read_csv(out / "analog.csv", dtype={"layout": str, "thresholds_cm": str})
    assert (analog.groupby("layout")["arm"].apply(set) == {"analog", "digital"}).all()
    assert analog.groupby("layout")["evaluations"].nunique().eq(1).all()  # equal budgets
    digital = analog[analog["arm"] == "digital"]
    assert (digital["thresholds_cm"] == "10 10 10 10").all()
    grid = {f"{100 * t:g}" for t in study.ANALOG_THRESHOLDS_M}
    assert all(set(t.split()) <= grid for t in analog["thresholds_cm"])
    summary = (out / "summary.md").read_text()
    assert "Robustness sweep" in summary and "Evolved motion" in summary and "Analog sensors" in summary
    assert "command table" in summary
    assert (
        "stuck at 0 or at 1" in summary and "extra sensor" in summary and not re.search(r"\bnan\b", summary)
    )
