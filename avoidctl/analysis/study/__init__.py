"""A study's results: ``export`` makes one row per trial attempt (replayed as the run ran,
with its answers) and one per event, as CSV, or a figure; ``frames`` the long table of
every frame (CSV or parquet); ``codebook`` describes each table beside it. Uses replay,
records (a study's trial folders, sidecars) and figures."""
