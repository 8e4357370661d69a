"""``avoidctl run --foxglove [HOST:PORT]``: each frame served live to the Foxglove app
(desktop or browser) by the Foxglove SDK's own WebSocket server, on the channels an
export with ``--schemas foxglove`` writes (avoidctl.records.foxglove_channels), with no
ROS anywhere. Stamps are the frame's measured start on the wall clock."""

from __future__ import annotations

from typing import Any

from avoidctl.devices.ros2.sink import unix_offset_s
from avoidctl.errors import InputError, Problem, require_extra
from avoidctl.records.foxglove_channels import FoxgloveChannels, FoxgloveFrame
from avoidctl.step.envelope import Command
from avoidctl.step.model import Frame
from avoidctl.step.names import FOXGLOVE_ADDRESS
from avoidctl.step.params import Params


def address(given: str) -> tuple[str, int]:
    """HOST:PORT (an IPv6 host in brackets: [::1]:8765) as a host and a port; anything
    else is the user's error."""
    host, colon, port = given.rpartition(":")
    host = host.removeprefix("[").removesuffix("]")
    if not colon or not host or not port.isdigit() or int(port) > 65535:
        raise InputError(
            Problem(
                f"{given!r} is not HOST:PORT (e.g. {FOXGLOVE_ADDRESS}; port 0: any free one)",
                field="--foxglove",
            )
        )
    return host, int(port)


class FoxgloveSink:
    """A Foxglove WebSocket server of the run's frames, and the events log's marks and
    notes as the experimenter makes them."""

    def __init__(self, given: str, clamp_cm: tuple[float, float]) -> None:
        require_extra("foxglove", "run --foxglove")
        import foxglove

        host, port = address(given)
        context = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name="avoidctl", host=host, port=port, context=context
            )
        except RuntimeError as exc:  # the SDK's FoxgloveError: the bind failed
            why = str(exc).removeprefix("FoxgloveError: ")
            raise InputError(
                Problem(
                    f"cannot serve Foxglove on {host}:{port}: {why}; give another "
                    "--foxglove HOST:PORT (port 0: any free one), or end what holds it",
                    field="--foxglove",
                )
            ) from None
        self.url = f"ws://{given.rpartition(':')[0]}:{self._server.port}"
        self.channels = FoxgloveChannels(context, clamp_cm)
        self.offset_s = unix_offset_s()
        self._said: dict[str, int] = {"marks": 0, "notes": 0}
        self._stamps: dict[int, int] = {}  # the last frame's number -> its stamp

    def stamp_ns(self, monotonic_s: float) -> int:
        return round((monotonic_s + self.offset_s) * 1e9)

    def publish(
        self,
        started_at: float,
        frame: Frame,
        command: Command,
        each: Any,
        params: Params,
        keys: dict[str, Any],
    ) -> None:
        """The frame that started at ``started_at`` (monotonic seconds), the targets sent
        for it, each sensor's raw reading (a profile's sensors: 1 x K, NaN missing; else
        None), the thresholds of the profile it ran under, and the experimenter's marks
        and notes so far (Keys.record()): those made since the frame before are logged at
        the frame they were made in."""
        for kind in ("marks", "notes"):
            for entry in keys[kind][self._said[kind] :]:
                text = entry.get("text")
                line = f"frame {entry['frame']}: {kind[:-1]}" + (f": {text}" if text else "")
                self.channels.note(self._stamps.get(entry["frame"], 0), line)
            self._said[kind] = len(keys[kind])
        stamp = self.stamp_ns(started_at)
        self._stamps = {frame.frame: stamp}  # the frame that marks made now are made in
        self.channels.log(
            FoxgloveFrame(
                stamp,
                frame.frame,
                frame.distance_cm,
                () if each is None else tuple(float(x) for x in each[0]),
                frame.n,
                frame.s,
                params.tolerance,
                frame.tolerance_eff,
                params.max_dislike,
                frame.phase.value,
                (frame.felt_phase or frame.phase).value,
                frame.motion,
                frame.intensity,
                frame.event,
                tuple(command.target),
            )
        )

    def close(self) -> None:
        self._server.stop()
