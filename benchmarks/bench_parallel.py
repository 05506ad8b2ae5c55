"""Parallel scaling of ``tsm run``: the same studies with --jobs 1 and --jobs 2 in one script run (issue 13 item 2).

    python benchmarks/bench_parallel.py [SPEC ...] [--jobs 1 2] [--rounds 1]

Runs ``tsm run SPEC ... --jobs N`` in a fresh interpreter into a fresh temporary store for each N
(default specs: the studies of ``make report``, MAIN_STUDIES in the Makefile), with a warm numba
cache (a short warm-up run first), and prints the wall time, runs per second and the speed-up over
the first N. With ``--rounds R`` the N alternate in order from round to round and the median speed-up of the
rounds is the figure (the same run's wall time scattered by up to 40 % within an hour on these shared machines).
The target is >= 1.85x for --jobs 2 on 2 cores.

It first measures the machine's own ceiling for that figure: the same compiled simulation (experiment 1's
(3.12)-(3.13) run) in one process, then in two processes at once, best of 3 each. Two processes that
share nothing but the machine slow each other down (memory, caches, the hypervisor), so ``2 x alone / both``
is about the most any runner can reach there. The load average is printed before and after each run; measure at
a quiet moment.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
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


PROBE = """
import sys, time
from tsm_pipeline import RunConfig, simulate
cfg = RunConfig()  # experiment 1's (3.12)-(3.13) run, 9 s
simulate(cfg)  # load the compiled core
t0 = time.perf_counter()
for _ in range(int(sys.argv[1])):
    simulate(cfg)
print(time.perf_counter() - t0)
"""


def ceiling(repeats: int = 4, trials: int = 3) -> tuple[float, float, float]:
    """(one process alone [s], the slower of two at once [s], 2 x alone / both): the machine's two-process scaling,
    each time the best of ``trials`` (a single trial scattered from 1.5x to 1.9x within minutes)."""
    def start():
        return subprocess.Popen([sys.executable, "-c", PROBE, str(repeats)], cwd=ROOT, stdout=subprocess.PIPE,
                                text=True)

    def seconds(proc) -> float:
        out, _ = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError("the scaling probe failed")
        return float(out)

    alone = min(seconds(start()) for _ in range(trials))
    both = min(max(seconds(p) for p in [start(), start()]) for _ in range(trials))
    return alone, both, 2 * alone / both


def count_runs(specs: list[str], store: Path) -> int:
    """Distinct runs the specs would run into an empty store (from ``tsm run --dry-run``)."""
    out = subprocess.run([str(TSM), "run", *specs, "--dry-run", "--store", str(store)], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    return int(re.search(r"(\d+) would run", out).group(1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("specs", nargs="*", default=[f"experiments/{name}.yaml" for name in MAIN_STUDIES])
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=1, help="alternated rounds; the median speed-up is the figure")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-parallel-") as tmp:
        tsm_run(["experiments/exp1.yaml"], 1, Path(tmp) / "warmup.h5")  # load or compile the core once
        n = count_runs(args.specs, Path(tmp) / "count.h5")
        before = _load()
        alone, both, ceil = ceiling()
        print(f"# machine ceiling (best of 3 each): one simulation process {alone:.2f} s, the slower of two at once "
              f"{both:.2f} s: "
              f"two processes reach {ceil:.2f}x (load average before {before}, after {_load()})")
        print(f"# bench_parallel: tsm run {' '.join(args.specs)} ({n} runs), fresh store each time")
        ups: dict[int, list[float]] = {jobs: [] for jobs in args.jobs[1:]}
        for r in range(args.rounds):
            order = args.jobs if r % 2 == 0 else args.jobs[::-1]
            walls = {}
            for jobs in order:
                before = _load()
                walls[jobs] = tsm_run(args.specs, jobs, Path(tmp) / f"jobs{jobs}-{r}.h5")
                print(f"round {r + 1} --jobs {jobs}: {walls[jobs]:7.1f} s, {n / walls[jobs]:6.2f} runs/s "
                      f"(load average before {before}, after {_load()})")
            for jobs in ups:
                ups[jobs].append(walls[args.jobs[0]] / walls[jobs])
        for jobs, values in ups.items():
            print(f"--jobs {jobs} over --jobs {args.jobs[0]}: speed-up {statistics.median(values):4.2f}x "
                  f"(median of {len(values)} rounds: {', '.join(f'{v:.2f}' for v in values)}; machine ceiling "
                  f"{ceil:.2f}x; target 1.85x)")


if __name__ == "__main__":
    main()
