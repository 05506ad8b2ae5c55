"""Units as data: every quantity field of the schemas declares its unit here, not in its description.

``field`` is pydantic's ``Field`` with two more keywords, stored in the field's ``json_schema_extra``
(so the JSON schema carries them too):

- ``unit``: the unit of the value, or one unit per element for a vector of mixed units (``Y``);
  ``"1"`` is dimensionless;
- ``unit_when``: ``{sibling field: {its value: unit}}`` where another option of the same section
  changes what the field measures (the operational-space baseline's ``K_dn`` is 1/s, or N m s/rad with
  ``null_space: torque``).

A field that holds the same name in two union branches (``controller.K_p`` of both task-space baselines)
declares its unit in each branch; ``config.fields.row_units`` reads the unit of every index row from
its branch, so a column may mix units but every row carries its own.
"""

from __future__ import annotations

from typing import Any

from pydantic import Field
from pydantic_core import PydanticUndefined

Unit = str | tuple[str, ...]

# Units of the paper's parameter vector Y_1..Y_9 of (4.2), (4.4).
Y_UNITS: tuple[str, ...] = ("kg m^2",) * 6 + ("N m",) * 3
# The task Jacobian maps qd to e-dot = (e^e-dot [m/s], e^a-dot [1/(rad s)]), so its rows differ in unit.
J_UNIT = "m/rad (e^e rows), 1/rad^2 (e^a row)"
DJ_UNIT = "m/rad^2 (e^e rows), 1/rad^3 (e^a row)"
JMJ_UNIT = "1/(kg rad^2) (e^e block; mixed units)"


def field(default: Any = PydanticUndefined, *, unit: Unit | None = None,
          unit_when: dict[str, dict[str, str]] | None = None, **kwargs: Any) -> Any:
    """``pydantic.Field(default, **kwargs)`` with its ``unit`` (and ``unit_when``) as data (module docstring)."""
    extra = {"unit": list(unit) if isinstance(unit, tuple) else unit} if unit is not None else {}
    if unit_when:
        extra["unit_when"] = unit_when
    return Field(default, json_schema_extra=extra or None, **kwargs)
