"""What a controller declares (``Declaration``), and the pieces its declaration may share with others.

Pure declarations: pydantic and the standard library, never numba, so the report, the store and ``tsm --help``
read a controller's label and colour without compiling anything (``tests/test_imports.py``). The compiled law is
reached through the declaration's ``law`` hook, which imports the core when it is called.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

from pydantic import Field

from ..config.spec import Spec
from ..config.units import field as unit_field

# Okabe & Ito (2008), "Color Universal Design": distinguishable under the common colour-vision deficiencies.
OKABE_ITO = {
    "black": "#000000", "orange": "#E69F00", "sky_blue": "#56B4E9", "bluish_green": "#009E73",
    "yellow": "#F0E442", "blue": "#0072B2", "vermillion": "#D55E00", "reddish_purple": "#CC79A7",
}
GREY = "#666666"  # for a line where Okabe & Ito's yellow is too light on white
BROWN = "#8C564B"  # matplotlib's tab10 brown: a controller's own colour once Okabe & Ito's are taken


class Differentiator(Spec):
    """Levant differentiators (3.27)-(3.28), Section 4 values."""

    lambda0_q: float = unit_field(1.1, gt=0, description="lambda-hat_0^q", unit="1")
    lambda1_q: float = unit_field(1.4, gt=0, description="lambda-hat_1^q", unit="1")
    lambda0_e: float = unit_field(1.1, gt=0, description="lambda-hat_0^e", unit="1")
    lambda1_e: float = unit_field(1.4, gt=0, description="lambda-hat_1^e", unit="1")
    init: Literal["exact", "zero"] = Field(
        "exact", description="exact: y0 = q(0), y1 = qd(0), z0 = e(0), z1 = e-dot(0) (Section 4); zero: y1 = z1 = 0"
    )
    positions: Literal["auto", "measured", "estimated"] = Field(
        "auto",
        description="positions fed to the controller: the raw measurements, the estimates y0, z0, "
        "or auto = estimates when there is measurement noise (docs/interpretation.md)",
    )
    discretization: Literal["explicit_euler", "semi_implicit", "implicit", "eigenvalue"] = Field(
        "explicit_euler",
        description="time discretisation over a control period: explicit Euler (default), semi-implicit or "
        "implicit Euler with the set-valued sign (Mojallizadeh, Brogliato & Acary 2021), or the eigenvalue-based "
        "scheme (Koch & Reichhartinger; Andritsch et al. 2021); docs/interpretation.md",
    )


# The Differentiator section as schema version 1 dumped it (Section 4), before ``discretization`` (issue 12).
DIFFERENTIATOR_V1 = {"lambda0_q": 1.1, "lambda1_q": 1.4, "lambda0_e": 1.1, "lambda1_e": 1.4, "init": "exact",
                     "positions": "auto"}


def differentiator_fields(kind: str, *, added_after_v1: bool) -> dict[str, Any]:
    """The identity's added-field entries (``config.identity``) of the ``differentiator`` section of a kind.

    A kind of schema version 1 (tsm, zergeroglu) added only ``discretization`` (issue 12); a kind added later
    added the whole section at its version-1 defaults, then ``discretization``.
    """
    prefix = f"controller[{kind}].differentiator"
    out: dict[str, Any] = {}
    if added_after_v1:
        out[prefix] = dict(DIFFERENTIATOR_V1)
        out.update({f"{prefix}.{name}": value for name, value in DIFFERENTIATOR_V1.items()})
    out[f"{prefix}.discretization"] = "explicit_euler"
    return out


class Needs(NamedTuple):
    """What a controller's law senses and needs in one run (the loop and the continuous reference read it).

    task_sensor: it reads e = f(q, X) - p_d from the task-space sensor (and, with velocities: differentiator,
    differentiates it); otherwise it computes its own error from q and the sensor is read only to record e.
    nt: the task dimension of the e it sees and of the e_hat recorded (2: e^e; 3: (e^e, e^a)).
    ns: the columns of its recorded ``s`` (the sliding variable, r, or the e-dot it used).
    n_state: the dimension of its internal state (the integral of (3.10)); its law returns the state's rate,
    which the loop integrates by forward Euler over the control period and the reference continuously.
    """

    task_sensor: bool
    nt: int
    ns: int
    n_state: int


@dataclass(frozen=True)
class Declaration:
    """One controller kind, declared in one place (docs/architecture.md, "Adding a controller").

    - ``schema``: its pydantic model, with ``kind: Literal[...]`` (its branch of the ``controller:`` union); a
      schema may have ``velocities`` and ``differentiator`` (``Differentiator``) to use the Levant differentiators;
    - ``record(cfg, model)``: its parameter record (a namedtuple of floats, bools and tuples) from the RunConfig
      and the run's ``model.records.Model``;
    - ``law()``: the hook that imports and returns its compiled law (a ``model.jit.kernel``), called as
      ``law(trig, seen, pt, state, model, bounds, record, scratch) -> (v, state rate, e_hat, s)``
      (``sim.loop``);
    - ``needs(section)``: what the law senses and needs (``Needs``) for its ``controller:`` section;
    - ``name(values)``: its label (the paper's equation numbers, or its kind) and the ``controller:`` section
      that label states, from the index columns ``naming`` (column -> value of a row that lacks it);
    - ``colors``: label -> colour of its labels in every figure, its main label first;
    - ``added_fields``: its fields added after schema version 1, with the default they had then
      (``config.identity``: they are hashed only off that default, so run ids stay stable);
    - ``serial_law()``: the hook that returns its step on the generic serial core, ``step(run, work, pt)``
      writing v, the state rate w and the shown s into ``work`` (``sim.serial_loop``); None where it runs on the
      paper's arm only.
    """

    schema: type[Spec]
    record: Callable[[Any, Any], tuple]
    law: Callable[[], Any]
    needs: Callable[[Any], Needs]
    name: Callable[[Mapping[str, Any]], tuple[str, dict[str, Any]]]
    naming: Mapping[str, Any]
    colors: Mapping[str, str]
    added_fields: Mapping[str, Any] = field(default_factory=dict)
    serial_law: Callable[[], Any] | None = None

    @property
    def kind(self) -> str:
        """The schema's ``kind`` literal."""
        return self.schema.model_fields["kind"].default


def named_by_kind(kind: str) -> Callable[[Mapping[str, Any]], tuple[str, dict[str, Any]]]:
    """``name`` of a controller outside the paper: its kind, and "with (3.27)-(3.28)" on the differentiators."""

    def name(values: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
        velocities = str(values.get("controller.velocities", "exact"))
        label = kind if velocities == "exact" else f"{kind} with (3.27)-(3.28)"
        return label, {"kind": kind, "velocities": velocities}

    return name


def estimated_regressor(cfg: Any, model: Any) -> tuple[float, ...]:
    """Y_hat_1..Y_hat_9 of M_hat, C_hat, G_hat: ``uncertainty.Y_hat`` (its first nine), else the true Y."""
    Y_hat = cfg.uncertainty.Y_hat
    return model.Y if Y_hat is None else tuple(float(y) for y in Y_hat[:9])
