"""A study's results: ``export`` makes one row per trial attempt (replayed as the run ran,
with its answers), as CSV, a long parquet table of frames, or a figure. Uses replay,
records (a study's trial folders, sidecars) and figures."""
