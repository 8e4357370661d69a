"""A study's results: ``export`` makes one row per trial attempt (replayed as the run ran,
with its answers) and one per event, as CSV, a long table of frames (CSV or parquet), or
a figure; ``codebook`` describes each table beside it. Uses replay, records (a study's
trial folders, sidecars) and figures."""
