"""studies/rerun_blocked.py (docs/rerun.md): the conclusive study re-run under the blocked collision rule. Its
plan (arms, budgets, independent paper seeds, pairing, order), a smoke run end to end, the onset
re-score against an independent evaluation, its status and its claims in the report."""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest
from helpers.common import load_study

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evaluate.rollout import score_unseen
from mkalpha_mj.world.config import STUDY_COLLISION_RULE
from studies import claims
from studies import conclusive_plan as cplan
from studies import rerun_plan as plan
from studies.registry import SPECS

SMOKE = ["--budget", "smoke", "--backend", "serial", "--fidelity", "planar", "--test-episodes", "2"]
SMOKE += ["--held-out-mazes", "1", "--held-out-episodes", "1"]
"""The smoke run, sized down: planar evolution (a fifth of a wheeled run's time), 2 test episodes, one
held-out maze of one episode."""


def test_rerun_plan_arms_seeds_order_and_runs() -> None:
    """Four arms at both budgets; the paper budget's seeds are its own (none a scale seed), every seed
    of a budget runs every arm (pairs); the layout claim's pairs go first, seed by seed; each run counts
    the study's rule and evolves in the default fidelity, wheeled."""
    jobs = plan.RERUN.plan()
    assert plan.EVOLVE_FIDELITY == "wheeled" and plan.RERUN.fidelity == plan.EVOLVE_FIDELITY
    assert plan.RERUN.rule == STUDY_COLLISION_RULE == "blocked" and plan.RERUN.rescore_rules == ("onset",)
    by_budget = {b: [j for j in jobs if j.budget == b] for b in ("scale", "paper")}
    assert [j.budget for j in jobs] == ["scale"] * 40 + ["paper"] * 12  # 200 GE first
    seeds = {b: sorted({j.seed for j in js}) for b, js in by_budget.items()}
    assert seeds == {"scale": list(range(10)), "paper": [100, 101, 102]}
    assert not set(seeds["scale"]) & set(seeds["paper"])  # no paper run continues a scale run
    for b, js in by_budget.items():
        assert {j.arm for j in js} == set(plan.ARMS)
        for s in seeds[b]:  # pairing: every arm has every seed of its budget
            assert sorted(j.arm for j in js if j.seed == s) == sorted(plan.ARMS)
        order = [(j.arm, j.seed) for j in js]
        n = len(seeds[b])
        layout = [(a, s) for s in seeds[b] for a in ("gp_paper_ga", "gp_uniform")]
        assert order[: 2 * n] == layout  # whole pairs of the paper's layout claim first
        assert order[2 * n : 3 * n] == [("nn_paper_ga", s) for s in seeds[b]]
        assert order[3 * n :] == [("gp_our_ga", s) for s in seeds[b]]
    for job in (by_budget["scale"][0], by_budget["paper"][-1]):
        config = job.config(plan.RERUN.fidelity, plan.RERUN.rule)
        assert config.scene.task.collision_rule == "blocked" and config.scene.fidelity == "wheeled"
        assert config.evaluations == (10_000 if job.budget == "scale" else 50_000)
        assert config.search == "paper" and config.protocol == "paper"
        conclusive = cplan.Job(job.arm, job.budget, job.seed).config("wheeled")
        assert conclusive.scene.task.collision_rule == "onset"  # the conclusive runs: the code default
        assert replace(config, scene=replace(config.scene, task=conclusive.scene.task)) == conclusive
    assert [j.seed for j in plan.RERUN.plan(smoke=True)][:2] == [0, 0]
    assert SPECS["rerun"].once_committed and SPECS["rerun"].committed_budget == "scale"


def test_rerun_claims_generated_from_conclusive() -> None:
    """Each conclusive claim over two re-run arms appears once more as ``rerun_<key>``: the same arms,
    direction, CSV and budget, its statement and metric naming the blocked rule and the wheeled
    fidelity; the strong-search and protocol claims (arms not re-run) have none."""
    mine = [c for c in claims.claims_of("rerun") if c.source == "final.csv"]
    base = {c.key: c for c in claims.claims_of("conclusive")}
    assert [c.key for c in mine] == [
        "rerun_layout_scale",
        "rerun_our_layout_scale",
        "rerun_gp_vs_nn_scale",
        "rerun_layout_paper",
        "rerun_our_layout_paper",
        "rerun_gp_vs_nn_paper",
    ]
    for c in mine:
        b = base[c.key.removeprefix("rerun_")]
        assert (c.a, c.b, c.direction, c.source, c.budget, c.pairing) == (
            b.a,
            b.b,
            b.direction,
            b.source,
            b.budget,
            b.pairing,
        )
        assert c.text.startswith(b.text) and "`blocked` rule" in c.text
        assert "wheeled fidelity, collisions counted by the `blocked` rule" in c.metric
    keys = [c.key for c in claims.CLAIMS]
    assert keys.index("rerun_layout_scale") == keys.index("gp_vs_nn_paper") + 1  # beside conclusive's
    assert len(set(keys)) == len(keys)


def test_rerun_other_claims_generated_at_both_budgets() -> None:
    """The paper's other claims (Fig. 3a, §8, §7 offline against on-line) appear once more per budget as
    ``rerun_<key>_<budget>`` of the re-run, reading the same columns from their part's folder; the
    conclusive machinery reads none of them from ``final.csv``."""
    from studies.claims_rerun import OTHER_PARTS, rerun_other_claims
    from studies.conclusive_comparisons import study_claims

    others = [c for c in claims.claims_of("rerun") if c.source.split("/")[0] in set(OTHER_PARTS.values())]
    ceiling = [c.key for c in claims.claims_of("rerun") if c.source.startswith("ceiling/")]
    assert ceiling == ["rerun_layout_ceiling", "rerun_our_layout_ceiling"]
    base = {c.key: c for c in claims.CLAIMS if c.key in OTHER_PARTS}
    assert set(base) == set(OTHER_PARTS) and len(others) == 2 * len(OTHER_PARTS)
    for c in others:
        key, budget = c.key.removeprefix("rerun_").rsplit("_", 1)
        b = base[key]
        assert c.budget == budget and c.source == f"{OTHER_PARTS[key]}/{budget}/{b.source}"
        assert (c.a, c.b, c.direction, c.pairing, c.values) == (b.a, b.b, b.direction, b.pairing, b.values)
        assert "`blocked` rule" in c.text and "`blocked` rule" in c.metric
    assert all(c.source == "final.csv" for b in ("scale", "paper") for c in study_claims(b, "rerun"))
    smoke = rerun_other_claims(claims.CLAIMS, ["smoke"])
    assert [c.budget for c in smoke] == ["smoke"] * len(OTHER_PARTS)


@pytest.fixture(scope="module")
def smoke(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One smoke run of the re-run (:data:`SMOKE`), shared by the tests below."""
    out = tmp_path_factory.mktemp("rerun") / "r"
    assert load_study("rerun_blocked").main([*SMOKE, "--out", str(out)]) == 0
    return out


def test_rerun_smoke_end_to_end(smoke: Path) -> None:
    """Every arm and seed runs under the blocked rule; final.csv has the other fidelity's and the onset
    rule's re-scores; the claims are compared on both rules; the held-out mazes and behaviour tables
    are written; the ceiling and GA alignment are left out, and the summary says so."""
    cfg = json.loads((smoke / "config.json").read_text())
    assert cfg["study"] == "rerun" and cfg["budget"] == "smoke" and cfg["fidelity"] == "planar"
    assert cfg["collision_rule"] == "blocked" and cfg["rescored_rules"] == ["onset"]
    assert cfg["planned_seeds"] == {"smoke": [0, 1]}
    assert [c["key"] for c in cfg["claims"]] == [c.key for c in claims.claims_of("rerun")]
    assert all("planar fidelity, collisions counted by" in c["primary_metric"] for c in cfg["claims"])
    assert (smoke / ".study").read_text() == "rerun\n"
    for arm in plan.ARMS:
        for seed in (0, 1):
            run = json.loads(
                (smoke / "runs_planar" / "smoke" / arm / f"seed_{seed}" / "config.json").read_text()
            )
            assert run["config"]["scene"]["task"]["collision_rule"] == "blocked"
    final = pd.read_csv(smoke / "final.csv")
    assert sorted(final["arm"]) == sorted(list(plan.ARMS) * 2)
    cols = ["test_fitness", "wheeled_fitness", "onset_fitness", "onset_collisions"]
    assert final[cols].notna().all().all()
    assert (final["onset_fitness"] != final["test_fitness"]).any()  # the rules count differently
    comps = pd.read_csv(smoke / "comparisons.csv")
    prim = comps[comps["role"] == "primary"]
    assert list(prim["claim"]) == ["rerun_layout_scale", "rerun_our_layout_scale", "rerun_gp_vs_nn_scale"]
    assert {"onset_fitness", "wheeled_fitness"} <= set(comps["metric"])
    held = pd.read_csv(smoke / "comparisons_held_out.csv")
    assert set(held["test_set"]) == {"training_maze", "held_out_mazes"}
    assert len(pd.read_csv(smoke / "held_out.csv")) == len(final)  # one maze per best
    for name in ("ceiling.csv", "ceiling_methods.csv", "ga_alignment.csv"):
        assert not (smoke / name).exists()
    assert (smoke / "rerun.png").read_bytes().startswith(b"\x89PNG")
    text = (smoke / "summary.md").read_text()
    assert text.startswith("# Study: the conclusive runs re-run under the `blocked` collision rule")
    assert "collisions counted by the `blocked` rule" in text and "seeds of their own (100, 101, 102)" in text
    assert "## The `blocked` rule against the `onset` rule" in text
    assert "- `rerun_layout_scale` (`smoke`): `blocked` **" in text
    assert "Left out of this re-run" in text and "region alignment (docs" not in text
    assert "`_strong`" not in text and "`_resampled`" not in text
    assert "python studies/rerun_blocked.py --budget smoke" in text and not re.search(r"\bnan\b", text)


def test_onset_column_is_an_independent_onset_evaluation(smoke: Path) -> None:
    """``onset_fitness`` of one best equals the library's own scoring of that best under the onset rule
    on the same unseen episodes, and ``test_fitness`` the same under the blocked rule."""
    final = pd.read_csv(smoke / "final.csv").set_index(["arm", "seed"])
    run = smoke / "runs_planar" / "smoke" / "gp_paper_ga" / "seed_0"
    from mkalpha_mj.evolve.controllers.run import load_config

    config, _ = load_config(run)
    table = load_controller(run / "best_controller.json").table
    for rule, col in (("onset", "onset_fitness"), ("blocked", "test_fitness")):
        scene = replace(config.scene, task=replace(config.scene.task, collision_rule=rule))
        mine = score_unseen(table, scene, 2, 0)["fitness"].mean()
        assert final.loc[("gp_paper_ga", 0), col] == pytest.approx(mine, abs=1e-4), rule


def test_rerun_status_and_runs_phase(smoke: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--phase status`` prints each budget and arm's runs finished, checkpoints and the CPU hours
    left, running nothing; ``--phase runs`` reuses finished runs and with ``--hours 0`` starts none;
    ``--seed-list`` needs ``--phase runs``."""
    study = load_study("rerun_blocked")
    argv = [*SMOKE, "--out", str(smoke)]
    before = {p: p.stat().st_mtime_ns for p in smoke.rglob("history.csv")}
    capsys.readouterr()
    assert study.main([*argv, "--phase", "status"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"rerun: {smoke / 'runs_planar'}"
    rows = {ln.split()[1]: ln.split() for ln in lines[2:-1]}
    assert set(rows) == set(plan.ARMS) and all(r[2:5] == ["2", "of", "2"] for r in rows.values())
    assert lines[-1].startswith("CPU hours left: 0.0")
    assert study.main([*argv, "--phase", "runs", "--arms", "gp_uniform", "--seed-list", "1"]) == 0
    assert {p: p.stat().st_mtime_ns for p in smoke.rglob("history.csv")} == before  # reused, not rerun
    empty = smoke.parent / "no_runs"
    assert study.main([*argv, "--phase", "runs", "--hours", "0", "--runs", str(empty)]) == 0
    assert not list(empty.rglob("history.csv"))  # --hours 0 starts no run
    with pytest.raises(ValueError, match="--seed-list selects runs only"):
        study.main([*argv, "--seed-list", "1"])


def test_rerun_status_estimates_from_the_conclusive_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """With no run of its own, ``--phase status`` takes the CPU time of the conclusive study's runs in
    the same fidelity (marked ``~``), scaled by evaluations from another budget where it has none."""
    ref = tmp_path / "ref"
    for budget, evals, cpu in (("scale", 10_000, 600.0), ("paper", 50_000, 1200.0)):
        d = ref / budget / "gp_paper_ga" / "seed_0"
        d.mkdir(parents=True)
        (d / "run_info.json").write_text(
            json.dumps({"cpu_s": cpu, "evaluations": evals, "resumed_from": None})
        )
    jobs = [j for j in plan.RERUN.plan() if j.arm in ("gp_paper_ga", "gp_uniform")]
    lines = cplan.progress_lines(jobs, tmp_path / "runs", "wheeled", ref)
    row = {(ln.split()[0], ln.split()[1]): ln.split() for ln in lines[1:-2]}
    assert row[("scale", "gp_paper_ga")][-2:] == ["~10", "1.7"]  # 10 runs x 600 s
    assert row[("paper", "gp_paper_ga")][-2:] == ["~20", "1.0"]  # 3 runs x 1200 s
    assert row[("scale", "gp_uniform")][-2:] == ["?", "?"]
    assert lines[-1].startswith("~: no run here measured in one go")
    assert cplan.progress_lines(jobs, tmp_path / "runs", "wheeled")[-1].startswith("CPU hours left")
    capsys.readouterr()


def test_report_shows_the_rerun_only_once_committed(tmp_path: Path, smoke: Path) -> None:
    """The report leaves the re-run and its claims out while ``logs/rerun/summary.md`` is not committed
    (the committed report is unchanged), and shows them once it is."""
    from studies import report
    from studies.common.committed import CommittedFiles
    from studies.report_claims import computed_claims, reported

    logs = tmp_path / "logs"
    logs.mkdir()
    files = CommittedFiles(logs)
    assert not reported("rerun", logs, files) and reported("conclusive", logs, files)
    assert not any(c.study == "rerun" for c, _ in computed_claims(logs, files))
    text = report.render_report(logs, logs)
    assert "rerun_" not in text and SPECS["rerun"].title not in text
    shutil.copytree(smoke, logs / "rerun", ignore=shutil.ignore_patterns("runs*"))
    files = CommittedFiles(logs)
    assert reported("rerun", logs, files)
    assert [c.key for c, _ in computed_claims(logs, files) if c.study == "rerun"] == [
        c.key for c in claims.claims_of("rerun")
    ]
    text = report.render_report(logs, logs)
    assert SPECS["rerun"].title in text and "`rerun_layout_scale` (`rerun`" in text


def test_rerun_other_claims_parts(smoke: Path) -> None:
    """The smoke run writes the trend, robustness and lives parts from its own bests under the blocked
    rule, each ``config.json`` naming the study it repeats with the rule and fidelity; every other claim
    is computed from them; and the summary has their section."""
    from studies.claims_rerun import ceiling_claims, rerun_other_claims
    from studies.rerun_other_claims import PARTS

    for part, study in PARTS.items():
        cfg = json.loads((smoke / part / "smoke" / "config.json").read_text())
        assert cfg["study"] == study and cfg["collision_rule"] == "blocked" and cfg["variant_of"] == "rerun"
        assert cfg["seed_list"] == [0, 1] and (smoke / part / "smoke" / ".study").read_text() == study + "\n"
        assert cfg["fidelity"] == ("wheeled" if part == "offline_vs_online" else "planar")
    ceiling = [replace(c, source=c.source.replace("/scale/", "/smoke/")) for c in ceiling_claims()]
    for c in [*ceiling, *rerun_other_claims(claims.CLAIMS, ["smoke"])]:
        r = claims.evaluate_claim(c, smoke)
        assert r is not None and r.n_a == r.n_b == 2, c.key
    trend = pd.read_csv(smoke / "exploration" / "smoke" / "trend.csv")
    hist = pd.read_csv(smoke / "runs_planar" / "smoke" / "gp_paper_ga" / "seed_1" / "history.csv")
    row = trend.set_index("seed").loc[1]
    assert row["area_last"] == hist["best_area_covered"].iloc[-1]
    assert row["collisions_first"] == hist["best_collisions"].iloc[0]
    episodes = pd.read_csv(smoke / "robustness" / "smoke" / "episodes.csv")
    complex_ = episodes[(episodes["scenario"] == "complex") & (episodes["arm"] == "paper_ga")]
    assert {"gp_paper_ga", "hand_reactive"} <= set(complex_["group"])
    assert set(episodes["arm"]) == {"paper_ga", "uniform", "our_ga"}
    lives = pd.read_csv(smoke / "offline_vs_online" / "smoke" / "lives.csv")
    assert sorted(lives["method"].unique()) == ["hand_reactive", "offline", "online", "online_best"]
    text = (smoke / "summary.md").read_text()
    assert "## The paper's other claims" in text and "`rerun_robust_complex_smoke`" in text
    assert "`rerun_layout_ceiling_smoke`" in text


def test_rerun_ceiling_scores_the_study_test_episodes(smoke: Path) -> None:
    """The ceiling part scores every GP best on the study's own test episodes (its fitness per episode
    equals ``test.csv``'s), runs two independent searches per layout arm, and ``ceiling.csv`` sets each
    against the arm's best GP best and the hand rule."""
    episodes = pd.read_csv(smoke / "ceiling" / "smoke" / "episodes.csv")
    test = pd.read_csv(smoke / "test.csv")
    test = test[(test["name"] == "best") & (test["fidelity"] == "planar")]
    gp = episodes[episodes["who"] == "gp"].merge(test, on=["arm", "seed", "run"], suffixes=("", "_test"))
    assert len(gp) == 2 * 2 * len(plan.ARMS[:3])  # 2 bests x 2 episodes x 3 layout arms
    assert (gp["episode_seed"] == gp["episode_seed_test"]).all()
    assert gp["fitness"].to_numpy() == pytest.approx(gp["fitness_test"].to_numpy(), abs=1e-6)
    assert (smoke / "ceiling" / "smoke" / "ceiling.png").read_bytes().startswith(b"\x89PNG")
    table = pd.read_csv(smoke / "ceiling" / "smoke" / "ceiling.csv", dtype={"table": str})
    assert sorted(table["arm"].unique()) == sorted(["gp_paper_ga", "gp_uniform", "gp_our_ga"])
    assert (table.groupby("arm")["ceiling_seed"].nunique() == 2).all()
    assert (table["evaluations"] == 20).all() and table["table"].str.fullmatch(r"[0-3]{16}").all()
    from studies.rerun_other_claims import dominance_frame

    dom = dominance_frame(smoke, "smoke")
    assert len(dom) == 6 and (dom["bests"] == 2 * dom["layout_arm"].map({"paper_ga": 2}).fillna(1)).all()
    assert "Does the ceiling dominate?" in (smoke / "summary.md").read_text()  # GP and NN bests of paper_ga
    row = table.iloc[0]
    mine = episodes[(episodes["arm"] == row["arm"]) & (episodes["who"] == "ceiling")]
    assert row["ceiling_test_fitness"] == pytest.approx(
        mine[mine["seed"] == row["ceiling_seed"]]["fitness"].mean()
    )


def test_rerun_lives_count_the_blocked_rule(smoke: Path) -> None:
    """The offline life of one best in ``lives.csv`` is the library's own fixed life of that best under
    the blocked rule (a life under the onset rule counts another number), and a second analysis reuses
    the lives (their files untouched)."""
    from mkalpha_mj.evolve.online.config import OnlineConfig
    from mkalpha_mj.evolve.online.life import fixed_life
    from studies.rerun_other_claims import SMOKE_MINUTES

    table = load_controller(
        smoke / "runs_planar" / "smoke" / "gp_paper_ga" / "seed_0" / "best_controller.json"
    ).table
    base = OnlineConfig(minutes=SMOKE_MINUTES)
    counts = {}
    for rule in ("blocked", "onset"):
        cfg = replace(base, scene=replace(base.scene, task=replace(base.scene.task, collision_rule=rule)))
        counts[rule] = int(fixed_life(table, cfg, 0).minutes["collisions"].sum())
    lives = pd.read_csv(smoke / "offline_vs_online" / "smoke" / "lives.csv").set_index(["method", "seed"])
    assert lives.loc[("offline", 0), "collisions"] == counts["blocked"] != counts["onset"]
    path = smoke / "offline_vs_online" / "smoke" / "lives.csv"
    before = path.stat().st_mtime_ns
    assert load_study("rerun_blocked").main([*SMOKE, "--out", str(smoke), "--hours", "0"]) == 0
    assert path.stat().st_mtime_ns == before
