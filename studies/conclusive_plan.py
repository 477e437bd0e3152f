"""The conclusive study's plan and runs (docs/decisions.md D12.7): arms, seeds per budget, the order runs
go in, and running (or reusing, or resuming) each one. ``studies/conclusive.py`` is the entry point."""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from studies.common.runs import ARMS, RunRecord, ensure_run, load_run, run_dir, run_finished

OUT = Path("logs/conclusive")
RUN_ARMS: dict[str, tuple[str, str]] = {
    "gp_paper_ga": ("gp", "paper_ga"),
    "gp_uniform": ("gp", "uniform"),
    "gp_our_ga": ("gp", "our_ga"),
    "nn_paper_ga": ("nn", "paper_ga"),
    "gp_paper_ga_strong": ("gp", "paper_ga"),
    "gp_uniform_strong": ("gp", "uniform"),
    "gp_paper_ga_resampled": ("gp", "paper_ga"),
}
"""Each arm's controller kind and layout (a key of :data:`studies.common.runs.ARMS`)."""
SEARCH: dict[str, str] = {"gp_paper_ga_strong": "strong", "gp_uniform_strong": "strong"}
"""The arms run with our ``strong`` search (docs/decisions.md D12.4: population 100, reseeding after 200
evaluations without a new best, no repeated tables); every other arm uses the paper's Table 3."""
PROTOCOL: dict[str, str] = {"gp_paper_ga_resampled": "resampled"}
"""The arms trained under our ``resampled`` protocol (docs/decisions.md D12.2: fresh training episodes every
generation equivalent, the reported best chosen on held-out validation episodes, never on test ones);
every other arm uses the paper's 10 fixed episodes."""
PLAN: dict[str, int] = {"scale": 10, "paper": 3}
"""Seeds per arm at each budget (docs/decisions.md D12.7)."""
PLAN_ARMS: dict[str, tuple[str, ...]] = {"paper": ("gp_paper_ga", "gp_uniform", "nn_paper_ga", "gp_our_ga")}
"""The arms a budget runs, where not all (docs/decisions.md D12.7 asks the paper's 1000 GE of the layout
claim's three layouts and of GP against NN, under the paper's search and protocol; our strong
search and resampled protocol run at ``scale`` only)."""
SMOKE_PLAN: dict[str, int] = {"smoke": 2}
FIDELITY = "planar"
"""The default evolution fidelity (the committed ``logs/conclusive`` analysis)."""
RESCORE = {"planar": "wheeled", "wheeled": "planar"}
"""The fidelity each evolution fidelity's bests are re-scored in (its columns are prefixed with its name)."""
N_TEST = 100
"""Unseen test episodes per best (docs/decisions.md D12.2: at least 100)."""
REFERENCES = ("hand_reactive", "always_forward")
"""Reference tables tested beside the bests, per layout."""
CLIMB_BUDGET = "quick"
"""Budget of each ceiling climb (1000 evaluations)."""
COLLISION_WEIGHTS = (5.0, 10.0, 20.0, 40.0)
REGION_STARTS = (-22.5, 0.0)


@dataclass(frozen=True)
class Job:
    """One evolution run of the study."""

    arm: str
    budget: str
    seed: int

    def config(self, fidelity: str = FIDELITY, rule: str | None = None) -> EvolutionConfig:
        """The run's config: the budget preset, the arm's search (:data:`SEARCH`), its training
        protocol (:data:`PROTOCOL`), its layout, and the collision rule ``rule``
        (docs/collision-rule.md; ``None``: the code default, as every committed conclusive run)."""
        kind, layout = RUN_ARMS[self.arm]
        config = EvolutionConfig.preset(
            kind,
            self.budget,
            search_of(self.arm),
            layout=ARMS[layout],
            fidelity=fidelity,
            protocol=protocol_of(self.arm),
        )
        if rule is None:
            return config
        task = replace(config.scene.task, collision_rule=rule)
        return replace(config, scene=replace(config.scene, task=task))


def search_of(arm: str) -> str:
    """The GP search an arm runs: ``strong`` for the arms of :data:`SEARCH`, else ``paper``."""
    return SEARCH.get(arm, "paper")


def protocol_of(arm: str) -> str:
    """The training protocol an arm runs: ``resampled`` for the arms of :data:`PROTOCOL`, else ``paper``."""
    return PROTOCOL.get(arm, "paper")


ORDER: tuple[tuple[str, ...], ...] = (
    ("gp_paper_ga", "gp_uniform"),
    ("nn_paper_ga",),
    ("gp_our_ga",),
    ("gp_paper_ga_strong", "gp_uniform_strong"),
    ("gp_paper_ga_resampled",),
)
"""Which arms run first: the paper's own layout claim (§6) seed by seed, then the network of the GP
against NN claim (§7), then our GA's layout, then the layout claim again under our stronger search,
then the paper layout under our resampled protocol; so a study stopped early has whole pairs of the
paper's claims."""


Seeds = int | Sequence[int]
"""A budget's seeds: a count ``n`` (seeds ``0..n-1``) or the seeds themselves."""


def seed_list(seeds: Seeds) -> list[int]:
    """The seeds of a plan entry: ``0..n-1`` for a count, else the seeds given."""
    return list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]


def plan(
    budgets: Mapping[str, Seeds],
    arms: Sequence[str] | None = None,
    budget_arms: Mapping[str, Sequence[str]] = PLAN_ARMS,
) -> list[Job]:
    """Every job, budget by budget (smallest first), then by :data:`ORDER`, seed-major within a group;
    a budget of ``budget_arms`` (:data:`PLAN_ARMS`) runs only its arms, and only ``arms`` (default:
    every arm of :data:`RUN_ARMS`) run at all."""
    allowed = RUN_ARMS if arms is None else arms
    return [
        Job(arm, budget, seed)
        for budget, seeds in budgets.items()
        for group in ORDER
        for seed in seed_list(seeds)
        for arm in group
        if arm in budget_arms.get(budget, RUN_ARMS) and arm in allowed
    ]


@dataclass(frozen=True)
class Variant:
    """One study over this plan's machinery (docs/decisions.md D12): the conclusive study
    (:data:`CONCLUSIVE`) or a re-run of it under other settings (``studies/rerun_blocked.py``).

    Attributes:
        study: Its name (registry key, ``config.json`` and folder marker; its script
            ``studies/<study>.py``; the prefix of its progress lines).
        out: Its committed output folder.
        arms: The arms it runs (keys of :data:`RUN_ARMS`), in :data:`ORDER`.
        seeds: Per budget, its seeds (:data:`Seeds`: a count or the seeds themselves).
        smoke: The same for ``--budget smoke``.
        budget_arms: The arms a budget runs, where not all of ``arms``.
        fidelity: The default evolution fidelity: its runs live in ``<out>/runs`` and its analysis
            in ``out``; another fidelity's in ``<out>/runs_<f>`` and ``<out>/<f>_evolved``.
        rule: The collision rule its runs count (docs/collision-rule.md); ``None``: the code
            default, which the committed conclusive runs used.
        rescore_rules: Other collision rules every best is re-scored under, on the same test
            episodes in the evolution fidelity (``final.csv`` columns ``<rule>_*``).
        extras: Whether it runs the ceiling climbs (docs/decisions.md D12.1) and the sensor GA's
            region alignment (D12.6); the collision-weight and cell-size sweeps re-score the
            test episodes and always run.
        title: The first line of its ``summary.md`` (``""``: the conclusive study's).
        notes: Lines of its ``summary.md`` after the opening paragraph (each ending in ``""``).
        rates_from: Per evolution fidelity, another study's runs whose CPU times ``--phase status``
            uses where none of its own is measured yet (:func:`progress_lines`).
        more: Claims of its own beyond those read from ``final.csv``, made after the tables from its
            finished runs (the re-run's, :func:`studies.rerun_other_claims.other_claims`, called with
            the runs, the output folder, the budgets and the options); returns its summary section.
    """

    study: str
    out: Path
    arms: tuple[str, ...]
    seeds: Mapping[str, Seeds]
    smoke: Mapping[str, Seeds]
    budget_arms: Mapping[str, Sequence[str]]
    fidelity: str = FIDELITY
    rule: str | None = None
    rescore_rules: tuple[str, ...] = ()
    extras: bool = True
    title: str = ""
    notes: tuple[str, ...] = ()
    rates_from: Mapping[str, Path] | None = None
    more: Callable[..., list[str]] | None = None

    def plan(self, smoke: bool = False) -> list[Job]:
        """Its jobs (:func:`plan`) at the smoke budget or at its own."""
        return plan(self.smoke if smoke else self.seeds, self.arms, self.budget_arms)

    def budget_arm_list(self, budget: str) -> tuple[str, ...]:
        """The arms it runs at ``budget``: those ``budget_arms`` names for it, in that order, else
        all of ``arms``."""
        wanted = self.budget_arms.get(budget)
        return self.arms if wanted is None else tuple(a for a in wanted if a in self.arms)


CONCLUSIVE = Variant("conclusive", OUT, tuple(RUN_ARMS), PLAN, SMOKE_PLAN, PLAN_ARMS)
"""The conclusive study itself (``studies/conclusive.py``)."""


def run_jobs(
    jobs: Sequence[Job],
    runs: Path,
    *,
    fidelity: str = FIDELITY,
    backend: str = "process",
    workers: int | None = None,
    deadline: float | None = None,
    rule: str | None = None,
    name: str = "conclusive",
) -> list[RunRecord]:
    """Run (or reuse, or resume) each job (under collision rule ``rule``, :meth:`Job.config`); after
    ``deadline`` (``time.time()``) start none, and keep only the finished runs found on disk (so
    ``--hours 0`` analyses what is there). Progress lines start with ``name``."""
    records = []
    for job in jobs:
        out = run_dir(runs, job.budget, job.arm, job.seed)
        if deadline is not None and time.time() >= deadline:
            if run_finished(out):
                records.append(load_run(out, job.arm))  # past the deadline: finished runs only
            continue
        t0 = time.perf_counter()
        rec = ensure_run(
            job.arm,
            job.config(fidelity, rule),
            job.seed,
            out,
            backend=backend,
            workers=workers,
        )
        state = "reused" if rec.reused else f"{time.perf_counter() - t0:.0f} s"
        print(
            f"{name}: {job.arm} {job.budget} seed {job.seed}: "
            f"fitness {float(rec.final['best_fitness']):.1f} ({state})",
            file=sys.stderr,
            flush=True,
        )
        records.append(rec)
    return records


def run_state(out: Path) -> tuple[str, int | None, float | None]:
    """A job's state on disk: (``finished``, ``checkpoint`` or ``missing``; evaluations done at the
    checkpoint; CPU seconds of a finished run measured in one go, ``None`` when not recorded or
    resumed)."""
    if run_finished(out):
        info_path = out / "run_info.json"
        info = json.loads(info_path.read_text(encoding="utf-8")) if info_path.is_file() else {}
        cpu = info.get("cpu_s") if info.get("resumed_from") is None else None
        return "finished", None, None if cpu is None else float(cpu)
    ckpt = out / "checkpoint" / "checkpoint.json"
    if ckpt.is_file():
        return "checkpoint", int(json.loads(ckpt.read_text(encoding="utf-8"))["evaluations"]), None
    return "missing", None, None


def reference_rate(reference: Path, budget: str, arm: str, evaluations: int) -> float | None:
    """CPU seconds per run of ``arm`` estimated from another study's runs (``<reference>/<budget>/<arm>/``,
    finished in one go with their CPU time measured): their median at ``budget``, else the median
    over its other budgets scaled to ``evaluations`` (too high when scaled up from shorter runs, too
    low when scaled down from longer ones: the fitness cache serves more of a longer run); ``None``
    when there is none."""
    found: dict[str, list[float]] = {}
    for info_path in sorted(Path(reference).glob(f"*/{arm}/seed_*/run_info.json")):
        info = json.loads(info_path.read_text(encoding="utf-8"))
        if info.get("cpu_s") is None or info.get("resumed_from") is not None or not info.get("evaluations"):
            continue
        scale = 1.0 if info_path.parts[-4] == budget else evaluations / float(info["evaluations"])
        found.setdefault(info_path.parts[-4], []).append(float(info["cpu_s"]) * scale)
    same = found.get(budget)
    if same:
        return statistics.median(same)
    others = [v for b, vs in found.items() for v in vs]
    return statistics.median(others) if others else None


def progress_lines(
    jobs: Sequence[Job], runs: Path, fidelity: str = FIDELITY, reference: Path | None = None
) -> list[str]:
    """The plan's progress per budget and arm: runs finished, checkpoints and how far they got, the
    median CPU time of the finished runs measured in one go, and the CPU hours left at that rate
    (``--phase status``; reads the run folders only). A row with no run measured here takes the rate
    of ``reference``'s runs (:func:`reference_rate`), marked ``~``."""
    rows = ["budget  arm                     finished  checkpoints (evaluations)  CPU min/run  CPU h left"]
    groups: dict[tuple[str, str], list[Job]] = {}
    known, unknown, estimated = 0.0, 0, False
    for job in jobs:
        groups.setdefault((job.budget, job.arm), []).append(job)
    for (budget, arm), group in groups.items():
        states = [run_state(run_dir(runs, budget, arm, j.seed)) for j in group]
        done = [s for s in states if s[0] == "finished"]
        partial = [(j.seed, s[1]) for j, s in zip(group, states, strict=True) if s[0] == "checkpoint"]
        cpus = [s[2] for s in done if s[2] is not None]
        per_run = statistics.median(cpus) if cpus else None
        total = group[0].config(fidelity).evaluations
        guess = per_run is None and reference is not None
        if guess and reference is not None:
            per_run = reference_rate(reference, budget, arm, total)
            estimated = estimated or per_run is not None
        left_runs = len(group) - len(done) - sum(int(e or 0) / total for _s, e in partial)
        ckpts = ", ".join(f"seed {s} at {e:,}" for s, e in partial) or "-"
        rate = f"{'~' if guess else ''}{per_run / 60:.0f}" if per_run is not None else "?"
        left = f"{left_runs * per_run / 3600:.1f}" if per_run is not None else "?"
        if per_run is not None:
            known += left_runs * per_run / 3600
        elif left_runs > 0:
            unknown += 1
        head = f"{budget:7s} {arm:23s} {len(done):2d} of {len(group):<3d}"
        rows.append(f"{head}  {ckpts:25s}  {rate:>11s}  {left:>10s}")
    rows.append(
        f"CPU hours left: {known:.1f} at the measured rates"
        + (f", plus {unknown} row(s) with no run measured in one go ('?')" if unknown else "")
    )
    if estimated:
        rows.append(
            f"~: no run here measured in one go; the median CPU time of the runs in {reference} "
            "(at that budget, else scaled by evaluations from another budget: too high from shorter runs, "
            "too low from longer ones), whose settings (the collision rule) may differ"
        )
    return rows
