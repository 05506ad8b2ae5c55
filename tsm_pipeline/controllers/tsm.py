"""The paper's terminal-sliding-mode controller, Section 3: its schema, record, needs, label and colours.

The compiled law is ``control.tsm.step`` (Eqs (3.10)-(3.13), (3.23), (3.25)-(3.26)); the differentiators'
variant (3.29)-(3.30) is this controller with ``velocities: differentiator``.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Mapping
from fractions import Fraction
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, field_validator

from .. import paper
from ..config.spec import Spec
from ..config.units import field
from .base import BROWN, OKABE_ITO, Declaration, Differentiator, Needs, differentiator_fields


def _parse_ratio(text: str) -> Fraction:
    a, _, b = str(text).partition("/")
    return Fraction(int(a), int(b or 1))


class TSMController(Spec):
    """Terminal sliding mode with estimated transpose Jacobian, Eqs (3.10)-(3.30).

    Paper variants: (3.12)-(3.13) = defaults; (3.13),(3.23) = switching boundary_layer;
    (3.25)-(3.26) = objective false; (3.29)-(3.30) = boundary_layer + velocities differentiator.
    """

    kind: Literal["tsm"] = "tsm"
    objective: bool = Field(True, description="track the extended task (e^e, e^a) with A; false: e^e only, (3.25)")
    switching: Literal["unit_vector", "boundary_layer", "implicit"] = Field(
        "unit_vector",
        description="s/||s|| everywhere (3.12), s/epsilon inside ||s|| < epsilon (3.23), or implicit: the implicit "
        "Euler step of (3.12) (Acary & Brogliato 2010), the layer of (3.23) with epsilon_k = h b (c/a)(V + W + c')",
    )
    epsilon: float = field(0.1, gt=0, description="boundary-layer width of (3.23), in units of s", unit="m/s")
    b_nominal: Annotated[float, Field(gt=0)] | Literal["a", "model"] = field(
        "model",
        description="nominal gain b of the s-dynamics (input matrix b I) used by switching: implicit: 'model' = "
        "lambda_max(J_hat M_hat^-1 J_hat^T) at q(0) times (d+1)^(d+1)/d^d for a delay of d periods (default), "
        "'a' = the bound a of (3.3), or a number; docs/servo.md",
        unit="1/(kg m^2)",
    )
    velocities: Literal["exact", "differentiator"] = Field(
        "exact", description="qd and e-dot measured exactly, or estimated by (3.27)-(3.28) from q and e"
    )
    differentiator: Differentiator = Differentiator()
    norms: Literal["paper", "true_norms"] = Field(
        "paper",
        description="W of (3.9) from the constants c3..c6 (paper), or from ||J_hat||_F and ||dJ_hat/dq||_F "
        "evaluated online with the estimated kinematics",
    )
    c: float = field(1.46, gt=1, description="gain c > 1/(1 - delta), Theorem 1 (c = c_e)", unit="1")
    c_prime: float = field(0.5, gt=0, description="gain c' > 0 (c' = c'_e), added to V of (3.12)", unit="m/s^2")
    lambda_0: float = field(51.0, gt=0, description="lambda_0 of (3.10) (scalar diagonal)", unit="1/s^2 m^(1-alpha1)")
    lambda_1: float = field(46.0, gt=0, description="lambda_1 of (3.10) (scalar diagonal)",
                            unit="m^(1-alpha2) s^(alpha2-2)")
    alpha_1: str = field("3/5", description="alpha_1 = a/b with a, b positive odd integers, a < b < 2a", unit="1")

    @field_validator("alpha_1", mode="before")
    @classmethod
    def _odd_ratio(cls, value: object) -> str:
        text = str(value).replace(" ", "")
        try:
            a, _, b = text.partition("/")
            num, den = int(a), int(b)
        except ValueError:
            raise ValueError(f"alpha_1 must be written a/b with integers a and b, got {value!r}") from None
        if num <= 0 or den <= 0 or num % 2 == 0 or den % 2 == 0:
            raise ValueError(f"alpha_1 = {text}: a and b must be positive odd integers (3.10)")
        if not num < den < 2 * num:
            raise ValueError(f"alpha_1 = {text}: needs a < b < 2a, i.e. 1/2 < alpha_1 < 1 (3.10)")
        return f"{num}/{den}"

    @property
    def alpha1(self) -> float:
        """alpha_1 as a float."""
        return float(_parse_ratio(self.alpha_1))

    @property
    def alpha2(self) -> float:
        """alpha_2 = 2 alpha_1 / (1 + alpha_1), Eq. (3.10)."""
        a1 = _parse_ratio(self.alpha_1)
        return float(2 * a1 / (1 + a1))



Tsm = namedtuple(
    "Tsm",
    [
        "with_objective",  # bool
        "boundary_layer",  # bool: (3.23) instead of (3.12)
        "epsilon",  # boundary-layer width
        "true_norms",  # bool: W from online ||J_hat||_F, ||dJ_hat/dq||_F instead of c3..c6
        "implicit",  # bool: implicit Euler switching, the layer of (3.23) with epsilon_k = h b g_k
        "hb",  # control period times the nominal input gain b [s]
        "c", "c_prime", "lambda0", "lambda1", "alpha1", "alpha2",
    ],
)


def nominal_input_gain(cfg: Any, m: Any) -> float:
    """The nominal b of the TSM's implicit switching (``controller.b_nominal``), Eqs (3.3), (3.23); docs/servo.md.

    Inside the layer of (3.23) with epsilon_k = h b g_k the law is u_k = -s_k / (h b), so a direction
    of J M^-1 J_hat^T with eigenvalue lambda follows s_(k+1) = s_k - (lambda / b) s_(k-d) + O(h) for
    a computation delay of d control periods (``hardware.delay``). That recursion converges without
    oscillating (the dominant roots of z^(d+1) - z^d + g real and positive) iff
    g = lambda / b <= d^d / (d+1)^(d+1) (1 for d = 0: dead-beat at g = 1; 1/4 for d = 1); for d = 0 it
    oscillates but converges up to g < 2 (the overshoot where lambda > b) and diverges beyond
    (lambda > 2b), which is chattering.

    - ``model`` (default): b = lambda_max (d+1)^(d+1) / d^d, with lambda_max the largest eigenvalue
      of the symmetric part of J_hat M_hat^-1 J_hat^T at q(0), from the estimated kinematics X_hat
      and the best-guess M_hat (``uncertainty.Y_hat``, else the nominal Y): no direction overshoots.
    - ``a``: the bound a of (3.3) (oscillates where lambda > a, chatters where lambda > 2a).
    - a number: itself.

    A larger b widens the layer (epsilon_k grows with b) and slows the slow directions
    (g = lambda_min / b): the error grows about linearly in b. ``m`` is the run's ``model.records.Model``.
    """
    from ..model.dynamics import mass_matrix  # the core, only when a run is compiled
    from ..model.kinematics import extended_kinematics, link_trig

    ctl = cfg.controller
    if ctl.b_nominal == "a":
        return float(cfg.uncertainty.bounds.a)
    if ctl.b_nominal != "model":
        return float(ctl.b_nominal)
    Y_hat = cfg.uncertainty.Y_hat
    Y = np.array(Y_hat[:9] if Y_hat is not None else m.Y, float)
    _, J_hat = extended_kinematics(link_trig(m.q_init), m.q_init, m.X_hat, m.objective, ctl.objective)
    J_hat = np.array(J_hat)[: 3 if ctl.objective else 2]
    G = J_hat @ np.linalg.solve(mass_matrix(np.array(m.q_init), Y), J_hat.T)
    d = cfg.hardware.delay
    return float(np.linalg.eigvalsh(0.5 * (G + G.T)).max()) * (d + 1) ** (d + 1) / d**d


def record(cfg: Any, model: Any) -> Tsm:
    """The Tsm record of ``cfg.controller``."""
    ctl = cfg.controller
    implicit = ctl.switching == "implicit"
    return Tsm(
        with_objective=bool(ctl.objective), boundary_layer=ctl.switching == "boundary_layer",
        epsilon=float(ctl.epsilon), true_norms=ctl.norms == "true_norms", implicit=implicit,
        hb=float(cfg.simulation.control_period) * nominal_input_gain(cfg, model) if implicit else 0.0,
        c=float(ctl.c), c_prime=float(ctl.c_prime), lambda0=float(ctl.lambda_0), lambda1=float(ctl.lambda_1),
        alpha1=float(ctl.alpha1), alpha2=float(ctl.alpha2),
    )


def needs(ctl: TSMController) -> Needs:
    """The task-space sensor, the task (e^e, e^a) with A or e^e without, s of that dimension and its integral."""
    nt = 3 if ctl.objective else 2
    return Needs(task_sensor=True, nt=nt, ns=nt, n_state=nt)


C325_LAYER = f"{paper.C325.label} with (3.23)"  # (3.25)-(3.26) with the boundary layer of (3.23)


def name(values: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """The paper's equation numbers of a TSM controller (README's table, inverted) and the section they state.

    The name follows from three fields; the section holds exactly what the name says (a boundary layer for any
    switching but the unit vector, so the implicit switching is the layer of (3.23) with epsilon_k), and
    ``report.runs.case_labels`` adds to the name every other setting in which a controller differs from it.
    """
    objective = bool(values["controller.objective"])
    velocities = str(values["controller.velocities"])
    exact = velocities == "exact"
    layer = str(values["controller.switching"]) != "unit_vector"
    section = {"kind": "tsm", "objective": objective, "switching": "boundary_layer" if layer else "unit_vector"}
    if not objective:  # (3.25)-(3.26) names no velocity option: a differentiator is added to the name
        return (C325_LAYER if layer else paper.C325.label), section
    section["velocities"] = velocities
    if not layer:
        return (paper.C312.label if exact else f"{paper.C312.label} with (3.27)-(3.28)"), section
    return (paper.C323.label if exact else paper.C329.label), section


def _serial_law():
    from ..control.tsm_serial import serial_step

    return serial_step


def _law():
    from ..control.tsm import step

    return step


DECLARATION = Declaration(
    schema=TSMController,
    record=record,
    law=_law,
    serial_law=_serial_law,
    needs=needs,
    name=name,
    naming={"controller.objective": True, "controller.switching": "unit_vector", "controller.velocities": "exact"},
    colors={paper.C312.label: OKABE_ITO["blue"], paper.C325.label: OKABE_ITO["vermillion"],
            C325_LAYER: BROWN,  # its own: it runs beside (3.25)-(3.26) and the baselines (planar_arms)
            paper.C323.label: OKABE_ITO["bluish_green"], paper.C329.label: OKABE_ITO["orange"]},
    added_fields={**differentiator_fields("tsm", added_after_v1=False), "controller[tsm].b_nominal": "model"},
)
