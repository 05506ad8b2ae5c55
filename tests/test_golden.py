"""Golden metrics: each of the paper's five controllers on one short case, pinned to 6 significant digits.

Any change of the simulator, the controllers or the metrics that moves a number shows here. A change
that is meant to move them regenerates the file and says why in its commit:

    .venv/bin/python tests/test_golden.py --write       # rewrites tests/golden_metrics.json

The case: the paper's setting at dt = control period = 1e-4 s over [0, 3.5] s (35 000 steps), torque
norms over [1, 3.5] s, errors over [3, 3.5] s, settling to ||e^e|| < 1 cm. (3.29)-(3.30) chatters at
this step, so its numbers hold for this code only to rounding: a reordering of floating-point
operations in the loop may move them by more than 1e-6 and needs a regeneration, with a note.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.sim import metrics as mx

sys.path.insert(0, str(Path(__file__).parent))  # also when run as a script, to regenerate
from test_simulator import CONTROLLERS  # noqa: E402  the paper's five controllers

GOLDEN = Path(__file__).with_name("golden_metrics.json")
TORQUE_WINDOW, ERROR_WINDOW, SETTLED = (1.0, 3.5), (3.0, 3.5), 1e-2
CASE = {"simulation": {"t_final": 3.5, "dt": 1e-4, "control_period": 1e-4},
        "evaluation": {"torque_window": list(TORQUE_WINDOW), "error_window": list(ERROR_WINDOW)}}


def golden_metrics(controller: dict) -> dict[str, float]:
    """J_tau in both readings, mean and max ||e^e|| over the error window, and the settling time."""
    r = simulate({**CASE, "controller": controller})
    assert r.status == "ok"
    j_integral, j_l2 = mx.torque_norms(r.t, r.cum, TORQUE_WINDOW)
    window = (r.t >= ERROR_WINDOW[0] - 1e-12) & (r.t <= ERROR_WINDOW[1] + 1e-9)
    err = np.linalg.norm(r.e[window, :2], axis=1)
    return {"J_tau_integral": j_integral, "J_tau_l2": j_l2, "mean_task_error": float(err.mean()),
            "max_task_error": float(err.max()), "settling_time": mx.settling_time(r.t, r.e, SETTLED)}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_golden_metrics_of_each_controller(name):
    pinned = json.loads(GOLDEN.read_text())[name]
    got = golden_metrics(CONTROLLERS[name])
    assert got.keys() == pinned.keys()
    for key, value in pinned.items():
        assert got[key] == pytest.approx(value, rel=1e-6, abs=0.0), (name, key)


def _write() -> None:
    values = {name: {k: float(f"{v:.7g}") for k, v in golden_metrics(ctl).items()} for name, ctl in CONTROLLERS.items()}
    GOLDEN.write_text(json.dumps(values, indent=2) + "\n")
    print(f"wrote {GOLDEN}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_golden.py --write")
    _write()
