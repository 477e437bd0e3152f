"""The paper's experiments: one thin script per study over the library (``python studies/X.py``).

Each script also runs as ``python -m studies.X`` from the repository root; what
they share is :mod:`studies.common`. The library (``mkalpha_mj``) imports
nothing from here.
"""
