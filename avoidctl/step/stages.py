"""The stages of one frame chained: the model's state, then the motion target, then the
envelope; the one function the live loop (a block of one frame) and replay (blocks of a
log) both call, so a run's log replays exactly."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from avoidctl.step.animate import Animator, Pose
from avoidctl.step.envelope import Commands
from avoidctl.step.model import Frames, Params, State, advance


@dataclass(frozen=True, slots=True)
class StepState:
    dislike: State
    pose: Pose


@dataclass(frozen=True, slots=True)
class Step:
    params: Params
    animator: Animator

    def start(self) -> StepState:
        return StepState(State(), self.animator.start())

    def advance(
        self, state: StepState, readings: Sequence[float | None]
    ) -> tuple[StepState, Frames, Commands]:
        """A frame per reading: the model, then the motion generator and the envelope."""
        dislike, frames = advance(self.params, state.dislike, readings)
        pose, commands = self.animator.play(state.pose, frames)
        return StepState(dislike, pose), frames, commands
