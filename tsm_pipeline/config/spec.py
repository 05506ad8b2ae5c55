"""The base of every schema: strict, frozen models and discriminated unions on ``kind``.

Apart from ``config.schemas`` so that a controller's declaration (``tsm_pipeline.controllers``) can define its
schema on the same base while ``config.schemas`` builds the controller union from the registry.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Discriminator, Field

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Pos = Annotated[float, Field(gt=0)]


def kind_of(default: str):
    """Discriminator on ``kind`` that reads a missing kind as ``default`` (a section may omit it)."""

    def kind(value: object) -> str:
        if isinstance(value, dict):
            return value.get("kind", default)
        return getattr(value, "kind", default)

    return Discriminator(kind)


class Spec(BaseModel):
    """Strict, immutable base of every schema: unknown keys and non-finite numbers (nan, inf) are errors.

    ``allow_inf_nan=False`` covers every float, inside tuples too: a NaN centre or an infinite gain
    would otherwise validate and end as NaN metrics or a run that diverges at t = 0.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

