"""Configuration: profiles, motions and calibrations, YAML in and validated models out, and
the pipeline they make for one relationship and Dominance."""
