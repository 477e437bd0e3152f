"""Invariants of the sensor-placement GA (paper §3, Table 1): fitness, operators, runs, errors."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from helpers.event_log import EventLog

from mkalpha_mj import cli
from mkalpha_mj.benchmarks.ga_deap import benchmark, run_deap_ga
from mkalpha_mj.evolve.loop import bit_operators as ops
from mkalpha_mj.evolve.sensors.config import (
    DEFAULT_REGION_WEIGHTS,
    SensorGAConfig,
    build_model,
    parse_region_weights,
)
from mkalpha_mj.evolve.sensors.fitness import (
    VARIANTS,
    FitnessModel,
    enumerate_genomes,
    exact_optimum,
    genome_array,
    mean_points_literal,
    slot_regions,
)
from mkalpha_mj.evolve.sensors.ga import SensorLayoutProblem, run_ga
from mkalpha_mj.evolve.sensors.weights import weights_making_optimal
from mkalpha_mj.world.layout import PAPER_GENOME, SensorLayout

# Four hand-made desirability strings (regions 0..7, forward first):
STRINGS = np.array(
    [
        [1, 0, 0, 0, 0, 0, 0, 0],  # forward only
        [1, 1, 0, 0, 0, 0, 0, 1],  # forward, front-left, front-right
        [0, 0, 0, 0, 1, 0, 0, 0],  # back only
        [1, 1, 1, 1, 1, 1, 1, 1],  # everywhere
    ],
    dtype=bool,
)
REGIONS = slot_regions(15)  # [0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7]
ONE_AHEAD = "100000000000000"
CLUSTER = "110000000000011"  # slots 0, 1, 13, 14: three neighbouring pairs


def model(variant: str, **kw: float) -> FitnessModel:
    return FitnessModel.from_strings(variant, STRINGS, REGIONS, 4, **kw)


def test_regions_are_centred_on_forward() -> None:
    """Region r spans [45 r - 22.5, 45 r + 22.5): slot 0 alone is forward, the others pair up."""
    assert REGIONS.tolist() == [0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7]
    # starting region 0 at 0 deg instead: slot 5 (120 deg) is region 2, slot 14 (336) region 7
    assert slot_regions(15, region_start_deg=0.0).tolist() == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7]


def test_mean_points_by_hand() -> None:
    """Formula (1)'s numerator, worked by hand for the four strings.

    Paper genome (slots 0, 2, 7, 13 = regions 0, 1, 4, 7): per string the 15 genes score
    11.5, 13.5, 10 and 2.5 points, mean 9.375. One sensor ahead: 16, 10, 10.5, -5, mean
    7.875. The cluster 0, 1, 13, 14 has the same regions' shares as the paper genome: 9.375.
    """
    g = genome_array([PAPER_GENOME, ONE_AHEAD, CLUSTER])
    literal = mean_points_literal(g, STRINGS, REGIONS)
    assert literal.tolist() == [9.375, 7.875, 9.375]
    assert model("literal").mean_points(g) == pytest.approx([9.375, 7.875, 9.375], abs=1e-12)


@pytest.mark.parametrize(
    ("variant", "kw", "expected"),
    [
        ("literal", {}, [9.375 / 4, 7.875, 9.375 / 4]),
        ("fixed_count", {}, [9.375 / 4, -math.inf, 9.375 / 4]),
        ("sensor_cost", {"sensor_cost": 0.25}, [9.375 - 1.0, 7.875 - 0.25, 9.375 - 1.0]),
        ("redundancy", {"redundancy_penalty": 1.0}, [9.375 / 4, -math.inf, (9.375 - 3) / 4]),
    ],
)
def test_variant_fitness_by_hand(variant: str, kw: dict, expected: list[float]) -> None:
    """Each variant's fitness of the three hand-worked genomes, vectorised and per child."""
    m = model(variant, **kw)
    g = genome_array([PAPER_GENOME, ONE_AHEAD, CLUSTER])
    assert m.fitness(g).tolist() == pytest.approx(expected, abs=1e-12)
    for row, want in zip(g, expected, strict=True):
        assert m.fitness_one(tuple(int(b) for b in row)) == pytest.approx(want, abs=1e-12)


def test_infeasible_genomes_score_minus_infinity() -> None:
    """No sensor, more than max_sensors, or a wrong count in a fixed-count variant: -inf."""
    g = genome_array(["000000000000000", "111110000000000", "101000000000010"])
    assert model("literal").fitness(g).tolist() == [
        -math.inf,
        -math.inf,
        pytest.approx(model("literal").fitness(g[2:])[0]),
    ]
    assert model("fixed_count").fitness(g[2:])[0] == -math.inf
    assert model("literal").fitness_one((0,) * 15) == -math.inf


@pytest.mark.parametrize("variant", VARIANTS)
def test_fast_fitness_agrees_with_the_long_way_on_every_genome(variant: str) -> None:
    """Per-slot precomputation = scoring every gene against every string, for all 1,940
    genomes and random strings; the per-child path agrees with the vectorised one."""
    rng = np.random.default_rng(3)
    strings = rng.random((100, 8)) < np.array(DEFAULT_REGION_WEIGHTS)
    m = FitnessModel.from_strings(variant, strings, REGIONS, 4)
    g = enumerate_genomes(15, 4)
    assert g.shape == (1940, 15)
    assert len({tuple(r) for r in g}) == 1940
    assert sorted(set(g.sum(axis=1).tolist())) == [1, 2, 3, 4]
    long_way = FitnessModel.from_strings("literal", strings, REGIONS, 4)
    assert long_way.mean_points(g) == pytest.approx(mean_points_literal(g, strings, REGIONS))
    fast = m.fitness(g)
    one = np.array([m.fitness_one(tuple(int(b) for b in r)) for r in g])
    assert np.array_equal(np.isinf(fast), np.isinf(one))
    assert one[np.isfinite(one)] == pytest.approx(fast[np.isfinite(fast)], abs=1e-9)


def test_literal_formula_prefers_one_sensor() -> None:
    """With the default weights (expected shares), formula (1)'s optimum is one sensor ahead."""
    expected = FitnessModel.from_rates("literal", DEFAULT_REGION_WEIGHTS, REGIONS, 4)
    assert exact_optimum(expected).genomes == (ONE_AHEAD,)


def test_weights_for_the_paper_genome_under_fixed_count() -> None:
    """Fixed count: the paper genome (one slot in each of regions 1, 4, 7, each of which has a
    second slot) is optimal only if those three regions weigh the same, at least as much as the
    unused ones; the computed weights show this, and enumeration confirms them."""
    m = FitnessModel.from_rates("fixed_count", DEFAULT_REGION_WEIGHTS, REGIONS, 4)
    assert PAPER_GENOME not in exact_optimum(m)
    w = weights_making_optimal(m, PAPER_GENOME, DEFAULT_REGION_WEIGHTS)
    assert w.weights is not None and w.verified
    assert w.weights[0] == 0.7
    assert w.weights[1] == w.weights[4] == w.weights[7]
    assert w.weights[4] >= max(w.weights[r] for r in (2, 3, 5, 6))
    again = FitnessModel.from_rates("fixed_count", w.weights, REGIONS, 4)
    assert PAPER_GENOME in exact_optimum(again)


def test_no_weights_when_a_same_region_genome_always_wins() -> None:
    """Under redundancy a genome with a neighbouring pair loses to its same-region twin for any
    weights: the search says so instead of inventing weights."""
    m = FitnessModel.from_rates("redundancy", DEFAULT_REGION_WEIGHTS, REGIONS, 4)
    w = weights_making_optimal(m, "110000010000010", DEFAULT_REGION_WEIGHTS)  # 0 and 1 neighbour
    assert w.weights is None and "always beats" in w.reason


# ----------------------------------------------------------------- operators
MUTATIONS = [ops.insert_mutation, ops.inversion_mutation, ops.scramble_mutation, ops.swap_mutation]


def random_genomes(rng: np.random.Generator, count: int) -> list[tuple[int, ...]]:
    return [ops.random_genome(15, 1, 4, rng) for _ in range(count)]


@pytest.mark.parametrize("mutation", MUTATIONS, ids=lambda f: f.__name__)
def test_mutations_keep_length_and_sensor_count_and_inputs(mutation) -> None:  # type: ignore[no-untyped-def]
    """A mutation only rearranges genes: same length, same number of sensors, input untouched."""
    rng = np.random.default_rng(0)
    for g in random_genomes(rng, 300):
        before = tuple(g)
        child = mutation(g, rng)
        assert g == before
        assert len(child) == 15 and sum(child) == sum(g)
        assert set(child) <= {0, 1}


def _segment(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, int]:
    diff = [i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y]
    return diff[0], diff[-1]


def test_each_mutation_does_what_its_name_says() -> None:
    """On distinct genes: swap exchanges two, inversion reverses a segment, scramble permutes a
    segment, insert moves one gene to just after another."""
    rng = np.random.default_rng(1)
    g = tuple(range(15))
    for _ in range(200):
        s = ops.swap_mutation(g, rng)
        i, j = _segment(g, s)
        assert s[i] == g[j] and s[j] == g[i] and sum(x != y for x, y in zip(g, s, strict=True)) == 2
        v = ops.inversion_mutation(g, rng)
        i, j = _segment(g, v)
        assert v[i : j + 1] == g[i : j + 1][::-1]
        c = ops.scramble_mutation(g, rng)
        assert sorted(c) == list(g)
        if c != g:
            i, j = _segment(g, c)
            assert sorted(c[i : j + 1]) == list(g[i : j + 1])
        n = ops.insert_mutation(g, rng)
        moved = [k for k in range(15) if n.index(k) != k]
        assert sorted(n) == list(g)
        # (j = i + 1 moves a gene to where it already is)
        assert n == g or any(tuple(x for x in n if x != m) == tuple(x for x in g if x != m) for m in moved)


def test_crossover_takes_a_head_and_a_tail_at_every_cut() -> None:
    """The child is a[:cut] + b[cut:] with cut in 1..n-1, every cut occurs, parents untouched."""
    rng = np.random.default_rng(2)
    a, b = (1,) * 15, (0,) * 15
    cuts = set()
    for _ in range(2000):
        child = ops.one_point_crossover(a, b, rng)
        cut = sum(child)
        assert child == a[:cut] + b[cut:]
        cuts.add(cut)
    assert cuts == set(range(1, 15))
    assert a == (1,) * 15 and b == (0,) * 15


@pytest.mark.parametrize(("lo", "hi"), [(1, 4), (4, 4), (2, 3)])
def test_repair_respects_the_limits_and_changes_no_more_than_needed(lo: int, hi: int) -> None:
    """Repair removes sensors only from an overfull genome and adds only to a short one."""
    rng = np.random.default_rng(4)
    for _ in range(500):
        g = tuple(int(x) for x in rng.integers(0, 2, 15))
        before = tuple(g)
        r = ops.repair(g, lo, hi, rng)
        assert g == before and len(r) == 15
        assert lo <= sum(r) <= hi
        if sum(g) > hi:
            assert all(x <= y for x, y in zip(r, g, strict=True))
        elif sum(g) < lo:
            assert all(x >= y for x, y in zip(r, g, strict=True))
        else:
            assert r == g


@pytest.mark.parametrize(("lo", "hi"), [(1, 4), (4, 4)])
def test_breed_keeps_length_limit_and_parents(lo: int, hi: int) -> None:
    """The GA's fused breed gives feasible children of the right length, leaves parents alone,
    and is a function of the generator state."""
    rng = np.random.default_rng(5)
    parents = [ops.random_genome(15, lo, hi, rng) for _ in range(100)]
    for a, b in itertools.pairwise(parents):
        saved = (tuple(a), tuple(b))
        kw = {
            "crossover_prob": 0.9,
            "mutation_prob": 0.9,
            "mutations": tuple(ops.MUTATIONS),
            "min_ones": lo,
            "max_ones": hi,
        }
        state = rng.bit_generator.state
        child = ops.breed(a, b, rng, **kw)
        rng.bit_generator.state = state
        assert ops.breed(a, b, rng, **kw) == child
        assert (a, b) == saved and len(child) == 15 and lo <= sum(child) <= hi


def test_random_genomes_are_feasible_and_varied() -> None:
    """Random individuals have 1..max sensors, every count occurs."""
    rng = np.random.default_rng(6)
    counts = {sum(g) for g in random_genomes(rng, 400)}
    assert counts == {1, 2, 3, 4}


# ----------------------------------------------------------------------- runs
# 10 slots, 3 sensors (175 genomes), other weights, and a population of 20 that cannot hold
# the whole space at the start
SMALL = dict(
    robot_diameter_m=0.07,
    max_sensors=3,
    population_size=20,
    region_weights=(0.9, 0.2, 0.6, 0.3, 0.5, 0.3, 0.6, 0.2),
)


@pytest.mark.parametrize("kw", [SMALL, {}], ids=["small", "paper-robot"])
def test_ga_reaches_the_enumerated_optimum_on_the_smoke_budget(kw: dict) -> None:
    """Every variant's best after the smoke budget ties the exact optimum by enumeration."""
    cfg = SensorGAConfig.preset("smoke", **kw)
    result = run_ga(cfg, seed=1)
    assert [v.variant for v in result.variants] == list(VARIANTS)
    for v in result.variants:
        assert v.reached_optimum, v.variant
        assert v.genome in v.optimum.genomes
        assert v.fitness == pytest.approx(v.optimum.fitness, abs=1e-9)
        assert v.evaluations == cfg.evaluations


def test_same_seed_same_files_other_seed_differs(tmp_path) -> None:
    """A run is a function of its seed: identical history.csv and best_layout.json."""
    cfg = SensorGAConfig.preset("smoke", variants=("fixed_count", "redundancy"))
    run_ga(cfg, 7, tmp_path / "a")
    run_ga(cfg, 7, tmp_path / "b")
    run_ga(cfg, 8, tmp_path / "c")
    for name in ("history.csv", "best_layout.json", "config.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    assert (tmp_path / "a" / "history.csv").read_bytes() != (tmp_path / "c" / "history.csv").read_bytes()


def test_observers_get_the_progress_lines_then_the_curves_of_history_csv(tmp_path) -> None:
    """A GA run tells each observer: on_start (no rows), each variant's status lines (those the
    progress callback gets), then one row per history.csv evaluation count holding every
    variant's best and mean fitness exactly as the file does, on_finish(None, None) (a layout
    has no controller), close; the files are those of a run without observers."""
    import csv

    cfg = SensorGAConfig.preset("smoke", variants=("fixed_count", "literal"))
    log, lines = EventLog(), []
    run_ga(cfg, 3, tmp_path / "a", lines.append, observers=[log])
    run_ga(cfg, 3, tmp_path / "b")
    with open(tmp_path / "a" / "history.csv", newline="") as f:
        history = list(csv.DictReader(f))
    counts = sorted({int(r["evaluations"]) for r in history})
    assert log.kinds() == ["start", *["generation"] * len(counts), "finish", "close"]
    assert log.calls[0] == ("start", [])
    assert log.lines == lines and {line.split(":")[0] for line in lines} == {"ga fixed_count", "ga literal"}
    for row, count in zip(log.rows(), counts, strict=True):
        for r in (r for r in history if int(r["evaluations"]) == count):
            assert row[f"{r['variant']}_best_fitness"] == float(r["best_fitness"])
            assert row[f"{r['variant']}_mean_fitness"] == float(r["mean_fitness"])
        assert len(row) == 4
    assert log.finish() == (None, None)
    for name in ("history.csv", "best_layout.json", "config.json"):  # summary.md holds timings
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_output_files_hold_together(tmp_path) -> None:
    """The files the issue lists exist; best_layout.json has one object per variant whose genome
    is a valid layout with matching slots and angles, and whose fitness is recomputed exactly
    from the strings saved in config.json (so those strings are the run's)."""
    cfg = SensorGAConfig.preset("smoke", variants=("literal", "redundancy"))
    run_ga(cfg, 3, tmp_path)
    for name in (
        "config.json",
        "history.csv",
        "best_layout.json",
        "summary.md",
        "convergence.png",
        "layouts_polar.png",
    ):
        assert (tmp_path / name).stat().st_size > 0
    conf = json.loads((tmp_path / "config.json").read_text())
    assert conf["seed"] == 3 and len(conf["config"]["region_weights"]) == 8
    assert SensorGAConfig.from_json(conf["config"]) == cfg
    strings = np.array([[c == "1" for c in s] for s in conf["derived"]["desirability_strings"]])
    assert strings.shape == (cfg.n_strings, 8)
    rows = json.loads((tmp_path / "best_layout.json").read_text())
    assert [r["variant"] for r in rows] == ["literal", "redundancy"]
    for r in rows:
        assert {"variant", "genome", "slots", "angles_deg", "fitness", "exact_optimum_fitness"} <= r.keys()
        layout = SensorLayout.from_genome(r["genome"])
        assert list(layout.slots or ()) == r["slots"] and list(layout.angles_deg) == r["angles_deg"]
        m = build_model(cfg, r["variant"], strings)
        assert m.fitness(genome_array(r["genome"]))[0] == r["fitness"]
        points = mean_points_literal(genome_array(r["genome"]), strings, REGIONS)[0]
        if r["variant"] == "literal":
            assert r["fitness"] == pytest.approx(points / len(r["slots"]), abs=1e-12)
    lines = (tmp_path / "history.csv").read_text().splitlines()
    assert lines[0] == "variant,evaluations,best_fitness,mean_fitness"
    assert [int(x.split(",")[1]) for x in lines[1:5]] == [1000, 2000, 3000, 4000]
    summary = (tmp_path / "summary.md").read_text()
    assert PAPER_GENOME in summary and "0.7" in summary


def test_problem_encodes_and_decodes_genomes() -> None:
    """encode/decode round-trip (checkpoints) and decode refuses an infeasible genome."""
    cfg = SensorGAConfig.preset("smoke")
    p = SensorLayoutProblem(build_model(cfg, "literal", STRINGS), cfg)
    g = tuple(int(c) for c in PAPER_GENOME)
    assert p.decode(p.encode(g)) == g
    with pytest.raises(ValueError, match="more than max_sensors"):
        p.decode("111110000000000")


def test_deap_version_is_a_working_ga() -> None:
    """The benchmark's DEAP comparison finds the exact optimum too (it is the same GA)."""
    cfg = SensorGAConfig.preset("smoke")
    for variant in ("literal", "fixed_count"):
        m = build_model(cfg, variant, STRINGS)
        genome, fit = run_deap_ga(m, cfg, seed=0)
        assert genome in exact_optimum(m)
        assert fit == pytest.approx(exact_optimum(m).fitness, abs=1e-9)


def test_benchmark_reports_both_figures() -> None:
    """benchmark() gives ga_evals_per_s and ga_vs_deap as positive numbers (no timing limits)."""
    out = benchmark(evaluations=400, rounds=1)
    assert set(out) == {"ga_evals_per_s", "ga_vs_deap"}
    assert all(math.isfinite(v) and v > 0 for v in out.values())


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"region_weights": (0.7, 1.2, 0.4, 0.25, 0.1, 0.25, 0.4, 0.55)}, r"1\.2 \(region 1\)"),
        ({"region_weights": (0.7, -0.1, 0.4, 0.25, 0.1, 0.25, 0.4, 0.55)}, r"-0\.1"),
        ({"region_weights": (0.7, 0.5)}, r"8 numbers.*got 2"),
        ({"max_sensors": 0}, r"max_sensors=0 is outside 1\.\.8"),
        ({"max_sensors": 9}, r"max_sensors=9 is outside 1\.\.8"),
        ({"evaluations": 150}, r"150 evaluations is smaller than the population \(200\)"),
        ({"crossover_prob": 1.5}, r"crossover_prob=1\.5"),
        ({"variants": ("literal", "nope")}, r"'nope'"),
    ],
)
def test_bad_config_is_one_line_naming_the_value(kw: dict, match: str) -> None:
    """Bad settings raise a one-line ValueError that names the value."""
    with pytest.raises(ValueError, match=match) as info:
        SensorGAConfig(**kw)
    assert "\n" not in str(info.value)


def test_bad_weights_text() -> None:
    """A weight that is not a number is named."""
    with pytest.raises(ValueError, match="'x'"):
        parse_region_weights("0.7,x")


@pytest.mark.parametrize(
    "argv",
    [
        ["--weights", "0.7,1.2,0.4,0.25,0.1,0.25,0.4,0.55"],
        ["--weights", "0.7,0.5,0.5"],
        ["--max-sensors", "0"],
        ["--max-sensors", "16"],
        ["--population", "300", "--evaluations", "100"],
    ],
)
def test_cli_bad_input_exits_2_with_one_line(argv: list[str], tmp_path, capsys) -> None:
    """`mkalpha ga` with bad input: exit status 2, one stderr line, nothing written."""
    out = tmp_path / "out"
    assert cli.main(["ga", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("mkalpha ga: error: ")
    assert not out.exists()


def test_cli_runs_the_smoke_budget(tmp_path, capsys) -> None:
    """`mkalpha ga --budget smoke` writes the result files and prints each variant's best."""
    assert (
        cli.main(
            [
                "-q",
                "ga",
                "--budget",
                "smoke",
                "--variant",
                "fixed_count",
                "--seed",
                "2",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "fixed_count:" in printed
    rows = json.loads((tmp_path / "best_layout.json").read_text())
    assert [r["variant"] for r in rows] == ["fixed_count"]
    assert rows[0]["fitness"] == pytest.approx(rows[0]["exact_optimum_fitness"], abs=1e-9)


def _tick_boxes_overlap(fig, ax) -> bool:  # type: ignore[no-untyped-def]
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    lo, hi = ax.get_xlim()
    boxes = [
        t.get_window_extent(renderer)
        for tick, t in ((tk, tk.label1) for tk in ax.xaxis.get_major_ticks() + ax.xaxis.get_minor_ticks())
        if t.get_visible() and t.get_text() and lo <= tick.get_loc() <= hi
    ]
    return any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])


@pytest.mark.parametrize("span", [(200, 1000), (100, 200_000), (300, 2_000)])
def test_log_axis_tick_labels_do_not_overlap(span: tuple[int, int]) -> None:
    """convergence.png's evaluation axis (docs/decisions.md D16): on a 3-inch panel the visible tick labels
    of a
    log axis over one to three decades never overlap (matplotlib's default, which labels the minor
    ticks of a short log axis, overlaps on the first two spans), and at least two are labelled."""
    from matplotlib.figure import Figure

    from mkalpha_mj.evolve.sensors.report import log_axis

    fig = Figure(figsize=(3.0, 3.0), layout="constrained")
    ax = fig.subplots()
    ax.plot(np.geomspace(*span, 50), np.linspace(0, 1, 50))
    log_axis(ax.xaxis)
    assert not _tick_boxes_overlap(fig, ax)
    lo, hi = ax.get_xlim()
    shown = [t for t in ax.xaxis.get_major_ticks() if t.label1.get_text() and lo <= t.get_loc() <= hi]
    assert len(shown) >= 2


def test_ga_figures_in_each_format(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """--format: run_ga writes convergence and layouts_polar as png, svg or pdf (smoke budget)."""
    cfg = SensorGAConfig.preset("smoke", variants=("fixed_count",))
    for fmt, magic in (("png", b"\x89PNG"), ("svg", b"<?xml"), ("pdf", b"%PDF")):
        run_ga(cfg, 0, tmp_path / fmt, figure_format=fmt)
        for stem in ("convergence", "layouts_polar"):
            assert (tmp_path / fmt / f"{stem}.{fmt}").read_bytes().startswith(magic)


# ------------------------------------------------------------------ the fast loop
@pytest.mark.parametrize(("lo", "hi"), [(1, 4), (4, 4), (2, 3), (1, 15)])
def test_breed_mask_is_breed_on_bit_masks(lo: int, hi: int) -> None:
    """breed_mask on masks, given the uniforms breed would draw, makes breed's child for every
    parent pair, sensor limit and mutation set (including each mutation alone)."""
    rng = np.random.default_rng(11)
    n = 15
    parents = [tuple(int(x) for x in rng.integers(0, 2, n)) for _ in range(400)]
    for k, (a, b) in enumerate(itertools.pairwise(parents)):
        names = tuple(ops.MUTATIONS) if k % 5 == 4 else (tuple(ops.MUTATIONS)[k % 5],)
        kw = {"crossover_prob": 0.9, "mutation_prob": 0.9, "mutations": names, "min_ones": lo, "max_ones": hi}
        state = rng.bit_generator.state
        child = ops.breed(a, b, rng, **kw)  # type: ignore[arg-type]
        after = rng.bit_generator.state
        rng.bit_generator.state = state
        u = rng.random(6 + 2 * n).tolist()
        assert rng.bit_generator.state == after  # breed draws exactly these uniforms
        codes = tuple(ops.MUTATION_CODES[m] for m in names)
        mask = ops.breed_mask(ops.genome_mask(a), ops.genome_mask(b), u, n, 0.9, 0.9, codes, lo, hi)
        assert ops.mask_genome(mask, n) == child


def _loop_results_equal(a, b) -> bool:  # type: ignore[no-untyped-def]
    return (
        a.history == b.history
        and a.best == b.best
        and a.best_fitness == b.best_fitness
        and a.population == b.population
        and np.array_equal(a.fitness, b.fitness)
        and a.evaluations == b.evaluations
    )


@pytest.mark.parametrize("variant", VARIANTS)
def test_fast_loop_gives_the_shared_loops_result(variant: str) -> None:
    """run_masks (bit masks, memoised fitness, worst kept in a heap) returns exactly what the
    shared steady-state loop returns: history rows, best, final population and fitness, for
    the GA's loop settings and for another population, tournament, log period and a budget
    that ends between rows."""
    from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
    from mkalpha_mj.evolve.loop.steady_state import run
    from mkalpha_mj.evolve.sensors.ga import run_masks

    strings = np.random.default_rng(3).random((100, 8)) < np.array(DEFAULT_REGION_WEIGHTS)
    loops = [
        (SensorGAConfig(evaluations=3000, budget="custom"), SteadyStateConfig(200, 3, 3000, log_every=100)),
        (
            SensorGAConfig(evaluations=1234, population_size=30, tournament_size=5, budget="custom"),
            SteadyStateConfig(30, 5, 1234, log_every=7, n_parents=3),
        ),
    ]
    for cfg, loop in loops:
        problem = SensorLayoutProblem(build_model(cfg, variant, strings), cfg)
        for seed in (0, 1):
            assert _loop_results_equal(run(problem, loop, seed), run_masks(problem, loop, seed))


def test_fast_loop_refuses_loops_it_does_not_cover() -> None:
    """run_masks names what it does not cover (batches, reseeding) instead of running it."""
    from mkalpha_mj.evolve.loop.contract import SteadyStateConfig
    from mkalpha_mj.evolve.sensors.ga import run_masks

    cfg = SensorGAConfig.preset("smoke")
    problem = SensorLayoutProblem(build_model(cfg, "literal", STRINGS), cfg)
    batched = SteadyStateConfig(200, 3, 400, batch_size=4)
    reseeding = SteadyStateConfig(200, 3, 400, reseed_after=50)
    for loop in (batched, reseeding):
        with pytest.raises(ValueError, match=r"steady_state\.run"):
            run_masks(problem, loop, 0)
