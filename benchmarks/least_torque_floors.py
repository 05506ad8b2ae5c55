"""The least-torque floors of the paper's setting and their convergence in the knots (issue 20).

    .venv/bin/python benchmarks/least_torque_floors.py               # the search, 16 -> 512 intervals
    .venv/bin/python benchmarks/least_torque_floors.py --extend 1024 # one more level from the stored optima

Runs ``sim.torque_floors.floors`` on the paper's Section 4 setting (``RunConfig()``: the true 3R, the friction
of (2.3), q(0), the circle (4.6), the torque window [1, 9] s) for the four nested constraint sets and both
readings, refining the knots level by level, and writes every level's numbers and the CPU time of each floor
to ``tsm_pipeline/report/least_torque_paper.json`` and the finest optimal motions (their B-spline
coefficients) to ``least_torque_paper.npz`` beside it. The report reads both: it re-evaluates the stored
motions with the exact friction (milliseconds) instead of optimising again, checks that they track p_d and
respect their set, and prints the convergence table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tsm_pipeline.config.schemas import RunConfig  # noqa: E402
from tsm_pipeline.report.floors import STUDY_FILE, STUDY_MOTIONS  # noqa: E402
from tsm_pipeline.sim import torque_floors as tf  # noqa: E402
from tsm_pipeline.sim.arm import PaperArm  # noqa: E402
from tsm_pipeline.sim.least_torque import refine  # noqa: E402

LEVELS = (16, 32, 64, 128, 256, 512)


def _machine() -> str:
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average "
            f"{os.getloadavg()[0]:.1f} at the end")


def _write(study: dict, arrays: dict[str, np.ndarray]) -> None:
    STUDY_FILE.write_text(json.dumps(study, indent=1) + "\n")
    np.savez_compressed(STUDY_MOTIONS, **arrays)
    print(f"wrote {STUDY_FILE} and {STUDY_MOTIONS}")


def search() -> None:
    cfg = RunConfig()
    t0 = time.process_time()
    fls = tf.floors(cfg, LEVELS, log=lambda line: print(line, flush=True))
    _write({"key": tf.floors_key(cfg), "levels": list(LEVELS), "cpu_seconds": time.process_time() - t0,
            "machine": _machine(), "date": time.strftime("%Y-%m-%d"), "floors": [tf.floor_record(fl) for fl in fls]},
           {tf.record_name(tf.floor_record(fl)): fl.best.motion.coefficients for fl in fls})


def extend(intervals: int) -> None:
    """One more level for every stored floor, from its stored optimum."""
    cfg = RunConfig()
    study = json.loads(STUDY_FILE.read_text())
    with np.load(STUDY_MOTIONS) as z:
        arrays = {k: z[k] for k in z.files}
    arm, target = PaperArm.from_config(cfg), tf.paper_target(cfg)
    for rec in study["floors"]:
        t0 = time.process_time()
        name = tf.record_name(rec)
        (tr,) = refine(arm, target, tf.motion_of(rec, arrays[name]), tf.constraints(cfg, rec["set"]), rec["reading"],
                       (intervals,))
        cpu = time.process_time() - t0
        rec["levels"].append({"intervals": intervals, "integral": tr.integral, "l2": tr.l2, "smoothed": tr.smoothed,
                              "task_error": tr.task_error, "iterations": tr.iterations})
        rec["motion"]["intervals"] = intervals
        rec["cpu_seconds"] += cpu
        study["cpu_seconds"] += cpu
        arrays[name] = tr.motion.coefficients
        before, after = (lev[rec["reading"]] for lev in rec["levels"][-2:])
        print(f"{name}: {before:.4f} -> {after:.4f} ({cpu:.0f} s of CPU)", flush=True)
    study["levels"].append(intervals)
    study["machine"], study["date"] = _machine(), time.strftime("%Y-%m-%d")
    _write(study, arrays)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--extend", type=int, metavar="N", help="refine every stored floor once more, to N intervals")
    args = ap.parse_args()
    extend(args.extend) if args.extend else search()
