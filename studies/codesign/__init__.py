"""The co-design study's parts (its command is ``python studies/codesign_landscape.py``).

* :mod:`studies.codesign.work`: the journal, the episode sets, the evaluations;
* :mod:`studies.codesign.layouts`: the refinement sets and ``layouts.csv``, from the journal;
* :mod:`studies.codesign.comparison`: the equal-budget comparison's runs, ``compare.csv``;
* :mod:`studies.codesign.summary`: figures and ``summary.md``, from the journal only;
* :mod:`studies.codesign.variants`: the future-work variants' tables and sections.
"""
