"""What every section of a profile, motion and study file is made of: a model that takes
no unknown key and no infinity, and the kinds of number its fields take, with the bounds
that keep every accepted profile's frames finite."""

from __future__ import annotations

import types
import typing
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator


class StrictModel(BaseModel):
    """Unknown keys are typos, not extras; infinities and NaN are never a setting; and a
    boolean is no number (YAML reads ``yes``, ``off``, ``true`` as booleans, which
    pydantic would otherwise take as 1 and 0)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_a_number(cls, value: Any, info: ValidationInfo) -> Any:
        if value.__class__ in _NEVER_BOOL or not _holds_bool(value) or info.field_name is None:
            return value
        if not _admits_bool(cls.model_fields[info.field_name].annotation):
            raise ValueError(
                "expected a number, not a boolean (YAML reads yes, no, on, off as booleans)"
            )
        return value


_NEVER_BOOL = {float, int, str, dict}  # most of a file's values: none is or holds a boolean


def _holds_bool(value: Any) -> bool:
    """A boolean, or a list of values one of which is."""
    if isinstance(value, bool):
        return True
    return isinstance(value, list | tuple) and any(_holds_bool(v) for v in value)


def _admits_bool(annotation: Any) -> bool:
    """Whether a field's type takes a boolean anywhere in it (bool, or Any, or a model
    or mapping whose own fields decide)."""
    if annotation is bool or annotation is Any:
        return True
    if isinstance(annotation, type) and not issubclass(annotation, int | float):
        return True  # text, a model, an enum: their own validation decides
    args = typing.get_args(annotation)
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _admits_bool(args[0])
    if origin in (typing.Union, types.UnionType, tuple, list, typing.Literal):
        return any(_admits_bool(a) for a in args if a is not type(None) and a is not ...)
    return origin is not None and origin not in (tuple, list)


Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
# Bounds that keep every accepted profile's frames finite: n <= a, s <= a / (1 - c), and
# a speed or amplitude times its gain stays a number pymycobot takes.
MAX_DISLIKE = 1e6
MIN_DISLIKE = 1e-9  # s / e_th stays finite (a subnormal e_th overflowed it)
Dislike = Annotated[float, Field(ge=MIN_DISLIKE, le=MAX_DISLIKE)]
Gain = Annotated[float, Field(gt=0, le=10)]
Decay = Annotated[float, Field(ge=0, lt=1, description="c in s_t = n_t + c*s_{t-1}, in [0, 1)")]
# The approach term's bounds keep n finite too: n <= a * (1 + 10 * 1000 / 1).
Speed = Annotated[float, Field(ge=1, le=1000)]
