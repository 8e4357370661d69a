"""What a check of a device found, in the words a maker acts on.

The arm's connect, the sensor's first lines and ``avoidctl doctor`` all report through
it: one line of what was checked, what it found and, when it failed, what to do.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Finding:
    """One check: ``ok`` when it passed; ``fix`` says what to do when it did not."""

    check: str
    ok: bool
    result: str
    fix: str = ""

    def line(self) -> str:
        """The finding as one line of a message: the result and, when failed, the fix."""
        return self.result if self.ok or not self.fix else f"{self.result}: {self.fix}"
