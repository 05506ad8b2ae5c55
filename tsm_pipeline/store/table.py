"""Typed columnar tables of the run index, and the rows the writer puts into them."""

from __future__ import annotations

import json
import math
from typing import Any

import h5py
import numpy as np
import pandas as pd

from ..sim.contract import BOUNDS_METRICS, FLOOR_METRICS, LIMIT_METRICS
from ..sim.metrics import METRICS

# --- typed columnar tables ---------------------------------------------------------------------

_RANK = {"b1": 0, "i8": 1, "f8": 2, "str": 3}


def _kind(value: Any) -> str | None:
    if value is None or value is pd.NA:
        return None
    if isinstance(value, (bool, np.bool_)):
        return "b1"
    if isinstance(value, (int, np.integer)):
        return "i8" if -(2**63) <= int(value) < 2**63 else "f8"
    if isinstance(value, (float, np.floating)):
        return "f8"
    return "str"


def _kinds(values: list[Any]) -> set[str]:
    """``{_kind(v) for v in values} - {None}``, decided once per type of value (an integer's kind also depends on
    its size, so integers are looked at one by one): the catalogue appends ~10^6 values at 10^4 runs."""
    kinds: set[str] = set()
    for tp in set(map(type, values)):
        if issubclass(tp, (int, np.integer)) and not issubclass(tp, (bool, np.bool_)):
            kinds.update(_kind(v) for v in values if type(v) is tp)
        else:
            kinds.add(_kind(next(v for v in values if type(v) is tp)))
    kinds.discard(None)
    return kinds


class _Column:
    """One typed column. f8: NaN is missing; i8: ``valid`` mask; b1: int8 with -1 missing; str: None."""

    __slots__ = ("kind", "data", "valid")

    def __init__(self, kind: str, data: np.ndarray, valid: np.ndarray | None = None):
        self.kind, self.data, self.valid = kind, data, valid

    @classmethod
    def missing(cls, kind: str, n: int) -> _Column:
        if kind == "f8":
            return cls(kind, np.full(n, np.nan))
        if kind == "i8":
            return cls(kind, np.zeros(n, np.int64), np.zeros(n, bool))
        if kind == "b1":
            return cls(kind, np.full(n, -1, np.int8))
        return cls(kind, np.full(n, None, object))

    @classmethod
    def from_values(cls, kind: str, values: list[Any]) -> _Column:
        n = len(values)
        if kind == "str":
            data = np.empty(n, object)
            data[:] = [None if v is None else (v if isinstance(v, str) else _as_text(v)) for v in values]
            return cls(kind, data)
        if kind == "f8":
            return cls(kind, np.array([math.nan if v is None else float(v) for v in values], np.float64))
        if kind == "i8":
            valid = np.array([v is not None for v in values], bool)
            data = np.array([0 if v is None else int(v) for v in values], np.int64)
            return cls(kind, data, None if valid.all() else valid)
        return cls(kind, np.array([-1 if v is None else int(bool(v)) for v in values], np.int8))

    def promote(self, kind: str) -> _Column:
        """This column converted to the wider ``kind`` (b1 < i8 < f8 < str)."""
        if kind == self.kind:
            return self
        return _Column.from_values(kind, self.values())

    def values(self) -> list[Any]:
        """Python values with None for missing."""
        if self.kind == "f8":
            return [None if math.isnan(v) else v for v in self.data.tolist()]
        if self.kind == "i8":
            vals = self.data.tolist()
            if self.valid is None:
                return vals
            return [v if ok else None for v, ok in zip(vals, self.valid.tolist(), strict=True)]
        if self.kind == "b1":
            return [None if v < 0 else bool(v) for v in self.data.tolist()]
        return list(self.data)

    def take(self, idx: np.ndarray) -> _Column:
        return _Column(self.kind, self.data[idx], None if self.valid is None else self.valid[idx])

    def concat(self, other: _Column) -> _Column:
        kind = max(self.kind, other.kind, key=_RANK.__getitem__)
        a, b = self.promote(kind), other.promote(kind)
        valid = None
        if a.valid is not None or b.valid is not None:
            valid = np.concatenate([
                a.valid if a.valid is not None else np.ones(a.data.size, bool),
                b.valid if b.valid is not None else np.ones(b.data.size, bool),
            ])
        return _Column(kind, np.concatenate([a.data, b.data]), valid)

    def series(self, name: str) -> pd.api.extensions.ExtensionArray | np.ndarray:
        if self.kind == "i8" and self.valid is not None and not self.valid.all():
            return pd.arrays.IntegerArray(self.data, ~self.valid)
        if self.kind == "b1":
            missing = self.data < 0
            return pd.arrays.BooleanArray(self.data == 1, missing) if missing.any() else self.data == 1
        return self.data


def _as_text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True, default=str)


class Table:
    """An immutable typed column table (operations return new tables)."""

    def __init__(self, n: int = 0, columns: dict[str, _Column] | None = None):
        self.n = n
        self.columns: dict[str, _Column] = columns or {}

    def __len__(self) -> int:
        return self.n

    def column(self, name: str) -> list[Any]:
        return self.columns[name].values() if name in self.columns else [None] * self.n

    def append(self, rows: list[dict[str, Any]]) -> Table:
        """A new table with ``rows`` added; new keys become columns (missing in older rows)."""
        if not rows:
            return self
        k = len(rows)
        names = list(self.columns)
        seen = set(names)
        for row in rows:
            for name in row:
                if name not in seen:
                    seen.add(name)
                    names.append(name)
        out = {}
        for name in names:
            values = [row.get(name) for row in rows]
            kinds = _kinds(values)
            old = self.columns.get(name)
            if old is None and not kinds:
                kinds = {"f8"}
            kind = max(kinds | ({old.kind} if old else set()), key=_RANK.__getitem__)
            new = _Column.from_values(kind, values)
            head = old if old is not None else _Column.missing(kind, self.n)
            out[name] = head.concat(new)
        return Table(self.n + k, out)

    def take(self, idx: np.ndarray) -> Table:
        return Table(int(idx.size), {name: col.take(idx) for name, col in self.columns.items()})

    def to_h5(self, group: h5py.Group, attrs: dict[str, dict[str, str]] | None = None) -> None:
        """Write the columns; a constant column is stored once as a scalar; ``attrs[name]`` goes on its dataset."""
        group.attrs["n_rows"] = self.n
        group.attrs["columns"] = json.dumps([[name, col.kind] for name, col in self.columns.items()])
        for name, col in self.columns.items():
            self._column_to_h5(group, name, col)
            for key, value in (attrs or {}).get(name, {}).items():
                group[name].attrs[key] = value

    def _column_to_h5(self, group: h5py.Group, name: str, col: _Column) -> None:
        data = col.data
        if col.kind == "str":
            codes, cats = pd.factorize(pd.Series(data, dtype=object), use_na_sentinel=True)
            if len(cats) == 1 and (codes == 0).all():
                group.create_dataset(name, data=str(cats[0]), dtype=h5py.string_dtype()).attrs["const"] = True
                return
            group.create_dataset(name, data=codes.astype(np.int32))
            group.create_dataset(f"{name}::categories", data=np.asarray(cats, dtype=object), dtype=h5py.string_dtype())
            return
        if self.n and (col.valid is None or col.valid.all()) and _constant(data):
            group.create_dataset(name, data=data[0]).attrs["const"] = True
            return
        group.create_dataset(name, data=data)
        if col.kind == "i8" and col.valid is not None:
            group.create_dataset(f"{name}::valid", data=col.valid)

    @classmethod
    def from_h5(cls, group: h5py.Group | None) -> Table:
        if group is None:
            return cls()
        n = int(group.attrs["n_rows"])
        out = {}
        for name, kind in json.loads(group.attrs["columns"]):
            ds = group[name]
            if ds.attrs.get("const", False):
                value = ds.asstr()[()] if kind == "str" else ds[()]
                data = np.full(n, value, object if kind == "str" else ds.dtype)
                out[name] = _Column(kind, data)
            elif kind == "str":
                codes = ds[()]
                cats = np.asarray(group[f"{name}::categories"].asstr()[()], dtype=object)
                data = np.empty(n, object) if not cats.size else cats[np.maximum(codes, 0)]
                if (codes < 0).any():
                    data[codes < 0] = None
                out[name] = _Column(kind, data)
            else:
                valid = group[f"{name}::valid"][()] if f"{name}::valid" in group else None
                out[name] = _Column(kind, ds[()], valid)
        return cls(n, out)

    def to_frame(self) -> pd.DataFrame:
        if not self.columns:
            return pd.DataFrame(index=pd.RangeIndex(self.n))
        return pd.DataFrame({name: col.series(name) for name, col in self.columns.items()}, copy=False)


def _constant(data: np.ndarray) -> bool:
    if data.dtype.kind == "f":
        return bool(np.all((data == data[0]) | (np.isnan(data) & np.isnan(data[0]))))
    return bool(np.all(data == data[0]))


# --- rows of the run index -------------------------------------------------------------------


def flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": [1, 2], "c": [{"d": 3}]}}`` -> ``{"a.b[0]": 1, "a.b[1]": 2, "a.c[0].d": 3}``; None stays a
    single key."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if isinstance(item, dict):  # a section in a list (a planar arm's links): robot.links[0].mass
                    out.update(flatten(item, f"{name}[{i}]."))
                else:
                    out[f"{name}[{i}]"] = _as_text(item) if isinstance(item, (list, tuple)) else item
        else:
            out[name] = value
    return out


# The index column of every metric of the recorded-data contract (``index_row`` writes them so).
METRIC_COLUMNS = tuple(f"metrics.{q.name}" for q in (*METRICS, *FLOOR_METRICS, *BOUNDS_METRICS, *LIMIT_METRICS))

META_FIELDS = ("status", "reason", "error", "t_stop", "steps", "sim_wall_time", "run_time", "started", "finished",
                "host", "package_version", "git_commit", "diagnostics_error", "floor_error")


def index_row(record: dict[str, Any], shard: str) -> dict[str, Any]:
    """The run-index row of a worker record: meta columns, flattened config, ``metrics.*``."""
    row: dict[str, Any] = {"run_id": record["run_id"]}
    for name in META_FIELDS:
        value = record.get(name)
        if name == "error" and isinstance(value, str):
            value = value.strip().splitlines()[-1][:500] if value.strip() else value
        row[name] = value
    row["shard"] = shard
    row.update(flatten(record["config"]))
    for name, value in (record.get("metrics") or {}).items():
        row[f"metrics.{name}"] = value
    return row

