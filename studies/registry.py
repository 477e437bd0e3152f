"""The study registry: every study's spec in one place (studies/README.md).

A :class:`Study` is the small spec of one study: its key (the folder under ``logs/`` and its
script), title and the paper's claim (for ``logs/REPORT.md``), its figures, its command,
the budget whose results are committed, and the claims it tests (:mod:`studies.claims`).
The scripts read their committed budget and folder from here (:data:`SPECS`), the report its
sections, ``studies/common/contract.py`` the owner of each folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from studies.claims import Claim, claims_of
from studies.common.contract import OWNER_FILE

__all__ = ["OWNER_FILE", "SPECS", "STUDIES", "Study"]


@dataclass(frozen=True)
class Study:
    """One experiment of the paper and where its outputs live.

    Attributes:
        key: Its directory under the logs (and its script ``studies/<key>.py``).
        title: Section title, with the paper's section.
        claim: What the paper claims, in its own terms.
        figures: Globs, relative to the study directory, of the figures to embed.
        script: The command that produces it.
        committed_budget: The budget whose results are kept in git under ``logs/<key>/``; a run at
            another budget writes ``logs/<key>/budget_<b>/`` (ignored).
        name: The study's name in its ``config.json`` and :data:`OWNER_FILE` marker, when not the key.
        runs_from: The study whose committed runs it tests, when not its own (the report reads their
            collision rule and fidelity from those runs' ``config.json``).
        headline: The heading of its ``summary.md`` whose first finding the report quotes in the
            study's short section (for a study without claims of the paper; ``""``: ``Verdict``).
        once_committed: Whether the report leaves the study and its claims out until its
            ``summary.md`` is committed (a planned study whose long runs are still to come, as the
            re-run, docs/rerun.md), rather than listing it as not run yet.
    """

    key: str
    title: str
    claim: str
    figures: tuple[str, ...] = ("*.png",)
    script: str = ""
    committed_budget: str = "quick"
    name: str = ""
    runs_from: str = ""
    headline: str = ""
    once_committed: bool = False

    @property
    def out(self) -> Path:
        """Its committed output folder, ``logs/<key>``."""
        return Path("logs") / self.key

    @property
    def study(self) -> str:
        """The name its ``config.json`` and folder marker give (the key, unless ``name`` says)."""
        return self.name or self.key

    @property
    def claims(self) -> list[Claim]:
        """The claims it tests (:data:`studies.claims.CLAIMS`)."""
        return claims_of(self.key)

    @property
    def command(self) -> str:
        """The command line that produces the study."""
        return self.script or f"python studies/{self.key}.py"


STUDIES: tuple[Study, ...] = (
    Study(
        "ga_sensor_layout",
        "Sensor-placement GA (paper §3, Table 1)",
        "A steady-state GA (Table 1: population 200, tournament 3, 1-point crossover, mutation 0.9, "
        "200,000 evaluations) with fitness (1) over 100 random desirability strings finds the layout "
        "`101000010000010`: 4 sensors at 0, 48, 168 and 312 degrees. Only the forward region's weight "
        "(0.7) is given.",
        ("default_weights/convergence.png", "default_weights/layouts_polar.png"),
        committed_budget="paper",
        headline="Does the GA reach the optimum?",
    ),
    Study(
        "conclusive",
        "The conclusive runs: layouts and GP against NN at 10 seeds and 200 GE (docs/decisions.md D12)",
        "With the same GP, the GA-evolved sensor arrangement gives a better average fitness than 4 "
        "uniformly spaced sensors (§6), and GP a better control strategy than the evolved neural "
        "controller (§7, Fig. 3b), both over 1000 generation equivalents.",
        ("conclusive.png",),
        committed_budget="scale",
    ),
    Study(
        "rerun",
        "The conclusive runs re-run under the `blocked` collision rule (docs/rerun.md, "
        "docs/collision-rule.md)",
        "With the same GP, the GA-evolved sensor arrangement gives a better average fitness than 4 "
        "uniformly spaced sensors (§6), and GP a better control strategy than the evolved neural "
        "controller (§7, Fig. 3b), both over 1000 generation equivalents; the paper's simulator counts "
        "collisions at each step (§4), here each blocked move.",
        ("rerun.png",),
        "python studies/rerun_blocked.py",
        committed_budget="scale",
        once_committed=True,
    ),
    Study(
        "gp_layout_vs_uniform",
        "GP: the GA layout against a uniform layout (paper §6, experiment 1)",
        "With the same GP, the GA-evolved sensor arrangement gives a better average fitness after 600 "
        "decision steps than 4 uniformly spaced sensors, over 1000 generation equivalents.",
        committed_budget="quick",
    ),
    Study(
        "gp_exploration",
        "GP exploration and collisions (paper §7, Fig. 3a)",
        "Exploration rises and collisions become more and more infrequent over the generations (each "
        "point the average of 10 runs); the best GP individual covers an area of 254 in 600 decision "
        "steps (the unit is not given).",
        committed_budget="quick",
        runs_from="gp_layout_vs_uniform",
    ),
    Study(
        "gp_robustness",
        "GP robustness in arenas it never saw (paper §1, §8)",
        "The evolved controller shows robust performance even when the robot is placed in a completely "
        "different, dynamically changing environment, or when the obstacles are moved around.",
        committed_budget="quick",
        runs_from="gp_layout_vs_uniform",
    ),
    Study(
        "gp_vs_nn",
        "GP against the hybrid neural network (paper §5, §7, Fig. 3b)",
        "GP generates a better control strategy than the evolved neural controller for an equal number "
        "of generations (average fitness over 1000 generation equivalents, and the generations needed "
        "to reach a given fitness).",
        committed_budget="quick",
    ),
    Study(
        "offline_vs_online",
        "Offline GP against Nordin-Banzhaf on-line evolution (paper §7)",
        "Collisions per minute over 60 minutes in the complex arena: the on-line method evolves a "
        "comparably good strategy only 40 to 60 minutes after training starts, the offline GP "
        "converges much faster, and the converged on-line controller keeps only a small advantage.",
        committed_budget="scale",
    ),
    Study(
        "fidelity",
        "The planar fidelity against the wheeled model (ours, docs/decisions.md D5; not a claim of "
        "the paper)",
        "(Not in the paper.) A planar rigid-body model of MKalpha, about 3x cheaper than the wheeled "
        "one, ranks controllers as the wheeled model does: fitness rank correlation >= 0.9 in the maze "
        "on the same episodes, with the wheeled retest on other episodes as the ceiling.",
        ("fidelity.png",),
        committed_budget="paper",
    ),
    Study(
        "fidelity/evolved",
        "The planar fidelity on evolved controllers, under the `blocked` rule (ours, docs/decisions.md "
        "D25; not a claim of the paper)",
        "(Not in the paper.) A study may evolve in the planar model only if the bests evolved in it score "
        "alike in both models: fitness rank correlation >= 0.9 and mean relative gap <= 5% over the bests "
        "evolved in each model, and the same layout verdict in every cell of {evolved in} x {scored in}.",
        (),
        "python studies/fidelity_evolved.py --budget scale --workers 2",
        committed_budget="scale",
        name="fidelity_evolved",
        headline="The layout claim in each cell",
    ),
    Study(
        "planar_walls",
        "Planar against wheeled at walls: why planar-evolved bests lose when re-scored (ours, "
        "docs/decisions.md D12)",
        "(Not in the paper.) The planar fidelity validated on random and committed controllers should also "
        "rank the controllers evolved in it as the wheeled model does; where it does not, the wall-slide "
        "primitive shows where the two models part.",
        ("walls.png",),
        committed_budget="scale",
        headline="1. The wall-slide primitive",
    ),
    Study(
        "codesign",
        "Sensor layout x controller: the ground truth of 1,365 layouts, and co-evolution (ours, "
        "docs/decisions.md D13)",
        "(Not in the paper, which designs in two stages: the GA picks the layout by formula (1), §3, then "
        "the GP evolves its controller, §4.) How good is that sequential choice against the best layout "
        "for the task, how well does formula (1) rank layouts, and does evolving layout and controller "
        "together do better at an equal budget?",
        ("ranked.png", "slots_polar.png", "screen_vs_refined.png"),
        "python studies/codesign_landscape.py --budget full --failures --robustness --motion "
        "--analog --sensor-counts 1,2,3,4,5,6",
        committed_budget="paper",
        name="codesign_landscape",
        headline="Where the paper's layout and our GA's rank",
    ),
)

SPECS: dict[str, Study] = {s.key: s for s in STUDIES}
"""The studies by key."""
