"""Results are safe (docs/decisions.md D12.8) and the figures' format and bars (docs/decisions.md D16).

* :func:`studies.common.options.study_out`: the committed folder only at the
  committed budget, a ``budget_<label>`` folder otherwise, ``--out`` when given;
  a folder holding results of a larger budget or more seeds is refused;
* ``studies/report.py`` states each study's budget and errors with ``--budget``
  when one differs;
* every study figure can be png, svg or pdf; the robustness figure's collision
  bars never go below 0 (read from the plotted bars, on the committed data).
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from helpers.common import load_study

from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.world.config import COLLISION_RULES, ArenaConfig, Scene, TaskConfig
from studies.common.options import study_out
from studies.common.output import collision_rule_of, finish_study, save_figure, write_study_config
from studies.gp_robustness_summary import figure

LOGS = Path(__file__).resolve().parents[2] / "logs"


def _results(folder: Path, budget: str | None, seeds: int = 5) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.md").write_text("# results\n")
    if budget is not None:
        write_study_config(folder, "x", budget, seeds, collision_rule="onset")
    return folder


def test_default_folder_only_at_the_committed_budget(tmp_path: Path) -> None:
    """At the committed budget the default folder; any other budget a budget_<b> folder beside the
    committed results; an explicit --out wins."""
    default = tmp_path / "logs" / "study"
    assert study_out(default, "quick", "quick", None) == default
    assert study_out(default, "quick", "smoke", None) == default / "budget_smoke"
    assert study_out(default, "quick", "paper", None) == default / "budget_paper"
    assert study_out(default, "quick", "quick", None, label="quick_1min") == default / "budget_quick_1min"
    assert study_out(default, "quick", "smoke", tmp_path / "mine") == tmp_path / "mine"
    with pytest.raises(ValueError, match="unknown budget"):
        study_out(default, "quick", "huge", None)


def test_smaller_runs_never_overwrite_results(tmp_path: Path) -> None:
    """A folder with results refuses a smaller budget, fewer seeds, another run label, or (without a
    config.json, outside the default folder) an unknown budget; the same or a larger run is allowed."""
    default = tmp_path / "study"
    _results(default, None)  # committed results without config.json: taken as the committed budget
    with pytest.raises(ValueError, match="would overwrite"):
        study_out(default, "quick", "smoke", default)
    assert study_out(default, "quick", "quick", None) == default
    assert study_out(default, "quick", "paper", default) == default
    held = _results(tmp_path / "held", "quick", seeds=5)
    with pytest.raises(ValueError, match="5 seeds"):
        study_out(default, "quick", "quick", held, seeds=3)
    with pytest.raises(ValueError):
        study_out(default, "quick", "smoke", held, seeds=10)
    with pytest.raises(ValueError):
        study_out(default, "quick", "quick", held, seeds=5, label="quick_1min")
    assert study_out(default, "quick", "quick", held, seeds=10) == held
    unknown = _results(tmp_path / "unknown", None)
    with pytest.raises(ValueError, match="unknown budget"):
        study_out(default, "quick", "quick", unknown)
    assert study_out(default, "quick", "smoke", tmp_path / "empty") == tmp_path / "empty"


def test_a_study_script_refuses_to_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The rule is wired into the scripts: a smoke run pointed at a folder of quick results exits with
    a one-line error (status 2) before running anything."""
    from studies.common.contract import run_study

    held = _results(tmp_path / "held", "quick", seeds=5)
    before = sorted(p.name for p in held.iterdir())
    for study, args in (
        ("gp_layout_vs_uniform", ["--seeds", "1"]),
        ("gp_vs_nn", ["--seeds", "1"]),
        ("offline_vs_online", ["--seeds", "1", "--minutes", "1"]),
        ("ga_sensor_layout", ["--seeds", "1"]),
    ):
        argv = ["--budget", "smoke", "--out", str(held), *args]
        assert run_study(study, load_study(study).main, argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "would overwrite" in err[0], err
    assert sorted(p.name for p in held.iterdir()) == before


def test_report_states_budgets_and_refuses_a_required_one(tmp_path: Path) -> None:
    """The report reads each study's budget (config.json, else its summary's command line) and shows
    it; with --budget, a study at another budget is an error (exit 2), not a silent mix."""
    report = load_study("report")
    logs = tmp_path / "logs"
    # without its config.json the committed gp_vs_nn exercises the fallback: its summary's command line
    shutil.copytree(
        LOGS / "gp_vs_nn", logs / "gp_vs_nn", ignore=shutil.ignore_patterns("runs", "config.json")
    )
    _results(logs / "gp_layout_vs_uniform", "smoke", seeds=1)
    text = report.render_report(logs, logs)
    assert report.study_budget(LOGS / "gp_vs_nn") == ("quick", "config.json")
    provenance = _section(text, "## Provenance")
    assert "| quick (summary.md (no config.json)) |" in _row(provenance, "| [`gp_vs_nn`]")
    assert "| smoke (config.json) |" in _row(provenance, "| [`gp_layout_vs_uniform`]")
    assert "different budgets" in text
    assert report.main(["--logs", str(logs), "--budget", "quick", "--out", str(tmp_path / "r.md")]) == 2
    assert not (tmp_path / "r.md").exists()


def _section(text: str, heading: str) -> str:
    """The part of the report from ``heading`` to the next heading of the same level."""
    level = heading.split(" ")[0] + " "
    part = text.split(f"\n{heading}", 1)[1]
    return part.split(f"\n{level}", 1)[0]


def _row(text: str, start: str) -> str:
    return next(line for line in text.splitlines() if line.startswith(start))


def test_report_claims_table_from_the_committed_csv(tmp_path: Path) -> None:
    """The table of claims is computed from the study's CSV: the gp_vs_nn row's means (the claims in
    full, Appendix B) are the means of test.csv's maze_fitness per arm, with a paired test, an effect
    size and a verdict; a superseded claim is in Appendix A, the claim superseding it at a glance."""
    report = load_study("report")
    logs = tmp_path / "logs"
    shutil.copytree(LOGS / "gp_vs_nn", logs / "gp_vs_nn", ignore=shutil.ignore_patterns("runs"))
    full = _section(report.render_report(logs, logs), "## Appendix B")
    test = pd.read_csv(logs / "gp_vs_nn" / "test.csv")
    row = _row(full, "| `gp_vs_nn`")
    gp = test.loc[test["arm"] == "gp", "maze_fitness"].mean()
    nn = test.loc[test["arm"] == "nn", "maze_fitness"].mean()
    assert f"gp {gp:.2f} vs nn {nn:.2f}" in row and "paired t" in row and "dz = " in row
    assert any(f"**{v}**" in row for v in ("agrees", "disagrees", "inconclusive"))
    assert "nan" not in row.replace("n/a", "")
    missing = _row(full, "| `layout`")
    assert "not computed" in missing
    # the 20-GE claim points to the conclusive study's claim of the same statement, not yet computed here
    assert "superseded by `gp_vs_nn_scale` (more seeds, 10x the budget) (not computed yet)" in row
    shutil.copytree(
        LOGS / "conclusive", logs / "conclusive", ignore=shutil.ignore_patterns("runs*", "wheeled*")
    )
    text = report.render_report(logs, logs)
    full = _section(text, "## Appendix B")
    row = _row(full, "| `gp_vs_nn`")
    later = _row(full, "| `gp_vs_nn_scale`")
    verdict = re.search(r"\*\*(agrees|disagrees|inconclusive)\*\* \(claim", later)
    assert (
        verdict
        and f"superseded by `gp_vs_nn_scale` (more seeds, 10x the budget): **{verdict[1]}** there" in row
    )
    glance = _section(text, "## Claims at a glance")
    assert "| `gp_vs_nn` (" not in glance and f": **{verdict[1]}** |" in _row(glance, "| `gp_vs_nn_scale`")
    old = _row(_section(text, "## Appendix A"), "| `gp_vs_nn` (`gp_vs_nn`, quick)")
    assert f"superseded by `gp_vs_nn_scale` (more seeds, 10x the budget): **{verdict[1]}** there" in old
    # each arm's bests' behaviour beside the fitness, from the committed behaviour.csv
    behaviour = pd.read_csv(logs / "conclusive" / "behaviour.csv", dtype={"budget": str})
    nn = behaviour[
        (behaviour["arm"] == "nn_paper_ga")
        & (behaviour["budget"] == "scale")
        & (behaviour["test_set"] == "training_maze")
    ]
    top = nn["label"].value_counts()
    for line in (later, _row(glance, "| `gp_vs_nn_scale`")):
        cell = line.split(" | ")[-1]
        assert f"nn_paper_ga: {top.index[0]} {top.iloc[0]}/{len(nn)}" in cell
        assert f"contact {nn['contact_share'].mean():.2f}" in cell
    assert "| - |" in row  # gp_vs_nn's study records no behaviour


def test_report_claims_say_their_rule_and_fidelity(tmp_path: Path) -> None:
    """Each claim's row at a glance says the collision rule and fidelity its numbers were measured
    under, read from the committed config.json (never fixed in the code): the conclusive study's,
    and the code default for runs whose config.json lacks the field (docs/collision-rule.md). A
    committed run of the same study under the other rule fills that column with the same claim
    computed from its own CSV; a combination with no committed run says "not run"."""
    from mkalpha_mj.world.config import COLLISION_RULES

    report = load_study("report")
    logs = tmp_path / "logs"
    skip = shutil.ignore_patterns("runs*", "wheeled_evolved", "work")
    shutil.copytree(LOGS / "conclusive", logs / "conclusive", ignore=skip)
    shutil.copytree(LOGS / "gp_vs_nn", logs / "gp_vs_nn")

    def glance(key: str) -> list[str]:
        text = report.render_report(logs, logs)
        return _row(_section(text, "## Claims at a glance"), f"| `{key}` (").split(" | ")

    cfg = json.loads((LOGS / "conclusive" / "config.json").read_text())
    rule, fidelity = cfg["collision_rule"], cfg["fidelity"]
    other = next(r for r in COLLISION_RULES if r != rule)
    cells = glance("layout_scale")
    assert cells[3] == f"rule `{rule}`, {fidelity} (`conclusive/config.json`)"
    assert cells[4] == f"`{other}`, {fidelity}: not run"
    # no wheeled-evolved variant here: the other fidelity is the same bests re-scored in it
    assert cells[5].startswith(f"`{rule}`, ") and "the same bests re-scored" in cells[5]
    comps = pd.read_csv(LOGS / "conclusive" / "comparisons.csv", dtype={"budget": str})
    rescore = comps[(comps["claim"] == "layout_scale") & comps["metric"].str.endswith("_fitness")]
    rescore = rescore[rescore["metric"] != "test_fitness"].iloc[0]
    assert f"`{rescore['metric']}`" in cells[5] and f"**{rescore['verdict']}**" in cells[5]
    primary = cells[2]

    # the same study under the other rule, committed beside it: its own config.json says so
    shutil.copytree(logs / "conclusive", logs / "conclusive_other")
    moved = {**cfg, "collision_rule": other}
    (logs / "conclusive_other" / "config.json").write_text(json.dumps(moved))
    cells = glance("layout_scale")
    assert cells[4].startswith(f"`{other}`, {fidelity} (`conclusive_other/`): ")
    assert primary.split(" (paired")[0] in cells[4]  # the same CSV: the same difference and interval
    assert "**agrees**" in cells[4] and "gp_paper_ga: wall-pusher" in cells[4]

    # the primary folder's config.json names the rule: flipping it flips the row
    (logs / "conclusive" / "config.json").write_text(json.dumps(moved))
    (logs / "conclusive_other" / "config.json").write_text(json.dumps(cfg))
    cells = glance("layout_scale")
    assert cells[3] == f"rule `{other}`, {fidelity} (`conclusive/config.json`)"
    assert cells[4].startswith(f"`{rule}`, {fidelity} (`conclusive_other/`): ")

    # runs without the field: the code default, said so, from the runs' own config.json files
    runs = [p for p in (logs / "gp_vs_nn").rglob("config.json") if p.parent != logs / "gp_vs_nn"]
    cells = report.render_report(logs, logs)
    row = _row(_section(cells, "## Appendix A"), "| `gp_vs_nn` (")
    assert row.startswith("| `gp_vs_nn` (`gp_vs_nn`, quick)")
    title = next(st.title for st in report.STUDIES if st.key == "gp_vs_nn")
    section = cells.split(f". {title}\n", 1)[1].split("\n### ", 1)[0]
    assert f"code default; {len(runs)} run `config.json` without the field" in section


def test_report_shows_the_conclusive_claims_in_each_model(tmp_path: Path) -> None:
    """Beside the claims table, the conclusive claims in each physics model, read from the committed
    comparisons: the planar primary and the wheeled re-score; wheeled-evolved runs with one seed are
    'not enough seeds', never a verdict."""
    report = load_study("report")
    logs = tmp_path / "logs"
    (logs / "conclusive" / "wheeled_evolved").mkdir(parents=True)
    comps = pd.read_csv(LOGS / "conclusive" / "comparisons.csv", dtype={"budget": str})
    comps.to_csv(logs / "conclusive" / "comparisons.csv", index=False)
    one = comps[comps["metric"] == "test_fitness"].assign(n=1)
    one.to_csv(logs / "conclusive" / "wheeled_evolved" / "comparisons.csv", index=False)
    held = pd.read_csv(LOGS / "conclusive" / "comparisons_held_out.csv", dtype={"budget": str})
    held.to_csv(logs / "conclusive" / "comparisons_held_out.csv", index=False)
    lines = report.models_table(logs)
    row = next(line for line in lines if line.startswith("| `layout_scale`"))
    primary = comps[(comps["claim"] == "layout_scale") & (comps["metric"] == "test_fitness")].iloc[0]
    rescore = comps[(comps["claim"] == "layout_scale") & (comps["metric"] == "wheeled_fitness")].iloc[0]
    cells = row.split(" | ")
    assert f"{primary['difference']:+.1f}" in cells[1] and f"**{primary['verdict']}**" in cells[1]
    assert f"{rescore['difference']:+.1f}" in cells[2] and f"**{rescore['verdict']}**" in cells[2]
    out = held[(held["claim"] == "layout_scale") & (held["metric"] == "fitness")]
    out = out[out["test_set"] == "held_out_mazes"].iloc[0]  # the planar test in held-out mazes
    header = next(line for line in lines if line.startswith("| claim |"))
    assert header.split(" | ")[3] == "planar-evolved, planar test in held-out mazes"
    assert (
        f"{out['difference']:+.1f} [{out['ci_low']:+.1f}" in cells[3] and f"**{out['verdict']}**" in cells[3]
    )
    assert "not enough seeds" in cells[4]
    small = comps[(comps["claim"] == "layout_paper") & (comps["metric"] == "test_fitness")].iloc[0]
    assert small["verdict_from"] == "t"  # n = 3: the verdict's interval is the wider t one, and shown
    paper_row = next(line for line in lines if line.startswith("| `layout_paper`"))
    assert f"t [{small['t_low']:+.1f}, {small['t_high']:+.1f}] (verdict)" in paper_row.split(" | ")[1]
    assert "(verdict)" not in cells[1]  # n = 10: the bootstrap interval alone
    assert report.models_table(tmp_path / "nothing") == []


def test_report_shows_the_fast_model_on_evolved_bests(tmp_path: Path) -> None:
    """Beside the models table, the fidelity validation on evolved bests from the committed
    agreement.csv and layout.csv: each evolution fidelity's Spearman and gap, every cell's layout
    verdict, and the conclusion computed from the targets (met or not), never written by hand."""
    from studies.report_models import EVOLVED_FIDELITY, evolved_fidelity_lines

    src = LOGS / EVOLVED_FIDELITY
    dst = tmp_path / "logs" / EVOLVED_FIDELITY
    dst.mkdir(parents=True)
    for name in ("agreement.csv", "layout.csv", "config.json"):
        (dst / name).write_bytes((src / name).read_bytes())
    agreement, layout = pd.read_csv(src / "agreement.csv"), pd.read_csv(src / "layout.csv")
    text = "\n".join(evolved_fidelity_lines(tmp_path / "logs"))
    for r in agreement.itertuples():
        assert f"| {r.evolved} | {int(r.n_bests)} | {r.spearman:.2f} | {r.mean_rel_gap:.0%} |" in text
    for r in layout.itertuples():
        assert f"evolved {r.evolved}, scored {r.scored}: {r.difference:+.1f}" in text
        assert f"**{r.verdict}**" in text
    met = bool(agreement["meets_targets"].all()) and bool(layout["same_verdict"].all())
    assert ("does not meet them" in text) is not met
    agreement.assign(meets_targets=True).to_csv(dst / "agreement.csv", index=False)
    layout.assign(same_verdict=True).to_csv(dst / "layout.csv", index=False)
    assert "The planar model meets them." in "\n".join(evolved_fidelity_lines(tmp_path / "logs"))
    assert evolved_fidelity_lines(tmp_path / "nothing") == []


def test_report_shows_a_claims_own_rescores_as_the_other_rule_and_fidelity(tmp_path: Path) -> None:
    """Where no committed variant of a study ran under the other rule or fidelity, the table of claims
    shows the claim's own bests re-scored under it (the secondary ``onset_fitness`` and
    ``planar_fitness`` rows of its comparisons.csv), labelled as a re-score; else "not run"."""
    from studies.claims import claims_of
    from studies.common.committed import CommittedFiles
    from studies.report_claims import _variant_cell

    logs = tmp_path / "logs"
    (logs / "rerun").mkdir(parents=True)
    comps = pd.read_csv(LOGS / "rerun" / "comparisons.csv", dtype={"budget": str})
    comps.to_csv(logs / "rerun" / "comparisons.csv", index=False)
    claim = next(c for c in claims_of("rerun") if c.key == "rerun_layout_scale")
    files = CommittedFiles(logs)
    for cond, metric in ((("onset", "wheeled"), "onset_fitness"), (("blocked", "planar"), "planar_fitness")):
        row = comps[(comps["claim"] == claim.key) & (comps["metric"] == metric)].iloc[0]
        cell = _variant_cell(claim, cond, {}, logs, files, ("blocked", "wheeled"))
        assert "the same bests re-scored" in cell and f"`{metric}`" in cell
        assert f"{row['difference']:+.2f} [{row['ci_low']:+.2f}, {row['ci_high']:+.2f}]" in cell
        assert f"**{row['verdict']}**" in cell
    diagonal = _variant_cell(claim, ("onset", "planar"), {}, logs, files, ("blocked", "wheeled"))
    assert diagonal.endswith("not run")
    comps[comps["metric"] != "onset_fitness"].to_csv(logs / "rerun" / "comparisons.csv", index=False)
    assert _variant_cell(claim, ("onset", "wheeled"), {}, logs, files, ("blocked", "wheeled")) == (
        "`onset`, wheeled: not run"
    )


def test_figures_in_each_format(tmp_path: Path) -> None:
    """save_figure writes png, svg and pdf (the --format choices) and refuses others."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [1, 0])
    for fmt, magic in (("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")):
        assert save_figure(fig, tmp_path, "f", fmt).read_bytes().startswith(magic)
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path, "f", "jpg")


def test_robustness_collision_bars_stay_at_or_above_zero(tmp_path: Path) -> None:
    """On the committed robustness.csv (where mean - std < 0 for some groups), every plotted collision
    error bar's lower end is at or above 0 and its upper end is mean + std."""
    rob = load_study("gp_robustness")
    agg = pd.read_csv(LOGS / "gp_robustness" / "robustness.csv")
    assert ((agg["collisions_mean"] - agg["collisions_std"]) < 0).any()  # the case that needs clipping
    cases = rob.scenarios(ArenaConfig())
    fig = figure(agg, "paper_ga", cases, tmp_path, "svg")
    assert (tmp_path / "robustness.svg").is_file()
    ax2 = fig.axes[1]
    lows, highs = [], []
    for container in ax2.containers:
        if type(container).__name__ != "ErrorbarContainer":
            continue
        for coll in container.lines[2]:
            for seg in coll.get_segments():
                lows.append(min(seg[:, 1]))
                highs.append(max(seg[:, 1]))
    assert lows and min(lows) >= 0.0
    a = agg[agg["arm"] == "paper_ga"]
    assert max(highs) == pytest.approx((a["collisions_mean"] + a["collisions_std"]).max())


def test_study_config_names_the_primary_metric(tmp_path: Path) -> None:
    """write_study_config records budget, seeds and the claims' primary metrics, as JSON."""
    from studies.claims import claims_of

    claims = [c.to_json() for c in claims_of("gp_vs_nn")]
    write_study_config(tmp_path, "gp_vs_nn", "smoke", 1, collision_rule="onset", claims=claims)
    data = json.loads((tmp_path / "config.json").read_text())
    assert (data["budget"], data["seeds"], data["run_label"]) == ("smoke", 1, "smoke")
    assert data["claims"][0]["primary_metric"].startswith("fitness of each seed's best")


def test_study_config_names_the_collision_rule(tmp_path: Path) -> None:
    """write_study_config (and finish_study) write ``collision_rule`` right after ``seeds``: a rule,
    or JSON null for a study without episodes; a bad rule is refused in one line, nothing written;
    the keyword is required (docs/studies.md, docs/collision-rule.md)."""
    for rule in (*COLLISION_RULES, None):
        write_study_config(tmp_path, "x", "smoke", 2, collision_rule=rule, eval_seed=0)
        text = (tmp_path / "config.json").read_text()
        data = json.loads(text)
        assert data["collision_rule"] == rule
        keys = ["study", "budget", "run_label", "seeds", "collision_rule", "eval_seed", "machine"]
        assert list(data) == keys
    assert '"collision_rule": null' in text
    finish_study(tmp_path, "x", "# x\n", [], 1.0, "smoke", 2, collision_rule="blocked", eval_seed=0)
    data = json.loads((tmp_path / "config.json").read_text())
    assert list(data)[3:6] == ["seeds", "collision_rule", "eval_seed"] and data["collision_rule"] == "blocked"
    assert list(data)[-2:] == ["wall_s", "machine"]
    (tmp_path / "config.json").unlink()
    with pytest.raises(ValueError, match="unknown collision_rule 'bumped'") as err:
        write_study_config(tmp_path, "x", "smoke", 2, collision_rule="bumped")
    assert "\n" not in str(err.value) and "onset, blocked" in str(err.value)
    assert not (tmp_path / "config.json").exists()
    with pytest.raises(TypeError):
        write_study_config(tmp_path, "x", "smoke", 2)


def test_collision_rule_of_reads_the_one_rule_simulated_with() -> None:
    """collision_rule_of reads the rule of a TaskConfig, a Scene, a config with a scene; a study
    whose episodes mix rules, or that names nothing, is refused in one line."""
    blocked = TaskConfig(collision_rule="blocked")
    config = EvolutionConfig.preset("gp", "smoke")
    assert collision_rule_of(TaskConfig(), Scene(), config) == config.scene.task.collision_rule == "onset"
    assert collision_rule_of(blocked, Scene(task=blocked)) == "blocked"
    for bad in ((TaskConfig(), blocked), ()):
        with pytest.raises(ValueError, match="one rule") as err:
            collision_rule_of(*bad)
        assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="no collision rule in a str"):
        collision_rule_of("onset")


def test_runs_are_labelled_by_their_real_size() -> None:
    """The report's list of runs names a run's budget by its sizes, not by its label alone: smoke
    sizes labelled quick are 'smoke (labelled quick)'; other sizes are custom."""
    report = load_study("report")
    smoke = {"budget": "quick", "evaluations": 150, "runs": 2, "steps": 60}
    assert report.real_budget(smoke) == "smoke (labelled quick)"
    assert report.real_budget({**smoke, "budget": "smoke"}) == "smoke"
    assert report.real_budget({"budget": "quick", "evaluations": 1000, "runs": 10, "steps": 600}) == "quick"
    assert report.real_budget({**smoke, "evaluations": 7}).startswith("custom (7 evaluations")


def test_demo_at_another_budget_goes_beside_the_committed_one(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The demo's default folder is logs/demo only at quick; a smoke demo without --out is routed to
    logs/demo/budget_smoke (the folder the demo is given, its stages stopped before any work)."""
    demo = load_study("demo")
    monkeypatch.chdir(tmp_path)
    seen: dict[str, Path] = {}

    def stop(self, out, seed, budget):  # type: ignore[no-untyped-def]
        seen["out"] = out
        raise ValueError("stopped before the stages")

    monkeypatch.setattr(demo.Demo, "__init__", stop)
    with pytest.raises(ValueError, match="stopped"):
        demo.main(["--budget", "smoke"])
    assert seen["out"] == Path("logs/demo/budget_smoke")
    with pytest.raises(ValueError, match="stopped"):
        demo.main(["--budget", "quick"])
    assert seen["out"] == Path("logs/demo")


def test_report_from_the_committed_logs_has_no_stale_summary(tmp_path: Path) -> None:
    """Every committed summary that judges a claim carries the computed verdict (docs/decisions.md D12.5), so
    the report flags none as written before the rule; a claim whose arms never ran is 'not computed'
    in the table of claims, never 'inconclusive'."""
    report = load_study("report")
    logs = tmp_path / "logs"
    for study in ("conclusive", "gp_layout_vs_uniform", "gp_exploration", "gp_robustness", "gp_vs_nn"):
        shutil.copytree(LOGS / study, logs / study, ignore=shutil.ignore_patterns("runs*", "work"))
    text = report.render_report(logs, logs)
    assert "written before the computed verdict rule" not in text
    final = pd.read_csv(logs / "conclusive" / "final.csv")
    final = final[~final["arm"].astype(str).str.endswith("_strong")]
    final.to_csv(logs / "conclusive" / "final.csv", index=False)
    row = next(
        line for line in report.render_report(logs, logs).splitlines() if "`layout_strong_scale`" in line
    )
    assert "not computed" in row and "inconclusive" not in row
