"""Data in and out: distance logs read, frame logs written, replays, summaries, sweeps,
tables and figures."""
