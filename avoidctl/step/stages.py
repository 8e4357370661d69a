"""The stages of one frame chained: the model's state, then the motion target, then the
envelope; the one function the live loop (a block of one frame) and replay (blocks of a
log) both call, so a run's log replays exactly."""

from __future__ import annotations

from dataclasses import dataclass

from avoidctl.step.animate import Animator, Pose
from avoidctl.step.envelope import Commands
from avoidctl.step.model import Audience, Frames, Params, Readings, State, advance


@dataclass(frozen=True, slots=True)
class StepState:
    dislike: State
    pose: Pose


@dataclass(frozen=True, slots=True)
class Step:
    params: Params
    animator: Animator

    def start(self, strain: float = 0.0) -> StepState:
        """The state before the first frame; ``strain``: the long-term strain a person
        brings from earlier runs (avoidctl.config.people)."""
        return StepState(State(strain=strain), self.animator.start())

    def advance(
        self, state: StepState, readings: Readings, audience: Audience = None
    ) -> tuple[StepState, Frames, Commands]:
        """A frame per reading (and audience count): the model, then the motion generator
        and the envelope."""
        felt, frames = self.feel(state, readings, audience)
        pose, commands = self.animator.play(state.pose, frames)
        return StepState(felt.dislike, pose), frames, commands

    def feel(
        self, state: StepState, readings: Readings, audience: Audience = None
    ) -> tuple[StepState, Frames]:
        """The model's stages alone, for what needs only the frames (a summary, a sweep, a
        figure of s): the phases, intensities and avoidance windows are the very ones
        ``advance`` gives, since a window's length comes from the motion's duration at its
        intensity, not from its targets. No target is computed, so the pose is left as it
        was: a state stepped so goes on with ``feel`` only, never to an arm."""
        dislike, frames = advance(self.params, state.dislike, readings, audience)
        return StepState(dislike, state.pose), frames
