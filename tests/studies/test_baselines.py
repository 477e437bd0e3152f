"""Smoke runs of the baseline studies (docs/decisions.md D10): GP against NN, offline against on-line.

Each script runs end to end into a temporary directory (real evolution runs and
real MuJoCo lives, smoke sizes, serial backend) and what it writes is checked
against the library recomputing it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.common import load_study as _study

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.online.life import fixed_life
from mkalpha_mj.world.config import TaskConfig
from studies.common.runs import run_dir


@pytest.fixture(scope="module")
def gp_vs_nn(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The GP-vs-NN study at the smoke budget, one seed."""
    out = tmp_path_factory.mktemp("gp_vs_nn")
    args = ["--budget", "smoke", "--seeds", "1", "--out", str(out), "--test-runs", "1"]
    assert _study("gp_vs_nn").main([*args, "--backend", "serial"]) == 0
    return out


def test_gp_vs_nn_writes_curves_levels_and_a_verdict(gp_vs_nn: Path) -> None:
    """Both kinds ran; curves.csv holds each run's history (one seed: mean = min = max);
    the highest level is the best run's final fitness and that run reached it; the summary
    states the paper's claim and a verdict."""
    out = gp_vs_nn
    curves = pd.read_csv(out / "curves.csv")
    levels = pd.read_csv(out / "levels.csv")
    for kind in ("gp", "nn"):
        hist = pd.read_csv(run_dir(out / "runs", "smoke", kind, 0) / "history.csv")
        c = curves[curves["arm"] == kind]
        np.testing.assert_allclose(c["best_fitness_mean"], hist["best_fitness"])
        np.testing.assert_allclose(c["best_fitness_min"], c["best_fitness_max"])
        assert load_controller(run_dir(out / "runs", "smoke", kind, 0) / "best_controller.json").kind == kind
    top = levels["level"].max()
    finals = curves[curves["generation_equivalent"] == curves["generation_equivalent"].max()]
    assert top == pytest.approx(finals["best_fitness_mean"].max(), abs=1e-3)
    assert levels.loc[levels["level"] == top, "reached"].any()
    summary = (out / "summary.md").read_text()
    assert "better control strategy" in summary and "Here:" in summary
    assert (out / "fitness.png").stat().st_size > 0 and (out / "test.csv").is_file()
    # the study's config.json names the rule its runs' config.json load as (docs/studies.md)
    runs = [load_config(run_dir(out / "runs", "smoke", k, 0))[0] for k in ("gp", "nn")]
    rules = {c.scene.task.collision_rule for c in runs}
    assert [json.loads((out / "config.json").read_text())["collision_rule"]] == list(rules) == ["onset"]


def test_offline_vs_online_lives_add_up(gp_vs_nn: Path, tmp_path: Path) -> None:
    """One-minute lives of every method: per life, lives.csv's collisions are the sum of
    its minutes; the offline life re-simulated from the offline run's controller gives the
    same minutes; the summary judges the paper's three claims."""
    out = tmp_path / "ovo"
    args = ["--seeds", "1", "--minutes", "1", "--runs", str(gp_vs_nn / "runs"), "--budget", "smoke"]
    args += ["--arm", "gp", "--fidelity", "wheeled"]
    argv = [*args, "--out", str(out), "--backend", "serial", "--format", "svg"]
    assert _study("offline_vs_online").main(argv) == 0
    assert (out / "collisions_per_minute.svg").read_bytes().startswith(b"<?xml")
    lives = pd.read_csv(out / "lives.csv")
    minutes = pd.read_csv(out / "minutes.csv")
    assert {"offline", "online", "online_best", "always_forward", "hand_reactive"} <= set(lives["method"])
    for _, life in lives.iterrows():
        sub = minutes[(minutes["method"] == life["method"]) & (minutes["seed"] == life["seed"])]
        assert int(sub["collisions"].sum()) == life["collisions"]
    ctl = load_controller(run_dir(gp_vs_nn / "runs", "smoke", "gp", 0) / "best_controller.json")
    again = fixed_life(ctl.table, OnlineConfig(minutes=1), 0).minutes
    offline = minutes[minutes["method"] == "offline"].drop(columns=["method", "seed"])
    offline = offline.dropna(axis=1, how="all").reset_index(drop=True)
    pd.testing.assert_frame_equal(offline, again, check_dtype=False, atol=1e-5)
    summary = (out / "summary.md").read_text()
    assert summary.count("- *") == 3 and "40 to 60 minutes" in summary
    assert "n/a (1 seed)" in summary and re.search(r"\bnan\b", summary) is None
    # its config.json names the rule of the offline run and of the lives (a file without the field
    # loads as the code default, docs/collision-rule.md)
    offline_rule = load_config(run_dir(gp_vs_nn / "runs", "smoke", "gp", 0))[0].scene.task.collision_rule
    life = json.loads((out / "online" / "seed_0" / "config.json").read_text())["config"]["scene"]["task"]
    life_rule = life.get("collision_rule", TaskConfig().collision_rule)
    study_rule = json.loads((out / "config.json").read_text())["collision_rule"]
    assert study_rule == offline_rule == life_rule == "onset"
