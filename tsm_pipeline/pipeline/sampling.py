"""The ``sample:`` block of a study: a paired Monte Carlo over the uncertainty set.

::

    sample:
      n: 32
      paired: true          # the same draws for every case and point (common random numbers)
      fields:
        uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}   # per element
        uncertainty.Y_hat: {relative: 0.2}       # each element times U(1 - 0.2, 1 + 0.2)
        uncertainty.friction.d2: {normal: [5.0, 0.5]}

Distributions, per element of a vector field:

- ``uniform: [lo, hi]``: U(lo, hi); ``lo`` and ``hi`` are numbers, lists (one per element) or dotted
  paths of the run's configuration (``uncertainty.X_lower``, read element by element);
- ``relative: r``: the element's value in the run's configuration times U(1 - r, 1 + r), with 0 < r < 1;
  an exact estimate (``uncertainty.Y_hat: null``) stands for the true value it replaces,
  (Y_1..Y_9, d0, d1) of ``robot.dynamics.Y`` and ``uncertainty.friction``, as drawn in the same sample
  when the block draws them too (so the estimate's error against the truth is r);
- ``normal: [mu, sigma]``: N(mu, sigma^2) truncated to the field's admissible range (``ge=0``,
  ``gt=0``, and [X_lower, X_upper] of (2.6) for ``uncertainty.X_hat`` and ``robot.X``).

No draw can leave the admissible range: a uniform or relative support that reaches outside it is a
validation error naming the field and the distribution, and the normal is truncated to it.

Draws: sample ``k`` of field ``F`` is the inverse CDF of its distribution at the uniforms
``default_rng(SeedSequence([seed, k], spawn_key=(key(F), *stream))).random(size)``, where ``key(F)``
is the first 4 bytes of sha256('tsm-sample-field:F'), so adding, removing or changing another field
leaves a field's uniforms as they were. With ``paired: true`` the stream is empty (every case and point
sees the same draws); with ``paired: false`` it holds a key of the case and the point.

Order: the values are computed in two passes. First every other field, around and within the run's configuration
before sampling; then the relative estimates of an exact Y_hat, around the true values with the first pass's
draws in place. Nothing else reads a draw (a bound given as a path may not be drawn), so a field's value changes
with another field only when it is a relative estimate of a truth the block draws, which is the point.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from typing import Any

import annotated_types
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from scipy.special import ndtr, ndtri

from ..config.fields import fields_at, models_of, path_parts, split_element

Bound = float | list[float] | str  # a number, one number per element, or a dotted path of the configuration

# Fields whose admissible range is given by other fields (2.6): path -> (lower path, upper path).
CROSS_BOUNDS = {"uncertainty.X_hat": ("uncertainty.X_lower", "uncertainty.X_upper"),
                "robot.X": ("uncertainty.X_lower", "uncertainty.X_upper")}


class SampleError(ValueError):
    """A sample block or a draw that cannot be used; the message names the field and the distribution."""


class Distribution(BaseModel):
    """One field's distribution: exactly one of uniform, relative, normal."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    uniform: tuple[Bound, Bound] | None = Field(None, description="[lo, hi] in the field's unit: numbers, "
                                                "lists per element, or dotted paths")
    relative: float | None = Field(None, gt=0, lt=1, description="r: the configured value times U(1 - r, 1 + r) "
                                   "[1]")
    normal: tuple[Bound, Bound] | None = Field(None, description="[mu, sigma] in the field's unit, truncated to "
                                               "the field's admissible range")

    @model_validator(mode="after")
    def _one(self) -> Distribution:
        given = [k for k in ("uniform", "relative", "normal") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one distribution, uniform: [lo, hi], relative: r or normal: [mu, sigma]"
                             + (f", not {' and '.join(given)}" if given else ""))
        return self

    @property
    def name(self) -> str:
        return next(k for k in ("uniform", "relative", "normal") if getattr(self, k) is not None)

    def text(self) -> str:
        """'uniform [uncertainty.X_lower, uncertainty.X_upper]', as an error message names it."""
        value = getattr(self, self.name)
        shown = f"{value:g}" if isinstance(value, float) else "[" + ", ".join(map(str, value)) + "]"
        return f"{self.name} {shown}"


class Sample(BaseModel):
    """A Monte Carlo block: n draws of the listed fields, derived from the study seed and the sample number."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    n: int = Field(ge=1, description="number of samples; each case and point runs once per sample")
    paired: bool = Field(True, description="the same draws for every case and point (common random numbers)")
    fields: dict[str, Distribution] = Field(description="dotted path of a float field (or vector element) -> "
                                            "its distribution")

    @field_validator("fields")
    @classmethod
    def _some(cls, fields: dict[str, Distribution]) -> dict[str, Distribution]:
        if not fields:
            raise ValueError("sample.fields is empty: name at least one field and its distribution")
        return fields


# --- draws -----------------------------------------------------------------------------------------


def _key(text: str) -> int:
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "big")


def field_key(path: str) -> int:
    """The spawn key of a field's stream: the first 4 bytes of sha256('tsm-sample-field:<path>')."""
    return _key(f"tsm-sample-field:{path}")


def uniforms(seed: int, sample_no: int, path: str, size: int, stream: tuple[int, ...] = ()) -> np.ndarray:
    """The ``size`` uniforms in [0, 1) behind sample ``sample_no`` of field ``path``."""
    ss = np.random.SeedSequence([seed, sample_no], spawn_key=(field_key(path), *stream))
    return np.random.default_rng(ss).random(size)


def stream_of(case: str, point: dict[str, Any]) -> tuple[int, ...]:
    """The extra spawn key of an unpaired study's draws: a key of its case and point."""
    return (_key("tsm-sample-run:" + json.dumps([case, point], sort_keys=True, default=str)),)


# --- reading the configuration -----------------------------------------------------------------------


def value_at(dump: dict[str, Any], path: str) -> Any:
    """The value at a dotted path (``name[i]`` for an element) of a dumped configuration, None if absent."""
    base, index = split_element(path)
    node: Any = dump
    for part, entry in path_parts(base):  # robot.links[1].mass: into entry 1 of robot.links
        node = node.get(part) if isinstance(node, dict) else None
        if entry is not None:
            node = node[entry] if isinstance(node, list) and entry < len(node) else None
    if index is not None and node is not None:
        return node[index] if index < len(node) else None
    return node


def true_value(dump: dict[str, Any], path: str) -> Any:
    """The configured value at ``path``; an exact ``uncertainty.Y_hat`` (null) is the true (Y_1..Y_9, d0, d1)."""
    base, index = split_element(path)
    value = value_at(dump, base)
    if value is None and base == "uncertainty.Y_hat":
        dyn = dump["robot"]["dynamics"]
        if dyn.get("kind") == "regressor":
            fr = dump["uncertainty"]["friction"]
            value = [*dyn["Y"], fr["d0"], fr["d1"]]
    if index is not None and value is not None:
        return value[index] if index < len(value) else None
    return value


def _schema_range(path: str) -> tuple[float, float, bool]:
    """(lower, upper, lower excluded) that the schema allows every element of ``path`` (ge / gt constraints)."""
    lo, hi, strict = -math.inf, math.inf, False
    for info in fields_at(path):
        metas = list(info.metadata)
        for arg in _element_types(info.annotation):  # Pos = Annotated[float, Field(gt=0)] inside a tuple
            for meta in getattr(arg, "__metadata__", ()):
                metas += getattr(meta, "metadata", [meta])
        for m in metas:
            if isinstance(m, annotated_types.Ge):
                lo = max(lo, float(m.ge))
            elif isinstance(m, annotated_types.Gt):
                lo, strict = max(lo, float(m.gt)), True
            elif isinstance(m, annotated_types.Le):
                hi = min(hi, float(m.le))
            elif isinstance(m, annotated_types.Lt):
                hi = min(hi, float(m.lt))
    return lo, hi, strict


def _element_types(annotation: Any) -> list[Any]:
    """The element types of a (possibly optional) tuple annotation, Annotated ones kept."""
    import typing

    out = []
    for arg in (annotation, *typing.get_args(annotation)):
        if typing.get_origin(arg) is tuple:
            out += [a for a in typing.get_args(arg) if a is not Ellipsis]
    return out


def is_float_field(path: str) -> bool:
    """True if the field at ``path`` holds floats (a number or a vector of numbers), not a section or a string."""
    import typing

    infos = fields_at(path)
    if not infos:
        return False
    for info in infos:
        if models_of(info.annotation):
            return False
        args = [info.annotation, *typing.get_args(info.annotation), *_element_types(info.annotation)]
        if not any(a is float or typing.get_args(a)[:1] == (float,) for a in args):
            return False
    return True


# --- one run's draws ---------------------------------------------------------------------------------


def _vector(value: Any, n: int, what: str) -> np.ndarray:
    a = np.atleast_1d(np.asarray(value, float))
    if a.size == 1:
        return np.full(n, float(a[0]))
    if a.size != n:
        raise SampleError(f"{what} has {a.size} values, the field has {n} elements")
    return a


def _bound(bound: Bound, dump: dict[str, Any], index: int | None, n: int, what: str) -> np.ndarray:
    """A bound as one number per element: a number, a list, or the configured value of a path."""
    if isinstance(bound, str):
        value = value_at(dump, bound)
        if value is None:
            raise SampleError(f"{what}: {bound!r} is not a field of the run's configuration, or it is null")
        if index is not None and isinstance(value, list) and split_element(bound)[1] is None:
            value = value[index]
        return _vector(value, n, f"{what}: {bound}")
    return _vector(bound, n, what)


def admissible(path: str, dump: dict[str, Any], n: int) -> tuple[np.ndarray, np.ndarray, float | None]:
    """Per element, the range [lower, upper] no draw may leave, and the schema's excluded lower end (gt), if any."""
    base, index = split_element(path)
    lo, hi, strict = _schema_range(base)
    lower, upper = np.full(n, lo), np.full(n, hi)
    if base in CROSS_BOUNDS:
        lp, up = CROSS_BOUNDS[base]
        lower = np.maximum(lower, _bound(lp, dump, index, n, path))
        upper = np.minimum(upper, _bound(up, dump, index, n, path))
    return lower, upper, lo if strict else None


def draw(path: str, dist: Distribution, dump: dict[str, Any], u: np.ndarray) -> np.ndarray:
    """The values of field ``path`` for the uniforms ``u`` (one per element) in the run whose configuration,
    before sampling, is ``dump``; SampleError if the distribution's support leaves the admissible range."""
    n = u.size
    what = f"sample.fields.{path}: {dist.text()}"
    lower, upper, excluded = admissible(path, dump, n)
    index = split_element(path)[1]
    if dist.normal is not None:
        mu, sigma = (_bound(b, dump, index, n, what) for b in dist.normal)
        if (sigma <= 0).any():
            raise SampleError(f"{what}: sigma must be positive, got {sigma.min():g}")
        a, b = ndtr((lower - mu) / sigma), ndtr((upper - mu) / sigma)
        if (b - a < 1e-12).any():
            raise SampleError(f"{what}: the normal has practically no mass in the admissible range "
                              f"[{lower.min():g}, {upper.max():g}] of the field")
        x = mu + sigma * ndtri(a + u * (b - a))  # inverse CDF of the truncated normal
        return np.clip(x, lower, upper)
    if dist.uniform is not None:
        lo, hi = (_bound(b, dump, index, n, what) for b in dist.uniform)
        if (lo > hi).any():
            raise SampleError(f"{what}: lo > hi in element {int(np.argmax(lo > hi))}")
    else:
        ref = true_value(dump, path)
        ref = _vector(ref, n, what)
        r = float(dist.relative)  # type: ignore[arg-type]
        lo, hi = np.minimum(ref * (1 - r), ref * (1 + r)), np.maximum(ref * (1 - r), ref * (1 + r))
    bad = (lo < lower) | (hi > upper) | ((lo <= excluded) if excluded is not None else False)
    if bad.any():
        i = int(np.argmax(bad))
        rule = ("[X_lower, X_upper] of (2.6)" if split_element(path)[0] in CROSS_BOUNDS else
                f"{'> ' if excluded is not None else '>= '}{lower[i]:g}" if math.isinf(upper[i]) else "")
        rng = rule or f"[{lower[i]:g}, {upper[i]:g}]"
        raise SampleError(f"{what}: its support [{lo[i]:g}, {hi[i]:g}] in element {i} reaches outside the "
                          f"field's admissible range {rng} = [{lower[i]:g}, {upper[i]:g}], so some draws "
                          "would be impossible")
    return lo + u * (hi - lo)


def estimates_truth(path: str, dist: Distribution, dump: dict[str, Any]) -> bool:
    """True for ``relative: r`` on an exact (null) ``uncertainty.Y_hat``: its reference is the true
    (Y_1..Y_9, d0, d1) it stands for, which other fields of the same block may draw."""
    return dist.relative is not None and path == "uncertainty.Y_hat" and value_at(dump, path) is None


def with_values(dump: dict[str, Any], values: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``dump`` with ``{dotted path or element: value}`` set (the path exists in ``dump``)."""
    out = copy.deepcopy(dump)
    for path, value in values.items():
        base, index = split_element(path)
        *sections, (name, entry) = path_parts(base)
        node = out
        for part, at in sections:
            node = node[part] if at is None else node[part][at]
        if entry is not None:
            node, name = node[name], entry
        if index is None:
            node[name] = value
        else:
            node[name] = [*node[name][:index], value, *node[name][index + 1:]]
    return out


def draw_run(sample: Sample, seed: int, sample_no: int, dump: dict[str, Any],
             stream: tuple[int, ...] = ()) -> dict[str, Any]:
    """{path: drawn value} of sample ``sample_no`` for the run whose configuration before sampling is ``dump``
    (a vector field gets a list, a number or an element a float), in the order of the block.

    Two passes: first every other field, from ``dump``; then each relative estimate of an exact ``uncertainty.Y_hat``
    (``estimates_truth``) around the true values with the first pass's draws in place, so that its error against
    the drawn truth is the r of the spec. The uniforms of a field depend on its path alone, so the order changes
    no draw of a field that reads no drawn one.
    """
    later = [path for path, dist in sample.fields.items() if estimates_truth(path, dist, dump)]
    out: dict[str, Any] = {}
    for path in (*(p for p in sample.fields if p not in later), *later):
        dist = sample.fields[path]
        config = with_values(dump, out) if path in later else dump
        ref = true_value(config, path)
        if ref is None:
            raise SampleError(f"sample.fields.{path}: {dist.text()}: the field is null in this run (it has no "
                              "length or value to draw around); set it in base or in the case")
        vector = isinstance(ref, list)
        x = draw(path, dist, config, uniforms(seed, sample_no, path, len(ref) if vector else 1, stream))
        out[path] = [float(v) for v in x] if vector else float(x[0])
    return {path: out[path] for path in sample.fields}
