"""Adding a controller by the steps of docs/architecture.md ("Adding a controller"), in this file.

The controller: computed-torque PD to a joint set point q_ref,

    v = M_hat(q) (K_p (q_ref - q) - K_d qd) + C_hat(q, qd) qd + G_hat(q)

With the exact model (Y_hat = Y) and no friction, (2.1) gives qdd = K_p (q_ref - q) - K_d qd, so the joint error
e_q = q_ref - q obeys the linear ODE e_q'' + K_d e_q' + K_p e_q = 0. With K_p = w^2, K_d = 2 w (critical damping)
and qd(0) = 0 its solution is e_q(t) = e_q(0) (1 + w t) exp(-w t): the oracle. The loop holds v over each control
period (zero-order hold), so it meets the oracle to first order in the period; the continuous-time reference
(``sim.reference``) meets it to the integrator's tolerance.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Literal

import numpy as np
import pytest

from tsm_pipeline import simulate
from tsm_pipeline.config.identity import run_id
from tsm_pipeline.config.schemas import RunConfig
from tsm_pipeline.config.spec import Spec
from tsm_pipeline.config.units import field
from tsm_pipeline.control.redundancy import model_torque
from tsm_pipeline.controllers import registry
from tsm_pipeline.controllers.base import OKABE_ITO, Declaration, Needs, estimated_regressor, named_by_kind
from tsm_pipeline.model.jit import kernel
from tsm_pipeline.sim.reference import solve_reference

# --- step 1: the compiled law, with the loop's signature ----------------------------------------------------


@kernel
def step(trig, seen, pt, state, m, bnd, ctl, scratch):
    """Computed-torque PD to q_ref on M_hat, C_hat, G_hat of Eqs (4.2)-(4.4) (module docstring); no state."""
    q, qd, r = seen.q, seen.qd, ctl.q_ref
    a = (ctl.Kp * (r[0] - q[0]) - ctl.Kd * qd[0], ctl.Kp * (r[1] - q[1]) - ctl.Kd * qd[1],
         ctl.Kp * (r[2] - q[2]) - ctl.Kd * qd[2])
    v = model_torque(q, qd, qd, a, ctl.Y_hat)
    return v, (0.0, 0.0, 0.0), seen.e, (r[0] - q[0], r[1] - q[1], r[2] - q[2])


# --- step 2: the declaration: schema, record, needs, label and colour, added fields ---------------------------


class CtPdController(Spec):
    """Computed-torque PD to a joint set point (a test's controller)."""

    kind: Literal["ct_pd"] = "ct_pd"
    K_p: float = field(100.0, gt=0, description="joint stiffness K_p", unit="1/s^2")
    K_d: float = field(20.0, gt=0, description="joint damping K_d", unit="1/s")
    q_ref: tuple[float, float, float] = field((-1.4, 1.4, 0.2), description="joint set point", unit="rad")


CtPd = namedtuple("CtPd", ["Kp", "Kd", "q_ref", "Y_hat"])


def record(cfg: Any, model: Any) -> CtPd:
    ctl = cfg.controller
    return CtPd(float(ctl.K_p), float(ctl.K_d), tuple(float(x) for x in ctl.q_ref), estimated_regressor(cfg, model))


DECLARATION = Declaration(
    schema=CtPdController,
    record=record,
    law=lambda: step,
    needs=lambda ctl: Needs(task_sensor=False, nt=2, ns=3, n_state=0),  # records s = q_ref - q
    name=named_by_kind("ct_pd"),
    naming={},
    colors={"ct_pd": OKABE_ITO["yellow"]},
    added_fields={"controller[ct_pd].kind": "ct_pd", "controller[ct_pd].K_p": 100.0, "controller[ct_pd].K_d": 20.0,
                  "controller[ct_pd].q_ref": [-1.4, 1.4, 0.2]},
)


# --- step 3: register it (a controller outside the package) ------------------------------------------------


@pytest.fixture
def ct_pd():
    with registry.registered(DECLARATION):
        yield DECLARATION


W = 10.0  # rad/s: K_p = W^2, K_d = 2 W
NO_FRICTION = {"d0": 0.0, "d1": 0.0, "d2": 0.0, "d3": 0.0, "d4": 0.0}


def _config(period: float, t_final: float = 1.0) -> dict:
    return {"controller": {"kind": "ct_pd", "K_p": W * W, "K_d": 2 * W},
            "uncertainty": {"friction": NO_FRICTION},
            "simulation": {"t_final": t_final, "dt": period, "control_period": period},
            "evaluation": {"torque_window": [0.0, t_final], "error_window": [0.0, t_final]}}


def _oracle(t: np.ndarray, q0: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """q(t) = q_ref - e_q(0) (1 + W t) exp(-W t): the critically damped error ODE from rest."""
    return q_ref - (q_ref - q0) * ((1.0 + W * t) * np.exp(-W * t))[:, None]


# --- step 4: its tests -----------------------------------------------------------------------------------------


def test_a_registered_controller_is_a_branch_of_the_schema_with_an_id_a_label_and_a_colour(ct_pd):
    from tsm_pipeline.report.catalog import controller_color, controller_name

    cfg = RunConfig.model_validate(_config(1e-4))
    assert isinstance(cfg.controller, CtPdController) and cfg.controller.q_ref == (-1.4, 1.4, 0.2)
    assert run_id(cfg) == run_id(RunConfig.model_validate(_config(1e-4)))
    assert controller_name({"controller.kind": "ct_pd"}) == ("ct_pd", {"kind": "ct_pd", "velocities": "exact"})
    assert controller_color("ct_pd") == OKABE_ITO["yellow"]
    with pytest.raises(ValueError, match="controller.ct_pd.K_pp"):
        RunConfig.model_validate({"controller": {"kind": "ct_pd", "K_pp": 1.0}})


def test_the_closed_loop_error_obeys_its_linear_ode_to_first_order_in_the_control_period(ct_pd):
    errors = []
    for period in (1e-4, 5e-5):
        result = simulate(_config(period))
        assert result.status == "ok" and result.s.shape[1] == 3 and result.e_hat.shape[1] == 2
        q0, q_ref = np.array(result.config.robot.q0), np.array(result.config.controller.q_ref)
        np.testing.assert_allclose(result.s, q_ref - result.q, rtol=0, atol=1e-15)  # its recorded s: e_q
        errors.append(np.abs(result.q - _oracle(result.t, q0, q_ref)).max())
    # the hold delays the feedback by about half a period: an error of order (h/2) W |e_q(0)|
    assert errors[0] < 0.5 * 1e-4 * W * np.abs(q_ref - q0).max(), errors
    assert 1.8 < errors[0] / errors[1] < 2.2, errors  # first order in the control period


def test_the_continuous_reference_meets_the_linear_ode(ct_pd):
    t = np.linspace(0.0, 0.5, 51)
    ref = solve_reference(_config(1e-4, 0.5), t_eval=t, rtol=1e-10, atol=1e-12)
    cfg = RunConfig.model_validate(_config(1e-4, 0.5))
    assert ref.success and ref.layout.integral.stop == ref.layout.integral.start  # no controller state
    np.testing.assert_allclose(ref.q, _oracle(t, np.array(cfg.robot.q0), np.array(cfg.controller.q_ref)),
                               rtol=0, atol=1e-8)


def test_unregistering_removes_the_branch():
    with registry.registered(DECLARATION):
        RunConfig.model_validate({"controller": {"kind": "ct_pd"}})
    with pytest.raises(ValueError, match="ct_pd"):
        RunConfig.model_validate({"controller": {"kind": "ct_pd"}})
    with pytest.raises(ValueError, match="already registered"):
        registry.register(registry.declaration("osc"))


def test_without_a_serial_law_it_runs_on_the_paper_arm_only(ct_pd):
    """The generic core runs the controllers that declare a ``serial_law``; another one is refused naming the field."""
    from tsm_pipeline.sim.serial_run import serial_run_from_config

    physical = {"kind": "physical", "masses": [3.0, 2.5, 1.5], "com": [0.2, 0.18, 0.15],
                "inertias": [0.04, 0.027, 0.011]}
    with pytest.raises(ValueError, match=r"controller.kind = 'ct_pd': the generic loop runs tsm, zergeroglu, osc, "
                                         r"jt_pd \(the other controllers run on the paper's arm\)"):
        serial_run_from_config({**_config(1e-4), "robot": {"dynamics": physical}})
