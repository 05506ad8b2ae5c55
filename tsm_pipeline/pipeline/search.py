"""The ``search:`` block of a study: a falsification search over the uncertainty set (issue 23).

::

    search:
      optimizer: de                 # random | de | cmaes
      budget: 300                   # evaluations per seed
      seeds: [1, 2, 3, 4, 5]
      objective: {metric: metrics.max_abs_ee, sense: max}   # or {robustness: rho_track}
      fields:
        uncertainty.X_hat: {uniform: [uncertainty.X_lower, uncertainty.X_upper]}
        uncertainty.friction.d2: {uniform: [0.0, 7.0]}

**Decision variables.** ``fields`` has the paths and the ``uniform`` and ``relative`` ranges of ``sample:``
(``pipeline.sampling``); a field's box is its support there, and a decision u in [0, 1] per element is the value
``lo + u (hi - lo)``, the formula of a draw. No value can leave the admissible set: a box that reaches outside the
field's schema range, [X_lower, X_upper] of (2.6) for ``uncertainty.X_hat``, or the friction bounds of Theorem 1
(``uncertainty.bounds.friction``: d0..d3 at most their ``*_upper``, d4 at least ``d4_lower``) for the true friction
is a validation error naming the field and the rule. (``normal:`` has no box and is refused.)

**Optimisers**, each on its own seed and ``budget`` evaluations per seed, in generations of ``population`` runs:

- ``random``: uniform points of the box, from ``default_rng([seed, 0])``;
- ``de``: ``scipy.optimize.differential_evolution`` from a Latin hypercube of ``population`` points, ``budget /
  population`` generations (``tol = 0``: no early stop), no polishing; its ``workers`` is a map that evaluates each
  generation as one batch of stored runs;
- ``cmaes``: ``cma.CMAEvolutionStrategy`` from the centre of the box, sigma 0.3, its own random state (the
  optional extra ``tsm-pipeline[search]``).

With ``compare_random: true`` (default) random search runs too, at the same budget and seeds, the baseline.

**Every evaluation is an ordinary stored run**: its configuration is the case's with the decision's values set,
its id ``run_id(config)``. The searches of a study advance together: one generation of every (case, optimiser,
seed) is one batch of ``run_planned`` on the runner's workers (or Dask). The scores come back from the store. A
search that is stopped and started again replays each optimiser against the store, which hands back the stored
runs' scores without running them, so it reaches the same evaluations and the same best; its state (generation,
best so far) is the store's study membership: the member ``(run_id, case, replicate)`` of evaluation k of slot s
(optimiser o, seed i: ``s = o * len(seeds) + i``) has ``replicate = 1 + s * budget + k``, and replicate 0 is the
case's nominal run (its configuration without the search).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Generator, Iterable
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..config.fields import split_element
from .robustness import Objective
from .sampling import Distribution, SampleError, draw, true_value, value_at

OPTIMIZERS = ("random", "de", "cmaes")

# The true friction of (2.3) within the bounds Theorem 1 assumes: path -> (lower path, upper path).
THEOREM_BOUNDS = {f"uncertainty.friction.d{i}": (None, f"uncertainty.bounds.friction.d{i}_upper") for i in range(4)}
THEOREM_BOUNDS["uncertainty.friction.d4"] = ("uncertainty.bounds.friction.d4_lower", None)


class SearchError(ValueError):
    """A search block that does not fit a run's configuration; the message names the field and the rule."""


class Search(BaseModel):
    """A falsification search: optimisers over a box of the uncertainty set, minimising an objective."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    optimizer: Literal["random", "de", "cmaes"] = Field(description="random | de (scipy's differential evolution) "
                                                        "| cmaes (the cma package)")
    budget: int = Field(ge=2, description="evaluations (runs) per seed and optimiser")
    seeds: list[int] = Field(min_length=1, description="one search per seed (each >= 0)")
    population: int = Field(10, ge=2, description="runs per generation; budget is a whole number of generations")
    compare_random: bool = Field(True, description="also run random search at the same budget and seeds")
    objective: Objective = Field(description="the robustness value or metric the search drives to its worst")
    fields: dict[str, Distribution] = Field(description="dotted path of a float field (or vector element) -> its "
                                            "range: uniform [lo, hi] (numbers, lists or paths, in the field's "
                                            "unit) or relative r [1]")

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, seeds: list[int]) -> list[int]:
        if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
            raise ValueError(f"search.seeds {seeds}: give distinct seeds >= 0")
        return seeds

    @model_validator(mode="after")
    def _fit(self) -> Search:
        if not self.fields:
            raise ValueError("search.fields is empty: name at least one field and its range")
        for path, dist in self.fields.items():
            if dist.normal is not None:
                raise ValueError(f"search.fields.{path}: {dist.text()}: a search needs a bounded range; give "
                                 "uniform: [lo, hi] or relative: r")
        if self.optimizer == "de" and self.population < 5:
            raise ValueError(f"search.population {self.population}: differential evolution needs at least 5 runs per "
                             "generation; make it 5 or more")
        if self.optimizer != "random" and self.budget % self.population:
            fit = self.budget // self.population * self.population or self.population
            raise ValueError(f"search.budget {self.budget} is not a whole number of generations of search.population "
                             f"{self.population}: make it {fit}")
        return self

    @property
    def optimizers(self) -> tuple[str, ...]:
        """The optimisers run, the study's first, then random search as the baseline."""
        return (self.optimizer, *(("random",) if self.compare_random and self.optimizer != "random" else ()))

    @property
    def slots(self) -> list[tuple[str, int]]:
        """(optimiser, seed) of each slot, in the order of their replicate numbers."""
        return [(opt, seed) for opt in self.optimizers for seed in self.seeds]

    def replicate(self, slot: int, k: int) -> int:
        """The member replicate of evaluation ``k`` of ``slot`` (0 is the nominal run)."""
        return 1 + slot * self.budget + k

    def decode(self, replicate: int) -> tuple[str, int, int] | None:
        """(optimiser, seed, evaluation) of a member's replicate; None for the nominal run."""
        if replicate <= 0:
            return None
        slot, k = divmod(replicate - 1, self.budget)
        opt, seed = self.slots[slot]
        return opt, seed, k


# --- the box ---------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Box:
    """The decision space of one case: per element of each field, its range [lo, hi]."""

    paths: tuple[str, ...]
    sizes: tuple[int | None, ...]  # elements of a vector field, None for a number
    lo: np.ndarray
    hi: np.ndarray

    @property
    def dim(self) -> int:
        return self.lo.size

    def values(self, u: np.ndarray) -> dict[str, Any]:
        """{path: value} at the decision ``u`` in [0, 1]^dim (clipped there): ``lo + u (hi - lo)``."""
        x = self.lo + np.clip(np.asarray(u, float), 0.0, 1.0) * (self.hi - self.lo)
        out, i = {}, 0
        for path, n in zip(self.paths, self.sizes, strict=True):
            part = x[i:i + (n or 1)]
            out[path] = [float(v) for v in part] if n is not None else float(part[0])
            i += n or 1
        return out


def _theorem_bound(path: str, dump: dict[str, Any], lo: np.ndarray, hi: np.ndarray, what: str) -> None:
    lower, upper = THEOREM_BOUNDS.get(split_element(path)[0], (None, None))
    for bound, bad, word in ((lower, lambda b: lo < b, "below"), (upper, lambda b: hi > b, "above")):
        if bound is None:
            continue
        b = value_at(dump, bound)
        if b is not None and bad(float(b)).any():
            end = float(lo.min() if word == "below" else hi.max())
            raise SearchError(f"{what}: its range reaches {end:g}, {word} {bound} = {float(b):g}; Theorem 1 "
                              "assumes the true friction within its bounds (uncertainty.bounds.friction): keep the "
                              f"range {'at least' if word == 'below' else 'at most'} {float(b):g}, or change the bound")


def box(search: Search, dump: dict[str, Any]) -> Box:
    """The decision box of a case whose configuration before the search is ``dump``; SearchError if a field's range
    leaves the admissible set (module docstring)."""
    paths, sizes, los, his = [], [], [], []
    for path, dist in search.fields.items():
        what = f"search.fields.{path}: {dist.text()}"
        ref = true_value(dump, path)
        if ref is None:
            raise SearchError(f"{what}: the field is null in this run (it has no length or value to search around); "
                              "set it in base or in the case")
        n = len(ref) if isinstance(ref, list) else None
        try:
            lo = draw(path, dist, dump, np.zeros(n or 1))
            hi = draw(path, dist, dump, np.ones(n or 1))
        except SampleError as exc:
            raise SearchError(str(exc).replace("sample.fields.", "search.fields.").replace(
                "so some draws would be impossible", "so the search could leave it")) from None
        _theorem_bound(path, dump, lo, hi, what)
        paths.append(path)
        sizes.append(n)
        los.append(lo)
        his.append(hi)
    return Box(tuple(paths), tuple(sizes), np.concatenate(los), np.concatenate(his))


# --- optimisers as generators: each yields a generation (rows in [0, 1]^dim) and is sent back its scores --------

Optimiser = Generator[np.ndarray, np.ndarray, None]


def random_search(dim: int, budget: int, population: int, seed: int) -> Optimiser:
    """Uniform points of [0, 1]^dim in generations of ``population`` (the last one shorter)."""
    rng = np.random.default_rng([seed, 0])
    left = budget
    while left > 0:
        n = min(population, left)
        yield rng.random((n, dim))
        left -= n


def _threaded(run: Callable[[Callable[[np.ndarray], np.ndarray]], None]) -> Optimiser:
    """A generator from an optimiser that calls ``evaluate(rows) -> scores`` itself (differential evolution):
    it runs in a thread, and each call is one generation handed out here."""
    asks: queue.Queue = queue.Queue(maxsize=1)
    tells: queue.Queue = queue.Queue(maxsize=1)
    done = object()

    class _Stop(Exception):
        pass

    def evaluate(rows: np.ndarray) -> np.ndarray:
        asks.put(np.asarray(rows, float))
        scores = tells.get()
        if scores is None:
            raise _Stop
        return scores

    def body() -> None:
        try:
            run(evaluate)
        except _Stop:
            pass
        except BaseException as exc:  # handed to the generator's caller
            asks.put(exc)
            return
        asks.put(done)

    thread = threading.Thread(target=body, daemon=True)
    thread.start()
    try:
        while True:
            rows = asks.get()
            if rows is done:
                return
            if isinstance(rows, BaseException):
                raise rows
            tells.put((yield rows))
    finally:
        if thread.is_alive():  # closed early (an error elsewhere): let the thread end
            tells.put(None)
            thread.join(timeout=5)


def differential_evolution(dim: int, budget: int, population: int, seed: int) -> Optimiser:
    """scipy's differential evolution on [0, 1]^dim: a Latin-hypercube start of ``population`` points and
    ``budget / population - 1`` generations, each evaluated as one batch (``workers``)."""
    from scipy.optimize import differential_evolution as de
    from scipy.stats import qmc

    rng = np.random.default_rng([seed, 1])
    init = qmc.LatinHypercube(d=dim, rng=rng).random(population)

    def run(evaluate: Callable[[np.ndarray], np.ndarray]) -> None:
        def workers(func, rows: Iterable[np.ndarray]) -> list[float]:  # scipy's map: one generation at a time
            return list(evaluate(np.array(list(rows))))

        de(lambda u: 0.0, [(0.0, 1.0)] * dim, maxiter=budget // population - 1, init=init, rng=rng, tol=0.0,
           atol=0.0, polish=False, updating="deferred", workers=workers)

    return _threaded(run)


def cma_es(dim: int, budget: int, population: int, seed: int) -> Optimiser:
    """CMA-ES (the ``cma`` package) on [0, 1]^dim from its centre, sigma 0.3, ``population`` per generation. cma
    draws from numpy's global random state: each search keeps its own and puts it back around each call."""
    try:
        import cma
    except ImportError:
        raise SearchError("search.optimizer cmaes needs the cma package: pip install 'tsm-pipeline[search]'") from None
    saved = np.random.get_state()
    np.random.seed(seed % 2**32)
    es = cma.CMAEvolutionStrategy(np.full(dim, 0.5), 0.3, {"bounds": [0.0, 1.0], "popsize": population,
                                                            "seed": seed + 1, "verbose": -9, "maxfevals": budget})
    mine = np.random.get_state()
    np.random.set_state(saved)
    left = budget
    while left > 0:
        saved = np.random.get_state()
        np.random.set_state(mine)
        rows = np.clip(np.array(es.ask()), 0.0, 1.0)
        mine = np.random.get_state()
        np.random.set_state(saved)
        scores = yield rows[:left]
        if len(rows) > left:
            break
        es.tell(list(rows), list(scores))
        left -= len(rows)


def optimiser(name: str, dim: int, budget: int, population: int, seed: int) -> Optimiser:
    """The generator of optimiser ``name`` (``OPTIMIZERS``)."""
    make = {"random": random_search, "de": differential_evolution, "cmaes": cma_es}[name]
    return make(dim, budget, population, seed)


# --- one search, as evaluations ---------------------------------------------------------------------------------


@dataclass
class Trace:
    """One (case, optimiser, seed) search: its evaluations' run ids and scores, in order."""

    case: str
    optimizer: str
    seed: int
    slot: int
    run_ids: list[str] = field(default_factory=list)
    scores: list[float] = field(default_factory=list)

    def best_so_far(self) -> np.ndarray:
        return np.minimum.accumulate(np.asarray(self.scores, float)) if self.scores else np.zeros(0)


def drive(searches: dict[tuple[str, int], Optimiser], evaluate: Callable[[dict[tuple[str, int], np.ndarray]],
          dict[tuple[str, int], np.ndarray]]) -> None:
    """Advance every search one generation at a time: collect a generation from each live one, ``evaluate`` them as
    one batch ({key: rows} -> {key: scores}), send each its scores; until all are done."""
    pending = {}
    for key, gen in searches.items():
        rows = next(gen, None)
        if rows is not None:
            pending[key] = rows
    while pending:
        scores = evaluate(pending)
        nxt = {}
        for key in pending:
            try:
                nxt[key] = searches[key].send(np.asarray(scores[key], float))
            except StopIteration:
                pass
        pending = nxt

