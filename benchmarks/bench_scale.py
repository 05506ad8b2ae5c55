"""A 10^4-run Monte Carlo with a metrics-only (or sparse) recording, end to end (issue 13 item 5).

    python benchmarks/bench_scale.py [--runs 10000] [--recording metrics|sparse|full] [--dir DIR] [--keep]

Writes a study of ``--runs`` runs of 2 s (two controllers x runs/2 paired samples of X_hat, Y_hat and the
Coulomb friction, as experiments/benchmark.yaml draws them; dt = control period = 1e-4 s so that the loop is
not the point), runs ``tsm run --jobs 2 --yes`` into a fresh temporary store and prints:

- runs per second of that ``tsm run`` (start-up included);
- the store's size on disk (target < 2 GB at 10^4 runs);
- ``ResultStore.index()``, best of 3 (target <= 0.5 s);
- the wall time of ``tsm report`` on the store (target <= 60 s).

Recordings: ``metrics`` = ``{series: none, diagnostics: false}``; ``sparse`` = e and v (and t) in float32, no
diagnostics; ``full`` = the defaults. The machine is shared: the load average is printed beside each figure.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from tsm_pipeline import ResultStore

ROOT = Path(__file__).resolve().parents[1]
TSM = Path(sys.executable).with_name("tsm")
RECORDINGS = {
    "metrics": {"series": "none", "diagnostics": False},
    "sparse": {"series": ["e", "v"], "diagnostics": False, "dtype": "float32"},
    "full": {},
}


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def spec(runs: int, recording: str) -> dict:
    """The study: 2 controllers x runs // 2 paired samples, 2 s each."""
    return {
        "schema_version": 1, "name": "scale", "seed": 20261216,
        "description": f"Scale check of issue 13: {runs} runs of 2 s, recording {recording!r}.",
        "base": {
            "simulation": {"t_final": 2.0, "dt": 1e-4, "control_period": 1e-4},
            "evaluation": {"torque_window": [0.5, 2.0], "error_window": [1.0, 2.0]},
            "recording": RECORDINGS[recording],
        },
        "sample": {"n": max(runs // 2, 1), "paired": True, "fields": {
            "uncertainty.X_hat": {"uniform": ["uncertainty.X_lower", "uncertainty.X_upper"]},
            "uncertainty.Y_hat": {"relative": 0.2},
            "uncertainty.friction.d2": {"normal": [5.0, 0.5]},
        }},
        "cases": {"eq3.13-3.23": {"controller": {"kind": "tsm", "switching": "boundary_layer"}},
                  "eq4.5": {"controller": {"kind": "zergeroglu"}}},
    }


def du(path: Path) -> int:
    """Bytes on disk of a file or folder (allocated blocks, as ``du``)."""
    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
    return sum(p.stat().st_blocks * 512 for p in files)


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the study (default 10000)")
    ap.add_argument("--recording", choices=sorted(RECORDINGS), default="metrics")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--dir", type=Path, default=None, help="work folder (default: a fresh temporary one)")
    ap.add_argument("--keep", action="store_true", help="keep the work folder (store, report)")
    args = ap.parse_args()
    work = args.dir or Path(tempfile.mkdtemp(prefix="tsm_scale_"))
    work.mkdir(parents=True, exist_ok=True)
    spec_path, store, out = work / "scale.yaml", work / "store" / "results.h5", work / "report"
    spec_path.write_text(yaml.safe_dump(spec(args.runs, args.recording), sort_keys=False))
    runs = 2 * max(args.runs // 2, 1)
    print(f"{runs} runs of 2 s, recording {args.recording!r} {RECORDINGS[args.recording]}, work folder {work}")
    try:
        print(f"tsm run --jobs {args.jobs} ... (load {_load()})", flush=True)
        wall = timed([str(TSM), "run", str(spec_path), "--store", str(store), "--jobs", str(args.jobs), "--yes"])
        print(f"tsm run: {wall:.1f} s, {runs / wall:.2f} runs/s (load {_load()})")
        size = du(store) + du(store.parent / (store.name + ".shards"))
        print(f"store size on disk: {size / 1e6:.1f} MB ({size / runs / 1e3:.1f} kB per run; target < 2000 MB "
              f"at 10^4 runs)")
        rs = ResultStore(store)
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            idx = rs.index()
            times.append(time.perf_counter() - t0)
        print(f"ResultStore.index(): best of 3 {min(times):.3f} s ({idx.shape[0]} x {idx.shape[1]}; target <= 0.5 s) "
              f"(load {_load()})")
        wall = timed([str(TSM), "report", "--store", str(store), "--out", str(out)])
        print(f"tsm report: {wall:.1f} s (target <= 60 s) (load {_load()})")
    finally:
        if not args.keep and args.dir is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
