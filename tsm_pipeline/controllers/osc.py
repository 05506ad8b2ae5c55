"""Operational-space control (Nakanishi et al., IJRR 2008), a task-space baseline of issue 11: its schema,
record, needs, label and colour. The compiled law is ``control.osc.step``.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any, Literal

from pydantic import Field

from ..config.spec import Spec
from ..config.units import field
from .base import (
    OKABE_ITO,
    Declaration,
    Differentiator,
    Needs,
    differentiator_fields,
    estimated_regressor,
    named_by_kind,
)


class OSCController(Spec):
    """Operational-space control, the simplified acceleration-based law of Nakanishi et al. (IJRR 2008).

    xdd_r = p_d'' - K_d e-dot - K_p e, qdd_r = J_hat# (xdd_r - J_hat-dot qd) + (I - J_hat# J_hat) xi,
    xi = -K_dn qd - k_A grad A, v = M_hat qdd_r + C_hat qd + G_hat (control/osc.py), with J_hat from
    X_hat and M_hat, C_hat, G_hat from Y_hat: the estimated model the TSM controller gets. The gains'
    defaults come from experiments/tuning_osc.yaml (docs/interpretation.md).
    """

    kind: Literal["osc"] = "osc"
    K_p: float = field(30000.0, gt=0, description="task stiffness K_p (isotropic)", unit="1/s^2")
    K_d: float = field(100.0, gt=0, description="task damping K_d (isotropic)", unit="1/s")
    K_dn: float = field(20.0, ge=0, description="null-space joint damping K_dn", unit="1/s",
                        unit_when={"null_space": {"torque": "N m s/rad"}})
    k_A: float = field(2000.0, ge=0, description="null-space gain k_A on grad A of (2.9)", unit="rad^2/s^2",
                       unit_when={"null_space": {"torque": "N m rad"}})
    null_space: Literal["acceleration", "torque"] = Field(
        "acceleration",
        description="xi enters through M_hat as a joint acceleration (Nakanishi et al.'s law), "
        "or is added to the torque without M_hat",
    )
    pseudo_inverse: Literal["exact", "damped"] = Field(
        "exact", description="J_hat# = J_hat^T (J_hat J_hat^T)^-1 (exact), or J_hat^T (J_hat J_hat^T + mu^2 I)^-1"
    )
    mu: float = field(0.01, gt=0, description="damping mu of the damped pseudo-inverse (pseudo_inverse damped)",
                      unit="m")
    velocities: Literal["exact", "differentiator"] = Field(
        "exact", description="qd and e-dot measured exactly, or estimated by (3.27)-(3.28) from q and e (as the TSM)"
    )
    differentiator: Differentiator = Differentiator()


# mu2 = mu^2 of the damped pseudo-inverse (0: exact); Y_hat (9,) the regressor parameters of M_hat, C_hat, G_hat.
Osc = namedtuple("Osc", ["Kp", "Kd", "Kdn", "kA", "torque_null", "mu2", "Y_hat"])  # torque_null: bool


def record(cfg: Any, model: Any) -> Osc:
    """The Osc record of ``cfg.controller``."""
    ctl = cfg.controller
    return Osc(Kp=float(ctl.K_p), Kd=float(ctl.K_d), Kdn=float(ctl.K_dn), kA=float(ctl.k_A),
               torque_null=ctl.null_space == "torque",
               mu2=float(ctl.mu) ** 2 if ctl.pseudo_inverse == "damped" else 0.0, Y_hat=estimated_regressor(cfg, model))


def needs(ctl: OSCController) -> Needs:
    """The task-space sensor's e^e; it records the e^e and e^e-dot it used."""
    return Needs(task_sensor=True, nt=2, ns=2, n_state=0)


def _serial_law():
    from ..control.osc import serial_step

    return serial_step


def _law():
    from ..control.osc import step

    return step


DECLARATION = Declaration(
    schema=OSCController,
    record=record,
    law=_law,
    serial_law=_serial_law,
    needs=needs,
    name=named_by_kind("osc"),
    naming={"controller.velocities": "exact"},
    colors={"osc": OKABE_ITO["sky_blue"]},
    added_fields={  # issue 11, with its tuned defaults (experiments/tuning_osc.yaml)
        "controller[osc].kind": "osc",
        "controller[osc].K_p": 30000.0,
        "controller[osc].K_d": 100.0,
        "controller[osc].K_dn": 20.0,
        "controller[osc].k_A": 2000.0,
        "controller[osc].null_space": "acceleration",
        "controller[osc].pseudo_inverse": "exact",
        "controller[osc].mu": 0.01,
        "controller[osc].velocities": "exact",
        **differentiator_fields("osc", added_after_v1=True),
    },
)
