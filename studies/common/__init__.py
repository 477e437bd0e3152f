"""What the study scripts share, by job.

* :mod:`studies.common.runs`: evolution runs reused, resumed or run, read back and averaged;
* :mod:`studies.common.output`: a study's ``config.json``, markdown, figures, progress lines;
* :mod:`studies.common.options`: the shared command line and the output folder (results are safe).

The reference controllers are the library's (:mod:`mkalpha_mj.controllers.reference`).
"""
