"""The way back to neutral, from wherever the last target left the arm: however a run
ends, and before its first frame, the arm glides there through the same envelope as any
motion."""

from __future__ import annotations

from dataclasses import dataclass

from avoidctl.devices.arm import Arm
from avoidctl.live.timing import Ticker
from avoidctl.step.animate import Animator, Pose, hold_neutral


@dataclass
class Sent:
    """The pose of the last target sent to the arm and the animator (neutral, envelope)
    in charge, kept current as each target goes out: whatever ends the run, even an
    exception in the middle of a frame, the way back to neutral starts from there."""

    pose: Pose
    animator: Animator


def glide_to_neutral(sent: Sent, arm: Arm) -> None:
    """Stream targets to neutral at 10 fps through the envelope, then wait until the arm
    is there: the way to neutral obeys the same limits and step bound as any motion."""
    animator = sent.animator
    ticker = Ticker()
    ticker.start()
    while True:
        ticker.wait()
        pose, command = hold_neutral(animator, sent.pose)
        arm.send(command)
        sent.pose = pose
        arm.check()
        if command.target == animator.neutral:
            break
    arm.wait_until(animator.neutral)
