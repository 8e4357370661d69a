"""The work done on records, one sub-package per capability: ``replay`` (the step over a
log, under a run's settings or a command's), ``sweep`` (every combination of a grid over
logs, vectorized), ``fit`` (profile values fitted to people's trials), ``study`` (a
study's trials as one table), ``export`` (a frame log as MCAP or CSV) and ``figures``
(the paper's figures and the other plots, drawn by several). The formats they read and
write are ``avoidctl.records``; a contract in pyproject.toml keeps each capability to the
ones below it: fit | study | export over sweep over replay over figures."""
