"""Compile time and cost per step of the generic loop with the sensor and the plant inlined or called apart.

    python benchmarks/bench_loop_apart.py [--horizon 0.2] [--repeats 3] [--no-panda]

``sim.serial_loop.serial_loop_for(step, apart)``: with ``apart`` the loop calls ``sense_apart`` and
``plant_apart``, compiled once per chain and task type and shared by every controller's loop, instead of inlining
them into each loop. The runner takes ``apart`` for the spatial chains (a URDF arm) and inlines for planar ones.
Each mode runs in its own interpreter with an empty numba cache (a fresh machine), the cases in order: a planar 4R
arm under the TSM (3.13),(3.23) with the boundary layer, then the Panda (the extra [robots]) under the same TSM,
osc and jt_pd. Printed per case: the CPU seconds of the first call (compile, and loading what an earlier case
compiled), and the CPU us per control step (best of ``--repeats`` runs of ``--horizon`` s at dt = 1e-5 s), beside
the other mode's; the two modes' runs must end in the same state.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

LINKS4 = [{"length": 0.4, "mass": 2.0, "com": 0.2, "inertia": 0.03},
          {"length": 0.36, "mass": 2.0, "com": 0.18, "inertia": 0.02},
          {"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.01},
          {"length": 0.2, "mass": 0.5, "com": 0.1, "inertia": 0.005}]
TSM = {"kind": "tsm", "switching": "boundary_layer"}
PANDA = {"kind": "urdf", "model": "panda"}
CASES = [("planar 4R, TSM", {"kind": "planar", "links": LINKS4}, TSM), ("Panda, TSM", PANDA, TSM),
         ("Panda, osc", PANDA, {"kind": "osc"}), ("Panda, jt_pd", PANDA, {"kind": "jt_pd"})]


def measure(apart: bool, horizon: float, repeats: int, panda: bool) -> list[dict]:
    """In this interpreter (its cache empty): each case's first-call CPU s, us per step and end state."""
    from tsm_pipeline.controllers.registry import declaration
    from tsm_pipeline.sim.serial_loop import serial_loop_for
    from tsm_pipeline.sim.serial_run import serial_recording, serial_run_from_config, serial_work

    rows = []
    for label, robot, ctl in CASES if panda else CASES[:1]:
        run, _ = serial_run_from_config({"robot": robot, "controller": ctl, "simulation": {"t_final": horizon},
                                         "evaluation": {"torque_window": [0.0, horizon],
                                                        "error_window": [0.0, horizon]},
                                         "recording": {"diagnostics": False}})
        loop = serial_loop_for(declaration(ctl["kind"]).serial_law(), apart=apart)
        cpu = time.process_time()
        loop(run._replace(n_steps=1), serial_work(run), serial_recording(run))
        first = time.process_time() - cpu
        best = float("inf")
        for _ in range(repeats):
            work, rec = serial_work(run), serial_recording(run)
            cpu = time.process_time()
            status, n_done, _ = loop(run, work, rec)
            best = min(best, (time.process_time() - cpu) / run.n_steps)
        rows.append({"case": label, "first_s": first, "us": best * 1e6, "status": int(status),
                     "x_end": [float(x) for x in work.x]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--horizon", type=float, default=0.2, help="simulated seconds per measured run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-panda", action="store_true", help="the planar case only (no extra [robots])")
    ap.add_argument("--mode", choices=["inlined", "apart"], help=argparse.SUPPRESS)  # a child's
    args = ap.parse_args()
    if args.mode:
        print(json.dumps(measure(args.mode == "apart", args.horizon, args.repeats, not args.no_panda)))
        return
    results = {}
    for mode in ("inlined", "apart"):  # one after the other: the compile times are CPU, not wall
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "TSM_NUMBA_CACHE_DIR": cache}
            cmd = [sys.executable, __file__, "--mode", mode, "--horizon", str(args.horizon), "--repeats",
                   str(args.repeats), *(["--no-panda"] if args.no_panda else [])]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
            results[mode] = json.loads(out.strip().splitlines()[-1])
    print(f"# the generic loop, sensor and plant inlined or apart; dt = 1e-5 s, best of {args.repeats} runs of "
          f"{args.horizon:g} s; each mode in a fresh interpreter with an empty cache; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    head = f"{'case':<18}{'first call CPU s':>18}{'':>10}{'us/step':>10}{'':>9}  same end state"
    print(head + "\n" + " " * 18 + f"{'inlined':>10}{'apart':>8}{'ratio':>8}{'inlined':>10}{'apart':>8}{'ratio':>8}")
    print("-" * len(head))
    total = {"inlined": 0.0, "apart": 0.0}
    for a, b in zip(results["inlined"], results["apart"], strict=True):
        total["inlined"] += a["first_s"]
        total["apart"] += b["first_s"]
        same = a["x_end"] == b["x_end"] and a["status"] == b["status"]
        print(f"{a['case']:<18}{a['first_s']:>10.1f}{b['first_s']:>8.1f}{b['first_s'] / a['first_s']:>8.2f}"
              f"{a['us']:>10.2f}{b['us']:>8.2f}{b['us'] / a['us']:>8.2f}  {'yes' if same else 'NO'}")
    print(f"{'all cases':<18}{total['inlined']:>10.1f}{total['apart']:>8.1f}{total['apart'] / total['inlined']:>8.2f}")


if __name__ == "__main__":
    main()
