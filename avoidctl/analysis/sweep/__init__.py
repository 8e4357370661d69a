"""Sweeps: logs replayed under every combination of a grid of profile values, vectorized
across combinations, agreeing exactly with replay. ``grid`` checks and holds the
combinations as columns of numbers (``merge`` builds keys that set only their own numbers
without a profile each); ``simulate`` runs them over each log in bounded memory. Uses
records (distance logs), configuration and the step's parameters."""
