"""Replay: the live loop's own step over a recorded distance log, with no hardware, and
what its frames amount to. ``settings`` turns a log, its run's sidecar and a command's
options into the settings of one replay; ``stepping`` steps the log in blocks under them
(and keeps the columns a figure draws, ``trace``); ``summary`` is what the frames amount
to (the live run keeps one too). Uses records (logs, sidecars, the frame writer), the
pipeline from configuration, and ``figures.trace``."""
