"""Speed of the closed-loop simulator for the paper's five controllers (issue 2's targets).

    python benchmarks/bench_sim.py [--repeats 5] [--uncompiled-horizon 0.02] [--ivp-horizon 0.05]

In one run it measures and prints, for each controller in the paper's Section 4 setting:

- compiled: us per control step of the loop (``SimulationResult.wall_time / steps``) over the full
  9 s scenario (900,000 steps of 1e-5 s) after a warm-up call, best and median of ``--repeats``, the
  CPU time per step (``time.process_time`` around ``simulate``, which a descheduled process does not
  accrue), and runs per second end to end (``simulate(config)`` including validation, allocation,
  result);
- the plant alone (900,000 RK4 steps of (2.1), the loop's own ``rk4_step``), measured in the same
  round-robin as the controllers, and the ratio loop / plant of the best times (wall and CPU);
- uncompiled: the same loop under NUMBA_DISABLE_JIT=1 in a subprocess (the variable must be set
  before numba is imported) over a short horizon, and the speed-up compiled / uncompiled;
- a naive ``scipy.integrate.solve_ivp`` (RK45) of the same closed loop with the controller evaluated
  continuously (``tsm_pipeline.sim.reference``), over a short horizon: us of wall time per simulated
  1e-5 s, RHS evaluations, and max |q_ivp(T) - q_fixed_step(T)|;
- the machine, and the time to first result of a fresh interpreter with a cold numba cache (an empty
  NUMBA_CACHE_DIR: the one-off compile) and with the warm cache (what every later run pays);
- the Panda's plant step (issue 22, ``_panda.py``): one RK4 step of (2.1), (2.3) of the 7-joint arm exported from its
  URDF on the generic core (``model.serial``, compiled), the same step driven from Python through Pinocchio
  (``pin.aba`` per stage) as a peer, and the closed-form 3R step as the yardstick, round-robin in the same run
  (needs the extra [robots]; ``--panda-only`` runs this part alone).

Targets: the loop within 2.0x of the plant alone for (3.13),(3.23) and (4.5) (issue 13; flagged
"!" when over), >= 100x faster than uncompiled (issue 2). The machine is shared: the load average is
printed with the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import scipy

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _panda  # noqa: E402
from _controllers import CONTROLLERS, whole_run  # noqa: E402
from _kernels import plant_steps  # noqa: E402

from tsm_pipeline import _jit_cache, simulate  # noqa: E402
from tsm_pipeline.config.schemas import as_config  # noqa: E402
from tsm_pipeline.sim.compile import compile_config, compiled_law  # noqa: E402
from tsm_pipeline.sim.reference import solve_reference  # noqa: E402

FULL = 9.0  # s, the paper's scenario
STEP = 1e-5  # s, default control period = integration step
RATIO_TARGET = {"tsm_bl": 2.0, "zergeroglu": 2.0}  # loop / plant (issue 13)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> str:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (
        f"CPU {cpu_model()} ({cores} cores available), {platform.system()} {platform.release()}; "
        f"Python {platform.python_version()}, numba {numba.__version__}, numpy {np.__version__}, "
        f"scipy {scipy.__version__}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )


def _config(controller: dict, t_final: float) -> dict:
    return {"controller": controller, "simulation": {"t_final": t_final}, **whole_run(t_final)}


def _worker(args: list[str], env_extra: dict[str, str]) -> dict:
    env = {**os.environ, **env_extra}
    proc = subprocess.run([sys.executable, str(HERE / "_worker.py"), *args], env=env, capture_output=True,
                          text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"worker {args} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compiled(repeats: int) -> tuple[dict, dict]:
    """Round-robin over the controllers and the plant, so that load from other processes spreads over all."""
    n = round(FULL / STEP)
    model = compile_config(as_config({})).model
    for _, _, controller in CONTROLLERS:
        simulate(_config(controller, 0.01))  # warm-up: load from the cache or compile
    plant_steps(model, 10)
    loop_us = {label: [] for label, _, _ in CONTROLLERS}
    cpu_us = {label: [] for label, _, _ in CONTROLLERS}
    e2e = {label: [] for label, _, _ in CONTROLLERS}
    plant = {"wall": [], "cpu": []}
    for _ in range(repeats):
        for label, _, controller in CONTROLLERS:
            t0, c0 = time.perf_counter(), time.process_time()
            result = simulate(_config(controller, FULL))
            e2e[label].append(time.perf_counter() - t0)
            cpu_us[label].append(1e6 * (time.process_time() - c0) / n)
            assert result.status == "ok" and result.steps == n, (label, result.status)
            loop_us[label].append(result.us_per_step)
        wall, cpu = plant_steps(model, n)
        plant["wall"].append(1e6 * wall / n)
        plant["cpu"].append(1e6 * cpu / n)
    loops = {
        label: {"best": min(loop_us[label]), "median": statistics.median(loop_us[label]), "cpu": min(cpu_us[label]),
                "runs_per_s": 1.0 / min(e2e[label])}
        for label in loop_us
    }
    return loops, {"best": min(plant["wall"]), "median": statistics.median(plant["wall"]), "cpu": min(plant["cpu"])}


def fixed_step_q(controller: dict, horizon: float) -> np.ndarray:
    result = simulate({"controller": controller, "simulation": {"t_final": horizon, "record_period": horizon / 5},
                       **whole_run(horizon)})
    return result.q[-1]


def ivp(horizon: float, rtol: float, atol: float, max_nfev: int) -> dict:
    out = {}
    for label, _, controller in CONTROLLERS:
        cfg = _config(controller, horizon)
        solve_reference(cfg, t_final=1e-4, rtol=rtol, atol=atol, max_nfev=max_nfev)  # compile the RHS kernels
        sol = solve_reference(cfg, t_final=horizon, t_eval=[horizon], rtol=rtol, atol=atol, max_nfev=max_nfev)
        row = {
            "nfev": sol.nfev, "wall_s": sol.wall_time, "t_reached": sol.t_reached, "done": sol.success,
            "us_per_sim_step": 1e6 * sol.wall_time / (sol.t_reached / STEP) if sol.t_reached > 0 else float("inf"),
        }
        row["dq"] = float(np.abs(sol.q[-1] - fixed_step_q(controller, horizon)).max()) if sol.success else None
        out[label] = row
    return out


def stick_probe(horizon: float, rtol: float, atol: float, max_nfev: int) -> tuple[float, float, int]:
    """Where solve_ivp stalls on the boundary-layer TSM, and when joint 3 first reverses in the fixed-step run.

    Returns (first sign change of qd_3 [s], time solve_ivp reached [s], its RHS evaluations).
    """
    controller = CONTROLLERS[1][2]
    fixed = simulate({"controller": controller, "simulation": {"t_final": horizon, "record_period": STEP},
                      **whole_run(horizon)})
    flips = np.nonzero(np.diff(np.sign(fixed.qd[1:, 2])))[0]
    t_flip = float(fixed.t[1 + flips[0]]) if flips.size else float("nan")
    sol = solve_reference(_config(controller, horizon), t_final=horizon, t_eval=[horizon], rtol=rtol, atol=atol,
                          max_nfev=max_nfev)
    return t_flip, sol.t_reached, sol.nfev


def rhs_us() -> float:
    """Cost of one closed-loop RHS evaluation of the reference, TSM (3.12)-(3.13), us."""
    rhs, x0, _ = _make_rhs()
    rhs(0.0, x0)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        rhs(0.0, x0)
    return 1e6 * (time.perf_counter() - t0) / n


def _make_rhs():
    from tsm_pipeline.sim.reference import make_closed_loop

    cfg = as_config(_config(CONTROLLERS[0][2], 0.01))
    return make_closed_loop(compile_config(cfg), compiled_law(cfg))


def panda(repeats: int, n_generic: int, n_pinocchio: int) -> None:
    """Print the Panda's plant step three ways (``_panda``), measured round-robin now."""
    why = _panda.available()
    print()
    if why:
        print(f"Panda plant step: left out ({why})")
        return
    model = compile_config(as_config({})).model
    r = _panda.measure(repeats, n_generic, n_pinocchio, lambda n: plant_steps(model, n))
    print(f"Panda plant step: one RK4 step of (2.1) with the friction (2.3), CPU us per step, best of {repeats} "
          f"round-robin batches ({n_generic:,} compiled steps, {n_pinocchio:,} from Python); load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    head = f"{'plant':<64}{'n':>3}{'us/step':>10}{'x 3R':>8}"
    print(head)
    print("-" * len(head))
    for label, n, key in (("closed-form 3R, model.dynamics.rk4_step (the yardstick)", 3, "closed_form"),
                          ("Panda, model.serial.rk4_step on the exported chain (compiled)", r["n"], "generic"),
                          ("Panda, RK4 in Python, pin.aba per stage (Pinocchio from Python)", r["n"], "pinocchio")):
        print(f"{label:<64}{n:>3}{r[key]:>10.3f}{r[key] / r['closed_form']:>8.2f}")
    print(f"(the Panda's two plants after {n_pinocchio:,} steps from the same state: max |dq| = {r['dq']:.1e} rad)")
    panda_closed_loop(repeats)


def panda_closed_loop(repeats: int, peer_steps: int = 300) -> None:
    """The Panda's closed loop (plant plus the TSM law (3.13),(3.23) with the boundary layer, exact velocities) at the
    paper's dt = 1e-5 s on the lifted circle: us per step (best of ``repeats`` 1 s runs) and the CPU of a 9 s run,
    beside the closed-form 3R's same loop and the same loop from Python through Pinocchio (``_panda_law``: best of
    ``repeats`` batches of ``peer_steps`` steps), with the peer's oracle (max relative |v_python - v_compiled| of one
    step from the same states) and the two loops' max |dq| after ``peer_steps`` steps from the start."""
    import _panda_law

    from tsm_pipeline.sim.serial_run import simulate_serial

    law = {"kind": "tsm", "switching": "boundary_layer"}
    short = {"simulation": {"t_final": 1.0}, "evaluation": {"torque_window": [0.0, 1.0], "error_window": [0.5, 1.0]},
             "recording": {"diagnostics": False}, "controller": law}
    rows = []
    for label, robot in (("closed-form 3R (the yardstick)", {}), ("Panda on the generic core", {"kind": "urdf",
                                                                                               "model": "panda"})):
        spec = {**short, **({"robot": robot} if robot else {})}
        best = min((lambda r: r.wall_time / r.steps)(simulate(spec)) for _ in range(repeats))
        rows.append((label, best * 1e6))
    peer = _panda_law.PandaLaw()
    rows.append(("Panda, the same law from Python through Pinocchio (peer)",
                 _panda_law.measure(peer, peer_steps, repeats)))
    oracle = _panda_law.oracle(peer)
    compiled_q = simulate_serial(peer.run._replace(n_steps=peer_steps, record_every=peer_steps)).recording.q[-1]
    dq = float(np.abs(peer.steps(peer_steps)[0] - compiled_q).max())
    cpu = time.process_time()
    nine = simulate({"robot": {"kind": "urdf", "model": "panda"}, "controller": law,
                     "recording": {"diagnostics": False}})
    cpu = time.process_time() - cpu
    print(f"Panda closed loop, dt = 1e-5 s, plant + TSM law, wall us per step (best of {repeats} 1 s runs; the peer: "
          f"of {repeats} batches of {peer_steps} steps); load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for label, us in rows:
        print(f"  {label:<58}{us:>9.2f} us/step{us / rows[0][1]:>9.2f} x 3R{us / rows[1][1]:>9.2f} x Panda")
    print(f"  (the peer is the compiled law: max |v_python - v_compiled| / max |v_compiled| = {oracle:.1e} over 10 "
          f"states near q(0); after {peer_steps} steps from the start the two loops' max |dq| = {dq:.1e} rad)")
    print(f"  a 9 s Panda run ({nine.steps:,} steps, {nine.status}): {cpu:.2f} s of CPU (the issue's target: 5 s)")
    # the setting of experiments/panda.yaml: the law at 1 kHz over an RK4 plant at 5e-5 s, the URDF's torque limits
    study = {"robot": {"kind": "urdf", "model": "panda"}, "controller": {"kind": "tsm", "switching": "implicit"},
             "hardware": {"torque_limit": "urdf"}, "recording": {"diagnostics": False},
             "simulation": {"dt": 5e-5, "control_period": 1e-3}}
    warm = {**study, "evaluation": short["evaluation"], "simulation": {**study["simulation"], "t_final": 1.0}}
    simulate(warm)  # compiles this variant
    cpu = time.process_time()
    nine = simulate(study)
    cpu = time.process_time() - cpu
    print(f"  a 9 s Panda run in the Panda study's setting (law at 1 kHz, RK4 at 5e-5 s, implicit switching; "
          f"{nine.steps:,} steps, {nine.status}): {cpu:.2f} s of CPU")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5, help="full 9 s runs per controller (compiled)")
    ap.add_argument("--uncompiled-horizon", type=float, default=0.02, help="s simulated under NUMBA_DISABLE_JIT=1")
    ap.add_argument("--uncompiled-repeats", type=int, default=2)
    ap.add_argument("--ivp-horizon", type=float, default=0.05, help="s integrated by solve_ivp")
    ap.add_argument("--ivp-max-nfev", type=int, default=200_000, help="RHS budget per solve_ivp run")
    ap.add_argument("--no-cold-start", action="store_true", help="skip the cold-cache compile measurement")
    ap.add_argument("--panda-repeats", type=int, default=5, help="batches of the Panda's plant step")
    ap.add_argument("--panda-steps", type=int, default=100_000, help="compiled steps per Panda batch (the Python "
                    "peer runs 1/50 of them)")
    ap.add_argument("--panda-only", action="store_true", help="measure the Panda's plant step alone")
    args = ap.parse_args()

    print("# bench_sim: the paper's Section 4 scenario, 9 s at control period = RK4 step = 1e-5 s")
    print(f"# machine: {machine()}")
    if args.panda_only:
        panda(args.panda_repeats, args.panda_steps, max(args.panda_steps // 50, 10))
        return

    if not args.no_cold_start:
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
            cold = _worker(["start", "0.001"], {"TSM_NUMBA_CACHE_DIR": cache})
        warm = _worker(["start", "0.001"], {})
        first = CONTROLLERS[0][0]
        print(f"# cold numba cache (empty TSM_NUMBA_CACHE_DIR), fresh interpreter: import {cold['import_s']:.2f} s, "
              f"first result {cold['first_call_s'][first]:.1f} s (the one-off JIT compile, once per machine and "
              f"core version), other controllers {max(v for k, v in cold['first_call_s'].items() if k != first):.3f}"
              f" s at most; total {cold['total_s']:.1f} s")
        print(f"# warm numba cache ({_jit_cache.CACHE_DIR}), fresh interpreter: import {warm['import_s']:.2f} s, "
              f"first result {warm['first_call_s'][first]:.2f} s; total for all five {warm['total_s']:.2f} s")

    comp, plant = compiled(args.repeats)
    unc = _worker(["loop", str(args.uncompiled_horizon), str(args.uncompiled_repeats)], {"NUMBA_DISABLE_JIT": "1"})
    ivp_default = ivp(args.ivp_horizon, 1e-3, 1e-6, args.ivp_max_nfev)
    ivp_tight = ivp(args.ivp_horizon, 1e-6, 1e-9, args.ivp_max_nfev)
    probe = stick_probe(2 * args.ivp_horizon, 1e-6, 1e-9, args.ivp_max_nfev)

    n_unc = round(args.uncompiled_horizon / STEP)
    print()
    print(f"compiled: loop us/step over 900,000 steps, best / median of {args.repeats} after a warm-up, and the best "
          f"CPU us/step; x plant: best loop / best plant, wall (CPU); runs/s end to end. uncompiled: "
          f"NUMBA_DISABLE_JIT=1, {n_unc} steps, best of {args.uncompiled_repeats}.")
    head = (f"{'controller':<14}{'eqs':<15}{'us/step':>8}{'median':>8}{'cpu':>7}{'x plant':>15}{'runs/s':>8}"
            f"{'uncomp us/step':>16}{'speed-up':>10}")
    print(head)
    print("-" * len(head))
    for label, eqs, _ in CONTROLLERS:
        c, u = comp[label], min(unc[label]["us_per_step"])
        x_wall, x_cpu = c["best"] / plant["best"], c["cpu"] / plant["cpu"]
        flag = " !" if x_wall > RATIO_TARGET.get(label, float("inf")) else ""
        ratio = u / c["best"]
        print(f"{label:<14}{eqs:<15}{c['best']:>8.3f}{c['median']:>8.3f}{c['cpu']:>7.3f}"
              f"{f'{x_wall:.2f}x ({x_cpu:.2f}x)':>15}{c['runs_per_s']:>8.3f}{u:>16.1f}{ratio:>9.0f}x{flag}"
              f"{'' if ratio >= 100 else ' (<100x)'}")
    print(f"plant alone (one RK4 step = 4 evaluations of (2.1), compiled): {plant['best']:.3f} us/step, median "
          f"{plant['median']:.3f}, cpu {plant['cpu']:.3f}; target: (3.13),(3.23) and (4.5) within "
          f"{RATIO_TARGET['tsm_bl']:.1f}x of it")

    for name, table in (("default tolerances rtol=1e-3, atol=1e-6", ivp_default), ("rtol=1e-6, atol=1e-9", ivp_tight)):
        print()
        print(f"naive solve_ivp RK45 ({name}), controller inside the RHS, horizon {args.ivp_horizon} s, "
              f"budget {args.ivp_max_nfev:,} RHS evaluations:")
        head = (f"{'controller':<14}{'eqs':<15}{'RHS evals':>11}{'wall s':>8}{'reached s':>11}"
                f"{'us/sim 1e-5 s':>15}{'x fixed-step':>14}{'max|dq| vs fixed-step':>23}")
        print(head)
        print("-" * len(head))
        for label, eqs, _ in CONTROLLERS:
            r = table[label]
            dq = f"{r['dq']:.2e} rad" if r["dq"] is not None else "n/a (budget hit)"
            slower = r["us_per_sim_step"] / comp[label]["best"]
            print(f"{label:<14}{eqs:<15}{r['nfev']:>11,}{r['wall_s']:>8.2f}{r['t_reached']:>11.3g}"
                  f"{r['us_per_sim_step']:>15.1f}{slower:>13.1f}x{dq:>23}")
    print(f"(x fixed-step: solve_ivp's wall time per simulated 1e-5 s over the compiled loop's us/step. One "
          f"closed-loop RHS evaluation from Python costs ~{rhs_us():.1f} us. max|dq| at T is the O(h) zero-order-hold "
          "difference plus the solver's own error, see tests/test_solve_ivp_crosscheck.py.)")
    t_flip, t_reached, nfev = probe
    print(f"(where it stalls: tsm_bl over {2 * args.ivp_horizon} s at rtol=1e-6 reaches t = {t_reached:.5f} s in "
          f"{nfev:,} evaluations; in the fixed-step run qd_3 first changes sign at t = {t_flip:.5f} s, where the "
          "Coulomb/Stribeck sign(qd) of (2.3) makes the joint stick, a sliding mode of the plant itself. The "
          "unit-vector switching (3.12) and the differentiators' sign(y0 - q) (3.27) stall it likewise.)")
    panda(args.panda_repeats, args.panda_steps, max(args.panda_steps // 50, 10))
    print(f"# load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
