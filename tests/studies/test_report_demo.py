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
    """On a copy of the sensor-GA logs, REPORT.md has a section for every study with the
    paper's claim; the GA section quotes the study's own tables verbatim and embeds its
    figures by paths that resolve; every study, the benchmark and the demo without outputs
    say "not run yet" with the command that produces them."""
    logs = _ga_logs(tmp_path)
    path = report.write_report(logs)
    assert path == logs / "REPORT.md"
    text = path.read_text()
    for study in report.STUDIES:
        assert f". {study.title}\n" in text
        assert study.claim in text
    ga_summary = (logs / "ga_sensor_layout" / "summary.md").read_text()
    tables = [ln for ln in ga_summary.splitlines() if ln.startswith("| ")]
    assert tables and all(ln in text for ln in tables)
    links = _image_links(text)
    assert "ga_sensor_layout/default_weights/convergence.png" in links
    assert all((logs / link).is_file() for link in links)
    for study in report.STUDIES[1:]:
        assert f"not run yet: `{study.command}`" in text
    assert "not run yet: `make bench`" in text
    assert "not run yet: `make demo`" in text


def test_report_rebases_links_and_reads_settings(tmp_path: Path) -> None:
    """A study's summary is quoted with its headings demoted and its relative figure links
    rebased onto REPORT.md's directory (each figure shown once); bench.json becomes a table;
    each evolution run is one row (a pipe in its expression escaped, an unfinished run said
    so); the settings the paper leaves open are read from the runs' config.json files, and a
    setting on which runs differ shows each value with its count."""
    logs = _ga_logs(tmp_path)
    study = logs / "gp_exploration"
    study.mkdir()
    shutil.copy(LOGS / "ga_sensor_layout/default_weights/convergence.png", study / "area.png")
    (study / "summary.md").write_text(
        "# Study: exploration\n\n## Area\n\n| ours | paper |\n| --- | --- |\n| 301 | 254 |\n\n"
        "![area](area.png)\n"
    )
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
    assert "#### Area\n" in text and "| 301 | 254 |" in text
    assert _image_links(text).count("../logs/gp_exploration/area.png") == 1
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
