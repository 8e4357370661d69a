"""The avoidctl command line: thin commands that parse, build the pipeline and print.

Heavy modules (pydantic, pymycobot, numpy) are imported inside the commands that use
them, so ``avoidctl --help`` starts as fast as typer itself.
"""

from avoidctl.cli.app import main

__all__ = ["main"]
