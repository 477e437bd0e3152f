"""The re-run's plan (docs/rerun.md): the conclusive study (docs/decisions.md D12) again, its runs
counting collisions by the study's rule (docs/collision-rule.md), as a
:class:`studies.conclusive_plan.Variant` of the conclusive plan. ``studies/rerun.py`` is the entry
point; :mod:`studies.claims` reads the claims' conditions from here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mkalpha_mj.world.config import STUDY_COLLISION_RULE
from studies.conclusive_plan import Variant

__all__ = [
    "ARMS",
    "EVOLVE_FIDELITY",
    "OUT",
    "PAPER_SEEDS",
    "RERUN",
    "RESCORE_RULE",
    "RULE",
    "SCALE_SEEDS",
    "SEEDS",
    "SMOKE_SEEDS",
]

OUT = Path("logs/rerun")
EVOLVE_FIDELITY = "wheeled"
"""The fidelity the re-run evolves in by default (``--fidelity`` chooses another): the fidelity
validation's choice on evolved bests (docs/decisions.md D25). The planar model may stand in for the
wheeled one only where it ranks the bests evolved in it as the wheeled model does (Spearman >= 0.9,
mean relative gap <= 0.05, the same layout verdict, :data:`studies.fidelity_evolved.TARGETS`); under
the study's rule it does not (``logs/fidelity/evolved/``: Spearman 0.64 and 0.77, gaps about 60%),
so the re-run evolves in the wheeled reference model. Its runs live in ``logs/rerun/runs/``; runs
evolving in the other fidelity in ``logs/rerun/runs_<f>/``, with their analysis in
``logs/rerun/<f>_evolved/``."""
RULE = STUDY_COLLISION_RULE
"""The collision rule every run of the re-run counts (docs/collision-rule.md, "Why `blocked` is the
study's default")."""
RESCORE_RULE = "onset"
"""The rule every best is also scored under, on the same test episodes (the rule of the committed
conclusive runs), so each claim can be shown under both rules."""
ARMS = ("gp_paper_ga", "gp_uniform", "gp_our_ga", "nn_paper_ga")
"""The arms (keys of :data:`studies.conclusive_plan.RUN_ARMS`): the paper's layout claim (§6) with our
GA's layout, and GP against NN (§7), all under the paper's search and protocol; the conclusive
study's strong-search and resampled arms are not re-run."""
SCALE_SEEDS = tuple(range(10))
"""The seeds at ``scale`` (200 GE; docs/decisions.md D12.7: 10 seeds per arm)."""
PAPER_SEEDS = (100, 101, 102)
"""The seeds at ``paper`` (the paper's 1000 GE, 3 per arm): seeds of their own, none of
:data:`SCALE_SEEDS`, so a paper-budget run is not a continuation of a 200-GE run (a run of the same
seed repeats the shorter one's first evaluations); they still pair across arms."""
SEEDS = {"scale": SCALE_SEEDS, "paper": PAPER_SEEDS}
SMOKE_SEEDS = {"smoke": (0, 1)}
"""``--budget smoke``: two seeds of every arm at the smoke preset (seconds)."""


def _other_claims(*args: Any, **kwargs: Any) -> list[str]:
    """:func:`studies.rerun_other_claims.other_claims`, imported when called (it reads the claims'
    registry, which reads this plan)."""
    from studies.rerun_other_claims import other_claims

    return other_claims(*args, **kwargs)


RERUN = Variant(
    "rerun",
    OUT,
    ARMS,
    SEEDS,
    SMOKE_SEEDS,
    {},
    fidelity=EVOLVE_FIDELITY,
    rule=RULE,
    rescore_rules=(RESCORE_RULE,),
    extras=False,
    rates_from={"wheeled": Path("logs/conclusive/runs_wheeled"), "planar": Path("logs/conclusive/runs")},
    more=_other_claims,
    title=f"# Study: the conclusive runs re-run under the `{RULE}` collision rule (docs/rerun.md; "
    "paper §5, §6, §7)",
    notes=(
        f"The paper-budget runs have seeds of their own ({', '.join(map(str, PAPER_SEEDS))}), none of "
        "the scale runs', so no paper-budget run continues a 200-GE run. Left out of this re-run, as "
        "they do not change with its parameters or need runs of their own: the ceiling climbs "
        "(docs/decisions.md D12.1: a climb evolves under its own config) and the sensor GA's region "
        "alignment (D12.6: no simulation, the same as `logs/conclusive/ga_alignment.csv`). The "
        "collision-weight and cell-size sweeps re-score the test episodes and are kept.",
        "",
    ),
)
"""The re-run as a variant of the conclusive study (:data:`studies.conclusive_plan.CONCLUSIVE`)."""
