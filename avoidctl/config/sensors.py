"""The profile's ``sensors`` section: several distance sensors on the Arduino (one line a
frame with a value per sensor: firmware/hcsr04_multi, firmware/hcsr04_ir), each one's
calibration, and how their readings are fused into the one the model reads
(avoidctl.step.fusion).

Without the section a profile has one sensor, read exactly as it always was: the frame
log has no per-sensor columns and nothing is fused.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from avoidctl.config.fields import StrictModel
from avoidctl.step.fusion import Fusion, FusionMethod

MAX_SENSORS = 4  # what firmware/hcsr04_multi fires in turn within a frame or so


class SensorSpec(StrictModel):
    """One sensor: its name (which one it is, in the line's order) and its calibration."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_-]{0,31}$", description="e.g. left, front")
    scale: Annotated[float, Field(gt=0, le=10)] = Field(
        1.0, description="distance = scale * raw + offset_cm, before the fusion"
    )
    offset_cm: Annotated[float, Field(ge=-100, le=100)] = Field(
        0.0, description="distance = scale * raw + offset_cm, before the fusion"
    )


class SensorsSection(StrictModel):
    """How many sensors a line of the Arduino holds, which is which, and the fusion."""

    count: Annotated[int, Field(ge=1, le=MAX_SENSORS)] | None = Field(
        None, description="how many values each line holds; default: as many as in each"
    )
    each: tuple[SensorSpec, ...] | None = Field(
        None,
        description="the sensors in the line's order (default: s1, s2, ... uncalibrated)",
    )
    fusion: FusionMethod = Field(
        "nearest",
        description="nearest: the closest valid reading of the frame; median: the middle one",
    )

    @model_validator(mode="after")
    def _counted(self) -> SensorsSection:
        if self.count is None and self.each is None:
            raise ValueError("give count (how many sensors), or each (one entry per sensor)")
        if self.each is not None and not 1 <= len(self.each) <= MAX_SENSORS:
            raise ValueError(
                f"each lists {len(self.each)} sensors: 1 to {MAX_SENSORS} go on a line"
            )
        if self.count is not None and self.each is not None and len(self.each) != self.count:
            raise ValueError(f"count is {self.count} but each lists {len(self.each)} sensors")
        if self.each is not None:
            names = [s.name for s in self.each]
            if len(set(names)) != len(names):
                raise ValueError(f"each sensor needs its own name: {', '.join(names)}")
        return self

    def specs(self) -> tuple[SensorSpec, ...]:
        if self.each is not None:
            return self.each
        assert self.count is not None
        return tuple(SensorSpec(name=f"s{k}") for k in range(1, self.count + 1))


class SensorTimeouts(StrictModel):
    """How long a run goes on while its sensor sends no reading (a line that parses, no
    echo included; a ROS 2 message). A gap shorter than ``stale_after_s`` is the
    ``missing_reading`` policy's; past it the sensor is stale (shown, and recorded as an
    event); past ``lost_after_s`` the run ends as for a sensor unplugged (exit 3, the arm
    to neutral): a robot must never go on reacting to nobody while a hand is there."""

    stale_after_s: Annotated[float, Field(gt=0, le=60)] = Field(
        1.0, description="s without a reading before the sensor is shown stale (10 frames)"
    )
    lost_after_s: Annotated[float, Field(gt=0, le=600)] = Field(
        5.0, description="s without a reading before the run ends, exit 3; also the start's wait"
    )

    @model_validator(mode="after")
    def _ordered(self) -> SensorTimeouts:
        if self.lost_after_s <= self.stale_after_s:
            raise ValueError(
                f"lost_after_s ({self.lost_after_s:g}) must be longer than stale_after_s "
                f"({self.stale_after_s:g})"
            )
        return self


def fusion_of(section: SensorsSection | None) -> Fusion | None:
    """The step's fusion of a profile's sensors; None for a profile of one sensor as ever."""
    if section is None:
        return None
    specs = section.specs()
    return Fusion(section.fusion, tuple(s.scale for s in specs), tuple(s.offset_cm for s in specs))
