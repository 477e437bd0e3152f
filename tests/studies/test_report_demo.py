"""The demo (``studies/demo.py``) end to end at the smoke budget, and the study report
(``studies/report.py``) on copies of real logs (docs/decisions.md D14)."""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import json
import re
import shutil
import sys
from pathlib import Path
from types import ModuleType

import pytest
from helpers.common import require

from mkalpha_mj import cli, recording
from mkalpha_mj.evolve.controllers.config import EvolutionConfig

REPO = Path(__file__).resolve().parents[2]
LOGS = REPO / "logs"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"studies_{name}", REPO / "studies" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


demo = _load("demo")
report = _load("report")


def _image_links(text: str) -> list[str]:
    return re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text)


def _ga_logs(tmp_path: Path) -> Path:
    logs = tmp_path / "logs"
    shutil.copytree(LOGS / "ga_sensor_layout", logs / "ga_sensor_layout")
    return logs


# ------------------------------------------------------------------------ demo
def test_demo_smoke_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`studies/demo.py --budget smoke` runs all six stages, printing one line with a wall time
    for each, and leaves every file it promises: the GA and GP run files, verified evolution
    and episode recordings, the unseen-arena CSV (4 arenas x 2 runs, equal to what `mkalpha
    evaluate --json` gives), the figure, the C header (and the firmware's sizes where avr-gcc
    is present), demo_summary.md, and its own REPORT.md beside them (never the logs' one) whose
    demo section is filled in, whose stage line counts its lines, and whose every image link
    resolves; the screenshot exists where a Vulkan driver does."""
    logs = _ga_logs(tmp_path)
    out = logs / "demo"
    argv = ["--out", str(out), "--logs", str(logs), "--budget", "smoke", "--backend", "serial"]
    assert demo.main(argv) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    printed = captured.out
    # the GP stage is not silent: its run's progress lines reach stderr (it once ran --quiet)
    assert "evolve gp: 0/" in captured.err and "evaluations/s" in captured.err, captured.err
    stage_lines = re.findall(r"^demo \[(\d)/6\] .+? (\d+\.\d) s  .+$", printed, re.M)
    assert [n for n, _ in stage_lines] == ["1", "2", "3", "4", "5", "6"], printed

    for name in ("ga/best_layout.json", "gp/best_controller.json", "gp/history.csv", "demo.png"):
        assert (out / name).is_file(), name
    recording.verify_rrd(out / "evolution.rrd")
    recording.verify_rrd(out / "episode.rrd")

    layout = json.loads((out / "ga/best_layout.json").read_text())
    fixed = next(v for v in layout if v["variant"] == "fixed_count")
    best = json.loads((out / "gp/best_controller.json").read_text())
    assert best["layout"] == fixed["genome"]

    with (out / "unseen_arenas.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert sorted({(r["arena"], r["arena_seed"]) for r in rows}) == sorted(
        (a, str(s)) for a, s, _ in demo.ARENAS
    )
    assert len(rows) == 2 * len(demo.ARENAS)
    args = ["evaluate", str(out / "gp/best_controller.json"), "--arena", "complex", "--runs", "2"]
    assert cli.main([*args, "--steps", "60", "--backend", "serial", "--json"]) == 0
    cli_runs = json.loads(capsys.readouterr().out)["runs"]
    ours = [r for r in rows if r["arena"] == "complex"]
    assert [int(r["area_cells"]) for r in ours] == [r["area_cells"] for r in cli_runs]
    assert [int(r["collisions"]) for r in ours] == [r["collisions"] for r in cli_runs]

    header = out / "firmware" / "mkalpha_controller.h"
    assert "mkalpha_decide" in header.read_text()
    summary = (out / "demo_summary.md").read_text()
    assert len(re.findall(r"^\| [1-6]\. ", summary, re.M)) == 6
    if shutil.which("avr-gcc"):
        assert re.search(r"^\| main\.elf \| \d+/32256 \| \d+/2048 \|$", summary, re.M), summary

    assert not (logs / "REPORT.md").exists()
    text = (out / "REPORT.md").read_text()
    demo_part = text.split("The demo (`make demo`)", 1)[1]
    assert "not run yet" not in demo_part.split("\n## ")[0]
    assert f"REPORT.md ({len(text.splitlines())} lines)" in summary
    for link in _image_links(text):
        assert (out / link).is_file(), link

    if not demo.vulkan_driver():
        assert "skipped: no Vulkan driver" in summary
    require(demo.vulkan_driver(), "no Vulkan driver for the headless rerun viewer (mesa-vulkan-drivers)")
    assert (out / "episode.png").stat().st_size > 10_000
    assert "episode.png" in _image_links(text)


def test_demo_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown budget or a negative seed is one line on stderr and exit status 2."""
    for argv in (["--budget", "huge"], ["--seed", "-1"]):
        with pytest.raises(SystemExit) as exc:
            demo.main(argv)
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("demo.py: error:"), err


# ---------------------------------------------------------------------- report
def test_report_sections_and_missing_studies(tmp_path: Path) -> None:
    """On a copy of the sensor-GA logs, REPORT.md has a short section for every study with the
    paper's claim; the GA section quotes its summary's first paragraph and its headline finding,
    links its full summary.md and embeds its figures by paths that resolve; every study, the
    benchmark and the demo without outputs say "not run yet" with the command that produces them."""
    logs = _ga_logs(tmp_path)
    path = report.write_report(logs)
    assert path == logs / "REPORT.md"
    text = path.read_text()
    studies = [s for s in report.STUDIES if not s.once_committed]  # a planned study: once committed
    for study in studies:
        assert f". {study.title}\n" in text
        assert study.claim in text
    ga_summary = (logs / "ga_sensor_layout" / "summary.md").read_text().splitlines()
    assert f"> {ga_summary[2]}" in text  # the lead paragraph, quoted
    finding = next(ln for ln in ga_summary if ln.startswith("40 of 40 runs"))  # its headline's finding
    assert f"> {finding}" in text
    assert "[`ga_sensor_layout/summary.md`](ga_sensor_layout/summary.md)" in text
    tables = [ln for ln in ga_summary if ln.startswith("| ")]
    assert tables and tables[0] not in text  # linked, never pasted
    links = _image_links(text)
    assert "ga_sensor_layout/default_weights/convergence.png" in links
    assert all((logs / link).is_file() for link in links)
    for study in studies[1:]:
        assert f"not run yet: `{study.command}`" in text
    assert "not run yet: `make bench`" in text
    assert "not run yet: `make demo`" in text


def test_report_rebases_links_and_reads_settings(tmp_path: Path) -> None:
    """A study's summary is quoted (its first paragraph) with its relative links rebased onto
    REPORT.md's directory, and each of its figures is shown or linked once; rebase_markdown demotes
    a summary's headings (the demo's summary); bench.json becomes a table; each evolution run is
    one row (a pipe in its expression escaped, an unfinished run said so); the settings the paper
    leaves open are read from the runs' config.json files, and a setting on which runs differ shows
    each value with its count."""
    logs = _ga_logs(tmp_path)
    study = logs / "gp_exploration"
    study.mkdir()
    shutil.copy(LOGS / "ga_sensor_layout/default_weights/convergence.png", study / "area.png")
    (study / "summary.md").write_text(
        "# Study: exploration\n\nRan 5 seeds; see [the table](table.csv).\n\n## Area\n\n"
        "| ours | paper |\n| --- | --- |\n| 301 | 254 |\n\n![area](area.png)\n"
    )
    lines, linked = report.rebase_markdown((study / "summary.md").read_text(), study, tmp_path / "out")
    assert "#### Area" in lines and "![area](../logs/gp_exploration/area.png)" in lines
    assert linked == {(study / "table.csv").resolve(), (study / "area.png").resolve()}
    for name, penalty in (("a", 10.0), ("b", 5.0)):
        cfg = EvolutionConfig.preset("gp", "smoke")
        data = cfg.to_json()
        data["scene"]["task"]["collision_penalty"] = penalty
        (logs / name).mkdir()
        (logs / name / "config.json").write_text(json.dumps({"config": data, "seed": 0}))
    (logs / "bench.json").write_text(json.dumps({"raw_steps_per_s": 71234.6, "workers": 2}))
    best = {"kind": "gp", "expr": "([0] | [1])", "provenance": {"fitness": 12.25}}
    (logs / "a" / "best_controller.json").write_text(json.dumps(best))
    (logs / "a" / "history.csv").write_text("evaluations,best_fitness\n150,12.25\n")

    text = report.write_report(logs, tmp_path / "out" / "REPORT.md").read_text()
    assert "> Ran 5 seeds; see [the table](../logs/gp_exploration/table.csv)." in text
    assert "| 301 | 254 |" not in text  # the summary is linked, not pasted
    assert text.count("../logs/gp_exploration/area.png") == 1
    assert "| `raw_steps_per_s` | 71,235 |" in text and "| `workers` | 2 |" in text
    assert "| fitness lost per collision | 10 (1 run); 5 (1 run) |" in text
    run_rows = [ln for ln in text.splitlines() if ln.startswith("| `../logs/")]
    assert (
        "| `../logs/a` | gp | smoke | `101000010000010` | 0 | 150 of 150 | 12.2 | `([0] \\| [1])` |"
        in run_rows
    )
    assert any(ln.startswith("| `../logs/b` |") and "unfinished of 150" in ln for ln in run_rows)
    assert f"| decision period (s) | {cfg.scene.task.decision_period_s:.4g} |" in text
    assert "| region 0 starts at (deg) | -22.5 |" in text
    assert "0.7, 0.55, 0.4, 0.25, 0.1, 0.25, 0.4, 0.55 (1 run)" in text


def test_report_reads_only(tmp_path: Path) -> None:
    """Writing the report changes no file under the logs but REPORT.md itself."""
    logs = _ga_logs(tmp_path)

    def digest() -> dict[str, str]:
        return {
            p.relative_to(logs).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in logs.rglob("*")
            if p.is_file() and p.name != "REPORT.md"
        }

    before = digest()
    report.write_report(logs)
    report.write_report(logs)
    assert digest() == before
    assert sorted(p.name for p in logs.iterdir()) == ["REPORT.md", "ga_sensor_layout"]


def test_report_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A logs directory that does not exist is one line on stderr and exit status 2."""
    assert report.main(["--logs", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no logs directory" in err[0]


def test_report_layout_on_the_committed_logs(tmp_path: Path) -> None:
    """The committed logs' report puts the answer first (docs/studies.md, "The report's layout"): the
    table of claims is its first section and first table; the body before the first appendix is
    under 600 lines; the provenance is one table naming every study with committed results (no
    study's provenance pasted elsewhere); the settings the paper leaves open are listed once, in an
    appendix; and a second run writes the same bytes."""
    from studies.common.committed import CommittedFiles

    text = report.render_report(LOGS, LOGS)
    headings = re.findall(r"^## .+$", text, re.M)
    assert headings[0] == "## Claims at a glance"
    first_table = next(ln for ln in text.splitlines() if ln.startswith("|"))
    assert first_table.startswith("| claim | the paper | ours: a - b [95% CI], n: verdict | measured under |")
    order = ["## Claims at a glance", "## Figures: one per claim", "## The studies, one short section each"]
    order += ["## Provenance"]
    assert [h for h in headings if h in order] == order
    lines = text.splitlines()
    first_appendix = next(i for i, ln in enumerate(lines) if ln.startswith(report.APPENDIX))
    assert all(not h.startswith(report.APPENDIX) for h in headings[: headings.index("## Provenance") + 1])
    assert first_appendix < 600, first_appendix

    assert re.findall(r"^#+ .*Provenance.*$", text, re.M) == ["## Provenance"]
    assert "This invocation took" not in text  # no summary's provenance block pasted
    provenance = text.split("\n## Provenance\n", 1)[1].split("\n## ", 1)[0]
    assert len(re.findall(r"^\| study \| budget \| reproduce \|", provenance, re.M)) == 1
    rows = [ln for ln in provenance.splitlines() if ln.startswith("| [`")]
    files = CommittedFiles(LOGS)
    present = [s for s in report.STUDIES if files.has(LOGS / s.key / "summary.md")]
    assert present
    for study in present:
        assert any(ln.startswith(f"| [`{study.key}`]") and study.command.split()[1] in ln for ln in rows)

    settings = re.findall(rf"^#+ .*{report.SETTINGS_TITLE}.*$", text, re.M)
    assert settings == [f"{report.APPENDIX} E. {report.SETTINGS_TITLE}"], settings
    assert text.count("| decision period (s) |") == 1

    out = tmp_path / "out" / "REPORT.md"
    first = report.write_report(LOGS, out).read_bytes()
    assert report.write_report(LOGS, out).read_bytes() == first
