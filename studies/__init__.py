"""The paper's experiments: one thin script per study over the library (``python studies/X.py``).

Each script also runs as ``python -m studies.X`` from the repository root; what
they share is :mod:`studies.common`; every study's spec is in :mod:`studies.registry`
and the claims they test in :mod:`studies.claims` (see ``studies/README.md``). The
library (``mkalpha_mj``) imports nothing from here.
"""
