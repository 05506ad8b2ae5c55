"""The controller registry: every controller kind the package knows, in the report's order.

Each entry is the ``DECLARATION`` of one module of this package (``controllers.base.Declaration``). Everything
that depends on the kind derives from it: the ``controller:`` union of the schemas (``controller_union``), the
identity's added fields, the compiled law the loop and the continuous reference call, the recorded dimensions,
the report's labels and colours. Adding a controller: docs/architecture.md, "Adding a controller".

``register`` adds a declaration at run time (a controller defined outside the package, e.g. in a test); the
schemas rebuild their union when it does (``watch``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Annotated, Any, Union

from pydantic import Tag

from ..config.spec import kind_of
from . import jt_pd, osc, tsm, zergeroglu
from .base import Declaration

_DECLARED: list[Declaration] = [tsm.DECLARATION, zergeroglu.DECLARATION, osc.DECLARATION, jt_pd.DECLARATION]
DEFAULT_KIND = "tsm"  # a controller: section without kind
_WATCHERS: list[Callable[[], None]] = []


def declarations() -> tuple[Declaration, ...]:
    """Every registered controller, in the report's order (the paper's first, then the baselines)."""
    return tuple(_DECLARED)


def declaration(kind: str) -> Declaration:
    """The declaration of a controller kind (KeyError for a kind nobody registered)."""
    for d in _DECLARED:
        if d.kind == kind:
            return d
    raise KeyError(f"no controller of kind {kind!r} is registered; the kinds are {', '.join(kinds())}")


def kinds() -> tuple[str, ...]:
    return tuple(d.kind for d in _DECLARED)


def controller_union() -> Any:
    """The discriminated union of the registered schemas on ``kind`` (a missing kind reads as tsm)."""
    branches = tuple(Annotated[d.schema, Tag(d.kind)] for d in _DECLARED)
    return Annotated[Union[branches], kind_of(DEFAULT_KIND)]  # noqa: UP007 (a union built from a tuple)


def added_fields() -> dict[str, Any]:
    """Every registered controller's fields added after schema version 1, with their defaults then."""
    return {path: value for d in _DECLARED for path, value in d.added_fields.items()}


def watch(callback: Callable[[], None]) -> None:
    """Call ``callback`` whenever the registered controllers change (the schemas rebuild their union)."""
    _WATCHERS.append(callback)


def register(decl: Declaration) -> None:
    """Add a controller declared outside this package; its kind must be new."""
    if decl.kind in kinds():
        raise ValueError(f"a controller of kind {decl.kind!r} is already registered")
    _DECLARED.append(decl)
    for callback in _WATCHERS:
        callback()


def unregister(kind: str) -> None:
    """Remove a controller added by ``register`` (the package's own stay)."""
    if kind in (tsm.DECLARATION.kind, zergeroglu.DECLARATION.kind, osc.DECLARATION.kind, jt_pd.DECLARATION.kind):
        raise ValueError(f"{kind!r} is one of the package's controllers")
    _DECLARED.remove(declaration(kind))
    for callback in _WATCHERS:
        callback()


@contextmanager
def registered(decl: Declaration) -> Iterator[Declaration]:
    """``register`` for the duration of a ``with`` block (a test's controller)."""
    register(decl)
    try:
        yield decl
    finally:
        unregister(decl.kind)
