"""Smoke runs of the GP studies (docs/decisions.md D11): the scripts really run, at the smoke budget.

Every study script runs end to end into a temporary directory (real GP runs,
real MuJoCo episodes, serial backend), and the numbers it writes are checked
against the library recomputing them independently.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.common import load_study as _study

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evaluate import rollout
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.evolve.controllers.run import load_config
from mkalpha_mj.sim.simulator import Simulator
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.seeding import episode_seeds
from studies.common.runs import ARMS, _same_config, ensure_run, run_dir, spread


@pytest.fixture(scope="module")
def layout_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """Study (a) at smoke size: one seed of each arm; the paper_ga run doubles as the 'paper run'."""
    root = tmp_path_factory.mktemp("gp_studies")
    out, runs = root / "layout", root / "runs"
    paper = run_dir(runs, "smoke", "paper_ga", 0)
    rc = _study("gp_layout_vs_uniform").main(
        [
            "--budget",
            "smoke",
            "--seeds",
            "1",
            "--out",
            str(out),
            "--runs",
            str(runs),
            "--backend",
            "serial",
            "--paper-run",
            str(paper),
        ]
    )
    assert rc == 0
    return out, runs


def test_layout_study_writes_its_files_and_the_numbers_reproduce(layout_study: tuple[Path, Path]) -> None:
    """Study (a): every output exists; a best's training fitness re-simulates exactly on its run's
    fitness episodes, and its unseen fitness on the 'evaluate' episodes."""
    out, runs = layout_study
    for name in (
        "history.csv",
        "fitness_spread.csv",
        "unseen.csv",
        "final.csv",
        "fitness.png",
        "unseen.png",
        "paper_run.png",
        "neighbours.csv",
        "summary.md",
    ):
        assert (out / name).is_file(), name
    final = pd.read_csv(out / "final.csv")
    assert sorted(final["arm"]) == sorted(ARMS)
    hist = pd.read_csv(out / "history.csv")
    assert len(hist) == 3 * 3  # 3 arms x 3 generation equivalents of the smoke budget
    for _, row in final.iterrows():
        d = run_dir(runs, "smoke", row["arm"], int(row["seed"]))
        config, seed = load_config(d)
        best = load_controller(d / "best_controller.json")
        train = rollout.evaluate([best], config.scene, config.runs, "serial", seed=seed, purpose="fitness")
        assert train["controller_fitness"].iloc[0] == pytest.approx(row["train_fitness"], abs=1e-9)
        unseen = rollout.evaluate([best], config.scene, 4, "serial", seed=0, purpose="evaluate")
        assert unseen["fitness"].mean() == pytest.approx(row["unseen_fitness"], abs=1e-9)
        info = json.loads((d / "run_info.json").read_text())
        assert info["wall_s"] > 0 and info["source"].startswith("measured by studies.common.runs.ensure_run")
        assert info["cpu_s"] > 0  # CPU time beside wall time (a shared machine inflates only the latter)
    neighbours = pd.read_csv(out / "neighbours.csv").merge(final, on=["arm", "seed"])
    assert list(neighbours["neighbours"]) == [48] * 3  # 16 percepts x 3 other commands
    assert np.allclose(neighbours["best_fitness"], neighbours["train_fitness"])
    assert (
        (neighbours["fitter_neighbours"] > 0)
        == (neighbours["best_neighbour_fitness"] > neighbours["train_fitness"])
    ).all()
    text = (out / "summary.md").read_text()
    assert "## Verdict" in text and "area_weight" in text and "collision_penalty" in text
    # one seed per arm: no test can run, and the summary says so instead of printing nan
    assert re.search(r"\bnan\b", text) is None and "n/a (1 seed)" in text
    assert "verdict (interval rule" in text and "**inconclusive**" in text
    cfg = json.loads((out / "config.json").read_text())
    assert (cfg["budget"], cfg["seeds"]) == ("smoke", 1)
    rules = {load_config(run_dir(runs, "smoke", arm, 0))[0].scene.task.collision_rule for arm in ARMS}
    assert [cfg["collision_rule"]] == list(rules) == ["onset"]  # its runs' rule (docs/studies.md)
    assert cfg["claims"][0]["primary_metric"] in text
    assert f"{final['train_fitness'].iloc[0]:.1f}" in text


def test_runs_are_reused_and_a_foreign_run_is_refused(layout_study: tuple[Path, Path]) -> None:
    """A finished run with the same settings is reused as is; other settings raise, overwriting nothing."""
    _, runs = layout_study
    d = run_dir(runs, "smoke", "paper_ga", 0)
    before = (d / "history.csv").read_bytes()
    rec = ensure_run(
        "paper_ga", EvolutionConfig.preset("gp", "smoke", layout=ARMS["paper_ga"]), 0, d, backend="serial"
    )
    assert rec.reused and (d / "history.csv").read_bytes() == before
    with pytest.raises(ValueError, match="other settings"):
        ensure_run("uniform", EvolutionConfig.preset("gp", "smoke", layout="uniform"), 0, d, backend="serial")
    with pytest.raises(ValueError, match="other settings"):
        ensure_run(
            "paper_ga", EvolutionConfig.preset("gp", "smoke", layout=ARMS["paper_ga"]), 1, d, backend="serial"
        )
    assert (d / "history.csv").read_bytes() == before


COMMITTED_RUN = Path(__file__).resolve().parents[2] / "logs/gp_layout_vs_uniform/runs/quick/paper_ga/seed_0"


@pytest.mark.skipif(not COMMITTED_RUN.is_dir(), reason="committed quick runs are not in this checkout")
def test_a_committed_run_is_reused_with_its_old_run_info(tmp_path: Path) -> None:
    """A committed run (its run_info.json written when the helpers were mkalpha_mj.studies_common) is
    reused as is: nothing is run or rewritten, and its measured wall time is read back."""
    d = tmp_path / "seed_0"
    shutil.copytree(COMMITTED_RUN, d)
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    assert b"mkalpha_mj.studies_common.ensure_run" in before["run_info.json"]
    config = EvolutionConfig.preset("gp", "quick", layout=ARMS["paper_ga"])
    rec = ensure_run("paper_ga", config, 0, d, backend="serial")
    assert rec.reused and rec.wall_s == json.loads(before["run_info.json"])["wall_s"]
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before


def test_committed_runs_with_flat_config_json_are_reused() -> None:
    """The committed study runs, whose config.json has the flat form of runs made before the
    scene was nested, are reused as they are (never re-run): ``ensure_run`` compares parsed
    configs; the unfinished conclusive runs are recognised as theirs too (so they resume)."""
    quick = Path(__file__).resolve().parents[2] / "logs" / "gp_layout_vs_uniform" / "runs"
    for arm in ARMS:
        for seed in range(5):
            d = run_dir(quick, "quick", arm, seed)
            assert "scene" not in json.loads((d / "config.json").read_text())["config"]
            before = (d / "history.csv").read_bytes()
            config = EvolutionConfig.preset("gp", "quick", layout=ARMS[arm])
            rec = ensure_run(arm, config, seed, d, backend="serial")
            assert rec.reused and rec.config == config and (d / "history.csv").read_bytes() == before
    scale = quick.parents[1] / "conclusive" / "runs_wheeled"
    for arm, layout in (("gp_paper_ga", "paper_ga"), ("gp_uniform", "uniform")):
        config = EvolutionConfig.preset("gp", "scale", layout=ARMS[layout])
        assert _same_config(run_dir(scale, "scale", arm, 2), config, 2)
        assert not _same_config(run_dir(scale, "scale", arm, 2), config, 3)


def test_exploration_study(layout_study: tuple[Path, Path], tmp_path: Path) -> None:
    """Study (b): one spread row per generation equivalent; unseen areas in cells and m² agree with
    the cell size, command shares sum to one, and an episode re-simulates to the same area."""
    _, runs = layout_study
    out = tmp_path / "exploration"
    rc = _study("gp_exploration").main(
        [
            "--budget",
            "smoke",
            "--seeds",
            "1",
            "--out",
            str(out),
            "--runs",
            str(runs),
            "--backend",
            "serial",
            "--paper-run",
            str(run_dir(runs, "smoke", "paper_ga", 0)),
            "--format",
            "svg",
        ]
    )
    assert rc == 0
    for name in (
        "exploration.csv",
        "trend.csv",
        "best_unseen.csv",
        "exploration.svg",
        "exploration_paper_run.svg",
        "summary.md",
    ):
        assert (out / name).is_file(), name
    agg = pd.read_csv(out / "exploration.csv")
    assert list(agg["generation_equivalent"]) == [1.0, 2.0, 3.0]
    u = pd.read_csv(out / "best_unseen.csv")
    config, _ = load_config(run_dir(runs, "smoke", "paper_ga", 0))
    assert len(u) == 2 * 4  # the seed's best and the 'paper run', 4 unseen episodes each
    assert np.allclose(u["area_m2"], u["area_cells"] * config.scene.task.cell_m**2)
    shares = u[["share_forward", "share_turn_right", "share_turn_left", "share_backward"]].sum(axis=1)
    assert np.allclose(shares, 1.0)
    best = load_controller(run_dir(runs, "smoke", "paper_ga", 0) / "best_controller.json")
    sim = Simulator(config.scene)
    seed = episode_seeds(0, "evaluate", 0, 4)[2]
    assert sim.run(best.table, seed).area_cells == u[u["source"] == "seed_0"]["area_cells"].iloc[2]
    assert "254" in (out / "summary.md").read_text()
    assert json.loads((out / "config.json").read_text())["collision_rule"] == config.scene.task.collision_rule


def test_robustness_study(layout_study: tuple[Path, Path], tmp_path: Path) -> None:
    """Study (c): every scenario and controller group is tested; the box episodes of always-forward
    equal a direct simulation of that controller in the box."""
    _, runs = layout_study
    out = tmp_path / "robustness"
    rc = _study("gp_robustness").main(
        [
            "--budget",
            "smoke",
            "--seeds",
            "1",
            "--out",
            str(out),
            "--runs",
            str(runs),
            "--arms",
            "paper_ga",
            "--episodes",
            "2",
            "--backend",
            "serial",
            "--paper-run",
            str(run_dir(runs, "smoke", "paper_ga", 0)),
            "--format",
            "pdf",
        ]
    )
    assert rc == 0
    assert (out / "robustness.pdf").read_bytes().startswith(b"%PDF")
    agg = pd.read_csv(out / "robustness.csv")
    study = sys.modules["study_gp_robustness"]
    names = [s.name for s in study.scenarios(EvolutionConfig().scene.arena_config)]
    assert set(agg["scenario"]) == set(names) and len(names) == 8
    assert set(agg["group"]) == {
        "gp_paper_ga",
        "gp_paper_run",
        "always_forward",
        "random_table",
        "hand_reactive",
    }
    eps = pd.read_csv(out / "episodes.csv")
    assert len(eps) == len(names) * (1 + 1 + 1 + 5 + 1) * 2
    box = eps[(eps["scenario"] == "box") & (eps["group"] == "always_forward")].sort_values("run")
    config, _ = load_config(run_dir(runs, "smoke", "paper_ga", 0))
    sim = Simulator(Scene(ARMS["paper_ga"], "box", 0, config.scene.task))
    direct = [sim.run((0,) * 16, s).fitness for s in episode_seeds(0, "evaluate", 0, 2)]
    assert list(box["fitness"]) == direct
    assert "## Verdict" in (out / "summary.md").read_text()
    assert json.loads((out / "config.json").read_text())["collision_rule"] == config.scene.task.collision_rule


def test_spread() -> None:
    """spread gives mean, sample std, min, max and the count per group."""
    frame = pd.DataFrame({"g": [1, 1, 1, 2], "v": [1.0, 2.0, 3.0, 5.0]})
    s = spread(frame, ["v"], ["g"]).set_index("g")
    assert s.at[1, "v_mean"] == 2.0 and s.at[1, "v_std"] == 1.0
    assert (s.at[1, "v_min"], s.at[1, "v_max"], s.at[1, "n"]) == (1.0, 3.0, 3)
    assert s.at[2, "n"] == 1 and np.isnan(s.at[2, "v_std"])
