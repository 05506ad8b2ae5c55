"""Parallel scaling of ``tsm run``: the same studies with --jobs 1 and --jobs 2 in one script run (issue 13 item 2).

    python benchmarks/bench_parallel.py [SPEC ...] [--jobs 1 2]

Runs ``tsm run SPEC ... --jobs N`` in a fresh interpreter into a fresh temporary store for each N
(default specs: the studies of ``make report``, MAIN_STUDIES in the Makefile), with a warm numba
cache (a short warm-up run first), and prints the wall time, runs per second and the speed-up over
the first N. The target is >= 1.85x for --jobs 2 on 2 cores. The machine is shared: the load
average is printed before and after each run; measure at a quiet moment.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TSM = Path(sys.executable).with_name("tsm")
MAIN_STUDIES = re.search(r"^MAIN_STUDIES := (.+)$", (ROOT / "Makefile").read_text(), re.M).group(1).split()


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def tsm_run(specs: list[str], jobs: int, store: Path) -> float:
    """Wall seconds of one ``tsm run`` into ``store``."""
    t0 = time.perf_counter()
    proc = subprocess.run([str(TSM), "run", *specs, "--jobs", str(jobs), "--store", str(store)], cwd=ROOT,
                          capture_output=True, text=True)  # the progress lines only on a failure
    if proc.returncode != 0:
        raise RuntimeError(f"tsm run --jobs {jobs} failed:\n{proc.stderr}")
    return time.perf_counter() - t0


def count_runs(specs: list[str], store: Path) -> int:
    """Distinct runs the specs would run into an empty store (from ``tsm run --dry-run``)."""
    out = subprocess.run([str(TSM), "run", *specs, "--dry-run", "--store", str(store)], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return int(re.search(r"(\d+) would run", out).group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("specs", nargs="*", default=[f"experiments/{name}.yaml" for name in MAIN_STUDIES])
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-parallel-") as tmp:
        tsm_run(["experiments/exp1.yaml"], 1, Path(tmp) / "warmup.h5")  # load or compile the core once
        n = count_runs(args.specs, Path(tmp) / "count.h5")
        print(f"# bench_parallel: tsm run {' '.join(args.specs)} ({n} runs), fresh store each time")
        base = None
        for jobs in args.jobs:
            before = _load()
            wall = tsm_run(args.specs, jobs, Path(tmp) / f"jobs{jobs}.h5")
            base = base or wall
            print(f"--jobs {jobs}: {wall:7.1f} s, {n / wall:6.2f} runs/s, speed-up {base / wall:4.2f}x "
                  f"(load average before {before}, after {_load()})")


if __name__ == "__main__":
    main()
