"""Are the simulator's numbers unchanged? Snapshot them on one checkout, compare on another.

    python benchmarks/check_metrics.py save FILE.json      # e.g. on main, before a change to the core
    python benchmarks/check_metrics.py compare FILE.json   # after it: exit status 1 on a difference

The snapshot holds, for the paper's five controllers over its 9 s scenario, the run's status and
t_stop and every metric of ``SimulationResult.metrics()``; for short runs that exercise every
option of the loop (noise, differentiators, true norms, unnormalised N, other trajectories, RK4
substeps, the baseline's options), every recorded series; Theorem 1's diagnostics of three of
them; and the torque floor's metrics.
``compare`` checks them to ``--rtol`` (1e-12) relative to each quantity's magnitude and says which
ones are also bit-identical. (3.29)-(3.30) is chaotic at dt = 1e-5 s: its 9 s metrics are
reported, and it is checked at a 0.2 s horizon instead. ``INTENDED`` lists the differences made on
purpose since ``metrics_2f3f932.json`` was saved (on main at 2f3f932).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _controllers import CONTROLLERS, whole_run  # noqa: E402

from tsm_pipeline import simulate  # noqa: E402
from tsm_pipeline.sim.floor import floor_metrics  # noqa: E402

SERIES = ("t", "q", "qd", "v", "e", "e_hat", "s", "A", "v_peak", "cum")
CHAOTIC = {"tsm_bl_diff"}
# Differences made on purpose since the snapshot, (section, case, quantity) -> why.
INTENDED = {
    ("series", "tsm_bl_diff_white", "e_hat"): "e_hat records the z0 the controller used at t_k, not z0 after the "
                                               "Euler step (core-speed)",
}
DIAGNOSED = {"tsm_bl_short", "tsm_no_obj_short", "zergeroglu_short"}
SHORT = {"simulation": {"t_final": 0.2, "record_period": 0.01}, **whole_run(0.2)}  # series only: windows inert
WHITE = {"noise": {"kind": "white", "std": 1e-4}}
OPTIONS = {  # short runs through every branch of the loop
    **{f"{label}_short": {"controller": c} for label, _, c in CONTROLLERS},
    "tsm_true_norms": {"controller": {"kind": "tsm", "norms": "true_norms"}},
    "tsm_no_obj_true_norms": {"controller": {"kind": "tsm", "objective": False, "norms": "true_norms"}},
    "tsm_unnormalized": {"controller": {"kind": "tsm"}, "objective": {"null_space": "unnormalized"}},
    "tsm_bl_white": {"controller": {"kind": "tsm", "switching": "boundary_layer"}, "uncertainty": WHITE},
    "tsm_bl_diff_white": {"controller": CONTROLLERS[3][2], "uncertainty": WHITE},
    "tsm_bl_diff_wiener_measured": {
        "controller": {**CONTROLLERS[3][2], "differentiator": {"positions": "measured", "init": "zero"}},
        "uncertainty": {"noise": {"kind": "wiener"}}},
    "tsm_no_obj_diff": {"controller": {"kind": "tsm", "objective": False, "velocities": "differentiator"}},
    "tsm_setpoint": {"controller": {"kind": "tsm"}, "trajectory": {"kind": "setpoint", "point": [0.5, 0.3]}},
    "tsm_lemniscate": {"controller": {"kind": "tsm", "switching": "boundary_layer"},
                       "trajectory": {"kind": "lemniscate"}},
    "tsm_substeps": {"controller": {"kind": "tsm", "switching": "boundary_layer"},
                     "simulation": {"dt": 1e-5, "control_period": 1e-4}},
    "zerg_estimated_kinematics": {"controller": {"kind": "zergeroglu", "kinematics": "estimated"}},
    "zerg_diff": {"controller": {"kind": "zergeroglu", "velocities": "differentiator"}},
    "zerg_diff_white": {"controller": {"kind": "zergeroglu", "velocities": "differentiator"}, "uncertainty": WHITE},
    "zerg_white": {"controller": {"kind": "zergeroglu"}, "uncertainty": WHITE},
    "zerg_lemniscate": {"controller": {"kind": "zergeroglu"}, "trajectory": {"kind": "lemniscate"}},
    "zerg_as_printed": {"controller": {"kind": "zergeroglu", "r_sign": "as_printed",
                                       "null_space_sign": "as_printed"},
                        "simulation": {"t_final": 2.0, "record_period": 0.01}, **whole_run(2.0)},
}


def _merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _floats(d: dict) -> dict:
    return {k: (v if isinstance(v, str) else float(v)) for k, v in d.items()}


def snapshot() -> dict:
    out: dict = {"full": {}, "series": {}, "diagnostics": {}, "floor": {}}
    for label, _, controller in CONTROLLERS:
        r = simulate({"controller": controller})
        out["full"][label] = _floats({"status": r.status, "t_stop": r.t_stop, **r.metrics()})
    for name, cfg in OPTIONS.items():
        r = simulate(_merge(SHORT, cfg))
        out["series"][name] = {"status": r.status, "t_stop": r.t_stop,
                               **{k: getattr(r, k).tolist() for k in SERIES}}
        if name in DIAGNOSED:
            out["diagnostics"][name] = {k: v.tolist() for k, v in r.diagnostics().items()}
    out["floor"]["default"] = _floats(floor_metrics({}))
    out["floor"]["lemniscate"] = _floats(floor_metrics({"trajectory": {"kind": "lemniscate"},
                                                       "simulation": {"t_final": 2.0},
                                                       "evaluation": {"torque_window": [1.0, 2.0],
                                                                   "error_window": [1.0, 2.0]}}))
    return out


def _close(a, b, rtol: float) -> tuple[bool, bool, float]:
    """(within rtol of the magnitude, bit-identical, relative difference)."""
    if isinstance(a, str) or isinstance(b, str):
        return a == b, a == b, 0.0 if a == b else math.inf
    x, y = np.asarray(a, float), np.asarray(b, float)
    if x.shape != y.shape:
        return False, False, math.inf
    same_nan = np.array_equal(np.isnan(x), np.isnan(y))
    x, y = np.nan_to_num(x, nan=0.0), np.nan_to_num(y, nan=0.0)
    scale = float(np.abs(x).max()) if x.size else 0.0
    diff = float(np.abs(x - y).max()) if x.size else 0.0
    rel = diff / scale if scale > 0 else diff
    return same_nan and rel <= rtol, same_nan and diff == 0.0, rel


def compare(old: dict, new: dict, rtol: float) -> bool:
    ok = True
    for section in ("full", "series", "diagnostics", "floor"):
        for case, quantities in old[section].items():
            worst, identical, failed, intended = 0.0, True, [], []
            for key, value in quantities.items():
                within, same, rel = _close(value, new[section][case][key], rtol)
                identical &= same
                worst = max(worst, rel)
                if not within:
                    (intended if (section, case, key) in INTENDED else failed).append(f"{key} ({rel:.2e})")
            chaotic = section == "full" and case in CHAOTIC
            verdict = ("bit-identical" if identical else "DIFFERS" if failed else "as intended" if intended
                       else "within rtol")
            print(f"{section:<12}{case:<30}{verdict:<15}max rel diff {worst:.2e}"
                  + (f"  [{', '.join(failed)}]" if failed else "") + ("  (chaotic: reported only)" if chaotic else "")
                  + "".join(f"  [{what}: intended, {INTENDED[(section, case, what.split()[0])]}]" for what in intended))
            if failed and not chaotic:
                ok = False
    return ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("save", "compare"))
    ap.add_argument("file", type=Path)
    ap.add_argument("--rtol", type=float, default=1e-12)
    args = ap.parse_args()
    snap = snapshot()
    if args.mode == "save":
        args.file.write_text(json.dumps(snap))
        print(f"saved {args.file}")
        return
    ok = compare(json.loads(args.file.read_text()), snap, args.rtol)
    print("all unchanged to rtol" if ok else "DIFFERENCES above rtol")
    raise SystemExit(0 if ok else 1)


if __name__ == "__main__":
    main()
