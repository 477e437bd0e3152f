"""Study: the conclusive runs re-run under the study's collision rule (docs/rerun.md, docs/collision-rule.md).

The committed conclusive study (``logs/conclusive/``, docs/decisions.md D12) counted collisions by the
``onset`` rule, the code default; the study's rule is ``blocked``
(:data:`mkalpha_mj.world.config.STUDY_COLLISION_RULE`: one collision per decision whose forward or
backward move is stopped by contact). This re-runs its paper-search arms under that rule, as a
variant of the conclusive study (:data:`studies.rerun_plan.RERUN`, the same plan, runs, tables and
summary by parameters):

* arms ``gp_paper_ga``, ``gp_uniform``, ``gp_our_ga`` and ``nn_paper_ga``, 10 seeds (0-9) at ``scale``
  (200 GE) and 3 seeds of their own (100-102) at ``paper`` (the paper's 1000 GE), so no paper-budget
  run continues a 200-GE run; seeds pair across arms within a budget, and the paper's layout claim
  runs first, seed by seed, so a re-run stopped early has whole pairs of it;
* evolving in ``--fidelity`` (default :data:`EVOLVE_FIDELITY`), runs in
  ``logs/rerun/runs/<budget>/<arm>/seed_<n>/`` (ordinary ``mkalpha evolve`` folders, reused when
  finished, resumed from their checkpoint when interrupted);
* every best tested on 100 unseen episodes in the evolution fidelity, re-scored in the other fidelity
  and under the ``onset`` rule on the same episodes (``final.csv`` columns ``onset_*``), in 10
  held-out mazes, with its behaviour label, each claim compared by the small-n rule
  (:func:`mkalpha_mj.analysis.comparisons.compare`); the claims are those of the conclusive study
  whose arms it runs, as ``rerun_<key>`` (:mod:`studies.claims`).

Run: ``python studies/rerun_blocked.py --phase status`` (what is finished, the CPU hours left),
``python studies/rerun_blocked.py --phase runs [--hours H] [--arms A ...] [--seed-list S ...]``
(the runs only, resumable), then ``python studies/rerun_blocked.py`` (the analysis; runs what is missing).
``--budget smoke`` runs the whole of it in seconds into ``logs/rerun/budget_smoke/`` (ignored).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from studies.conclusive import parser, run
from studies.rerun_plan import EVOLVE_FIDELITY, RERUN

__all__ = ["EVOLVE_FIDELITY", "RERUN", "main"]


def main(argv: Sequence[str] | None = None) -> int:
    """The re-run (:data:`studies.rerun_plan.RERUN`) with ``argv`` (:func:`studies.conclusive.parser`)."""
    return run(RERUN, parser(RERUN, "rerun_blocked.py", __doc__).parse_args(argv), argv)


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("rerun", main))
