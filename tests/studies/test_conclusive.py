"""studies/conclusive.py (docs/decisions.md D12): a smoke run writes every table, the figure and a summary
whose
claims are computed with paired statistics; a rerun reuses the runs and the test episodes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.common import load_study

from mkalpha_mj.evaluate.unseen import unseen_seeds
from mkalpha_mj.evolve.controllers.run import load_config
from studies import claims
from studies import conclusive_comparisons as paired
from studies import conclusive_plan as plan
from studies import conclusive_tables as tables
from studies.conclusive_ceiling import START_METHODS


def test_conclusive_study_smoke(tmp_path: Path) -> None:
    study = load_study("conclusive")
    out = tmp_path / "c"
    argv = ["--budget", "smoke", "--out", str(out), "--backend", "serial", "--ceiling-seeds", "1"]
    assert study.main(argv) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["budget"] == "smoke" and cfg["fidelity"] == "planar"
    assert [c["key"] for c in cfg["claims"]] == list(paired.CLAIM_KEYS)
    assert all(c["primary_metric"] for c in cfg["claims"])
    run_rule = load_config(out / "runs" / "smoke" / "gp_paper_ga" / "seed_0")[0].scene.task.collision_rule
    assert cfg["collision_rule"] == run_rule and list(cfg)[3:5] == ["seeds", "collision_rule"]
    final = pd.read_csv(out / "final.csv")
    assert len(final) == 2 * len(plan.RUN_ARMS)
    # the `_strong` arms run our search (docs/decisions.md D12.4), the rest Table 3's
    for arm in plan.RUN_ARMS:
        run_cfg = json.loads((out / "runs" / "smoke" / arm / "seed_0" / "config.json").read_text())["config"]
        strong = arm.endswith("_strong")
        assert run_cfg.get("search", "paper") == plan.search_of(arm) == ("strong" if strong else "paper")
        assert run_cfg.get("unique_tables", False) == strong
        if run_cfg["kind"] == "gp":
            assert run_cfg["gp"]["population_size"] == (100 if strong else 50)
        resampled = arm.endswith("_resampled")  # our protocol (item 2), the rest the paper's
        assert run_cfg.get("protocol", "paper") == plan.protocol_of(arm)
        assert plan.protocol_of(arm) == ("resampled" if resampled else "paper")
    assert cfg["arm_settings"] == {
        "gp_paper_ga_strong": {"search": "strong", "protocol": "paper"},
        "gp_uniform_strong": {"search": "strong", "protocol": "paper"},
        "gp_paper_ga_resampled": {"search": "paper", "protocol": "resampled"},
    }
    resampled_hist = pd.read_csv(out / "runs" / "smoke" / "gp_paper_ga_resampled" / "seed_0" / "history.csv")
    assert resampled_hist["validation_fitness"].notna().any()  # the best is chosen on validation episodes
    validated = final.set_index("arm")["validation_fitness"].notna()
    assert validated.to_dict() == {arm: arm.endswith("_resampled") for arm in final["arm"]}
    assert final[["test_fitness", "wheeled_fitness", "test_forward_area_cells"]].notna().all().all()
    assert (final["test_forward_area_cells"] <= final["test_area_cells"] + 1e-9).all()
    test = pd.read_csv(out / "test.csv", dtype={"budget": str})
    assert set(test["fidelity"]) == {"planar", "wheeled"}
    assert test.groupby(tables.KEY).size().eq(4).all()  # 4 unseen episodes per controller at smoke
    # the file is the test cache: episode seeds exact integers, metrics at full precision
    assert test["episode_seed"].dtype == np.int64
    assert list(test["episode_seed"]) == [unseen_seeds(0, 4)[r] for r in test["run"]]
    comps = pd.read_csv(out / "comparisons.csv")
    prim = comps[comps["role"] == "primary"]
    assert list(prim["claim"]) == list(paired.SCALE_CLAIM_KEYS)
    assert set(comps["verdict"]) <= {"agrees", "disagrees", "inconclusive"}
    sweep = pd.read_csv(out / "collision_weight.csv")
    assert sorted(set(sweep["collision_weight"])) == [5, 10, 20, 40]
    # at the evolution's own weight (10) the sweep is the primary comparison itself
    at10 = sweep[sweep["collision_weight"] == 10].set_index("claim")["difference"]
    assert (at10 - prim.set_index("claim")["difference"]).abs().max() < 1e-6
    cells = pd.read_csv(out / "cell_size.csv")
    assert sorted(set(cells["cell_cm"])) == [1, 2, 4]
    ceiling = pd.read_csv(out / "ceiling.csv")
    assert set(ceiling["gp_arm"]) == {"gp_paper_ga", "gp_uniform", "gp_our_ga"}
    assert (ceiling["climb_train_fitness"] >= ceiling["gp_train_fitness"] - 1e-9).all()
    methods = pd.read_csv(out / "ceiling_methods.csv")  # each method's gap to the best table found
    assert {"GP best", "NN best", "hand rule"} <= set(methods["method"]) <= set(START_METHODS)
    assert set(methods[methods["method"] == "NN best"]["gp_arm"]) == {"gp_paper_ga"}  # NN on its layout
    assert (methods["train_gap"] >= -1e-9).all() and (
        methods["climbed_train_fitness"] <= methods["best_train_fitness"] + 1e-9
    ).all()
    gp_rows = methods[methods["method"] == "GP best"].set_index(["gp_arm", "seed"])
    assert (gp_rows["test_gap"] - ceiling.set_index(["gp_arm", "seed"])["test_gap"]).abs().max() < 1e-6
    assert methods[methods["method"] == "random table"]["start_test_fitness"].isna().all()
    assert methods[methods["method"] == "hand rule"]["start_test_fitness"].notna().all()
    ga = pd.read_csv(out / "ga_alignment.csv", dtype={"optimum": str, "ga_best": str})
    assert set(ga["region_start_deg"]) == {-22.5, 0.0}
    summary = (out / "summary.md").read_text()
    assert "Primary metrics" in summary and "verdict" in summary
    assert "Not computed" not in summary  # every arm ran: every claim is compared
    assert not re.search(r"\bnan\b", summary)
    assert (out / "conclusive.png").read_bytes().startswith(b"\x89PNG")
    _check_held_out(out, final, prim, summary, cfg)
    before = (out / "test.csv").stat().st_mtime_ns
    runs_before = {p: p.stat().st_mtime_ns for p in (out / "runs").rglob("history.csv")}
    assert study.main(argv) == 0  # everything reused: the same test rows, no run rewritten
    assert {p: p.stat().st_mtime_ns for p in (out / "runs").rglob("history.csv")} == runs_before
    pd.testing.assert_frame_equal(pd.read_csv(out / "test.csv", dtype={"budget": str}), test)
    assert (out / "test.csv").stat().st_mtime_ns >= before
    held = pd.read_csv(out / "held_out.csv", dtype={"budget": str, "table": str})
    assert study.main([*argv, "--held-out-mazes", "0"]) == 0  # held-out mazes off: no section, no rows
    assert "## Held-out mazes" not in (out / "summary.md").read_text()
    behaviour = pd.read_csv(out / "behaviour.csv")
    assert set(behaviour["test_set"]) == {"training_maze"}
    pd.testing.assert_frame_equal(
        pd.read_csv(out / "held_out.csv", dtype={"budget": str, "table": str}), held
    )


def _check_held_out(
    out: Path, final: pd.DataFrame, prim: pd.DataFrame, summary: str, cfg: dict[str, object]
) -> None:
    """The smoke run's held-out mazes (2 mazes x 2 episodes at smoke) and behaviour tables."""
    from mkalpha_mj.sim.behaviour import DESCRIPTOR_COLUMNS, LABELS
    from mkalpha_mj.world.seeding import HELD_OUT_FLOOR, held_out_arena_seeds

    held = pd.read_csv(out / "held_out.csv", dtype={"budget": str, "table": str})
    assert len(held) == 2 * len(final)  # every final best in each of 2 held-out mazes
    assert list(dict.fromkeys(held["arena_seed"])) == list(held_out_arena_seeds(0, 2))
    assert cfg["held_out_arena_seeds"] == list(held_out_arena_seeds(0, 2))
    assert (held["arena_seed"] >= HELD_OUT_FLOOR).all() and (held["episodes"] == 2).all()
    assert held[["fitness", *DESCRIPTOR_COLUMNS]].notna().all().all()
    assert set(held["label"]) <= set(LABELS)
    behaviour = pd.read_csv(out / "behaviour.csv", dtype={"budget": str})
    assert behaviour.groupby("test_set").size().to_dict() == {
        "held_out_mazes": len(final),
        "training_maze": len(final),
    }
    train = behaviour[behaviour["test_set"] == "training_maze"].set_index(["arm", "seed"])
    # the training maze's row is the same unseen episodes as test.csv: the same fitness (final.csv: 6 digits)
    assert (train["fitness"] - final.set_index(["arm", "seed"])["test_fitness"]).abs().max() < 1e-4
    assert (
        train["contact_share"] - final.set_index(["arm", "seed"])["test_contact_share"]
    ).abs().max() < 1e-5
    ho = behaviour[behaviour["test_set"] == "held_out_mazes"].set_index(["arm", "seed"])
    assert (ho["fitness"] - held.groupby(["arm", "seed"])["fitness"].mean()).abs().max() < 1e-9
    comps = pd.read_csv(out / "comparisons_held_out.csv")
    assert list(comps.columns[:5]) == ["budget", "claim", "metric", "role", "test_set"]
    p = comps[comps["role"] == "primary"]
    assert set(p["test_set"]) == {"training_maze", "held_out_mazes"}
    assert list(p[p["test_set"] == "held_out_mazes"]["claim"]) == list(paired.SCALE_CLAIM_KEYS)
    same = p[p["test_set"] == "training_maze"].set_index("claim")["difference"]
    assert (same - prim.set_index("claim")["difference"]).abs().max() < 1e-6  # = comparisons.csv's
    assert "## Held-out mazes" in summary
    assert "in mazes never trained in" in summary and "| `layout_scale` | n = 2 |" in summary
    assert "bests' behaviour, training maze (a; b)" in summary
    row = next(ln for ln in summary.splitlines() if ln.startswith("| layout_scale | test_fitness |"))
    assert re.search(r"`gp_paper_ga` [a-z-]+ \d/2.*; contact \d\.\d\d; `gp_uniform` ", row), row


def test_held_out_frame_scores_the_episodes_of_score_held_out(tmp_path: Path) -> None:
    """The study scores many bests per maze at once; each best's rows are those of the library's
    :func:`mkalpha_mj.evaluate.unseen.score_held_out` for it alone (the same mazes and episodes), and a
    rerun reuses them."""
    from types import SimpleNamespace

    from mkalpha_mj.controllers.reference import reference_tables
    from mkalpha_mj.evaluate.unseen import score_held_out
    from studies.common.runs import ARMS
    from studies.conclusive_held_out import held_out_frame

    job = plan.Job("gp_paper_ga", "smoke", 0)
    config = job.config()
    recs = [
        SimpleNamespace(
            arm=arm,
            seed=0,
            config=config,
            controller=SimpleNamespace(table=reference_tables(ARMS["paper_ga"])[name][0]),
        )
        for arm, name in (("a", "hand_reactive"), ("b", "always_forward"))
    ]
    held = held_out_frame(recs, tmp_path, 2, 3, 5, "serial", None)  # type: ignore[arg-type]
    assert len(held) == 4 and list(held["arm"]) == ["a", "a", "b", "b"]
    for r in recs:
        lib = score_held_out(r.controller.table, config.scene, 5, 2, 3).groupby("maze")["fitness"].mean()
        ours = held[held["arm"] == r.arm].set_index("maze")["fitness"]
        assert np.allclose(ours.to_numpy(), lib.to_numpy())
    assert held["fitness"].nunique() > 1
    cached = pd.read_csv(tmp_path / "held_out.csv", dtype={"budget": str, "table": str})
    cached.loc[0, "fitness"] = -12345.0
    cached.to_csv(tmp_path / "held_out.csv", index=False)
    again = held_out_frame(recs, tmp_path, 2, 3, 5, "serial", None)  # type: ignore[arg-type]
    assert again["fitness"].iloc[0] == -12345.0  # reused from the file, not simulated again


def test_conclusive_wheeled_evolved_smoke(tmp_path: Path) -> None:
    """``--fidelity wheeled``: the runs evolve in the wheeled model (``<out>/runs_wheeled``), the primary
    metric is wheeled test fitness and the planar one is the re-score, with the same claims; a claim
    whose arms did not run (``--arms``) is listed as not computed, never given a verdict."""
    study = load_study("conclusive")
    out = tmp_path / "w"
    argv = ["--budget", "smoke", "--fidelity", "wheeled", "--out", str(out), "--backend", "serial"]
    argv += ["--arms", "gp_paper_ga", "gp_uniform"]
    assert study.main(argv) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["fidelity"] == "wheeled" and cfg["rescored_in"] == "planar"
    assert all("wheeled fidelity" in c["primary_metric"] for c in cfg["claims"])
    run_cfg = json.loads(next((out / "runs_wheeled").rglob("config.json")).read_text())
    assert run_cfg.get("fidelity", "wheeled") == "wheeled" or run_cfg["scene"]["fidelity"] == "wheeled"
    final = pd.read_csv(out / "final.csv")
    assert final[["test_fitness", "planar_fitness"]].notna().all().all()
    assert "wheeled_fitness" not in final
    test = pd.read_csv(out / "test.csv", dtype={"budget": str})
    best = test[test["name"] == "best"]
    means = best.groupby(["arm", "seed", "fidelity"])["fitness"].mean().unstack("fidelity")
    merged = final.set_index(["arm", "seed"])
    assert (means["wheeled"] - merged["test_fitness"]).abs().max() < 1e-6  # primary: wheeled test episodes
    assert (means["planar"] - merged["planar_fitness"]).abs().max() < 1e-6
    comps = pd.read_csv(out / "comparisons.csv")
    assert "planar_fitness" in set(comps["metric"]) and set(comps["claim"]) == {"layout_scale"}
    assert (out / "ceiling.csv").read_text().strip() == ""  # no climbs by default when wheeled
    summary = (out / "summary.md").read_text()
    assert (
        "evolves in the **wheeled** fidelity" in summary and "Wheeled training, planar re-scoring" in summary
    )
    assert "Not computed at budget `smoke`" in summary and "`gp_vs_nn_scale`" in summary
    assert not re.search(r"\bnan\b", summary)


def test_conclusive_runs_can_be_split_by_seed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--phase runs --arms A --seed-list S``: only those jobs run (two runners on one arm share the
    machine); ``--seed-list`` without ``--phase runs`` is refused in one line (an analysis of some
    seeds would look like the whole study); ``--phase status`` reports what is finished and left."""
    study = load_study("conclusive")
    out = tmp_path / "s"
    argv = ["--budget", "smoke", "--out", str(out), "--backend", "serial", "--arms", "gp_uniform"]
    assert study.main([*argv, "--phase", "runs", "--seed-list", "1"]) == 0
    done = sorted(p.parent.name for p in (out / "runs").rglob("best_controller.json"))
    assert done == ["seed_1"]
    capsys.readouterr()
    assert study.main([*argv, "--phase", "status"]) == 0  # reads the run folders, runs nothing
    status = capsys.readouterr().out.splitlines()
    row = next(line for line in status if line.startswith("smoke   gp_uniform "))
    assert row.split()[2:5] == ["1", "of", "2"] and row.split()[-2] != "?"  # seed 1's CPU time, measured
    assert status[-1].startswith("CPU hours left: ")
    assert sorted(p.parent.name for p in (out / "runs").rglob("best_controller.json")) == ["seed_1"]
    with pytest.raises(ValueError, match="--seed-list selects runs only"):
        study.main([*argv, "--seed-list", "1"])


def test_paper_budget_plan_and_claims() -> None:
    """The paper's 1000 GE (docs/decisions.md D12.7): 3 seeds of the four paper-search arms only, and its
    claims are judged on the paper-budget rows alone, the same number in the study and the report."""
    jobs = plan.plan(plan.PLAN)
    paper = [j for j in jobs if j.budget == "paper"]
    assert {j.arm for j in paper} == {"gp_paper_ga", "gp_uniform", "nn_paper_ga", "gp_our_ga"}
    assert len(paper) == 4 * plan.PLAN["paper"]
    assert {j.arm for j in jobs if j.budget == "scale"} == set(plan.RUN_ARMS)
    assert [c.key for c in paired.study_claims("paper")] == list(paired.PAPER_CLAIM_KEYS)
    assert [c.key for c in paired.study_claims("smoke")] == list(paired.SCALE_CLAIM_KEYS)
    assert all(c.budget == "paper" for c in paired.study_claims("paper"))
    rng = np.random.default_rng(0)
    rows = [
        {"arm": arm, "budget": budget, "seed": seed}
        for budget, seeds in (("scale", 4), ("paper", 3))
        for arm in plan.RUN_ARMS
        for seed in range(seeds)
    ]
    final = pd.DataFrame(rows)
    for col in ["test_fitness", *(c for c, _, _ in paired.secondary())]:
        final[col] = rng.normal(100, 10, len(final))
    final.loc[final["budget"] == "paper", "test_fitness"] += 1000  # a scale row in a paper claim shows
    paper_comps = paired.comparisons(final, "paper")
    assert [k for k, _, role, _ in paper_comps if role == "primary"] == list(paired.PAPER_CLAIM_KEYS)
    for key, _, role, comp in paper_comps:
        if role != "primary":
            continue
        claim = next(c for c in paired.study_claims("paper") if c.key == key)
        want = final[(final["budget"] == "paper") & (final["arm"] == claim.a)].sort_values("seed")
        assert comp.n_a == 3 and comp.mean_a == pytest.approx(want["test_fitness"].mean())
        again = claims.evaluate_claim(claim, Path("."), final)  # the report's reading of final.csv
        assert again is not None and again.difference == pytest.approx(comp.difference)
    scale = [k for k, _, role, _ in paired.comparisons(final, "scale") if role == "primary"]
    assert scale == list(paired.SCALE_CLAIM_KEYS)


def test_budgets_part_pairs_each_paper_run_with_its_scale_run() -> None:
    """The summary's 200 GE against 1000 GE table: one row per paper-budget run that has its seed's
    scale run, with the change in test fitness and whether the best table is the same."""
    from studies.conclusive_parts import budgets_part

    final = pd.DataFrame(
        [
            {
                "arm": "gp_paper_ga",
                "seed": 0,
                "budget": "scale",
                "train_fitness": 175.8,
                "test_fitness": 148.6,
                "table": "0101",
            },
            {
                "arm": "gp_paper_ga",
                "seed": 0,
                "budget": "paper",
                "train_fitness": 175.8,
                "test_fitness": 148.6,
                "table": "0101",
            },
            {
                "arm": "gp_uniform",
                "seed": 0,
                "budget": "scale",
                "train_fitness": 162.0,
                "test_fitness": 104.3,
                "table": "0111",
            },
            {
                "arm": "gp_uniform",
                "seed": 0,
                "budget": "paper",
                "train_fitness": 170.0,
                "test_fitness": 110.3,
                "table": "0011",
            },
            {
                "arm": "gp_uniform",
                "seed": 1,
                "budget": "paper",
                "train_fitness": 150.0,
                "test_fitness": 90.0,
                "table": "0011",
            },
        ]
    )
    lines = budgets_part(final)
    rows = [line for line in lines if line.startswith("| gp_")]
    assert rows == [
        "| gp_paper_ga | 0 | 175.8 | 175.8 | 148.6 | 148.6 | 0.0 | yes |",
        "| gp_uniform | 0 | 162.0 | 170.0 | 104.3 | 110.3 | 6.0 | no |",
    ]  # seed 1 of gp_uniform has no scale run: no row
    assert budgets_part(final[final["budget"] == "scale"]) == []


def test_few_pairs_note_states_the_chance_of_a_verdict_with_no_effect() -> None:
    """At 3 pairs, all differences share a sign a quarter of the time with no effect, and then the
    paired percentile interval excludes 0: the summary says so beside such claims, never at 10 pairs,
    and the verdict, taken from the wider t interval below 6 pairs (docs/collision-rule.md,
    "Small-n verdicts"), gives a verdict with no effect about 5% of the time, not a quarter."""
    from mkalpha_mj.analysis import stats
    from mkalpha_mj.analysis.comparisons import compare
    from studies.conclusive_summary import _few_pairs_note

    three = compare([3.0, 2.0, 5.0], [1.0, 1.5, 1.0], paired=True, direction="greater")
    assert three.ci.low is not None and three.ci.low > 0  # the bootstrap alone would agree
    assert three.verdict == "inconclusive" and three.verdict_from == "t"
    note = " ".join(_few_pairs_note([three]))
    assert "n = 3: 1 in 4" in note and "wider" in note
    ten = compare(list(range(10)), [v - 1.0 for v in range(10)], paired=True, direction="greater")
    assert _few_pairs_note([ten]) == []
    rng = np.random.default_rng(1)  # the bound, measured: no effect, 3 pairs
    null = [
        compare(rng.normal(size=3), rng.normal(size=3), paired=True, direction="greater", resamples=500)
        for _ in range(400)
    ]
    boot_only = [stats.verdict(c.ci, "greater") for c in null]
    assert sum(v != "inconclusive" for v in boot_only) / len(null) >= 0.2
    assert sum(c.verdict != "inconclusive" for c in null) / len(null) <= 0.1
