"""Why the TSM fails on the Panda's path (c) (issue 22, docs/interpretation.md item 18, path (c)).

The path is a circle inside the reach (the sphere of radius |p_0 - p_2| about joint 2's origin p_2), tangent to it
at the start p_0, where the elbow (joint 4) is 0.03 rad from straight and sigma_min(j) = 5.6e-3. Leaving p_0 inwards
needs the elbow, the weak direction of j. With the yaml's gains the TSM's net torque on joint 4 beyond gravity stays
below 2 N m, under the plant's Coulomb + Stribeck friction (5 + 2 N m, Eq. (2.3)): joint 4 does not move for a second
and e^e grows. Without friction the elbow moves, but towards straight, through the singularity; with the
switching gain three times larger (c = 4.38) the same law tracks.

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


def circle_point(tr, t: float) -> np.ndarray:
    """p_d(t) of the path's circle3d, normal along y: c + r (cos(t + phase) u + sin(t + phase) v), u = x, v = -z."""
    a = tr.omega * t + tr.phase
    return np.array(tr.center) + tr.radius * np.array([np.cos(a), 0.0, -np.sin(a)])


def test_path_c_starts_on_the_path_near_the_singularity():
    cfg = as_config(path_c(1.0))
    chain, _ = true_chain(cfg)
    q0 = np.array(cfg.robot.q_init)
    j = se.jacobians(chain, q0, np.zeros(7))[0][:3]
    assert np.linalg.svd(j, compute_uv=False)[-1] == pytest.approx(5.6e-3, abs=1e-4)
    assert np.linalg.norm(np.asarray(se.frames(chain, q0)[3]) - circle_point(cfg.trajectory, 0.0)) < 1e-9  # e^e(0) = 0


def test_the_elbow_sticks_under_friction_and_the_error_grows():
    res = simulate(path_c(1.0))
    t, q, e = res.series["t"], res.series["q"], res.series["e"]
    assert np.abs(q[:, 3] - q[0, 3]).max() < 2e-3  # joint 4 held for 1 s (measured 6.7e-4 rad)
    chain, _ = true_chain(res.config)
    k = np.searchsorted(t, 0.5)
    net = res.series["v"][k] - se.inverse_dynamics(chain, q[k], res.series["qd"][k], np.zeros(7))
    assert abs(net[3]) < 2.0  # the elbow's torque beyond gravity (measured 0.4 N m) < the Coulomb 5 N m
    assert np.linalg.norm(e[-1, :3]) > 0.04  # measured 0.061 m at 1 s


def test_without_friction_the_elbow_moves_but_straightens_through_the_singularity():
    """Friction is not the whole story: without it the elbow moves at once, but towards straight, and the motion
    crosses the singular set of j (and of the basic joints' block j_B) within 0.05 s and leaves the path."""
    free = {"friction": {"d0": 0.0, "d1": 0.0, "d2": 0.0, "d3": 0.0, "d4": 0.0}}
    res = simulate(path_c(0.3, uncertainty=free))
    t, q, e = res.series["t"], res.series["q"], res.series["e"]
    chain, _ = true_chain(res.config)
    k = np.searchsorted(t, 0.05)
    assert q[k, 3] > q[0, 3] + 0.01  # towards straight (measured -0.497 -> -0.475 rad)
    assert np.linalg.svd(se.jacobians(chain, q[k], np.zeros(7))[0][:3], compute_uv=False)[-1] < 3e-3  # 1.2e-3
    assert np.linalg.norm(e[np.searchsorted(t, 0.2), :3]) > 0.1  # measured 0.43 m


def test_a_threefold_switching_gain_breaks_the_elbow_free_and_tracks():
    res = simulate(path_c(2.0, controller={"c": 4.38}))
    q, e = res.series["q"], res.series["e"]
    assert np.abs(q[:, 3] - q[0, 3]).max() > 0.5  # the elbow folds (to -1.31 rad at 2 s)
    assert np.linalg.norm(e[-1, :3]) < 1e-3  # measured 8.2e-4 m at 2 s
    # on the study's first path twice the gain (c = 2.92) failed as the nominal one (0.25 m at 2 s; not run here)


def test_the_circle_stays_inside_the_reach():
    """Every point of the path is within |p_0 - p_2| of joint 2's origin (the reach with the joint limits ignored),
    and a posture reaches it (least squares from q(0)). The study's first path (c) left that sphere by 45.5 mm."""
    least_squares = pytest.importorskip("scipy.optimize").least_squares
    cfg = as_config(path_c(1.0))
    chain, _ = true_chain(cfg)
    q0, tr = np.array(cfg.robot.q_init), cfg.trajectory
    _, p, _, p0 = se.frames(chain, q0)
    p2 = p[1]

    reach = np.linalg.norm(p0 - p2)
    assert all(np.linalg.norm(circle_point(tr, t) - p2) <= reach + 1e-12 for t in np.linspace(0.0, 2 * np.pi, 200))
    for t in (1.0, 2.5, 4.0, 5.5):
        fit = least_squares(lambda q, t=t: np.asarray(se.frames(chain, q)[3]) - circle_point(tr, t), q0, xtol=1e-12,
                            ftol=1e-12)
        assert np.linalg.norm(fit.fun) < 1e-6
