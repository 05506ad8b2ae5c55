"""RunConfig fields under the names the run index gives them: ``controller.epsilon``, ``uncertainty.X_hat[0]``.

The index flattens a configuration (``store.flatten``): sections joined by dots, vector elements
written ``name[i]``, union branches not named. ``fields_at`` finds the schema field of such a name
(in every branch that has it); ``unit_of``, ``row_units`` and ``column_unit`` read its unit, which
the schemas declare as data (``config.units``), per union branch and option: ``controller.K_p`` is
1/s^2 in a row of the operational-space baseline and N/m in a row of the Jacobian-transpose one. So studies
and tables speak the index's language.
"""

from __future__ import annotations

import functools
import itertools
import re
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import pandas as pd
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from .schemas import RunConfig

_ELEMENT = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")


def split_element(path: str) -> tuple[str, int | None]:
    """``"uncertainty.X_hat[0]"`` -> ``("uncertainty.X_hat", 0)``; a path without an element -> ``(path, None)``."""
    m = _ELEMENT.match(path)
    return (m["base"], int(m["index"])) if m else (path, None)


def path_parts(base: str) -> list[tuple[str, int | None]]:
    """The sections of a dotted path with the entry each names in a list of sections:
    ``"robot.links[1].mass"`` -> ``[("robot", None), ("links", 1), ("mass", None)]``."""
    return [split_element(part) for part in base.split(".")]


def schema_parts(path: str) -> list[str]:
    """The schema's field names along ``path``, list entries and the element suffix dropped:
    ``"robot.links[1].friction[2]"`` -> ``["robot", "links", "friction"]``."""
    return [name for name, _ in path_parts(split_element(path)[0])]


def models_of(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models a field annotation can hold (several for a discriminated union; the items' for a list)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return models_of(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType, list, tuple):  # a list or tuple of models: its items' models
        return [m for arg in typing.get_args(annotation) for m in models_of(arg)]
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return []


def fields_at(path: str) -> list[FieldInfo]:
    """Every schema field at the dotted ``path`` (element suffix ignored), one per union branch that has it."""
    models: list[type[BaseModel]] = [RunConfig]
    found: list[FieldInfo] = []
    parts = schema_parts(path)
    for depth, name in enumerate(parts):
        found = [m.model_fields[name] for m in models if name in m.model_fields]
        if depth < len(parts) - 1:
            models = [s for info in found for s in models_of(info.annotation)]
    return found


def vector_length(info: FieldInfo) -> int | None:
    """The fixed length of a tuple field (``tuple[float, float, float]`` -> 3); None if variable or not a tuple."""
    annotation = info.annotation
    for arg in (annotation, *typing.get_args(annotation)):  # Optional[tuple[...]] too
        if typing.get_origin(arg) is tuple:
            items = typing.get_args(arg)
            return None if Ellipsis in items else len(items)
    return None


def is_vector(info: FieldInfo) -> bool:
    """True for a tuple field (a vector of the configuration)."""
    annotation = info.annotation
    return any(typing.get_origin(arg) is tuple for arg in (annotation, *typing.get_args(annotation)))


# --- units (declared in the schemas by ``config.units.field``) ------------------------------------

Condition = tuple[tuple[str, Any], ...]  # (index column, value) pairs a row must match


@dataclass(frozen=True)
class _Variant:
    """The unit of a field in the rows that match ``when``; ``qualifier`` says which rows in a header."""

    when: Condition
    unit: str
    qualifier: str


def _kind_of(model: type[BaseModel]) -> str | None:
    info = model.model_fields.get("kind")
    return info.default if info is not None and isinstance(info.default, str) else None


def _element_unit(unit: Any, index: int | None) -> str:
    if not isinstance(unit, list | tuple):
        return unit
    if index is not None:
        return unit[index] if index < len(unit) else ""
    runs = [(u, len(list(g))) for u, g in itertools.groupby(unit)]
    return runs[0][0] if len(runs) == 1 else ", ".join(f"{n} x {u}" if n > 1 else u for u, n in runs)


@functools.cache
def _variants(path: str) -> tuple[_Variant, ...]:
    """Every unit the field at ``path`` can have, with the index values that select it (union kinds, options)."""
    base, index = split_element(path)
    raw, parts = base.split("."), schema_parts(path)  # raw keeps list entries: the index's column names
    branches: list[tuple[type[BaseModel], Condition]] = [(RunConfig, ())]
    out: list[_Variant] = []
    for depth, name in enumerate(parts):
        prefix = ".".join(raw[:depth])
        nxt = []
        for model, when in branches:
            info = model.model_fields.get(name)
            if info is None:
                continue
            kind = _kind_of(model)
            if kind is not None and depth > 0:
                when = (*when, (f"{prefix}.kind", kind))
            if depth == len(parts) - 1:
                extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
                if extra.get("unit") is None:
                    continue
                qualifier = " ".join(str(v) for _, v in when)
                out.append(_Variant(when, _element_unit(extra["unit"], index), qualifier))
                for sibling, units in (extra.get("unit_when") or {}).items():
                    col = f"{prefix}.{sibling}" if prefix else sibling
                    for value, unit in units.items():
                        named = " ".join(filter(None, (qualifier, f"{sibling} {value}")))
                        out.append(_Variant((*when, (col, value)), unit, named))
            else:
                nxt += [(m, when) for m in models_of(info.annotation)]
        branches = nxt
    return tuple(out)


def _unit_where(variants: tuple[_Variant, ...], row: Mapping[str, Any]) -> str:
    """The unit of the most specific variant whose conditions ``row`` meets ("" if none does)."""
    best, unit = -1, ""
    for v in variants:
        if len(v.when) > best and all(row.get(col) == value for col, value in v.when):
            best, unit = len(v.when), v.unit
    return unit


def _join(variants: list[_Variant]) -> str:
    """One unit, or each unit with the rows it belongs to: '1/s^2 (kind_a), N/m (kind_b)'."""
    units = list(dict.fromkeys(v.unit for v in variants))
    if len(units) <= 1:
        return units[0] if units else ""
    return ", ".join(f"{u} ({'; '.join(v.qualifier for v in variants if v.unit == u) or 'default'})" for u in units)


def unit_of(path: str, row: Mapping[str, Any] | None = None) -> str:
    """The unit of the field at the index column ``path`` (``"m/s"``; ``"1"``: dimensionless; ``""``: none declared).

    With ``row`` (index values of one run: ``controller.kind``, the options) the unit of that run's branch;
    without, the unit every branch shares, or each unit with the branch it belongs to.
    """
    variants = _variants(path)
    return _unit_where(variants, row) if row is not None else _join(list(variants))


def _condition_columns(variants: tuple[_Variant, ...]) -> list[str]:
    return list(dict.fromkeys(col for v in variants for col, _ in v.when))


def row_units(df: pd.DataFrame, column: str) -> pd.Series:
    """The unit of ``column`` in every row of the index ``df`` (the unit travels with the row)."""
    variants = _variants(column)
    conds = [c for c in _condition_columns(variants) if c in df]
    if not conds:
        return pd.Series(_unit_where(variants, {}), index=df.index, dtype=object)
    keys = df[conds].astype(object).where(df[conds].notna(), None)
    lookup = {k: _unit_where(variants, dict(zip(conds, k, strict=True)))
              for k in keys.drop_duplicates().itertuples(index=False, name=None)}
    return pd.Series([lookup[k] for k in keys.itertuples(index=False, name=None)], index=df.index, dtype=object)


def column_unit(df: pd.DataFrame | None, column: str) -> str:
    """The unit of ``column`` over the rows of ``df`` that hold a value: one unit, or each unit with its rows
    ('1/s^2 (kind_a), N/m (kind_b)'); without ``df``, over every branch of the schema."""
    held = df[df[column].notna()] if df is not None and column in df else None
    if held is None or not len(held):
        return unit_of(column)
    units = list(dict.fromkeys(row_units(held, column)))
    if len(units) == 1:
        return units[0]
    variants = _variants(column)
    return ", ".join(f"{u} ({'; '.join(dict.fromkeys(v.qualifier for v in variants if v.unit == u))})" for u in units)
