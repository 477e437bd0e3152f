"""Successive halving's bookkeeping (docs/ceiling-and-design.md, "Successive halving")."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest

from mkalpha_mj.evolve.design.halving import (
    HalvingConfig,
    all_genomes,
    halving_schedule,
    mirror_genome,
    noise_figures,
    survivors,
)


def test_schedule_of_the_1365_mkalpha_layouts() -> None:
    """Each round keeps the better half (rounded up) until at most ``final`` remain; per layout
    the evaluations and both episode counts double up to their caps."""
    h = HalvingConfig(evaluations=4, max_evaluations=64, runs=2, max_runs=10, validation_runs=2, final=4)
    rounds = halving_schedule(math.comb(15, 4), h)
    assert [r.layouts for r in rounds] == [1365, 683, 342, 171, 86, 43, 22, 11, 6]
    assert [r.keep for r in rounds] == [683, 342, 171, 86, 43, 22, 11, 6, 4]
    assert [r.evaluations for r in rounds] == [4, 8, 16, 32, 64, 64, 64, 64, 64]
    assert [r.runs for r in rounds] == [2, 4, 8, 10, 10, 10, 10, 10, 10]
    assert [r.validation_runs for r in rounds] == [2, 4, 8, 10, 10, 10, 10, 10, 10]
    assert all(a.keep == b.layouts for a, b in itertools.pairwise(rounds))
    assert rounds[0].planned_episodes() == 1365 * (4 * 2 + 2)


@pytest.mark.parametrize(("n", "final", "layouts"), [(4, 4, []), (5, 4, [5]), (9, 2, [9, 5, 3]), (1, 1, [])])
def test_schedule_small_cases(n: int, final: int, layouts: list[int]) -> None:
    rounds = halving_schedule(n, HalvingConfig(final=final))
    assert [r.layouts for r in rounds] == layouts
    assert [r.index for r in rounds] == list(range(len(layouts)))
    if rounds:
        assert rounds[-1].keep == final


def test_survivors_break_ties_by_the_universe_order() -> None:
    order = ["a", "b", "c", "d"]
    assert survivors({"d": 1.0, "c": 2.0, "b": 1.0, "a": 0.0}, 2, order) == ["c", "b"]
    assert survivors({"d": 1.0, "b": 1.0}, 1, order) == ["b"]


def test_genomes_and_mirrors() -> None:
    """All C(slots, N) genomes, distinct, each with N ones; mirroring is an involution that
    takes slot i to -i mod slots (slot 0, forward, stays)."""
    genomes = all_genomes(15, 4)
    assert len(genomes) == len(set(genomes)) == 1365
    assert all(g.count("1") == 4 and len(g) == 15 for g in genomes)
    assert genomes[0] == "111100000000000"
    assert mirror_genome("110000000000000") == "100000000000001"
    assert mirror_genome("101000010000010") == "101000010000010"[0] + "101000010000010"[:0:-1]
    assert all(mirror_genome(mirror_genome(g)) == g for g in genomes)
    with pytest.raises(ValueError, match="cannot place 16 sensors"):
        all_genomes(15, 16)


def test_noise_figures_from_hand_built_scores() -> None:
    """Mirror pairs: each unordered pair once, a symmetric layout not paired with itself;
    the repeated round: mean absolute difference and rank correlation."""
    r0 = {"1100": 10.0, "1001": 14.0, "1010": 3.0, "0110": 5.0, "0011": 9.0}
    # mirrors (4 slots): 1100<->1001, 0110<->0011, 1010 is its own
    noise = noise_figures(r0, {"1100": 11.0, "1001": 13.0, "0110": 7.0})
    assert noise["mirror_pairs"] == 2
    assert noise["mirror_mean_abs_diff"] == pytest.approx((4.0 + 4.0) / 2)
    assert noise["mirror_sd_abs_diff"] == pytest.approx(0.0)
    assert noise["repeat_layouts"] == 3
    assert noise["repeat_mean_abs_diff"] == pytest.approx((1 + 1 + 2) / 3)
    assert noise["repeat_spearman"] == pytest.approx(1.0)


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match=r"is above halving\.max_runs"):
        HalvingConfig(runs=20, max_runs=10)
    with pytest.raises(ValueError, match="at least one layout"):
        halving_schedule(0, HalvingConfig())


def test_a_real_run_keeps_its_books(tmp_path: Path) -> None:
    """A real (1-sensor, smoke) design run: round r holds exactly the survivors of round r-1
    (the better half by validation score, ties by the universe's order), every search spends
    exactly its round's evaluations, the finalists are the last round's survivors and the
    answer is the best of them; the same seed gives the same run, another seed other episodes."""
    from mkalpha_mj.evolve.design.config import DesignConfig
    from mkalpha_mj.evolve.design.run import run_design

    config = DesignConfig.preset("smoke", sensors=1)
    result = run_design(config, 3, tmp_path / "a", backend="serial")
    rec = result.records
    alive = result.universe
    assert len(alive) == 15
    for plan in result.rounds:
        entries = {k.split(":", 1)[1]: e for k, e in rec.items() if k.startswith(f"r{plan.index}:")}
        assert sorted(entries) == sorted(alive) and plan.layouts == len(alive)
        assert all(e["evaluations"] == plan.evaluations for e in entries.values())
        alive = survivors({g: e["score"] for g, e in entries.items()}, plan.keep, result.universe)
    finals = {e["layout"]: e["score"] for k, e in rec.items() if k.startswith("final:")}
    assert sorted(finals) == sorted(alive)
    assert all(rec[f"final:{g}"]["evaluations"] == config.halving.final_evaluations for g in finals)
    assert result.layout == survivors(finals, 1, result.universe)[0] and result.score == finals[result.layout]
    again = run_design(config, 3, tmp_path / "b", backend="serial")
    assert (tmp_path / "a" / "journal.jsonl").read_bytes() == (tmp_path / "b" / "journal.jsonl").read_bytes()
    assert (again.layout, again.table) == (result.layout, result.table)
    other = run_design(config, 4, tmp_path / "c", backend="serial")
    first = {k: e["score"] for k, e in rec.items() if k.startswith("r0:")}
    assert first != {k: e["score"] for k, e in other.records.items() if k.startswith("r0:")}
