"""Cost per control step of each discretisation of the servo loop (issue 12).

    python benchmarks/bench_servo.py [--repeats 5] [--horizon 1.0]

For (3.29)-(3.30) under each differentiator discretisation and switching, (3.13),(3.23) under both
switchings and (4.5) under both robust terms: us of wall time and of CPU time per control step,
best of ``--repeats``, over ``--horizon`` seconds at a 10 kHz loop with the RK4 plant at the same
step (one substep, so a step is one controller + differentiator + plant evaluation), and the
difference to the paper's discretisation of the same controller. Hardware effects (encoder, torque
limit, one period of delay) are timed on the default implicit case. Prints a table; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

from tsm_pipeline import simulate

C329 = {"kind": "tsm", "switching": "boundary_layer", "velocities": "differentiator"}
CASES = {
    "(3.29)-(3.30) explicit_euler / boundary_layer": C329,
    **{f"(3.29)-(3.30) {d} / boundary_layer": {**C329, "differentiator": {"discretization": d}}
       for d in ("semi_implicit", "implicit", "eigenvalue")},
    "(3.29)-(3.30) implicit / implicit": {**C329, "switching": "implicit",
                                          "differentiator": {"discretization": "implicit"}},
    "(3.13),(3.23) boundary_layer": {"kind": "tsm", "switching": "boundary_layer"},
    "(3.13),(3.23) implicit": {"kind": "tsm", "switching": "implicit"},
    "(4.5) smooth": {"kind": "zergeroglu"},
    "(4.5) implicit": {"kind": "zergeroglu", "robust_term": "implicit"},
}
HARDWARE = {"encoder_resolution": 4.793689960306688e-05, "torque_limit": [220.3, 120.0, 24.0], "delay": 1}


def _time(controller: dict, horizon: float, repeats: int, hardware: dict | None = None) -> tuple[float, float]:
    cfg = {"controller": controller, "hardware": hardware or {},
           "simulation": {"t_final": horizon, "dt": 1e-4, "control_period": 1e-4, "record_period": 1e-2},
           "evaluation": {"torque_window": [0.0, horizon], "error_window": [0.0, horizon]}}
    simulate(cfg)  # compile / warm up
    wall, cpu = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        r = simulate(cfg)
        cpu.append(1e6 * (time.process_time() - c0) / r.steps)
        wall.append(r.us_per_step)
    return min(wall), min(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--horizon", type=float, default=1.0)
    args = ap.parse_args()
    print(f"{'case':52s} {'wall us/step':>12s} {'cpu us/step':>12s}")
    for name, ctl in CASES.items():
        wall, cpu = _time(ctl, args.horizon, args.repeats)
        print(f"{name:52s} {wall:12.3f} {cpu:12.3f}")
    wall, cpu = _time(CASES["(3.29)-(3.30) implicit / implicit"], args.horizon, args.repeats, HARDWARE)
    print(f"{'(3.29)-(3.30) implicit / implicit + hardware':52s} {wall:12.3f} {cpu:12.3f}")


if __name__ == "__main__":
    main()
