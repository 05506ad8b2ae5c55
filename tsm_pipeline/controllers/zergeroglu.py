"""The robust baseline of Zergeroglu et al. / Ozbay et al., Eq. (4.5): its schema, record, needs, label, colour.

The compiled law is ``control.zergeroglu.step`` (``serial_step`` on the generic serial core).
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import Field

from .. import paper
from ..config.spec import Spec
from ..config.units import field
from .base import OKABE_ITO, Declaration, Differentiator, Needs, differentiator_fields


class ZergerogluController(Spec):
    """Robust baseline of Zergeroglu et al. / Ozbay et al., Eq. (4.5), with Section 4 gains."""

    kind: Literal["zergeroglu"] = "zergeroglu"
    K: float = field(245.0, gt=0, description="gain K", unit="N m s/rad")
    alpha: float = field(374.5, gt=0, description="gain alpha of the reference velocity", unit="1/s")
    k_null: float = field(10.0, ge=0, description="null-space gain (the printed 10)", unit="1/s")
    Delta: float = field(10.0, gt=0, description="robust term bound Delta of v_R", unit="N m")
    epsilon_R: float = field(
        0.01, gt=0, description="epsilon of the robust term v_R of (4.5); not the TSM's boundary layer epsilon",
        unit="N m",
    )
    robust_term: Literal["smooth", "implicit"] = Field(
        "smooth",
        description="robust term v_R: r Delta^2 / (||r|| Delta + epsilon_R) (4.5), or implicit: the implicit Euler "
        "step of Delta Sgn(r), Delta r / max(||r||, h Lambda_max Delta) (Acary & Brogliato 2010)",
    )
    r_sign: Literal["desired_minus_actual", "as_printed"] = Field(
        "desired_minus_actual", description="r = qd_r - qd (Zergeroglu et al., default) or r = qd - qd_r (as printed)"
    )
    null_space_sign: Literal["descend", "as_printed"] = Field(
        "descend", description="null-space term descends A (default) or climbs it (as printed)"
    )
    kinematics: Literal["exact", "estimated"] = Field(
        "exact", description="link lengths of j: the true X (the paper: (4.5) needs X) or X_hat"
    )
    velocities: Literal["exact", "differentiator"] = Field(
        "exact", description="qd measured exactly or estimated by (3.27) from q"
    )
    differentiator: Differentiator = Differentiator()




Zerg = namedtuple(
    "Zerg",
    [
        "K", "alpha", "k_null", "Delta", "eps_R",
        "r_sign",  # +1: r = qd_r - qd (default); -1: as printed
        "null_sign",  # -1: null-space term descends A (default); +1: as printed
        "implicit",  # bool: implicit Euler robust term, v_R = Delta r / max(||r||, h b_R Delta)
        "hb",  # control period times b_R = Lambda_max [s kg^-1 m^-2]
        "Y_hat",  # (11,) best-guess (Y1..Y9, d0, d1)
        "X_model",  # (3,) link lengths the controller uses
    ],
)


def record(cfg: Any, model: Any) -> Zerg:
    """The Zerg record of ``cfg.controller``: Y_hat is ``uncertainty.Y_hat``, else the true (Y, d0, d1)."""
    ctl = cfg.controller
    Y_hat = cfg.uncertainty.Y_hat
    if Y_hat is None:
        Y_hat = (*model.Y, model.d[0], model.d[1])
    return Zerg(
        K=float(ctl.K), alpha=float(ctl.alpha), k_null=float(ctl.k_null), Delta=float(ctl.Delta),
        eps_R=float(ctl.epsilon_R),
        r_sign=1.0 if ctl.r_sign == "desired_minus_actual" else -1.0,
        null_sign=-1.0 if ctl.null_space_sign == "descend" else 1.0,
        implicit=ctl.robust_term == "implicit",
        hb=float(cfg.simulation.control_period * cfg.uncertainty.bounds.Lambda_max),
        Y_hat=tuple(float(y) for y in Y_hat),
        X_model=model.X if ctl.kinematics == "exact" else model.X_hat,
    )


def needs(ctl: ZergerogluController) -> Needs:
    """No task-space sensor: (4.5) computes e^e from q and its kinematics; it records e^e and r (3 joints)."""
    return Needs(task_sensor=False, nt=2, ns=3, n_state=0)


def name(values: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """(4.5), or "(4.5) with (3.27)" on the q differentiator, and the section that states it."""
    velocities = str(values["controller.velocities"])
    label = paper.C45.label if velocities == "exact" else f"{paper.C45.label} with (3.27)"
    return label, {"kind": "zergeroglu", "velocities": velocities}


def _law():
    from ..control.zergeroglu import step

    return step


def _serial_law():
    from ..control.zergeroglu import serial_step

    return serial_step


DECLARATION = Declaration(
    schema=ZergerogluController,
    record=record,
    law=_law,
    serial_law=_serial_law,
    needs=needs,
    name=name,
    naming={"controller.velocities": "exact"},
    colors={paper.C45.label: OKABE_ITO["reddish_purple"]},
    added_fields={**differentiator_fields("zergeroglu", added_after_v1=False),
                  "controller[zergeroglu].robust_term": "smooth"},
)
