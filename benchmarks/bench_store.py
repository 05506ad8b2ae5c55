"""Benchmark of the result store's catalogue at 10^3, 10^4 and 10^5 runs.

For each size it builds a store whose catalogue indexes N synthetic runs (realistic columns: the
flattened RunConfig of both controller branches, meta columns, the metrics), then times, alternating
the schemes in one writer session:

- a commit of one run that rewrites the whole catalogue (``max_log=0``: what every commit of store
  format 2 did; it also wrote one ExternalLink per run, which format 3 dropped, so the format-2 figure
  was higher still);
- an incremental commit of one run (a shard plus one catalogue log entry), which is what ``tsm run``
  pays per batch;
- a compaction (the log folded into a new base: the cost of the full rewrite, once every ``max_log``
  commits);
- opening the writer (lock, catalogue read), and ``ResultStore.index()`` with 64 log entries on top of
  the base and right after a compaction.

At the largest size it also times ``index()``, ``runs()`` and typical pandas filters.

Usage: python benchmarks/bench_store.py [--sizes 1000 10000 100000] [--repeats 3] [--dir /tmp/bench_store]
"""

from __future__ import annotations

import argparse
import os
import secrets
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from tsm_pipeline import ResultStore
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.sim.contract import FLOOR_METRICS
from tsm_pipeline.sim.metrics import METRICS as RUN_METRICS
from tsm_pipeline.store import Table, flatten
from tsm_pipeline.store.catalogue import Snapshot, compact

METRICS = tuple(q.name for q in (*RUN_METRICS, *FLOOR_METRICS))  # the recorded-data contract's metrics


def synthetic_rows(n: int, seed: int = 0) -> list[dict]:
    """n index rows like those of real studies: 8 studies' worth of varied parameters."""
    rng = np.random.default_rng(seed)
    templates = {
        kind: flatten(RunConfig.model_validate({"controller": {"kind": kind},
                                                "uncertainty": {"noise": {"kind": "white", "std": 1e-4}}}
                                               ).model_dump(mode="json"))
        for kind in ("tsm", "zergeroglu")
    }
    statuses = np.array(["ok", "ok", "ok", "ok", "diverged", "failed"])
    eps = 10.0 ** rng.uniform(-4, 1, n)
    std = 10.0 ** rng.integers(-6, -1, n)
    dt = np.array([1e-3, 2.5e-4, 1e-4, 2.5e-5, 1e-5, 2.5e-6, 1e-6])[rng.integers(0, 7, n)]
    kinds = rng.integers(0, 2, n)
    status = statuses[rng.integers(0, len(statuses), n)]
    metric_values = rng.lognormal(5, 1, (n, len(METRICS)))
    rows = []
    for i in range(n):
        kind = "tsm" if kinds[i] == 0 else "zergeroglu"
        row = {"run_id": secrets.token_hex(8), "status": str(status[i]), "reason": None,
               "error": "FloatingPointError: boom" if status[i] == "failed" else None,
               "t_stop": 9.0, "steps": 900_000, "sim_wall_time": 2.0, "run_time": 2.6,
               "started": "2026-12-13T15:00:00+0000", "finished": "2026-12-13T15:00:03+0000", "host": "vm",
               "package_version": "0.1.0", "git_commit": "0889538", "diagnostics_error": None, "floor_error": None,
               "shard": "results.h5.shards/000001-00000000.h5", **templates[kind]}
        row["controller.epsilon" if kind == "tsm" else "controller.epsilon_R"] = float(eps[i])
        row["uncertainty.noise.std"] = float(std[i])
        row["simulation.dt"] = row["simulation.control_period"] = float(dt[i])
        row["simulation.seed"] = int(rng.integers(0, 2**32))
        if status[i] != "failed":
            row.update({f"metrics.{m}": float(v) for m, v in zip(METRICS, metric_values[i], strict=True)})
        rows.append(row)
    return rows


def one_record() -> dict:
    cfg = RunConfig.model_validate({"simulation": {"t_final": 1.0},
                                    "evaluation": {"torque_window": [0.0, 1.0], "error_window": [0.0, 1.0]}})
    n = 1001
    t = np.arange(n) * 1e-3
    arrays = {k: np.zeros((n, 3)) for k in ("q", "qd", "v", "e", "e_hat", "s", "cum")}
    arrays.update(t=t, A=np.zeros(n), v_peak=np.zeros(n))
    return {"run_id": run_id(cfg), "config": cfg.model_dump(mode="json"), "status": "ok", "arrays": arrays,
            "metrics": {m: 1.0 for m in METRICS}, "t_stop": 1.0, "steps": 100_000, "sim_wall_time": 0.2}


def timed(label: str, fn, repeat: int = 3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    print(f"{label:58s} {best * 1e3:9.1f} ms")
    return out


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def build(folder: Path, table: Table, members: Table) -> ResultStore:
    """A store whose base indexes ``table`` (runs whose shards do not exist: the index is what is timed)."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    store = ResultStore(folder / "results.h5")
    with store.writer():
        pass  # creates the lock file
    compact(store.path, Snapshot(1, table, members, ["results.h5.shards/000001-00000000.h5"], {}), "bench", {})
    return store


def commits(store: ResultStore, record: dict, repeats: int) -> dict[str, float]:
    """Best times [s] of a full-rewrite commit, an incremental commit and a compaction, alternated."""
    best = {"full": float("inf"), "log": float("inf"), "compact": float("inf")}
    with store.writer(max_age=1e9) as w:
        for _ in range(repeats):
            for kind in ("full", "log", "compact"):
                if kind != "compact":
                    w.add(record)
                    w.set_study_members("bench", [(record["run_id"], "c", 0)])
                t0 = time.perf_counter()
                w.commit(compact={"full": True, "log": False, "compact": True}[kind])
                best[kind] = min(best[kind], time.perf_counter() - t0)
                if kind != "compact":
                    w.set_study_members("bench", [])  # the next add is a change again
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--dir", type=Path, default=None, help="where to build the stores (default: a temp dir)")
    args = parser.parse_args()
    folder = args.dir or Path(tempfile.mkdtemp(prefix="bench_store_"))
    print(f"# bench_store: load average at the start {load()}")
    t0 = time.perf_counter()
    rows = synthetic_rows(max(args.sizes))
    table = Table().append(rows)
    members = Table().append([{"run_id": r["run_id"], "study": f"study{i % 8}", "case": f"case{i % 5}",
                               "replicate": i % 5} for i, r in enumerate(rows)])
    label = "build the synthetic rows (Python dicts -> typed columns)"
    print(f"{label:58s} {(time.perf_counter() - t0) * 1e3:9.1f} ms")
    record = one_record()
    results = {}
    for n in args.sizes:
        idx = np.arange(n)
        store = build(folder / f"n{n}", table.take(idx), members.take(idx))
        print(f"\n## {n} runs: base {store.path.stat().st_size / 1e6:.1f} MB, {len(table.columns)} run columns")
        best = commits(store, record, args.repeats)
        for label, key in (("commit, full catalogue rewrite (format-2 scheme)", "full"),
                           ("commit, incremental (shard + log entry)", "log"),
                           ("compaction (log folded into a new base)", "compact")):
            print(f"{label:58s} {best[key] * 1e3:9.1f} ms")
        timed("open the writer (lock + catalogue read)", lambda s=store: s.writer().__enter__().lock.release(),
              repeat=args.repeats)
        with store.writer(max_age=1e9, max_log=1 << 30) as w:  # 64 entries on the log
            for i in range(64):
                w.set_study_members("bench", [(record["run_id"], "c", i)])
                w.commit()
        timed("ResultStore.index(), 64 log entries on the base", store.index, repeat=args.repeats)
        with store.writer() as w:
            w.commit(compact=True)
        timed("ResultStore.index(), right after a compaction", store.index, repeat=args.repeats)
        results[n] = best
        print(f"# load average {load()}")
    print("\n# summary [ms]: runs, full rewrite, incremental, compaction")
    for n, best in results.items():
        print(f"  {n:>7d} {best['full'] * 1e3:10.1f} {best['log'] * 1e3:10.1f} {best['compact'] * 1e3:10.1f}")

    idx = timed("ResultStore.index()  (runs joined with study members)", store.index)
    timed("ResultStore.runs()   (one row per run)", store.runs)
    print(f"  -> DataFrame {idx.shape[0]} x {idx.shape[1]}, {idx.memory_usage(deep=False).sum() / 1e6:.0f} MB; "
          f"dtypes {dict(idx.dtypes.astype(str).value_counts())}")
    sel = timed("filter: study, kind, status, epsilon range (boolean mask)", lambda: idx[
        (idx["study"] == "study3") & (idx["controller.kind"] == "tsm") & (idx["status"] == "ok")
        & idx["controller.epsilon"].between(1e-3, 1e-1)])
    print(f"  -> {len(sel)} rows")
    timed("filter: DataFrame.query on dotted names", lambda: idx.query(
        "`controller.kind` == 'zergeroglu' and `simulation.dt` <= 1e-5 and `metrics.torque_norm_l2` < 100"))
    timed("groupby study/case: median torque norm", lambda: idx.groupby(["study", "case"])[
        "metrics.torque_norm_l2"].median())
    print(f"# load average at the end {load()}")
    if args.dir is None:
        shutil.rmtree(folder)


if __name__ == "__main__":
    main()
