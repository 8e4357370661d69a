"""avoidctl: a myCobot 280 arm that endures, then avoids, a hand coming too close."""

__version__ = "0.1.0"
