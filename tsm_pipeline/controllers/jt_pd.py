"""Approximate-Jacobian transpose control (Cheah et al.), a task-space baseline of issue 11: its schema, record,
needs, label and colour. The compiled law is ``control.jt_pd.step``.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Literal

from pydantic import Field

from ..config.spec import Spec
from ..config.units import field
from .base import GREY, Declaration, Differentiator, Needs, differentiator_fields, estimated_regressor, named_by_kind


class JtPdController(Spec):
    """Approximate-Jacobian transpose control with gravity compensation (Cheah et al.), tracking by feed-forward.

    v = -J_hat^T (K_p e + K_v e-dot) - K_q (qd - qd_d) + M_hat qdd_d + C_hat(q, qd_d) qd_d + G_hat
    - (I - J_hat# J_hat) k_N grad A, with qd_d = J_hat# p_d' and qdd_d = J_hat# (p_d'' - J_hat-dot(q, qd_d) qd_d)
    (control/jt_pd.py; at a set point the law of Cheah et al.). The gains' defaults come from
    experiments/tuning_jt_pd.yaml (docs/interpretation.md). Its damping is a torque, so the control period h bounds
    it on a light distal joint: (K_v + K_q) h / M_jj < 2, or qd_j grows each period (tests/test_pose_loops.py: the
    default gains on a 1.5e-3 kg m^2 wrist need h = 5e-6 s).
    """

    kind: Literal["jt_pd"] = "jt_pd"
    K_p: float = field(100000.0, gt=0, description="task stiffness K_p (isotropic)", unit="N/m")
    K_v: float = field(300.0, gt=0, description="task damping K_v (isotropic)", unit="N s/m")
    K_q: float = field(10.0, ge=0, description="joint damping K_q", unit="N m s/rad")
    k_N: float = field(1000.0, ge=0, description="null-space posture gain k_N on grad A of (2.9)", unit="N m rad")
    pseudo_inverse: Literal["exact", "damped"] = Field(
        "exact", description="J_hat# of the feed-forward and the projector: exact, or damped with mu"
    )
    mu: float = field(0.01, gt=0, description="damping mu of the damped pseudo-inverse (pseudo_inverse damped)",
                      unit="m")
    velocities: Literal["exact", "differentiator"] = Field(
        "exact", description="qd and e-dot measured exactly, or estimated by (3.27)-(3.28) from q and e (as the TSM)"
    )
    differentiator: Differentiator = Differentiator()


# mu2 = mu^2 of the damped pseudo-inverse (0: exact); Y_hat (9,) the regressor parameters of M_hat, C_hat, G_hat.
JtPd = namedtuple("JtPd", ["Kp", "Kv", "Kq", "k_null", "mu2", "Y_hat"])


def record(cfg: Any, model: Any) -> JtPd:
    """The JtPd record of ``cfg.controller``."""
    ctl = cfg.controller
    return JtPd(Kp=float(ctl.K_p), Kv=float(ctl.K_v), Kq=float(ctl.K_q), k_null=float(ctl.k_N),
                mu2=float(ctl.mu) ** 2 if ctl.pseudo_inverse == "damped" else 0.0,
                Y_hat=estimated_regressor(cfg, model))


def needs(ctl: JtPdController) -> Needs:
    """The task-space sensor's e^e; it records the e^e and e^e-dot it used."""
    return Needs(task_sensor=True, nt=2, ns=2, n_state=0)


def _serial_law():
    from ..control.jt_pd import serial_step

    return serial_step


def _law():
    from ..control.jt_pd import step

    return step


DECLARATION = Declaration(
    schema=JtPdController,
    record=record,
    law=_law,
    serial_law=_serial_law,
    needs=needs,
    name=named_by_kind("jt_pd"),
    naming={"controller.velocities": "exact"},
    colors={"jt_pd": GREY},
    added_fields={  # issue 11, with its tuned defaults (experiments/tuning_jt_pd.yaml)
        "controller[jt_pd].kind": "jt_pd",
        "controller[jt_pd].K_p": 100000.0,
        "controller[jt_pd].K_v": 300.0,
        "controller[jt_pd].K_q": 10.0,
        "controller[jt_pd].k_N": 1000.0,
        "controller[jt_pd].pseudo_inverse": "exact",
        "controller[jt_pd].mu": 0.01,
        "controller[jt_pd].velocities": "exact",
        **differentiator_fields("jt_pd", added_after_v1=True),
    },
)
