"""What a falsification search costs beside its runs, and --jobs 2 against --jobs 1 on one search (issue 23).

    python benchmarks/bench_search.py [--t-final 1.0] [--budget 40] [--seeds 2] [--jobs 1 2]

Runs the same search (the six controllers of experiments/worst_case.yaml, DE and random search, ``budget``
evaluations per seed, generations of 10, runs of ``t_final`` seconds) into a fresh temporary store once per
``--jobs`` value, in this process, with a warm numba cache (a short warm-up search first), and prints per value:

- the wall time of the search, the runs per second and the speed-up over the first value;
- the time inside ``run_planned`` (the runner and its workers) and outside it (the search itself: the optimisers,
  building and identifying the runs' configurations, reading the scores from the store), and the latter as a
  share of the former (the issue's target: at most 5 %);
- the runs' own time (the sum of their stored ``run_time``, wall seconds in the workers) against the runner's wall
  time times the workers: near 100 % the workers were busy; a ``run_time`` that doubles from --jobs 1 to 2 means
  the two workers got one core between them (the machine's other load), and no runner can scale there.

The load average is printed before and after each search: the machine is shared, measure at a quiet moment.
"""

from __future__ import annotations

import argparse
import copy
import os
import tempfile
import time
from pathlib import Path

from tsm_pipeline.pipeline.search_runs import run_search
from tsm_pipeline.pipeline.study import Study, read_yaml
from tsm_pipeline.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def bench_study(t_final: float, budget: int, seeds: int, name: str = "bench_search") -> Study:
    """experiments/worst_case.yaml at ``t_final`` (its window the last 10 %) with ``budget`` x ``seeds``."""
    data = read_yaml(ROOT / "experiments" / "worst_case.yaml")
    data = copy.deepcopy(data)
    data["name"] = name
    data.pop("include")
    data["base"]["simulation"] = {"t_final": t_final}
    data["base"]["evaluation"] = {"torque_window": [0.0, t_final], "error_window": [0.9 * t_final, t_final]}
    data["search"].update(budget=budget, seeds=list(range(1, seeds + 1)))
    return Study.model_validate(data)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--t-final", type=float, default=1.0, help="horizon of each run [s] (default 1)")
    ap.add_argument("--budget", type=int, default=40, help="evaluations per seed and optimiser (default 40)")
    ap.add_argument("--seeds", type=int, default=2, help="seeds per optimiser (default 2)")
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        warm = bench_study(0.05, 10, 1, "warm_up")
        run_search(warm, Path(tmp) / "warm.h5", jobs=2, floor=True, quiet=True)
        study = bench_study(args.t_final, args.budget, args.seeds)
        first = None
        print(f"search: 6 controllers x (de, random) x {args.seeds} seeds x {args.budget} evaluations of "
              f"{args.t_final:g} s runs")
        for jobs in args.jobs:
            store = Path(tmp) / f"jobs{jobs}.h5"
            before = _load()
            t0 = time.perf_counter()
            result = run_search(study, store, jobs=jobs, floor=True, quiet=True)
            wall = time.perf_counter() - t0
            busy = float(ResultStore(store).runs()["run_time"].sum())
            outside = result.elapsed - result.run_wall
            first = first or wall
            print(f"--jobs {jobs}: {wall:.1f} s wall, {result.ran} runs ({result.ran / wall:.2f} runs/s), speed-up "
                  f"{first / wall:.2f}x; in the runner {result.run_wall:.1f} s over {result.batches} batches, the "
                  f"search itself {outside:.2f} s = {100 * outside / result.run_wall:.1f} % of it; the runs' own time "
                  f"{busy:.1f} s = {100 * busy / (result.run_wall * jobs):.0f} % of the runner's wall x workers "
                  f"(load {before} -> {_load()})")


if __name__ == "__main__":
    main()
