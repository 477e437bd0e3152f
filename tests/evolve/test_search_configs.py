"""Training protocols and GP search configurations (docs/decisions.md D12.2 and D12.4).

``paper`` (the default of both) must leave the committed runs unchanged;
``resampled`` trains on fresh episodes every generation equivalent and reports
the best on a held-out validation set; ``strong`` reseeds within its budget and
keeps the population free of repeated tables.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.controllers.config import GENERATION, EvolutionConfig, config_from_json
from mkalpha_mj.evolve.controllers.problems import GPProblem
from mkalpha_mj.evolve.controllers.run import read_history, run_evolution
from mkalpha_mj.evolve.loop.steady_state import run
from mkalpha_mj.world.seeding import episode_seeds

LOGS = Path(__file__).resolve().parents[2] / "logs"
COMMITTED = LOGS / "gp_layout_vs_uniform" / "runs" / "quick" / "paper_ga" / "seed_0"


class SeedLog(Evaluator):
    """A real serial evaluator that also notes every episode seed it is asked for."""

    def __init__(self, *args: object, **kw: object) -> None:
        super().__init__(*args, **kw)  # type: ignore[arg-type]
        self.seen: set[int] = set()

    def fitness(self, tables: Sequence[Sequence[int]], seeds: Sequence[int]):  # type: ignore[no-untyped-def]
        self.seen.update(int(s) for s in seeds)
        return super().fitness(tables, seeds)


def _loop(config: EvolutionConfig, seed: int):  # type: ignore[no-untyped-def]
    """The run as run_evolution does it, keeping the problem and the loop's result."""
    scene = config.scene
    ev = SeedLog(scene, backend="serial", cache=FitnessCache())
    problem = GPProblem(
        config.gp,
        ev,
        episode_seeds(seed, "fitness", 0, config.runs),
        scene.sensor_layout.n_sensors,
        config.resampling(seed),
    )
    return problem, run(problem, config.loop(), seed), ev


# ----------------------------------------------------------------- paper defaults
@pytest.mark.skipif(not COMMITTED.is_dir(), reason="committed quick runs are not in this checkout")
def test_committed_run_config_still_matches_the_paper_defaults() -> None:
    """The committed quick run's (flat) config.json is what EvolutionConfig's flat form gives
    today for the same preset (so studies reuse it, and resumes keep their fingerprint): the
    new fields are absent at their paper defaults and read back as paper."""
    data = json.loads((COMMITTED / "config.json").read_text())
    config = EvolutionConfig.preset("gp", "quick", layout="101000010000010")
    assert json.loads(json.dumps(config.legacy_json(), sort_keys=True, default=str)) == data["config"]
    back = config_from_json(data["config"])
    assert back == config
    assert (back.protocol, back.search, back.unique_tables) == ("paper", "paper", False)
    assert EvolutionConfig.preset("gp", "quick", search="paper") == EvolutionConfig.preset("gp", "quick")


@pytest.mark.skipif(not COMMITTED.is_dir(), reason="committed quick runs are not in this checkout")
def test_paper_protocol_scores_the_committed_best_at_its_recorded_fitness() -> None:
    """Under `paper` every evaluation uses episode_seeds(seed, "fitness", 0, 10), whatever its
    index, and the committed best scores exactly the training fitness its run recorded."""
    config, seed = EvolutionConfig.preset("gp", "quick"), 0
    best = load_controller(COMMITTED / "best_controller.json")
    with Evaluator(config.scene, backend="serial") as ev:
        problem = GPProblem(config.gp, ev, episode_seeds(seed, "fitness", 0, 10), 4, config.resampling(seed))
        assert problem.resampling is None and problem.rescore([], np.array([]), 50) is None
        assert {problem.training_seeds(i) for i in (0, 49, 50, 999)} == {episode_seeds(0, "fitness", 0, 10)}
        ((fit, _),) = ev.fitness([best.table], problem.training_seeds(0))
    assert fit == best.provenance["fitness"]


def test_paper_run_files_have_no_new_columns(tmp_path: Path) -> None:
    """A paper-protocol, paper-search run writes the same history columns and provenance keys as
    before this change (no protocol, validation or search entries)."""
    run_evolution(EvolutionConfig.preset("gp", "smoke"), 0, tmp_path, backend="serial")
    header = (tmp_path / "history.csv").read_text().splitlines()[0]
    assert "validation" not in header and "rescored" not in header
    prov = load_controller(tmp_path / "best_controller.json").provenance
    assert not {"protocol", "validation_fitness", "search"} & set(prov)
    assert not {"protocol", "search", "unique_tables"} & set(
        json.loads((tmp_path / "config.json").read_text())["config"]
    )


# --------------------------------------------------------------------- resampled
def test_resampled_training_seeds_change_every_ge_and_never_touch_validation_or_test() -> None:
    """Each generation equivalent has its own 10 training episodes; none is a validation episode,
    a paper training episode or a test episode (purpose "evaluate", epochs 0 and 1, 100 each)."""
    config = EvolutionConfig.preset("gp", "quick", protocol="resampled")
    res = config.resampling(7)
    assert res is not None
    per_ge = [res.training_seeds(g) for g in range(20)]
    flat = [s for seeds in per_ge for s in seeds]
    assert len(set(flat)) == len(flat) == 200
    forbidden = set(res.validation_seeds()) | set(episode_seeds(7, "fitness", 0, 10))
    for epoch in (0, 1):
        forbidden |= set(episode_seeds(7, "evaluate", epoch, 100))
    assert not set(flat) & forbidden
    assert len(set(res.validation_seeds())) == config.validation_runs


def test_resampled_run_uses_only_training_and_validation_episodes() -> None:
    """A resampled smoke run asks the evaluator only for its GE training episodes and the fixed
    validation set, and the training episodes of GE g are used from evaluation 50 g on."""
    config = EvolutionConfig.preset("gp", "smoke", protocol="resampled", validation_runs=3, steps=30)
    problem, result, ev = _loop(config, 2)
    res = config.resampling(2)
    assert res is not None
    training = {s for g in range(config.evaluations // GENERATION) for s in res.training_seeds(g)}
    assert ev.seen == training | set(res.validation_seeds())
    assert problem.training_seeds(149) == res.training_seeds(2)
    assert [r["evaluations"] for r in problem.validation_log] == [50, 100]  # before each re-score
    assert result.history[1]["count_rescored"] == 50  # the population was re-scored at 50


def test_resampled_best_is_the_validation_champion(tmp_path: Path) -> None:
    """The run's best_controller.json is the member with the best validation fitness seen: its
    fitness on the validation episodes is the reported one, and no member of the final
    population's validated top scores better on them."""
    config = EvolutionConfig.preset(
        "gp", "smoke", protocol="resampled", validation_runs=3, validate_top=5, steps=30
    )
    out = run_evolution(config, 1, tmp_path, backend="serial")
    best = load_controller(tmp_path / "best_controller.json")
    res = config.resampling(1)
    assert res is not None
    with Evaluator(config.scene, backend="serial") as ev:
        ((val, _),) = ev.fitness([best.table], res.validation_seeds())
        assert val == best.provenance["validation_fitness"] == best.provenance["fitness"] == out.fitness
        # the loop's own best (on the last GE's training episodes) is not better on validation
        problem, loop_result, _ = _loop(config, 1)
        ((loop_val, _),) = ev.fitness([problem.table(loop_result.best)], res.validation_seeds())
    assert loop_val <= val
    rows = read_history(tmp_path / "history.csv")
    vals = [float(r["validation_fitness"]) for r in rows if r["validation_fitness"]]
    assert vals == sorted(vals) and vals[-1] == val  # the champion only improves


def test_resampled_resume_ends_like_an_uninterrupted_run(tmp_path: Path) -> None:
    """The champion and the validation log live in the checkpoint: a run stopped after its
    100-evaluation checkpoint and resumed writes the same files as one that was not stopped."""
    config = EvolutionConfig.preset(
        "gp", "smoke", protocol="resampled", validation_runs=2, evaluations=200, checkpoint_every=50, steps=30
    )
    run_evolution(config, 4, tmp_path / "full", backend="serial")

    class KilledError(Exception):
        pass

    import mkalpha_mj.evolve.controllers.problems as cp

    original = cp.ControllerProblem.evaluate

    def dying(self, individuals, first_index):  # type: ignore[no-untyped-def]
        if first_index >= 120:
            raise KilledError
        return original(self, individuals, first_index)

    cp.ControllerProblem.evaluate = dying  # type: ignore[method-assign]
    try:
        with pytest.raises(KilledError):
            run_evolution(config, 4, tmp_path / "cut", backend="serial")
    finally:
        cp.ControllerProblem.evaluate = original  # type: ignore[method-assign]
    run_evolution(config, 4, tmp_path / "cut", resume=True, backend="serial")
    for name in ("history.csv", "best_controller.json"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "full" / name).read_bytes()


# ------------------------------------------------------------------------ strong
@pytest.fixture(scope="module")
def paper_and_strong():  # type: ignore[no-untyped-def]
    """The paper and strong searches on the same 400-evaluation smoke run (30 decisions)."""
    paper = EvolutionConfig.preset("gp", "smoke", evaluations=400, steps=30)
    strong = EvolutionConfig.preset("gp", "smoke", search="strong", evaluations=400, steps=30)
    return (paper, *_loop(paper, 0)[:2]), (strong, *_loop(strong, 0)[:2])


def test_strong_search_reseeds_where_the_paper_search_does_not(paper_and_strong) -> None:  # type: ignore[no-untyped-def]
    """On the same smoke run the paper's reseeding threshold (1000 evaluations) never fires; the
    strong configuration's (200 without a new best) does, and both spend exactly the budget."""
    (paper, _, rp), (strong, _, rs) = paper_and_strong
    assert (strong.population, strong.reseed_after, strong.unique_tables) == (100, 200, True)
    assert paper.reseed_after > paper.evaluations
    assert rp.reseeds == 0 and rs.reseeds >= 1
    assert rs.evaluations == rp.evaluations == 400


def test_strong_search_keeps_every_table_in_the_population_distinct(paper_and_strong) -> None:  # type: ignore[no-untyped-def]
    """With unique tables no two members of the final population share a table, where the
    paper's search on the same budget ends with repeats (so the check can fail)."""
    for (_, problem, result), distinct in zip(paper_and_strong, (False, True), strict=True):
        tables = [problem.table(g) for g in result.population]
        assert (len(set(tables)) == len(tables)) is distinct


def test_unknown_protocol_or_search_is_named() -> None:
    """A bad protocol or search is a ValueError naming it."""
    with pytest.raises(ValueError, match="protocol 'fresh'"):
        EvolutionConfig.preset("gp", "smoke", protocol="fresh")
    with pytest.raises(ValueError, match="search 'best'"):
        EvolutionConfig.preset("gp", "smoke", search="best")


def test_score_unseen_uses_test_episodes_of_the_scene() -> None:
    """score_unseen scores a controller on episode_seed(seed, "evaluate", 0, r) in the given
    scene (its task's decisions included), none of them a training or validation episode, and
    gives the same rows as rollout.evaluate on those settings."""
    from mkalpha_mj.evaluate.rollout import evaluate, score_unseen

    config = EvolutionConfig.preset("gp", "smoke", steps=20)
    scene = config.scene
    frame = score_unseen((0,) * 16, scene, 4, 9)
    assert list(frame["seed"]) == list(episode_seeds(9, "evaluate", 0, 4))
    assert (frame["decisions"] == 20).all()
    res = EvolutionConfig.preset("gp", "smoke", protocol="resampled").resampling(9)
    assert res is not None
    assert not set(frame["seed"]) & (set(res.validation_seeds()) | set(episode_seeds(9, "fitness", 0, 10)))
    again = evaluate([(0,) * 16], scene, 4, "serial", seed=9)
    assert frame.equals(again)


def test_cli_protocol_and_search_reach_the_run(tmp_path: Path) -> None:
    """`mkalpha evolve gp --protocol resampled --search strong` runs with both: config.json names
    them, the population is 100, and the best's provenance carries its validation fitness."""
    from mkalpha_mj.cli import main

    out = tmp_path / "run"
    # argparse refuses an unknown protocol before anything runs (exit 2)
    assert main(["-q", "evolve", "gp", "--protocol", "fresh", "--out", str(out)]) == 2
    assert not out.exists()
    args = ["-q", "evolve", "gp", "--budget", "smoke", "--backend", "serial", "--out", str(out)]
    assert main([*args, "--protocol", "resampled", "--search", "strong", "--evaluations", "100"]) == 0
    saved = json.loads((out / "config.json").read_text())["config"]
    assert (saved["protocol"], saved["search"], saved["gp"]["population_size"]) == (
        "resampled",
        "strong",
        100,
    )
    prov = load_controller(out / "best_controller.json").provenance
    assert prov["protocol"] == "resampled" and prov["fitness"] == prov["validation_fitness"]
