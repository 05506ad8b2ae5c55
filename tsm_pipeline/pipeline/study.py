"""Declarative studies: a base ``RunConfig`` and the ways it varies, expanded into identified runs.

A study is a YAML file (or a ``Study`` built in Python)::

    schema_version: 1
    name: ablation_epsilon
    include: paper_base.yaml          # shared partial RunConfig, relative to this file
    base: {controller: {kind: tsm, switching: boundary_layer}}
    grid: {controller.epsilon: [1.0e-4, 1.0e-3, 1.0e-2]}       # cartesian product
    zip: [{simulation.dt: [1e-4, 1e-5], simulation.control_period: [1e-4, 1e-5]}]
    cases: {eq3.13-3.23: {}, eq4.5: {controller: {kind: zergeroglu}}}
    replicates: 5                     # seeds derived from ``seed``
    seed: 0
    sample: {n: 32, paired: true, fields: {uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}}}

Each run's configuration is, from weakest to strongest: the included file, ``base``, the case, the
grid/zip point, the replicate's seed, and the sample's draws (``pipeline.sampling``: a Monte Carlo
over the uncertainty set, drawn from the study seed and the sample number; the index column
``replicate`` holds the sample number, and a study has either ``replicates`` or ``sample``).
Dicts merge key by key, except that a section whose
``kind`` changes is replaced (a Zergeroglu controller does not inherit TSM gains). Keys may be
dotted paths (``controller.epsilon: 0.1``) anywhere in ``base`` or a case.

A run's id is ``run_id(config)``: a hash of the canonical JSON of the resolved configuration (see
``canonical_json`` for how fields added after schema version 1 keep old ids stable).
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import re
import typing
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator

from ..config.fields import is_vector, path_parts, split_element, vector_length
from ..config.fields import models_of as _models_of
from ..config.identity import LATER_UNIONS, run_id
from ..config.schemas import RunConfig
from .reportspec import FigureSpec, check_report
from .sampling import Sample, SampleError, draw_run, is_float_field, stream_of
from .search import Search, SearchError, box

STUDY_SCHEMA_VERSION = 1
DEFAULT_CASE = "base"

class StudyError(ValueError):
    """A study that cannot be loaded, expanded or validated; the message names the study and field."""


# --- schema introspection --------------------------------------------------------------------


def _kind_of(model: type[BaseModel]) -> str | None:
    info = model.model_fields.get("kind")
    return None if info is None else info.default


def schema_paths(model: type[BaseModel] = RunConfig, prefix: str = "") -> list[str]:
    """Every field path of ``model``, union branches written ``name[kind]`` (as in ``identity._V1_FIELDS``)."""
    out = []
    for name, info in model.model_fields.items():
        path = prefix + name
        out.append(path)
        for sub in _models_of(info.annotation):
            kind = _kind_of(sub)
            out += schema_paths(sub, f"{path}[{kind}]." if kind is not None else f"{path}.")
    return out


# Sections renamed since a spec could name them: old name -> today's (RunConfig rejects the old one too).
_RENAMED_SECTIONS = {"metrics": "evaluation"}  # issue 20: configured windows apart from the results metrics.*


def _path_error(path: str, where: str, name: str, fields: list[str]) -> str:
    hint = [_RENAMED_SECTIONS[name]] if where == "RunConfig" and name in _RENAMED_SECTIONS else \
        difflib.get_close_matches(name, fields, n=1)
    maybe = f" Did you mean {hint[0]!r}?" if hint else ""
    if where == "RunConfig" and name in _RENAMED_SECTIONS:
        maybe = f" The section {name} is called {hint[0]} since issue 20: write {path.replace(name, hint[0], 1)!r}."
    return (f"path {path!r} does not exist in RunConfig: {where} has no field {name!r}.{maybe} "
            f"Its fields are: {', '.join(fields)}.")


def check_path(path: str, data: dict | None = None) -> None:
    """Raise ``StudyError`` if the dotted ``path`` is not a field of RunConfig.

    With ``data`` (a partial RunConfig dict), discriminated unions follow the branch its ``kind``
    selects (or the field's default branch), so ``controller.switching`` is an error for a
    Zergeroglu controller. Without it, the path must exist in at least one branch. A vector element
    is written as the index names it, ``uncertainty.X_hat[0]``; an entry of a list of sections too,
    ``robot.links[1].mass``.
    """
    base, index = split_element(path)
    if index is not None:
        return _check_element(path, base, index, data)
    parts = path_parts(path)
    if not all(name for name, _ in parts):
        raise StudyError(f"path {path!r} is not a dotted field path such as 'controller.epsilon'")
    models: list[type[BaseModel]] = [RunConfig]
    node: Any = data
    where = "RunConfig"
    for depth, (name, entry) in enumerate(parts):
        candidates = [m for m in models if name in m.model_fields]
        if not candidates:
            fields = sorted({f for m in models for f in m.model_fields})
            raise StudyError(_path_error(path, where, name, fields))
        if depth == len(parts) - 1:
            return
        annotation = candidates[0].model_fields[name].annotation
        subs = [s for m in candidates for s in _models_of(m.model_fields[name].annotation)]
        if not subs:
            raise StudyError(
                f"path {path!r} does not exist in RunConfig: {where}.{name} is a value, not a section "
                "(vary a vector as a whole, e.g. grid: {uncertainty.X_hat: [[0.4, 0.36, 0.3], [0.5, 0.28, 0.35]]}, "
                "or one element as the index names it, e.g. grid: {uncertainty.X_hat[0]: [0.45, 0.5]})"
            )
        node = node.get(name) if isinstance(node, dict) else None
        where = name if where == "RunConfig" else f"{where}.{name}"
        if (entry is not None) != _is_list_of_sections(annotation):
            raise StudyError(f"path {path!r}: {where} is a list of sections, so name one entry, e.g. "
                             f"{where}[0].{parts[depth + 1][0]}" if entry is None else
                             f"path {path!r}: {where} is a section, not a list of them; drop [{entry}]")
        if entry is not None:
            if isinstance(node, list) and entry >= len(node):
                raise StudyError(f"path {path!r}: {where} has {len(node)} entries, [0] to [{len(node) - 1}]")
            node = node[entry] if isinstance(node, list) else None
            where = f"{where}[{entry}]"
        if len(subs) > 1 and data is not None:
            kind = node.get("kind") if isinstance(node, dict) else None
            if kind is None:
                default = candidates[0].model_fields[name].default
                kind = getattr(default, "kind", None)
            chosen = [s for s in subs if _kind_of(s) == kind]
            if chosen:
                subs = chosen
                where = f"{where} (kind {kind!r})"
        models = subs


def _is_list_of_sections(annotation: Any) -> bool:
    """True for a field that holds a list of sections (``robot.links``), whose entries a path names ``[i]``."""
    for arg in (annotation, *typing.get_args(annotation)):
        if typing.get_origin(arg) in (list, tuple) and _models_of(arg):
            return True
    return False


def _field_info(path: str, data: dict | None):
    """The FieldInfo at an existing dotted ``path``, following the union branch ``data`` selects."""
    models: list[type[BaseModel]] = [RunConfig]
    subs = models
    node: Any = data
    parts = path_parts(path)
    for depth, (name, entry) in enumerate(parts):
        # the selected branch, else any branch that has the field (no data: robot.links of a planar arm)
        info = next(m.model_fields[name] for m in (*models, *subs) if name in m.model_fields)
        if depth == len(parts) - 1:
            return info
        subs = _models_of(info.annotation)
        node = node.get(name) if isinstance(node, dict) else None
        if entry is not None:
            node = node[entry] if isinstance(node, list) and entry < len(node) else None
        kind = node.get("kind") if isinstance(node, dict) else getattr(info.default, "kind", None)
        models = [s for s in subs if _kind_of(s) == kind] or subs


def _check_element(path: str, base: str, index: int, data: dict | None) -> None:
    """Raise ``StudyError`` unless ``base`` is a vector field with an element ``index``."""
    if split_element(base)[1] is not None:  # x[0][1]: an element of an element
        raise StudyError(f"path {path!r}: a path names one element of a vector, e.g. robot.X[0]")
    check_path(base, data)
    info = _field_info(base, data)
    if not is_vector(info):
        raise StudyError(f"path {path!r}: {base} is not a vector, so it has no element [{index}]; vary {base} itself")
    current = _vector_at(base, data)
    n = vector_length(info) or (len(current) if current is not None else None)
    if n is not None and index >= n:
        raise StudyError(f"path {path!r}: {base} has {n} elements, [0] to [{n - 1}]")


def _node_at(data: dict | None, base: str) -> Any:
    """The value at the dotted ``base`` of ``data`` (list entries followed), None if absent."""
    node: Any = data
    for name, entry in path_parts(base):
        node = node.get(name) if isinstance(node, dict) else None
        if entry is not None:
            node = node[entry] if isinstance(node, list) and entry < len(node) else None
    return node


def _vector_at(base: str, data: dict | None) -> list | None:
    """The value of the vector ``base`` in ``data``, else its schema default (None if it has none)."""
    node = _node_at(data, base)
    if node is None:
        node = _field_info(base, data).get_default(call_default_factory=True)
    return None if node is None else list(node)


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set the field at the dotted ``path`` of ``data`` in place, creating sections on the way; an entry of a list
    of sections (``robot.links[1].mass``) must exist already."""
    *sections, (name, entry) = path_parts(path)
    node: Any = data
    for part, index in sections:
        node = node.setdefault(part, {})
        if index is not None:
            if not isinstance(node, list) or index >= len(node):
                raise StudyError(f"path {path!r}: {part} has no entry [{index}] in this run; give the list in base "
                                 "or in the case")
            node = node[index]
    node[name] = value


def set_elements(data: dict[str, Any], elements: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``data`` with vector elements set: ``{"uncertainty.X_hat[0]": 0.45}`` changes one entry of
    ``uncertainty.X_hat`` (the vector of ``data``, or its default) and keeps the others."""
    out = copy.deepcopy(data)
    for path, value in elements.items():
        base, index = split_element(path)
        vector = _vector_at(base, out)
        if vector is None:
            raise StudyError(f"path {path!r}: {base} has no default value to change an element of; set the whole "
                             f"vector {base} in base or in the case")
        vector[index] = value
        set_path(out, base, vector)
    return out


# --- merging ---------------------------------------------------------------------------------

_DEFAULTS = RunConfig().model_dump(mode="json")


def expand_dotted(data: dict[str, Any]) -> dict[str, Any]:
    """``{"a.b": 1, "a": {"c": 2}}`` -> ``{"a": {"b": 1, "c": 2}}`` (recursively)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        if not isinstance(key, str):
            raise StudyError(f"key {key!r} is not a string")
        value = expand_dotted(value) if isinstance(value, dict) else value
        head, *rest = key.split(".")
        for part in reversed(rest):
            value = {part: value}
        out = merge(out, {head: value})
    return out


def merge(base: dict[str, Any], over: dict[str, Any], defaults: Any = None) -> dict[str, Any]:
    """Deep-merge ``over`` into a copy of ``base``; a section whose ``kind`` changes is replaced.

    ``defaults`` is the matching part of ``RunConfig().model_dump()``, which gives the kind a
    section has when ``base`` does not state it.
    """
    out = copy.deepcopy(base)
    for key, value in over.items():
        old = out.get(key)
        sub_default = defaults.get(key) if isinstance(defaults, dict) else None
        if isinstance(value, dict) and isinstance(old, dict):
            old_kind = old.get("kind", sub_default.get("kind") if isinstance(sub_default, dict) else None)
            if "kind" in value and value["kind"] != old_kind:
                out[key] = copy.deepcopy(value)
            else:
                out[key] = merge(old, value, sub_default)
        else:
            out[key] = copy.deepcopy(value)
    return out


# --- YAML ------------------------------------------------------------------------------------


class _Loader(yaml.SafeLoader):
    """yaml.SafeLoader that reads 1e-3 as a float (YAML 1.2) and rejects duplicate keys."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    loader.flatten_mapping(node)
    out = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if isinstance(key, (dict, list)):  # YAML allows "? {a: 1}" as a key; a study has plain keys
            raise StudyError(f"line {key_node.start_mark.line + 1}: a key must be a plain value, not a "
                             f"{'mapping' if isinstance(key, dict) else 'list'}")
        if key in out:
            raise StudyError(f"duplicate key {key!r} at line {key_node.start_mark.line + 1}")
        out[key] = loader.construct_object(value_node, deep=deep)
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML mapping from ``path``, loaded safely (no Python objects)."""
    path = Path(path)
    if path.is_dir():
        raise StudyError(f"{path} is a directory, not a study file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError(f"{path} is not a UTF-8 text file (byte {exc.start} cannot be decoded); "
                         "a study is a YAML text file") from None
    except OSError as exc:
        raise StudyError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        data = yaml.load(text, Loader=_Loader)  # noqa: S506 -- a SafeLoader subclass
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None
    except yaml.MarkedYAMLError as exc:
        raise StudyError(_yaml_message(path, exc)) from None
    except yaml.YAMLError as exc:
        raise StudyError(f"{path} is not valid YAML: {exc}") from None
    except RecursionError:
        raise StudyError(f"{path} is nested too deeply to be a study") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise StudyError(f"{path} must hold a mapping at the top level, not {type(data).__name__}")
    return data


def _yaml_message(path: Path, exc: yaml.MarkedYAMLError) -> str:
    """'<path>, line L, column C: <problem>' with the offending line and a caret."""
    mark = exc.problem_mark or exc.context_mark
    problem = exc.problem or exc.context or "invalid YAML"
    if "constructor for the tag" in problem:
        problem += " (only plain YAML is allowed: Python object tags are never loaded)"
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
    text = f"{path} is not valid YAML: {where}: {problem}"
    if exc.context and exc.problem and exc.context_mark:
        text += f" ({exc.context} at line {exc.context_mark.line + 1}, column {exc.context_mark.column + 1})"
    snippet = mark.get_snippet(indent=4, max_length=80) if mark else None
    return f"{text}\n{snippet}" if snippet else text


def project_root(start: Path) -> Path:
    """The nearest ancestor of ``start`` holding pyproject.toml or .git (else ``start`` itself)."""
    start = start.resolve()
    for folder in (start, *start.parents):
        if (folder / "pyproject.toml").exists() or (folder / ".git").exists():
            return folder
    return start


def _resolve_include(include: str, folder: Path, root: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    """The partial RunConfig of an included file, its own ``include:`` resolved first."""
    if not include.strip():  # Path('') is the study's own folder
        raise StudyError("include is empty: name the shared base file, relative to the study file (e.g. include: "
                         "paper_base.yaml), or leave include out")
    if Path(include).is_absolute():
        raise StudyError(f"include {include!r} must be a path relative to the study file")
    target = (folder / include).resolve()
    if target.is_dir():
        raise StudyError(f"include {include!r} is the folder {target}, not a file: name the shared base file in it, "
                         "e.g. include: paper_base.yaml")
    if not target.is_relative_to(root):
        raise StudyError(f"include {include!r} resolves to {target}, outside the project directory {root}")
    if target in seen:
        raise StudyError(f"include cycle: {' -> '.join(str(p) for p in (*seen, target))}")
    data = read_yaml(target)
    inner = data.pop("include", None)
    base = _resolve_include(str(inner), target.parent, root, (*seen, target)) if inner is not None else {}
    try:
        return merge(base, expand_dotted(data), _DEFAULTS)
    except StudyError as exc:
        raise StudyError(f"{target}: {exc}") from None


# --- the Study schema ------------------------------------------------------------------------

_NAME = r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$"


class Study(BaseModel):
    """A named family of runs: base configuration, grid, zip groups, cases and replicates."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    schema_version: Literal[1] = STUDY_SCHEMA_VERSION
    name: str = Field(pattern=_NAME, description="study name (letters, digits, _ . + -)")
    description: str = Field("", description="what the study shows, for readers and reports")
    include: str | None = Field(None, description="shared base file (partial RunConfig), relative to this file")
    base: dict[str, Any] = Field(default_factory=dict, description="partial RunConfig merged over the include")
    grid: dict[str, list[Any]] = Field(default_factory=dict, description="dotted path -> values (cartesian)")
    zip: list[dict[str, list[Any]]] = Field(
        default_factory=list, description="groups of dotted paths varied together (equal lengths)"
    )
    cases: dict[str, dict[str, Any]] = Field(default_factory=dict, description="case name -> partial RunConfig")
    replicates: int = Field(1, ge=1, description="runs per point, each with its own derived simulation.seed")
    seed: int = Field(0, ge=0, description="study seed from which each run's simulation.seed is derived; applies "
                      "whenever it is given, and always with replicates > 1")
    report: list[FigureSpec] = Field(default_factory=list, description="extra figures of the study's report "
                                     "section, checked against its index columns (pipeline.reportspec)")
    sample: Sample | None = Field(None, description="Monte Carlo draws of uncertain fields, n runs per case and "
                                  "point (pipeline.sampling)")
    search: Search | None = Field(None, description="a falsification search over uncertain fields, per case "
                                  "(pipeline.search)")

    _source: Path | None = PrivateAttr(None)

    @field_validator("cases")
    @classmethod
    def _case_names(cls, cases: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        for name in cases:
            if not re.match(_NAME, str(name)):
                raise ValueError(f"case name {name!r} must use letters, digits and _ . + - only")
        return cases

    @model_validator(mode="after")
    def _axes(self) -> Study:
        seen: dict[str, str] = {}
        for path, values in self.grid.items():
            if not values:
                raise ValueError(f"grid.{path} has no values")
            seen[path] = "grid"
        for i, group in enumerate(self.zip):
            if not group:
                raise ValueError(f"zip[{i}] is empty")
            lengths = {path: len(values) for path, values in group.items()}
            if len(set(lengths.values())) != 1:
                raise ValueError(f"zip[{i}] paths need equal lengths, got {lengths}")
            if 0 in lengths.values():
                raise ValueError(f"zip[{i}] has no values")
            for path in group:
                if path in seen:
                    raise ValueError(f"{path!r} is varied twice (in {seen[path]} and zip[{i}])")
                seen[path] = f"zip[{i}]"
        if self.seeded and "simulation.seed" in seen:
            raise ValueError("simulation.seed is varied by replicates (derived from the study seed whenever "
                             "replicates > 1 or seed: is given); do not also put it in grid or zip")
        for path in seen:
            base = split_element(path)[0]
            if base != path and base in seen:
                raise ValueError(f"{path!r} is an element of {base!r}, which is varied too (in {seen[base]})")
            check_path(path)
        if self.sample is not None:
            self._check_sample(self.sample, seen)
        if self.search is not None:
            self._check_search(self.search)
        return self

    def _check_search(self, search: Search) -> None:
        """A search varies its fields over the cases alone: no grid, zip, replicates or sample beside it; its fields
        exist and hold floats, and the paths of its ranges are fields."""
        beside = [name for name, given in (("grid", self.grid), ("zip", self.zip), ("sample", self.sample),
                                           ("replicates", self.replicates > 1)) if given]
        if beside:
            raise ValueError(f"search: and {beside[0]}: do not combine: a search study has cases only (one search per "
                             f"case); put the {beside[0]} in another study")
        for path, dist in search.fields.items():
            where = f"search.fields.{path}: {dist.text()}"
            try:
                check_path(path)
            except StudyError as exc:
                raise ValueError(f"{where}: {exc}") from None
            if not is_float_field(path):
                raise ValueError(f"{where}: {path} does not hold numbers, so it cannot be searched")
            base = split_element(path)[0]
            others = [p for p in search.fields if p != path and split_element(p)[0] in (path, base)]
            if others:
                raise ValueError(f"{where}: {others[0]!r} is searched too; search a vector whole or by elements")
            for bound in dist.uniform or ():
                if isinstance(bound, str):
                    try:
                        check_path(bound)
                    except StudyError as exc:
                        raise ValueError(f"{where}: bound {bound!r}: {exc}") from None
                    if bound in search.fields or split_element(bound)[0] in search.fields:
                        raise ValueError(f"{where}: bound {bound!r} is searched too; a range is read before the search")

    def _check_sample(self, sample: Sample, seen: dict[str, str]) -> None:
        """The sample block's fields exist, hold floats, are not also varied, and its paths are fields."""
        if self.replicates > 1:
            raise ValueError("sample: and replicates > 1 do not combine: each sample is one run per case and "
                             "point (the index column replicate holds the sample number); drop replicates")
        for path, dist in sample.fields.items():
            where = f"sample.fields.{path}: {dist.text()}"
            try:
                check_path(path)
            except StudyError as exc:
                raise ValueError(f"{where}: {exc}") from None
            if not is_float_field(path):
                raise ValueError(f"{where}: {path} does not hold numbers, so it cannot be drawn")
            base = split_element(path)[0]
            clash = next((p for p in (path, base) if p in seen), None) or next(
                (p for p in seen if split_element(p)[0] == path), None)
            if clash is not None and (dist.relative is None or clash != path):
                raise ValueError(f"{where}: {clash!r} is varied in {seen[clash]} too; a drawn field replaces the "
                                 "point's value (relative: r perturbs it, and may share the path)")
            others = [p for p in sample.fields if p != path and split_element(p)[0] in (path, base)]
            if others:
                raise ValueError(f"{where}: {others[0]!r} is drawn too; draw a vector whole or by elements")
            for bound in (dist.uniform or dist.normal or ()):
                if isinstance(bound, str):
                    try:
                        check_path(bound)
                    except StudyError as exc:
                        raise ValueError(f"{where}: bound {bound!r}: {exc}") from None
                    if bound in sample.fields or split_element(bound)[0] in sample.fields:
                        raise ValueError(f"{where}: bound {bound!r} is drawn too; a bound is read before the draws")

    @property
    def seeded(self) -> bool:
        """True when runs get ``simulation.seed`` from the study seed: replicates > 1, or ``seed`` given (not with
        ``sample:``, whose draws derive from the seed instead and leave simulation.seed as configured)."""
        return self.sample is None and self.search is None and (self.replicates > 1 or "seed" in self.model_fields_set)

    @property
    def source(self) -> Path | None:
        """The YAML file this study came from, if any."""
        return self._source

    @property
    def varied_paths(self) -> list[str]:
        """Dotted paths of the grid and zip axes, in order."""
        return [*self.grid, *(p for group in self.zip for p in group)]

    @property
    def size(self) -> int:
        """Number of runs the study expands into (with a search: its nominal runs and every evaluation)."""
        if self.search is not None:
            return max(len(self.cases), 1) * (1 + len(self.search.slots) * self.search.budget)
        n = max(len(self.cases), 1) * (self.sample.n if self.sample else self.replicates)
        for values in self.grid.values():
            n *= len(values)
        for group in self.zip:
            n *= len(next(iter(group.values())))
        return n

    def label(self) -> str:
        return f"study {self.name!r}" + (f" ({self._source})" if self._source else "")

    def included_base(self) -> dict[str, Any]:
        """The included file's partial RunConfig (empty without ``include``)."""
        if self.include is None:
            return {}
        folder = self._source.parent if self._source else Path.cwd()
        try:
            return _resolve_include(self.include, folder, project_root(folder), ())
        except StudyError as exc:
            raise StudyError(f"{self.label()}: {exc}") from None

    def points(self) -> list[dict[str, Any]]:
        """The grid x zip points, each as {dotted path: value}."""
        axes: list[list[dict[str, Any]]] = [[{path: v} for v in values] for path, values in self.grid.items()]
        for group in self.zip:
            n = len(next(iter(group.values())))
            axes.append([{path: values[i] for path, values in group.items()} for i in range(n)])
        return [dict(item for part in combo for item in part.items()) for combo in itertools.product(*axes)]

    def expand(self, samples: Iterable[int] | None = None) -> list[PlannedRun]:
        """Every run of the study, validated; raise ``StudyError`` listing the invalid ones.

        ``samples``: only these sample numbers of the ``sample:`` block (each is drawn from the study seed
        and its number alone, so sample 7 expanded alone is the sample 7 of the whole study).
        """
        if samples is not None and self.sample is None:
            raise StudyError(f"{self.label()} has no sample: block, so it has no sample to select")
        wanted = range(self.sample.n) if self.sample else range(self.replicates)
        if samples is not None:
            picked = sorted(set(samples))
            outside = [k for k in picked if k not in wanted]
            if outside:
                raise StudyError(f"{self.label()}: sample {outside[0]} does not exist; its samples are 0 to "
                                 f"{len(wanted) - 1} (sample.n = {len(wanted)})")
            wanted = picked
        included = self.included_base()  # its errors name the study already
        try:
            common = merge(included, expand_dotted(self.base), _DEFAULTS)
            cases = {name: expand_dotted(over) for name, over in (self.cases or {DEFAULT_CASE: {}}).items()}
        except StudyError as exc:
            raise StudyError(f"{self.label()}: {exc}") from None
        runs, errors, invalid = [], [], 0
        spec = self.model_dump(mode="json")  # stored with the study's members, for its report section
        for case, over in cases.items():
            case_data = merge(common, over, _DEFAULTS)
            for point in self.points():
                dump = None  # the point's configuration before the draws, validated once
                for rep in wanted:
                    params = dict(point)
                    if self.seeded:
                        params["simulation.seed"] = replicate_seed(self.seed, rep)
                    where = f"case {case!r}" + "".join(f", {k}={v!r}" for k, v in params.items())
                    try:
                        if self.sample is not None:
                            if dump is None:
                                dump = self._configure(case_data, params).model_dump(mode="json")
                                for path in self.sample.fields:  # e.g. robot.links[7] of a 4-link arm
                                    check_path(path, dump)
                            stream = () if self.sample.paired else stream_of(case, point)
                            drawn = draw_run(self.sample, self.seed, rep, dump, stream)
                            where += f", sample {rep}"
                            params.update(drawn)
                        cfg = self._configure(case_data, params)
                        if self.search is not None:  # the nominal run; its box must lie in the admissible set
                            box(self.search, cfg.model_dump(mode="json"))
                    except (StudyError, SampleError, SearchError) as exc:
                        errors.append(f"{where}: {exc}")
                        invalid += 1
                        continue
                    except ValidationError as exc:
                        errors.extend(f"{where}: {line}" for line in format_validation_error(exc))
                        invalid += 1
                        continue
                    runs.append(PlannedRun(run_id(cfg), self.name, case, rep, params, cfg, spec))
        if errors:
            errors = list(dict.fromkeys(errors))  # a distribution that does not fit fails every sample alike
            shown = "\n  - ".join(errors[:12])
            more = f"\n  ... and {len(errors) - 12} more" if len(errors) > 12 else ""
            raise StudyError(f"{self.label()} has {invalid} invalid run(s):\n  - {shown}{more}")
        bad = check_report(self.report, [run.config for run in runs])
        if bad:
            raise StudyError(f"{self.label()}: its report block does not fit its runs:\n  - " + "\n  - ".join(bad))
        return runs

    def _configure(self, case_data: dict[str, Any], params: dict[str, Any]) -> RunConfig:
        """The validated RunConfig of a case with these dotted parameters (vector elements among them)."""
        # vector elements, and fields inside a list entry (robot.links[1].mass), are set into the merged sections
        elements = {k: v for k, v in params.items() if split_element(k)[1] is not None}
        entries = {k: v for k, v in params.items() if k not in elements and "[" in k}
        plain = {k: v for k, v in params.items() if k not in elements and k not in entries}
        data = merge(case_data, expand_dotted(plain), _DEFAULTS)
        for path in self.varied_paths:
            check_path(path, data)
        data = set_elements(data, elements)
        for path, value in entries.items():
            set_path(data, path, value)
        return RunConfig.model_validate(data)


def format_validation_error(exc: ValidationError) -> list[str]:
    """One line per pydantic error: 'field.path: message (input ...)'."""
    lines = []
    for err in exc.errors():
        loc = ""
        parts = err["loc"]
        if len(parts) > 1 and LATER_UNIONS.get(parts[0]) == parts[1]:
            parts = parts[:1] + parts[2:]  # robot.X, not robot.paper.X: the branch a spec writes without a kind
        for part in parts:
            loc += f"[{part}]" if isinstance(part, int) else (f".{part}" if loc else str(part))
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "union_tag_invalid":
            ctx = err.get("ctx", {})
            lines.append(f"{loc}: unknown kind {ctx.get('tag')!r}; the valid kinds are {ctx.get('expected_tags')}")
            continue
        if err["type"] == "union_tag_not_found":
            lines.append(f"{loc}: cannot tell which kind this is")
            continue
        if err["type"] not in ("value_error", "assertion_error") and "input" in err:
            shown = repr(err["input"])
            msg += f" (got {shown if len(shown) <= 60 else shown[:57] + '...'})"
        expected = err.get("ctx", {}).get("expected")
        if err["type"] == "literal_error" and isinstance(err.get("input"), str) and err["input"].strip() == expected:
            msg += f": write the number {expected} without quotes"  # schema_version: '1'
        if err["type"] == "extra_forbidden":
            lines.append(f"{loc}: {msg}{_unknown_key_hint(exc.title, err['loc'])}")
            continue
        lines.append(f"{loc}: {msg}" if loc and loc not in msg else msg)
    return lines


def _unknown_key_hint(title: str, loc: tuple) -> str:
    """' Did you mean ...?' for an unknown key at ``loc`` of a Study or RunConfig, or ''."""
    models: list[type[BaseModel]] = [{"Study": Study}.get(title, RunConfig)]
    for part in loc[:-1]:
        if isinstance(part, int):  # an item of a tuple of sections
            continue
        holders = [m for m in models if part in m.model_fields]
        if holders:
            models = [s for m in holders for s in _models_of(m.model_fields[part].annotation)]
        else:  # pydantic puts the union tag in the location: controller.tsm.epsilon
            models = [m for m in models if _kind_of(m) == part]
        if not models:
            return ""
    name = str(loc[-1])
    fields = sorted({f for m in models for f in m.model_fields})
    if models == [Study] and name in RunConfig.model_fields:
        return f"; {name!r} is a section of a run: put it under base: (or a case), e.g. base: {{{name}: ...}}"
    hint = difflib.get_close_matches(name, fields, n=1, cutoff=0.6)
    if not hint:
        return f"; the valid keys here are: {', '.join(fields)}"
    what = next((m.model_fields[hint[0]].description for m in models if hint[0] in m.model_fields), None)
    return f"; did you mean {hint[0]!r}?" + (f" ({what})" if what else "")


@dataclass(frozen=True)
class PlannedRun:
    """One expanded run of a study: its id, where it comes from, and its resolved configuration."""

    run_id: str
    study: str
    case: str
    replicate: int
    params: dict[str, Any] = field(compare=False)
    config: RunConfig = field(compare=False, repr=False)
    spec: dict[str, Any] | None = field(default=None, compare=False, repr=False)  # the study, as JSON


def load_study(path: str | Path) -> Study:
    """Read a study YAML file; errors name the file and the field."""
    path = Path(path)
    data = read_yaml(path)
    version = data.get("schema_version", STUDY_SCHEMA_VERSION)
    if version != STUDY_SCHEMA_VERSION or isinstance(version, bool):
        raise StudyError(f"{path}: {_version_problem(version)}")
    try:
        study = Study.model_validate(data)
    except ValidationError as exc:
        lines = "\n  - ".join(format_validation_error(exc))
        raise StudyError(f"{path} is not a valid study:\n  - {lines}") from None
    except StudyError as exc:
        raise StudyError(f"{path}: {exc}") from None
    study._source = path
    return study


def _version_problem(version: Any) -> str:
    """Why ``schema_version: <version>`` cannot be read, and the fix."""
    only = f"this tsm-pipeline reads study schema version {STUDY_SCHEMA_VERSION} only"
    if isinstance(version, int) and not isinstance(version, bool):
        return (f"schema_version {version} is not supported: {only}"
                + ("; the file needs a newer tsm-pipeline." if version > STUDY_SCHEMA_VERSION else
                   "; version 1 is the first, so there is nothing to migrate from."))
    if isinstance(version, str) and version.strip() == str(STUDY_SCHEMA_VERSION):
        return (f"schema_version is the text {version!r}, not the number {STUDY_SCHEMA_VERSION}: write the number "
                f"without quotes, schema_version: {STUDY_SCHEMA_VERSION}")
    written = f"the text {version!r}" if isinstance(version, str) else str(version).lower()
    return f"schema_version is {written}, not a version number: write schema_version: {STUDY_SCHEMA_VERSION} ({only})"


def is_base_file(data: dict[str, Any]) -> bool:
    """True for a shared base file: no ``name`` and only RunConfig sections (and ``include``) at the top."""
    return "name" not in data and bool(data) and set(data) <= set(RunConfig.model_fields) | {"include"}


def expand_specs(paths: list[str | Path], on_skip=None) -> tuple[list[Study], list[PlannedRun]]:
    """Load and expand several study files; study names must be unique.

    Shared base files among ``paths`` (``experiments/*.yaml`` matches ``paper_base.yaml``) are skipped, and
    so is a file given again (the same file, however spelt: ``tsm run experiments/*.yaml experiments/exp1.yaml``);
    ``on_skip(path, why)`` is told. Two different files that define one study name are an error.
    """
    studies, runs, names, given = [], [], {}, {}
    for path in paths:
        key = Path(path).resolve()
        if key in given:
            if on_skip:
                on_skip(path, f"the same file as {given[key]}, given again; read once")
            continue
        given[key] = path
        if is_base_file(read_yaml(path)):
            if on_skip:
                on_skip(path, "a shared base file (no name:), not a study; skipped")
            continue
        study = load_study(path)
        if study.name in names:
            raise StudyError(f"study name {study.name!r} is defined by two files, {names[study.name]} and {path}; a "
                             "name stands for one study in the store: rename one of them (name: ...) or give one "
                             "file only")
        names[study.name] = path
        studies.append(study)
        runs += study.expand()
    if not studies:
        raise StudyError(f"no study among {', '.join(map(str, paths))} (only shared base files)")
    return studies, runs


# --- seeds and identity ----------------------------------------------------------------------


def replicate_seed(study_seed: int, replicate: int) -> int:
    """Seed of replicate ``replicate``: the first 4 bytes of sha256('tsm-replicate:<seed>:<r>')."""
    digest = hashlib.sha256(f"tsm-replicate:{study_seed}:{replicate}".encode()).digest()
    return int.from_bytes(digest[:4], "big")


