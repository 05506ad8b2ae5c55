"""Why the Panda's path (c) fails (issue 22, docs/interpretation.md item 18, path (c)): two measured mechanisms.

1. The elbow sticks. At q(0) the elbow (joint 4) is 0.03 rad from straight, sigma_min(j) = 5.6e-3, and the path
   starts along the weak (radial) direction of j. With the yaml's gains the TSM's net torque on joint 4 beyond
   gravity stays below 1 N m, under the plant's Coulomb + Stribeck friction (5 + 2 N m, Eq. (2.3)): joint 4 does
   not move for a second and e^e grows. Without friction, or with the switching gain three times larger (c = 4.38),
   the same law tracks.
2. The circle leaves the workspace: for t in (4.56, 6.28) s it lies outside the Panda's reach, by up to 45.5 mm at
   t = 5.42 s, so no controller tracks it there.

Nominal model, exact velocities, URDF torque limits, 1 kHz over RK4 at 5e-5 s, as experiments/panda.yaml.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("pinocchio", reason="robot: {kind: urdf} needs the extra [robots]: pip install "
                    "'tsm-pipeline[robots]' (Pinocchio)")

from tsm_pipeline import simulate  # noqa: E402
from tsm_pipeline.config.schemas import as_config  # noqa: E402
from tsm_pipeline.model import serial as se  # noqa: E402
from tsm_pipeline.sim.arm_chain import true_chain  # noqa: E402

pytestmark = pytest.mark.slow

STUDY = yaml.safe_load((Path(__file__).parents[1] / "experiments" / "panda.yaml").read_text())
PATH_C = 2  # the third entry of the study's zip: path (c)


def path_c(t_final: float, **sections) -> dict:
    """Path (c) of the study's base, nominal model, TSM (3.13),(3.23) with the implicit switching, t in [0, t_final]."""
    zipped = STUDY["zip"][0]
    spec = {key: dict(value) for key, value in STUDY["base"].items()}
    spec["robot"] = {**spec["robot"], "q0": zipped["robot.q0"][PATH_C]}
    spec["trajectory"] = zipped["trajectory"][PATH_C]
    spec["simulation"] = {**spec["simulation"], "t_final": t_final}
    spec["recording"] = {"series": ["q", "qd", "e", "v"], "diagnostics": False}
    spec["evaluation"] = {"torque_window": [0.0, t_final], "error_window": [0.0, t_final]}
    spec["controller"] = {"kind": "tsm", "switching": "implicit"}
    for name, value in sections.items():
        spec[name] = {**spec.get(name, {}), **value}
    return spec


def test_path_c_starts_on_the_path_near_the_singularity():
    cfg = as_config(path_c(1.0))
    chain, _ = true_chain(cfg)
    q0 = np.array(cfg.robot.q_init)
    j = se.jacobians(chain, q0, np.zeros(7))[0][:3]
    assert np.linalg.svd(j, compute_uv=False)[-1] == pytest.approx(5.6e-3, abs=1e-4)
    tr = cfg.trajectory
    assert np.linalg.norm(np.asarray(se.frames(chain, q0)[3]) - (np.array(tr.center) + tr.radius * np.array(
        [1.0, 0.0, 0.0]))) < 1e-9  # e^e(0) = 0


def test_the_elbow_sticks_under_friction_and_the_error_grows():
    res = simulate(path_c(1.0))
    t, q, e = res.series["t"], res.series["q"], res.series["e"]
    assert np.abs(q[:, 3] - q[0, 3]).max() < 2e-3  # joint 4 held for 1 s (measured 6.7e-4 rad)
    chain, _ = true_chain(res.config)
    k = np.searchsorted(t, 0.5)
    net = res.series["v"][k] - se.inverse_dynamics(chain, q[k], res.series["qd"][k], np.zeros(7))
    assert abs(net[3]) < 2.0  # the elbow's torque beyond gravity (measured 0.4 N m) < the Coulomb 5 N m
    assert np.linalg.norm(e[-1, :3]) > 0.1  # measured 0.136 m at 1 s


def test_without_friction_the_same_law_tracks():
    free = {"friction": {"d0": 0.0, "d1": 0.0, "d2": 0.0, "d3": 0.0, "d4": 0.0}}
    e = simulate(path_c(1.0, uncertainty=free)).series["e"]
    assert np.linalg.norm(e[-1, :3]) < 0.02  # measured 7.3 mm at 1 s


def test_a_threefold_switching_gain_breaks_the_elbow_free_and_tracks():
    res = simulate(path_c(2.0, controller={"c": 4.38}))
    q, e = res.series["q"], res.series["e"]
    assert np.abs(q[:, 3] - q[0, 3]).max() > 0.5  # the elbow folds (to -1.4 rad)
    assert np.linalg.norm(e[-1, :3]) < 1e-3  # measured 0.3 mm at 2 s
    # twice the gain (c = 2.92) does not: it fails as the nominal one (0.25 m at 2 s; not run here)


def test_the_circle_leaves_the_workspace_after_4_56_s():
    least_squares = pytest.importorskip("scipy.optimize").least_squares
    cfg = as_config(path_c(1.0))
    chain, _ = true_chain(cfg)
    q0, tr = np.array(cfg.robot.q_init), cfg.trajectory

    def gap(t: float) -> float:
        pd = np.array(tr.center) + tr.radius * np.array([np.cos(t), 0.0, -np.sin(t)])
        rng = np.random.default_rng(0)
        starts = [q0, *(q0 + rng.uniform(-0.6, 0.6, 7) for _ in range(4))]
        return min(float(np.linalg.norm(least_squares(lambda q: np.asarray(se.frames(chain, q)[3]) - pd, s,
                                                      xtol=1e-12, ftol=1e-12).fun)) for s in starts)

    assert gap(4.0) < 1e-6
    assert gap(5.42) > 0.04  # measured 45.5 mm (13 starts): no posture reaches it
