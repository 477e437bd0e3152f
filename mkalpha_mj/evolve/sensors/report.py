"""Files and figures of a sensor-GA run (paper §3; docs/design.md, "Sensor GA files").

:func:`write_outputs` writes, under one directory:

* ``config.json``: the whole resolved config, the seed, and what was derived
  from them (slots, their angles and regions, the drawn strings);
* ``history.csv``: ``variant, evaluations, best_fitness, mean_fitness`` every
  ``log_every`` evaluations;
* ``best_layout.json``: one object per variant (``variant, genome, slots,
  angles_deg, fitness, exact_optimum_fitness`` and the comparison with the
  exact optimum and with the paper's genome);
* ``summary.md``: the study table and what it shows;
* ``convergence.png`` and ``layouts_polar.png`` (the latter like the paper's Fig. 2).

Figures use :class:`matplotlib.figure.Figure` directly (no pyplot state).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.evolve.sensors.config import (
    DEFAULT_REGION_WEIGHTS,
    SensorGAResult,
    VariantResult,
    build_model,
)
from mkalpha_mj.evolve.sensors.fitness import (
    N_REGIONS,
    REGION_WIDTH_DEG,
    slot_regions,
)
from mkalpha_mj.evolve.sensors.weights import WeightsForGenome
from mkalpha_mj.util.safe_io import atomic_path, atomic_write_text
from mkalpha_mj.world.layout import PAPER_GENOME, SensorLayout, slot_angle_deg

__all__ = ["HISTORY_COLUMNS", "best_layout_rows", "curve_rows", "write_outputs"]

HISTORY_COLUMNS = ("variant", "evaluations", "best_fitness", "mean_fitness")
REGION_NAMES = (
    "forward",
    "front-left",
    "left",
    "back-left",
    "back",
    "back-right",
    "right",
    "front-right",
)
FIGURE_DPI = 100


def write_outputs(result: SensorGAResult, out_dir: Path, figure_format: str = "png") -> None:
    """Write every file of a run under ``out_dir`` (created if needed); figures as ``figure_format``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "config.json", json.dumps(_config_json(result), indent=2) + "\n")
    atomic_write_text(out_dir / "history.csv", _history_csv(result))
    atomic_write_text(out_dir / "best_layout.json", json.dumps(best_layout_rows(result), indent=2) + "\n")
    atomic_write_text(out_dir / "summary.md", _summary_md(result))
    _convergence_figure(result, out_dir / f"convergence.{figure_format}")
    _polar_figure(result, out_dir / f"layouts_polar.{figure_format}")


# ----------------------------------------------------------------------- data
def _slot_regions(result: SensorGAResult) -> np.ndarray:
    return slot_regions(result.config.n_slots, result.config.region_start_deg)


def _config_json(result: SensorGAResult) -> dict[str, Any]:
    cfg = result.config
    start = cfg.region_start_deg
    return {
        "seed": result.seed,
        "config": cfg.to_json(),
        "derived": {
            "n_slots": cfg.n_slots,
            "slot_angles_deg": [slot_angle_deg(i, cfg.n_slots) for i in range(cfg.n_slots)],
            "slot_regions": [int(r) for r in _slot_regions(result)],
            "regions": [
                {
                    "region": r,
                    "name": REGION_NAMES[r],
                    "from_deg": start + r * REGION_WIDTH_DEG,
                    "to_deg": start + (r + 1) * REGION_WIDTH_DEG,
                    "weight": cfg.region_weights[r],
                }
                for r in range(N_REGIONS)
            ],
            "strings_drawn": "once per run, shared by all variants",
            "string_ones_share": [float(x) for x in result.strings.mean(axis=0)],
            "desirability_strings": ["".join("1" if b else "0" for b in row) for row in result.strings],
            "max_sensors_enforced_by": "repair",
            "paper_genome": PAPER_GENOME,
        },
    }


def _history_rows(result: SensorGAResult) -> list[tuple[str, int, float, float]]:
    """The rows of ``history.csv``: (variant, evaluations, best, mean) every ``log_every``
    evaluations, variant by variant."""
    every = result.config.log_every
    rows = []
    for v in result.variants:
        logged = [r for r in v.history if r["evaluations"] % every == 0]
        if v.history and v.history[-1]["evaluations"] % every:
            logged.append(v.history[-1])  # a budget that is not a multiple ends with its own row
        rows += [
            (v.variant, r["evaluations"], float(r["best_fitness"]), float(r["mean_fitness"])) for r in logged
        ]
    return rows


def _history_csv(result: SensorGAResult) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(HISTORY_COLUMNS)
    for variant, evaluations, best, mean in _history_rows(result):
        writer.writerow([variant, evaluations, repr(best), repr(mean)])
    return buf.getvalue()


def curve_rows(result: SensorGAResult) -> list[dict[str, float]]:
    """The run's curves as history rows (what :mod:`mkalpha_mj.evolve.loop.observers` reports):
    the rows of ``history.csv`` pivoted to one per evaluation count, with the columns
    ``<variant>_best_fitness`` and ``<variant>_mean_fitness`` (best columns first, variants
    in name order)."""
    history = pd.DataFrame(_history_rows(result), columns=list(HISTORY_COLUMNS))
    wide = history.pivot_table(
        index="evaluations", columns="variant", values=["best_fitness", "mean_fitness"]
    )
    return [
        {f"{variant}_{column}": float(value) for (column, variant), value in row.items()}
        for _, row in wide.iterrows()
    ]


def _weights_json(w: WeightsForGenome) -> dict[str, Any]:
    return {
        "weights": list(w.weights) if w.weights is not None else None,
        "changed": {str(r): {"from": a, "to": b} for r, (a, b) in w.changed.items()},
        "l1_change": w.l1_change,
        "verified_by_enumeration": w.verified,
        "genomes_tied_at_optimum": w.n_tied,
        "reason": w.reason or None,
    }


def best_layout_rows(result: SensorGAResult) -> list[dict[str, Any]]:
    """The ``best_layout.json`` objects, one per variant."""
    rows = []
    for v in result.variants:
        rows.append(
            {
                "variant": v.variant,
                "genome": v.genome,
                "slots": list(v.layout.slots or ()),
                "angles_deg": list(v.layout.angles_deg),
                "fitness": v.fitness,
                "exact_optimum_fitness": v.optimum.fitness,
                "reached_optimum": v.reached_optimum,
                "evaluations_to_optimum": v.evaluations_to_optimum,
                "optimal_genomes": list(v.optimum.genomes),
                "genomes_enumerated": v.optimum.n_enumerated,
                "paper_genome": PAPER_GENOME,
                "paper_genome_fitness": v.paper_fitness if math.isfinite(v.paper_fitness) else None,
                "paper_genome_optimal": v.paper_optimal,
                "weights_making_paper_genome_optimal": _weights_json(v.weights_for_paper),
                "evaluations": v.evaluations,
            }
        )
    return rows


# -------------------------------------------------------------------- summary
def _angles(layout: SensorLayout) -> str:
    return ", ".join(f"{a:g}" for a in layout.angles_deg)


def _weights_line(weights: tuple[float, ...]) -> str:
    return ", ".join(f"{REGION_NAMES[r]} {w:g}" for r, w in enumerate(weights))


def _summary_md(result: SensorGAResult) -> str:
    cfg = result.config
    share = result.strings.mean(axis=0)
    assumed = tuple(cfg.region_weights) == DEFAULT_REGION_WEIGHTS
    lines = [
        "# Sensor-placement GA (paper §3, Table 1)",
        "",
        f"Seed {result.seed}; budget `{cfg.budget}`: {cfg.evaluations:,} fitness evaluations per "
        f"variant; population {cfg.population_size}; tournament {cfg.tournament_size}; 1-point "
        f"crossover p = {cfg.crossover_prob:g}; mutation p = {cfg.mutation_prob:g} "
        f"({', '.join(cfg.mutation_ops)}, one drawn at random); replace worst; "
        f"{cfg.n_slots} slots; at most {cfg.max_sensors} sensors, enforced by repair.",
        "",
        "**Region weights** (region 0 forward, counter-clockwise, each 45 degrees wide, region 0 "
        f"from {cfg.region_start_deg:g} to {cfg.region_start_deg + REGION_WIDTH_DEG:g} degrees): "
        f"{_weights_line(cfg.region_weights)}. "
        + (
            "Only forward 0.7 is the paper's; the other seven are our assumption (linear fall of "
            "0.15 per region to 0.1 behind, symmetric)."
            if assumed
            else "These weights were set for this run."
        ),
        "",
        f"**Desirability strings**: {cfg.n_strings}, drawn once per run and shared by all "
        f"variants (a fixed fitness: replace-worst keeps no lucky draws, and the exact optimum "
        f"is well defined). Share of 1-bits per region in this run: "
        f"{', '.join(f'{x:.2f}' for x in share)}.",
        "",
        "| variant | GA best genome | angles (deg) | fitness | exact optimum | GA reached it "
        "| optimal genomes | paper genome's fitness | paper genome optimal |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for v in result.variants:
        opt = v.optimum
        shown = ", ".join(f"`{g}`" for g in opt.genomes[:4])
        more = f" and {len(opt.genomes) - 4} more" if len(opt.genomes) > 4 else ""
        lines.append(
            f"| {v.variant} | `{v.genome}` | {_angles(v.layout)} | {v.fitness:.4f} "
            f"| {opt.fitness:.4f} | {'yes' if v.reached_optimum else 'no'} | {shown}{more} "
            f"| {v.paper_fitness:.4f} | {'yes' if v.paper_optimal else 'no'} |"
        )
    lines += [
        "",
        f"The exact optimum scores every genome with 1 to {cfg.max_sensors} sensors "
        f"({result.variants[0].optimum.n_enumerated:,} genomes); fixed-count variants "
        "give the genomes with another count -inf.",
        "",
    ]
    lines += _findings(result)
    lines += _weights_section(result)
    lines += [
        "## Timing",
        "",
        "| variant | evaluations | seconds | evaluations/s |",
        "| --- | --- | --- | --- |",
    ]
    for v in result.variants:
        lines.append(
            f"| {v.variant} | {v.evaluations:,} | {v.seconds:.2f} "
            f"| {v.evaluations / max(v.seconds, 1e-9):,.0f} |"
        )
    lines += [
        "",
        "Figures: `convergence.png` (best and mean fitness against evaluations), "
        "`layouts_polar.png` (the best layouts over the region weights, like the paper's "
        "Fig. 2).",
        "",
    ]
    return "\n".join(lines)


def _findings(result: SensorGAResult) -> list[str]:
    out = ["## What it shows", ""]
    for v in result.variants:
        k = v.layout.n_sensors
        opt_k = sorted({g.count("1") for g in v.optimum.genomes})
        regions = sorted({REGION_NAMES[int(r)] for r in _slot_regions(result)[list(v.layout.slots or ())]})
        out.append(
            f"- **{v.variant}**: the GA's best has {k} sensor{'s' * (k != 1)} "
            f"(in {', '.join(regions)}); every exact optimum has "
            f"{' or '.join(str(x) for x in opt_k)} sensor{'s' * (opt_k != [1])}; "
            + (
                f"{len(v.optimum.genomes)} genomes share the optimum (slots of one region score the same); "
                if len(v.optimum.genomes) > 1
                else "it is unique; "
            )
            + (
                f"the GA's best first tied it after {v.evaluations_to_optimum:,} evaluations "
                f"(of {v.evaluations:,}; logged every {_fine_step(v)})."
                if v.evaluations_to_optimum is not None
                else "the GA never reached it."
            )
        )
    out += [
        "",
        "Why: with the strings fixed, the mean total points of a genome are `base + sum of "
        "gain[s]` over its sensors, with `gain[s] = 4 q - 1.5` and `base = sum over all slots "
        "of (1 - 1.5 q)` (q = share of 1-bits of the slot's region). Formula (1) divides by the "
        "number of sensors, so while `base` is positive (any weights that are not high all "
        "round) one sensor in the best region wins: the literal formula prefers a single "
        "sensor. With the count held fixed, each sensor adds its own `gain`, independently of "
        "the others: the best genome is the slots of the highest-weighted regions, which "
        "puts the second sensor of a region before the best slot of a lower one.",
        "",
    ]
    model = build_model(result.config, "literal", result.strings)
    gains = [
        float(model.gain[list(model.regions).index(r)]) if r in model.regions else math.nan
        for r in range(N_REGIONS)
    ]
    out += [
        f"In this run `base` = {model.base:.3f}; `gain` per region: "
        + ", ".join(f"{REGION_NAMES[r]} {g:+.2f}" for r, g in enumerate(gains))
        + ".",
        "",
    ]
    return out


def _fine_step(v: VariantResult) -> int:
    ev = sorted({int(r["evaluations"]) for r in v.history})
    return min((b - a for a, b in itertools.pairwise(ev)), default=v.evaluations)


def _weights_section(result: SensorGAResult) -> list[str]:
    out = [
        f"## Weights that make the paper's genome `{PAPER_GENOME}` optimal",
        "",
        "A linear programme over the 8 weights (forward held at the paper's 0.7, all in "
        "[0, 1]) finds the weights nearest (sum of absolute changes) to the ones above under "
        "which the paper's genome is optimal in expectation (share of 1-bits = weight), "
        "against every other genome; the answer is checked by enumeration.",
        "",
        "| variant | weights needed | changed from the above | genomes tied at the optimum | verified |",
        "| --- | --- | --- | --- | --- |",
    ]
    for v in result.variants:
        w = v.weights_for_paper
        if w.weights is None:
            out.append(f"| {v.variant} | none: {w.reason} | | | |")
            continue
        changed = "; ".join(f"{REGION_NAMES[r]} {a:g} -> {b:g}" for r, (a, b) in w.changed.items())
        out.append(
            f"| {v.variant} | {', '.join(f'{x:g}' for x in w.weights)} "
            f"| {changed or 'none'} | {w.n_tied} | {'yes' if w.verified else 'no'} |"
        )
    out += [
        "",
        "In expectation the paper's genome can only tie: a slot of the same region "
        "scores the same, and where its regions also need equal weights, a run's 100 random "
        "strings decide between the tied genomes by chance.",
        "",
    ]
    return out


# -------------------------------------------------------------------- figures
def _count_label(value: float, _pos: object = None) -> str:
    """A count in few characters: 200, 1k, 20k, 200k, 1M."""
    for div, suffix in ((1e6, "M"), (1e3, "k")):
        if value >= div:
            return f"{value / div:g}{suffix}"
    return f"{value:g}"


def log_axis(axis: Any) -> None:
    """A log-scaled axis whose tick labels do not overlap (docs/decisions.md D16).

    Major ticks at 1, 2 and 5 per decade, labelled compactly (``200``, ``1k``,
    ``20k``), only where the axis spans under 2 decades, else at the powers of
    10 alone; minor ticks unlabelled (matplotlib's default labels them too on a
    short log axis, and they overlap).
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax = axis.axes
    if axis.axis_name == "x":
        ax.set_xscale("log")
        lo, hi = ax.get_xlim()
    else:
        ax.set_yscale("log")
        lo, hi = ax.get_ylim()
    decades = math.log10(max(hi, 1e-12) / max(lo, 1e-12))
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0) if decades < 2 else (1.0,)))
    axis.set_major_formatter(FuncFormatter(_count_label))
    axis.set_minor_formatter(NullFormatter())


def _convergence_figure(result: SensorGAResult, path: Path) -> None:
    from matplotlib.figure import Figure

    n = len(result.variants)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(5.0 * cols, 3.0 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, v in zip(axes.flat, result.variants, strict=False):
        logged = list({int(r["evaluations"]): r for r in v.history}.values())  # one per count
        ev = [r["evaluations"] for r in logged]
        ax.plot(ev, [r["best_fitness"] for r in logged], label="best so far")
        ax.plot(ev, [r["mean_fitness"] for r in logged], "--", label="population mean")
        log_axis(ax.xaxis)
        ax.axhline(v.optimum.fitness, color="k", lw=0.8, ls=":", label="exact optimum")
        ax.set_title(f"{v.variant}: best {v.genome}", fontsize=9)
        ax.set_xlabel("fitness evaluations")
        ax.set_ylabel("fitness")
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    with atomic_path(path) as tmp:  # a symlink at path is replaced, never followed
        fig.savefig(tmp, dpi=FIGURE_DPI, format=path.suffix.lstrip(".") or "png")


def _polar_figure(result: SensorGAResult, path: Path) -> None:
    from matplotlib.figure import Figure

    cfg = result.config
    n = len(result.variants)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(3.2 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, subplot_kw={"projection": "polar"})
    edges = np.radians(cfg.region_start_deg + REGION_WIDTH_DEG * np.arange(N_REGIONS + 1))
    weights = np.array([*cfg.region_weights, cfg.region_weights[0]])
    slot_th = np.radians([slot_angle_deg(i, cfg.n_slots) for i in range(cfg.n_slots)])
    paper = SensorLayout.from_genome(PAPER_GENOME) if cfg.n_slots == len(PAPER_GENOME) else None
    for ax, v in zip(axes.flat, result.variants, strict=False):
        _polar_panel(ax, v, edges, weights, slot_th, paper)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle("Best layouts over the region weights (forward up, counter-clockwise)", fontsize=9)
    with atomic_path(path) as tmp:  # a symlink at path is replaced, never followed
        fig.savefig(tmp, dpi=FIGURE_DPI, format=path.suffix.lstrip(".") or "png")


def _polar_panel(
    ax: Any,
    v: VariantResult,
    edges: np.ndarray,
    weights: np.ndarray,
    slot_th: np.ndarray,
    paper: SensorLayout | None,
) -> None:
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(1)
    ax.step(edges, weights, where="post", color="tab:blue", lw=1.5, label="region weight")
    ax.plot(np.linspace(0, 2 * np.pi, 100), np.full(100, 1.0), color="0.6", lw=0.8)
    ax.scatter(slot_th, np.full(slot_th.size, 1.0), s=8, color="0.6")
    chosen = np.radians(v.layout.angles_deg)
    ax.scatter(chosen, np.full(chosen.size, 1.0), s=60, color="tab:red", zorder=3, label="GA best")
    if paper is not None:
        pth = np.radians(paper.angles_deg)
        ax.scatter(
            pth,
            np.full(pth.size, 1.18),
            s=40,
            facecolors="none",
            edgecolors="k",
            zorder=3,
            label="paper's genome",
        )
    ax.set_ylim(0, 1.3)
    ax.set_yticks([0.25, 0.5, 0.75])
    ax.tick_params(labelsize=6)
    ax.set_title(f"{v.variant}\n{v.genome}  F={v.fitness:.3f}", fontsize=8)
    ax.legend(fontsize=5, loc="lower right", bbox_to_anchor=(1.15, -0.15))
