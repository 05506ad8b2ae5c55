"""Cost per call of the generic serial-chain core (model.serial) beside the closed-form 3R plant.

    python benchmarks/bench_serial.py [--repeats 60] [--batch-ms 5]

In one run, for planar arms of n = 3..7 links and two 7-joint spatial chains (z joints behind rotated
placements, as a URDF arm like the Panda has them; and unaligned axes), the microseconds per call of

- RNEA: inverse dynamics tau = M qdd + C qd + G at a new state (frames, link inertias, the two passes);
- forward dynamics: qdd = M^-1 (tau - C qd - G - D) (the fused CRBA + RNEA sweep, friction (2.3), Cholesky);
- one RK4 step of the plant (2.1) (four forward dynamics) with the paper's friction;
- the same RK4 step in a loop compiled without numba's reference counting (``_nrt=False``), which is
  what a loop that allocates nothing could use: numba increfs and decrefs every array of the records
  at every step;

beside the closed-form 3R RK4 step (model.dynamics.rk4_step) of the same physical arm, the yardstick,
and the ratios. Each figure is the best of ``--repeats`` batches of about ``--batch-ms`` of CPU time
(time.process_time, which a descheduled process does not accrue), the batches of all chains taken
round-robin; the machine and its load average are printed. Targets (issue 21): the generic RK4 step at
n = 3 within 1.5x the closed form, at n = 7 (planar) within 4x.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

from tsm_pipeline.model import serial as se
from tsm_pipeline.model.chain import chain_data, friction_coefficients, planar_chain, serial_chain
from tsm_pipeline.model.dynamics import gravity, regressor_from_physical, rk4_step

PAPER_FRICTION = (2.0, 2.0, 5.0, 2.0, 0.2)  # d0..d4, config.schemas.Friction
H = 1e-5  # s, the paper's integration step
# A physical planar arm: the paper's link lengths X with uniform-rod masses, extended link by link for n > 3.
LENGTHS = (0.4, 0.36, 0.3, 0.28, 0.25, 0.22, 0.2)
MASSES = (3.0, 2.5, 1.5, 1.2, 1.0, 0.8, 0.6)
TARGETS = {3: 1.5, 7: 4.0}  # RK4 step / closed form (issue 21)


# Compiled loops, not cached: numba would not see a change of the kernels they inline.
@njit
def loop_rnea(chain, data, q, qd, qdd, n_calls):
    for _ in range(n_calls):
        q[0] += 1e-9  # a new state each call
        se.forward_kinematics(chain, data, q)
        se.link_inertias(chain, data)
        se.rnea(chain, data, qd, qdd, 1.0)
    return data.tau[0]


@njit
def loop_forward(chain, data, q, qd, tau, d, q_init, n_calls):
    for _ in range(n_calls):
        q[0] += 1e-9
        se.forward_dynamics(chain, data, q, qd, tau, se.friction, (d, q_init), data.qdd)
    return data.qdd[0]


@njit
def loop_rk4(chain, data, q, qd, tau, d, q_init, n_calls):
    for _ in range(n_calls):
        se.rk4_step(chain, data, q, qd, tau, H, se.friction, (d, q_init))
    return q[0]


@njit(_nrt=False)
def loop_rk4_no_nrt(chain, data, q, qd, tau, d, q_init, n_calls):
    for _ in range(n_calls):
        se.rk4_step(chain, data, q, qd, tau, H, se.friction, (d, q_init))
    return q[0]


@njit
def loop_closed_form(q, qd, v, Y, d, q_init, n_calls):
    for _ in range(n_calls):
        q, qd = rk4_step(q, qd, v, Y, d, q_init, H)
    return q[0] + qd[0]


def planar(n: int):
    lengths, masses = np.array(LENGTHS[:n]), np.array(MASSES[:n])
    return planar_chain(lengths, masses, lengths / 2, masses * lengths**2 / 12, 9.81)


def spatial(unaligned: bool):
    """A 7-joint chain: random placements (fixed seed), z joints behind rotated placements, or unaligned axes."""
    rng = np.random.default_rng(22)
    placements, axes, bodies = [], [], []
    for _ in range(7):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        placements.append((Q * np.sign(np.linalg.det(Q)), rng.uniform(-0.2, 0.2, 3)))
        axes.append(rng.normal(size=3) if unaligned else (0.0, 0.0, 1.0))
        m = rng.uniform(0.5, 4.0)
        bodies.append((m, rng.uniform(-0.1, 0.1, 3), np.diag(rng.uniform(0.005, 0.05, 3))))
    return serial_chain(placements, axes, bodies, (0.0, 0.0, -9.81), (np.eye(3), np.array([0.0, 0.0, 0.1])))


def cpu_per_call(fn, args, n_calls: int) -> float:
    t0 = time.process_time()
    fn(*args, n_calls)
    return (time.process_time() - t0) / n_calls


def machine() -> str:
    model = "unknown"
    try:
        model = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("model name"))
    except (OSError, StopIteration):
        model = platform.processor() or model
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"CPU {model} ({cores} cores available); Python {platform.python_version()}, numba {numba.__version__}, "
            f"numpy {np.__version__}")


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=60, help="batches per figure (the best is kept)")
    parser.add_argument("--batch-ms", type=float, default=5.0, help="CPU time per batch [ms]")
    args = parser.parse_args()

    chains = {f"planar {n}R": planar(n) for n in range(3, 8)}
    chains["spatial 7, z joints"] = spatial(unaligned=False)
    chains["spatial 7, unaligned"] = spatial(unaligned=True)
    kinds = {"RNEA": loop_rnea, "forward dynamics": loop_forward, "RK4 step": loop_rk4,
             "RK4 step, no NRT": loop_rk4_no_nrt}

    cases = {}  # (chain, kind) -> (fn, args)
    for name, chain in chains.items():
        n = chain.n
        q0 = np.full(n, 0.3) if n > 3 else np.array([-np.pi / 2, np.pi / 2, 0.0])
        d = friction_coefficients(PAPER_FRICTION, n)
        tau = se.gravity_torque(chain, q0)  # holds the arm near q(0), as the controllers do
        for kind, fn in kinds.items():
            data, q, qd = chain_data(chain), q0.copy(), np.full(n, 0.1)
            cases[name, kind] = fn, ((chain, data, q, qd, np.zeros(n)) if kind == "RNEA"
                                     else (chain, data, q, qd, tau, d, q0.copy()))
    # the yardstick: the closed-form 3R plant of the same physical arm (planar 3R above)
    Y = tuple(regressor_from_physical(MASSES[:3], np.array(LENGTHS[:3]) / 2,
                                      np.array(MASSES[:3]) * np.array(LENGTHS[:3]) ** 2 / 12, LENGTHS[:3], 9.81))
    q0 = (-np.pi / 2, np.pi / 2, 0.0)
    cases["closed-form 3R", "RK4 step"] = loop_closed_form, (q0, (0.1, 0.1, 0.1), tuple(gravity(q0, Y)), Y,
                                                             PAPER_FRICTION, q0)
    agree = np.allclose(se.gravity_torque(chains["planar 3R"], q0), gravity(q0, Y), rtol=1e-12)

    load_before = load()
    t0 = time.perf_counter()
    batch = {}
    for key, (fn, fargs) in cases.items():  # compile, then size the batches
        fn(*fargs, 10)
        batch[key] = max(10, int(args.batch_ms * 1e-3 / max(cpu_per_call(fn, fargs, 2000), 1e-9)))
    compile_s = time.perf_counter() - t0
    best = dict.fromkeys(cases, np.inf)
    for _ in range(args.repeats):  # round-robin, so a burst of load hits every case alike
        for key, (fn, fargs) in cases.items():
            best[key] = min(best[key], cpu_per_call(fn, fargs, batch[key]))

    yard = best["closed-form 3R", "RK4 step"] * 1e6
    print(f"# Generic serial-chain core: cost per call [us] (best of {args.repeats} batches of ~{args.batch_ms:g} ms "
          "CPU time each)")
    print(f"# {machine()}")
    print(f"# load average before: {load_before}, after: {load()}; compile of the loops {compile_s:.1f} s")
    print(f"# closed-form 3R RK4 step (the yardstick): {yard:.3f} us; its G equals the generic planar 3R's: {agree}")
    print()
    header = f"{'chain':<22} {'n':>2} {'RNEA':>7} {'fwd dyn':>8} {'RK4 step':>9} {'x closed':>9} {'no NRT':>8} " \
             f"{'x closed':>9}  target"
    print(header)
    print("-" * len(header))
    print(f"{'closed-form 3R':<22} {3:>2} {'':>7} {'':>8} {yard:>9.3f} {1.0:>9.2f}")
    for name, chain in chains.items():
        us = {kind: best[name, kind] * 1e6 for kind in kinds}
        ratio, ratio_nrt = us["RK4 step"] / yard, us["RK4 step, no NRT"] / yard
        target = TARGETS.get(chain.n) if name.startswith("planar") else None
        flag = "" if target is None else f"<= {target}x: {'met' if ratio <= target else 'NOT met'}" \
                                         f" ({'met' if ratio_nrt <= target else 'not met'} without NRT)"
        print(f"{name:<22} {chain.n:>2} {us['RNEA']:>7.3f} {us['forward dynamics']:>8.3f} {us['RK4 step']:>9.3f} "
              f"{ratio:>9.2f} {us['RK4 step, no NRT']:>8.3f} {ratio_nrt:>9.2f}  {flag}")


if __name__ == "__main__":
    main()
