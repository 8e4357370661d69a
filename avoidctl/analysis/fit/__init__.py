"""Fits: the profile values under which the model's first avoidance comes when each
trial's person wanted it. ``trials`` reads a trials table and ``study`` a study's trials;
``space`` maps the fitted keys to a unit cube; ``table`` scores a grid of points (the
sweep's machinery) or one point (the step over each log); ``search`` finds the best point
with its bootstrap intervals and ``pooling`` each participant's; ``figure`` and
``write`` give the result as a plot and into a profile. Uses sweep, records and
configuration."""
