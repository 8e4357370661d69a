"""Thin edges of the pipeline: the distance sensor and the arm, real and virtual."""
