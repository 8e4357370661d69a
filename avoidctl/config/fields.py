"""What every section of a profile, motion and study file is made of: a model that takes
no unknown key and no infinity, and the kinds of number its fields take, with the bounds
that keep every accepted profile's frames finite."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field


class StrictModel(BaseModel):
    """Unknown keys are typos, not extras; infinities and NaN are never a setting."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
# Bounds that keep every accepted profile's frames finite: n <= a, s <= a / (1 - c), and
# a speed or amplitude times its gain stays a number pymycobot takes.
MAX_DISLIKE = 1e6
Dislike = Annotated[float, Field(gt=0, le=MAX_DISLIKE)]
Gain = Annotated[float, Field(gt=0, le=10)]
Decay = Annotated[float, Field(ge=0, lt=1, description="c in s_t = n_t + c*s_{t-1}, in [0, 1)")]
# The approach term's bounds keep n finite too: n <= a * (1 + 10 * 1000 / 1).
Speed = Annotated[float, Field(ge=1, le=1000)]
