"""Cost per control step of the TSM closed loop on the generic core (sim.serial_loop) beside the closed-form 3R loop.

    python benchmarks/bench_serial_loop.py [--horizon 1.0] [--repeats 5]

In one run, for the boundary-layer TSM (3.13),(3.23) with exact velocities on the paper's circle, control period =
RK4 step = 1e-5 s, the CPU microseconds per control step (plant + TSM law + recording every 1 ms) of

- the closed-form 3R loop (``sim.loop``, the paper's arm given by physical parameters, ``dynamics: physical``);
- the generic loop (``sim.serial_loop``) on the same arm (n = 3), and on planar arms of n = 4..7 links (the paper's
  three links, then shorter ones; X_hat off by the paper's ratios, then +-10 %; q(0) = (-pi/2, pi/2, 0, ..., 0));

and, to split each step, the plant alone (one RK4 step of (2.1) with the friction (2.3): ``dynamics.rk4_step``, and
``serial.rk4_step`` in a loop without reference counting, as the generic loop is compiled). Each figure is the best
of ``--repeats`` runs of ``--horizon`` simulated seconds (CPU time, ``time.process_time``, which a descheduled
process does not accrue), the cases taken round-robin; the machine and its load average are printed.
Targets (issue 21, item 8): the generic step at n = 3 within 1.5x the closed form, at n = 7 within 4x.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _kernels import plant_only  # noqa: E402
from bench_serial import loop_rk4_no_nrt  # noqa: E402

from tsm_pipeline.config.schemas import as_config  # noqa: E402
from tsm_pipeline.config.series import row_width  # noqa: E402
from tsm_pipeline.control.tsm_serial import serial_step  # noqa: E402
from tsm_pipeline.model.chain import chain_data, planar_chain  # noqa: E402
from tsm_pipeline.model.records import Noise  # noqa: E402
from tsm_pipeline.model.serial import gravity_torque  # noqa: E402
from tsm_pipeline.sim.compile import bounds_params, compile_config, compiled_law  # noqa: E402
from tsm_pipeline.sim.loop import simulate_loop  # noqa: E402
from tsm_pipeline.sim.serial_loop import serial_loop_for  # noqa: E402
from tsm_pipeline.sim.serial_run import serial_recording, serial_run, serial_run_from_config, serial_work  # noqa: E402

STEP = 1e-5  # s
PHYSICAL = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15], "inertias": [0.04, 0.027, 0.011]}
LENGTHS = (0.4, 0.36, 0.3, 0.2, 0.18, 0.16, 0.14)
MASSES = (3.0, 2.5, 1.5, 1.0, 0.8, 0.6, 0.5)
X_HAT_RATIO = (1.25, 0.7778, 1.1667, 1.1, 0.9, 1.1, 0.9)  # the paper's X_hat / X, then +-10 %
TARGETS = {3: 1.5, 7: 4.0}


def config(horizon: float) -> dict:
    return {"controller": {"kind": "tsm", "switching": "boundary_layer"}, "robot": {"dynamics": PHYSICAL},
            "simulation": {"t_final": horizon},
            "evaluation": {"torque_window": [0.0, horizon], "error_window": [0.0, horizon]}}


def closed_form_case(horizon: float):
    """The closed-form loop of the paper's arm: (function, its arguments)."""
    cfg = as_config(config(horizon))
    run = compile_config(cfg)
    k = run.sim.n_steps // run.sim.record_every + 1
    z = np.zeros
    rec = z((k, row_width(3)))  # the recorded rows of config.series
    return simulate_loop, (compiled_law(cfg), run, Noise(z((1, 3)), z((1, 3))), rec), run


def generic_case(n: int, horizon: float, paper_ctl):
    """The generic loop of an n-link planar arm: (function, its arguments)."""
    if n == 3:
        run, _ = serial_run_from_config(config(horizon))
    else:
        lengths, masses = np.array(LENGTHS[:n]), np.array(MASSES[:n])
        chain = planar_chain(lengths, masses, lengths / 2, masses * lengths**2 / 12)
        q0 = np.zeros(n)
        q0[:2] = (-np.pi / 2, np.pi / 2)
        run = serial_run(chain, lengths * np.array(X_HAT_RATIO[:n]), paper_ctl, bounds_params(as_config({})), q0=q0,
                         t_final=horizon)
    return serial_loop_for(serial_step), (run, serial_work(run), serial_recording(run)), run


def cpu_of(fn, args) -> float:
    t0 = time.process_time()
    fn(*args)
    return time.process_time() - t0


def machine() -> str:
    try:
        model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or "unknown"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"CPU {model} ({cores} cores available); Python {platform.python_version()}, numba {numba.__version__}, "
            f"numpy {np.__version__}")


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--horizon", type=float, default=1.0, help="simulated seconds per measurement")
    parser.add_argument("--repeats", type=int, default=5, help="measurements per case (the best is kept)")
    args = parser.parse_args()
    steps = round(args.horizon / STEP)

    closed_fn, closed_args, closed_run = closed_form_case(args.horizon)
    cases = {"closed-form 3R": (closed_fn, closed_args)}
    runs = {}
    for n in range(3, 8):
        fn, fargs, runs[n] = generic_case(n, args.horizon, closed_run.ctl)
        cases[f"generic {n}R"] = fn, fargs
    # the plants alone, as many RK4 steps as the loops take
    m = closed_run.model
    v = tuple(float(x) for x in gravity_torque(runs[3].chain, np.array(m.q_init)))
    plants = {"closed-form 3R": (plant_only, (m.q_init, m.qd_init, v, m.Y, m.d, m.q_init, STEP, steps))}
    for n, run in runs.items():
        plants[f"generic {n}R"] = (loop_rk4_no_nrt, (run.chain, chain_data(run.chain), run.q_init.copy(), np.zeros(n),
                                              gravity_torque(run.chain, run.q_init), run.d, run.q_init, steps))

    load_before = load()
    t0 = time.perf_counter()
    status = {}
    for name, (fn, fargs) in cases.items():  # compile or load, and check that the runs end well
        out = fn(*fargs)
        status[name] = "ok" if int(out[0]) == 0 and int(out[1]) == steps // 100 + 1 else f"stopped at {out[2]:.3g} s"
    for fn, fargs in plants.values():
        fn(*fargs)
    warm_s = time.perf_counter() - t0
    best = dict.fromkeys([*[("loop", k) for k in cases], *[("plant", k) for k in plants]], np.inf)
    for _ in range(args.repeats):  # round-robin, so a burst of load hits every case alike
        for name, (fn, fargs) in cases.items():
            best["loop", name] = min(best["loop", name], cpu_of(fn, fargs) / steps)
        for name, (fn, fargs) in plants.items():
            best["plant", name] = min(best["plant", name], cpu_of(fn, fargs) / steps)

    yard = best["loop", "closed-form 3R"] * 1e6
    print(f"# TSM (3.13),(3.23), exact velocities, the paper's circle: CPU us per control step (plant + law + "
          f"recording), best of {args.repeats} runs of {args.horizon:g} s ({steps:,} steps)")
    print(f"# {machine()}")
    print(f"# load average before: {load_before}, after: {load()}; compile or cache load and a first run of each: "
          f"{warm_s:.1f} s")
    print()
    header = (f"{'loop':<16} {'n':>2} {'us/step':>8} {'x closed':>9} {'plant us':>9} {'law+task us':>12} "
              f"{'run':>8}  target")
    print(header)
    print("-" * len(header))
    for name in cases:
        us, plant = best["loop", name] * 1e6, best["plant", name] * 1e6
        n = 3 if name == "closed-form 3R" else int(name.split()[1][:-1])
        target = TARGETS.get(n) if name != "closed-form 3R" else None
        flag = "" if target is None else f"<= {target}x: {'met' if us / yard <= target else 'NOT met'}"
        print(f"{name:<16} {n:>2} {us:>8.3f} {us / yard:>9.2f} {plant:>9.3f} {us - plant:>12.3f} "
              f"{status.get(name, ''):>8}  {flag}")


if __name__ == "__main__":
    main()
