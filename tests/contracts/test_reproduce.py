"""Committed results reproduce byte-identically from their config (docs/decisions.md D6.8).

A refactor must not move one derived value: the sensor GA study's literal run under
the paper's weights (``logs/ga_sensor_layout/paper_weights_literal``), a smoke GP run
(``tests/golden/gp_smoke``, written by the code before the configuration tree (docs/decisions.md D6)), one
``mkalpha evaluate --json`` of the demo controller, and the demo's C header
(``tests/golden/demo``, from the quick demo's run) are rebuilt here from their inputs and
compared byte for byte (only ``evaluate``'s wall-clock ``timing`` is left out).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mkalpha_mj.cli import main
from mkalpha_mj.evolve.controllers.run import load_config, run_evolution
from mkalpha_mj.evolve.sensors.config import SensorGAConfig
from mkalpha_mj.evolve.sensors.ga import run_ga
from mkalpha_mj.sim.behaviour import LABELS
from mkalpha_mj.sim.episode import DESCRIPTOR_COLUMNS

REPO = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).resolve().parents[1] / "golden"
DEMO = GOLDEN / "demo"


def test_sensor_ga_study_run_reproduces(tmp_path: Path) -> None:
    """The GA's committed best layout, config and history come back byte for byte."""
    src = REPO / "logs" / "ga_sensor_layout" / "paper_weights_literal"
    data = json.loads((src / "config.json").read_text())
    run_ga(SensorGAConfig.from_json(data["config"]), data["seed"], out_dir=tmp_path)
    for name in ("best_layout.json", "config.json", "history.csv"):
        assert (tmp_path / name).read_bytes() == (src / name).read_bytes(), name


def test_gp_smoke_run_reproduces_from_its_config(tmp_path: Path) -> None:
    """A GP run rebuilt from its saved config.json writes the same controller, config and history.

    The golden config.json is in the nested form (the scene under ``"scene"``); the run was made
    from the flat form of runs before the scene was nested, which reads back to the same config
    (its controller and history bytes are the ones the code before the configuration tree (docs/decisions.md
    D6) wrote)."""
    config, seed = load_config(GOLDEN / "gp_smoke")
    flat = tmp_path / "flat"
    flat.mkdir()
    data = json.loads((GOLDEN / "gp_smoke" / "config.json").read_text())
    (flat / "config.json").write_text(json.dumps({**data, "config": config.legacy_json()}))
    assert load_config(flat) == (config, seed)
    run_evolution(config, seed, tmp_path / "run", backend="serial")
    for name in ("best_controller.json", "config.json", "history.csv"):
        assert (tmp_path / "run" / name).read_bytes() == (GOLDEN / "gp_smoke" / name).read_bytes(), name


def test_evaluate_json_reproduces(capsys: pytest.CaptureFixture[str]) -> None:
    """``mkalpha evaluate --json`` of the demo controller gives the same metrics and seeds.

    The output has grown the behaviour descriptors, the label and the collision rule since
    the golden file was written (docs/collision-rule.md); every value the golden file holds
    comes back unchanged, and nothing else is new."""
    argv = ["-q", "evaluate", str(DEMO / "best_controller.json"), "--arena", "box"]
    assert main([*argv, "--runs", "2", "--steps", "50", "--backend", "serial", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    got.pop("timing")
    want = json.loads((GOLDEN / "evaluate_demo_box.json").read_text())
    added = set(DESCRIPTOR_COLUMNS)
    assert set(got) - set(want) == {"behaviour"} and set(got["scene"]) - set(want["scene"]) == {
        "collision_rule"
    }
    assert got["scene"]["collision_rule"] == "onset" and got["behaviour"] in LABELS
    pairs = [*zip(got["runs"], want["runs"], strict=True), (got["mean"], want["mean"])]
    assert all(set(g) - set(w) == added for g, w in pairs)
    assert {k: v for k, v in got["mean"].items() if k not in added} == want["mean"]
    assert [{k: v for k, v in r.items() if k not in added} for r in got["runs"]] == want["runs"]
    assert {k: v for k, v in got.items() if k not in ("runs", "mean", "behaviour", "scene")} == {
        k: v for k, v in want.items() if k not in ("runs", "mean", "scene")
    }
    assert {k: v for k, v in got["scene"].items() if k != "collision_rule"} == want["scene"]


def test_demo_c_header_reproduces(tmp_path: Path) -> None:
    """``mkalpha export-c`` of the demo controller writes the committed header byte for byte."""
    assert main(["-q", "export-c", str(DEMO / "best_controller.json"), "-o", str(tmp_path)]) == 0
    header = "mkalpha_controller.h"
    assert (tmp_path / header).read_bytes() == (DEMO / header).read_bytes()
