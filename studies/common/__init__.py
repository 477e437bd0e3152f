"""What the study scripts share, by job.

* :mod:`studies.common.runs`: evolution runs reused, resumed or run, read back and averaged;
* :mod:`studies.common.output`: a study's ``config.json``, markdown, figures, progress lines;
* :mod:`studies.common.options`: the output folder (results are safe) and the GP studies' parser;
* :mod:`studies.common.contract`: the CLI's contract for studies (bounded options, one-line
  errors, folder owners, Ctrl-C);
* :mod:`studies.common.committed`: the committed files of a logs tree (what the report reads).

The reference controllers are the library's (:mod:`mkalpha_mj.controllers.reference`).
"""
