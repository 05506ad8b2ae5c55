"""Dask at scale: the same study through a Dask ``LocalCluster`` and through the local process pool.

    python benchmarks/bench_dask.py [--runs 200] [--t-final 0.2] [--workers 2] [--rounds 3]

In one script run, the same ``--runs`` short runs (a grid over the TSM gain lambda_0 and the
boundary-layer width, so every run has its own id) go through

- the local pool: ``tsm_pipeline.pipeline.runner.run_planned(..., executor="local", jobs=W)``;
- Dask: a ``distributed.LocalCluster`` of W single-threaded worker processes, and
  ``run_planned(..., executor="dask", scheduler=cluster.scheduler_address)``,

each into its own temporary store, after one warm-up run per executor (numba's on-disk cache is
warm for both). The machine may be shared, so the two alternate for ``--rounds`` rounds (local
first in odd rounds, Dask first in even ones, each into a fresh store) and the ratio is taken per
round; the median round is the figure. The local pool's wall time includes starting its worker processes, as every
`tsm run` does; the cluster is started before its clock starts, as an existing cluster would be.
It prints the throughput (runs/s) of each, their ratio, and whether the two indexes are identical
in run ids, statuses, configuration columns and metrics (the columns that describe where and when
a run ran, such as host, pid and timings, are left out).
Target (issue 13): Dask throughput within 15 % of the local pool, identical indexes.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from tsm_pipeline import ResultStore, Study
from tsm_pipeline.pipeline.progress import Progress
from tsm_pipeline.pipeline.runner import run_planned

PROVENANCE = {"shard", "started", "finished", "host", "pid", "sim_wall_time", "run_time", "git_commit",
              "package_version", "python"}


def study(n: int, t_final: float) -> Study:
    """n distinct runs: lambda_0 x epsilon grid of the boundary-layer TSM, (3.13),(3.23)."""
    k = max(1, math.ceil(math.sqrt(n)))
    lambdas = np.round(np.linspace(30.0, 70.0, k), 6).tolist()
    epsilons = np.round(np.geomspace(0.01, 1.0, k), 8).tolist()
    s = Study.model_validate({
        "name": "bench_dask",
        "base": {"controller": {"kind": "tsm", "switching": "boundary_layer"}, "simulation": {"t_final": t_final},
                 "evaluation": {"torque_window": [0.0, t_final], "error_window": [0.0, t_final]}},
        "grid": {"controller.lambda_0": lambdas, "controller.epsilon": epsilons},
    })
    return s


def comparable(idx: pd.DataFrame) -> pd.DataFrame:
    cols = [c for c in idx.columns if c not in PROVENANCE]
    return idx[cols].sort_values("run_id").reset_index(drop=True)


def timed(runs, store: ResultStore, **kwargs) -> float:
    start = time.perf_counter()
    summary = run_planned(runs, store, log=lambda text: None, progress=Progress(len(runs), quiet=True), **kwargs)
    wall = time.perf_counter() - start
    if summary.failed:
        sys.exit(f"{summary.failed} runs failed under {kwargs}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--t-final", type=float, default=0.2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    from distributed import LocalCluster

    runs = study(args.runs, args.t_final).expand()[: args.runs]
    warm = study(1, 0.01).expand()
    print(f"# bench_dask: {len(runs)} runs of {args.t_final:g} s (boundary-layer TSM, dt = 1e-5 s), "
          f"{args.workers} workers; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    walls: dict[str, list[float]] = {"local": [], "dask": []}
    with tempfile.TemporaryDirectory(prefix="bench_dask_") as tmp:
        tmp = Path(tmp)
        timed(warm, ResultStore(tmp / "warm_local.h5"), jobs=args.workers)
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=40) as cluster:
            timed(warm, ResultStore(tmp / "warm_dask.h5"), executor="dask", scheduler=cluster.scheduler_address)
            options = {"local": {"jobs": args.workers},
                       "dask": {"executor": "dask", "scheduler": cluster.scheduler_address}}
            indexes = {}
            for k in range(args.rounds):
                for name in (("local", "dask") if k % 2 == 0 else ("dask", "local")):
                    store = ResultStore(tmp / f"{name}-{k}.h5")
                    walls[name].append(timed(runs, store, **options[name]))
                    indexes.setdefault(name, comparable(store.index()))
        a, b = indexes["local"], indexes["dask"]
        same = a.columns.equals(b.columns) and a.equals(b)
    print(f"{'round':6s} {'local s':>8s} {'dask s':>8s} {'local/s':>8s} {'dask/s':>8s} {'dask/local':>10s}")
    ratios = []
    for k, (lo, da) in enumerate(zip(walls["local"], walls["dask"], strict=True)):
        ratios.append(lo / da)
        print(f"{k + 1:<6d} {lo:8.2f} {da:8.2f} {len(runs) / lo:8.2f} {len(runs) / da:8.2f} {lo / da:10.3f}")
    ratio = float(np.median(ratios))
    print(f"dask / local throughput, median of {args.rounds} rounds: {ratio:.3f} (target >= 0.85); "
          f"indexes identical: {same}")
    print(f"# load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if not same:
        diff = [c for c in a.columns if c in b.columns and not a[c].equals(b[c])]
        print(f"columns that differ: {diff[:20]}")


if __name__ == "__main__":
    main()
