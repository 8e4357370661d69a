"""Figures (matplotlib, from the ``plot`` extra, imported only when one is drawn):
``dislike`` the paper's Fig. 2 from a replay's ``trace`` (with the Future Work's
``layers``), ``curves`` its Fig. 1 from a profile, ``heatmap`` a sweep's metric,
``motion`` a motion preview; ``output`` checks and writes the file. Used by replay,
sweep, fit, study and the commands; uses only the step's constants."""
