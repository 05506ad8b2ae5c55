"""Per-run overhead: what one run costs outside the step loop, for the paper's 9 s scenario (issue 13 item 2).

    python benchmarks/bench_run_overhead.py [--repeats 3] [--t-final 9.0]

Times each phase of ``pipeline.runner.execute_run`` for each of the paper's five controllers, as
it does them, and the store write of the record it returns:

- validate: ``RunConfig.model_validate``, the run id and the canonical JSON;
- simulate outside the loop: ``simulate`` minus the loop's own wall time (compiling the config into
  records, noise paths, recording buffers, the result object);
- arrays: the contiguous float64 copies of the recorded series;
- metrics, diagnostics (Theorem 1's hypotheses along the motion);
- floor: the torque floor computed afresh (the first run of a worker with this robot and trajectory)
  and from the worker's cache (every later one);
- pack: ``store.writer.pack``, which the runner's workers run: the arrays compressed into the shard's
  blocks;
- store: ``StoreWriter.add`` of the packed record and one commit of a batch of one into a store that has a
  catalogue already (a shard and a catalogue log entry: what every commit of a study but the first
  pays), and, as the reference, the format-2 commit of the same record (``_store_format2``: one dataset
  per series and metric, the whole catalogue rewritten), timed in the same run.

Each phase is the best of ``--repeats``; the budget is 15 % of the loop's time. The shares are
printed with the floor cached or fresh, with the format-2 store, and without the store (the parent's work
in a study). The machine is shared: the load average is printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _controllers import CONTROLLERS, whole_run  # noqa: E402
from _store_format2 import commit_format2  # noqa: E402

from tsm_pipeline import ResultStore, simulate  # noqa: E402
from tsm_pipeline.config.identity import canonical_json, run_id  # noqa: E402
from tsm_pipeline.config.schemas import RunConfig  # noqa: E402
from tsm_pipeline.config.series import SERIES  # noqa: E402
from tsm_pipeline.pipeline import runner  # noqa: E402
from tsm_pipeline.sim.floor import floor_metrics  # noqa: E402
from tsm_pipeline.store.writer import pack  # noqa: E402

BUDGET = 0.15  # of the loop's time


def _timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def _validate(config: dict) -> tuple[RunConfig, str, str]:
    cfg = RunConfig.model_validate(config)
    return cfg, run_id(cfg), canonical_json(cfg)


def phases(controller: dict, t_final: float) -> dict[str, float]:
    """Seconds of each phase of one run, in execute_run's order."""
    spec = {"controller": controller, "simulation": {"t_final": t_final}, **whole_run(t_final)}
    config = RunConfig.model_validate(spec).model_dump(mode="json")
    out = {}
    (cfg, rid, _), out["validate"] = _timed(_validate, config)
    result, total = _timed(simulate, cfg)
    out["loop"] = result.wall_time
    out["simulate outside the loop"] = total - result.wall_time
    _, out["arrays"] = _timed(lambda: {s.name: np.ascontiguousarray(getattr(result, s.name), dtype=np.float64)
                                         for s in SERIES})
    _, out["metrics"] = _timed(result.metrics)
    _, out["diagnostics"] = _timed(result.diagnostics)
    _, out["floor, fresh"] = _timed(floor_metrics, cfg)
    runner._FLOOR_CACHE.clear()
    runner.cached_floor_metrics(cfg)
    _, out["floor, cached"] = _timed(runner.cached_floor_metrics, cfg)
    record = runner.execute_run(rid, config)
    packed, out["pack (in the worker)"] = _timed(pack, record)
    with tempfile.TemporaryDirectory(prefix="bench-overhead-") as tmp:
        _, out["store, format 2 (ref)"] = _timed(commit_format2, Path(tmp) / "v2", record)
        store = ResultStore(Path(tmp) / "results.h5")
        with store.writer() as writer:  # the first commit writes the catalogue's base
            writer.set_study_members("other", [("0" * 16, "c", 0)])
        with store.writer() as writer:
            _, add = _timed(writer.add, packed)
            _, commit = _timed(writer.commit)
    out["store add + commit"] = add + commit
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--t-final", type=float, default=9.0)
    args = ap.parse_args()
    print(f"# bench_run_overhead: one {args.t_final:g} s run per controller, best of {args.repeats} per phase; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for _, _, controller in CONTROLLERS:
        simulate({"controller": controller, "simulation": {"t_final": 0.01},
                  **whole_run(0.01)})  # load the compiled code
    floor_metrics({"simulation": {"t_final": 0.01}, **whole_run(0.01)})
    best: dict[str, dict[str, float]] = {}
    for _ in range(args.repeats):
        for label, _, controller in CONTROLLERS:
            for phase, seconds in phases(controller, args.t_final).items():
                row = best.setdefault(label, {})
                row[phase] = min(row.get(phase, np.inf), seconds)
    names = [p for p in next(iter(best.values())) if p != "loop"]
    head = f"{'phase':<28}" + "".join(f"{label:>13}" for label in best)
    print(head)
    print("-" * len(head))
    print(f"{'loop [s]':<28}" + "".join(f"{row['loop']:>13.3f}" for row in best.values()))
    for phase in names:
        print(f"{phase + ' [ms]':<28}" + "".join(f"{1e3 * row[phase]:>13.1f}" for row in best.values()))
    ref, new = "store, format 2 (ref)", ("pack (in the worker)", "store add + commit")
    for label, skip in (("outside, floor cached", ("floor, fresh", ref)),
                        ("outside, floor fresh", ("floor, cached", ref)),
                        ("floor cached, format-2 store", ("floor, fresh", *new)),
                        ("outside but the store", ("floor, fresh", *new, ref))):
        shares = [sum(v for k, v in row.items() if k not in ("loop", *skip)) / row["loop"] for row in best.values()]
        print(f"{label + ' / loop':<28}" + "".join(f"{100 * s:>12.1f}%" for s in shares)
              + f"   (budget {100 * BUDGET:.0f} %)")
    for label, phases_ in (("parent, format 2 / loop", (ref,)), ("parent, add + commit / loop", new[1:])):
        shares = [sum(row[p] for p in phases_) / row["loop"] for row in best.values()]
        print(f"{label:<28}" + "".join(f"{100 * s:>12.1f}%" for s in shares) + "   (the store writer's share)")
    print(f"# load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
