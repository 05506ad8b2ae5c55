"""The least-torque floors of the paper's setting and their convergence in the knots (issue 20).

    .venv/bin/python benchmarks/least_torque_floors.py            # ~10 min of CPU on one core

Runs ``sim.torque_floors.floors`` on the paper's Section 4 setting (``RunConfig()``: the true 3R, the
friction of (2.3), q(0), the circle (4.6), the torque window [1, 9] s) for the four nested constraint sets
and both readings, refining the knots 16 -> 512 intervals, and writes every level's numbers, the CPU time of
each floor and the finest optimal motions to ``tsm_pipeline/report/least_torque_paper.json``. The report
reads that file: it re-evaluates the stored motions with the exact friction (milliseconds) instead of
optimising again, checks that they track p_d and respect their set, and prints the convergence table.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tsm_pipeline.config.schemas import RunConfig  # noqa: E402
from tsm_pipeline.sim import torque_floors as tf  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "tsm_pipeline" / "report" / "least_torque_paper.json"
LEVELS = (16, 32, 64, 128, 256, 512)


def main() -> None:
    cfg = RunConfig()
    t0 = time.process_time()
    fls = tf.floors(cfg, LEVELS, log=lambda line: print(line, flush=True))
    OUT.write_text(json.dumps({
        "key": tf.floors_key(cfg), "levels": list(LEVELS), "cpu_seconds": time.process_time() - t0,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
                   f"load average {os.getloadavg()[0]:.1f} at the end",
        "date": time.strftime("%Y-%m-%d"), "floors": [tf.floor_record(fl) for fl in fls]}, indent=1) + "\n")
    print(f"wrote {OUT} ({time.process_time() - t0:.0f} s of CPU)")


if __name__ == "__main__":
    main()
