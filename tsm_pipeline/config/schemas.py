"""Pydantic schemas of one run. The defaults are exactly the paper's Section 4 setting.

Every open choice of the paper is a field with the default of docs/interpretation.md. All models are frozen and
forbid unknown keys; variants are discriminated unions on ``kind``. Units are in the field
descriptions. ``RunConfig()`` is the paper's first controller, Eqs (3.12)-(3.13), on the circle (4.6).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, field_validator, model_validator
from pydantic.fields import FieldInfo

from .. import paper
from ..controllers.registry import controller_union, watch
from ..controllers.tsm import TSMController
from .series import SERIES_NAMES
from .spec import Pos, Spec, Vec2, Vec3, kind_of
from .units import DJ_UNIT, J_UNIT, JMJ_UNIT, Y_UNITS, field
from .urdf import PACKAGED, Description, Joint, describe, packaged_files, require_pinocchio

SCHEMA_VERSION = 1

# --- robot -----------------------------------------------------------------------------------


class RegressorDynamics(Spec):
    """M and G through the paper's parameters Y_1..Y_9, Eqs (4.2), (4.4)."""

    kind: Literal["regressor"] = "regressor"
    Y: tuple[float, float, float, float, float, float, float, float, float] = field(
        (7.7, 2.4, 0.4, 2.6, 1.3, 1.2, 128.0, 64.0, 16.0),
        description="Y_1..Y_9 (Section 4 nominal values)", unit=Y_UNITS,
    )


class PhysicalDynamics(Spec):
    """M and G of a planar 3R arm in a vertical plane from physical link parameters."""

    kind: Literal["physical"] = "physical"
    masses: tuple[Pos, Pos, Pos] = field(description="link masses m_i", unit="kg")
    com: Vec3 = field(description="distance from joint i to the centre of mass of link i", unit="m")
    inertias: tuple[Annotated[float, Field(ge=0)], ...] = field(
        description="link inertias about the centre of mass, normal to the plane", unit="kg m^2"
    )
    gravity: float = field(9.81, ge=0, description="gravitational acceleration along -y", unit="m/s^2")


class Friction(Spec):
    """True friction and disturbance D of Eq. (2.3)."""

    d0: float = field(2.0, ge=0, description="position stiffness at velocity reversal", unit="N m/rad")
    d1: float = field(2.0, ge=0, description="viscous coefficient", unit="N m s/rad")
    d2: float = field(5.0, ge=0, description="Coulomb coefficient", unit="N m")
    d3: float = field(2.0, ge=0, description="Stribeck coefficient", unit="N m")
    d4: float = field(0.2, ge=0, description="Stribeck velocity constant", unit="s^2/rad^2")


class PaperArm(Spec):
    """The planar 3R arm of Fig. 1, the default robot: true kinematics, dynamics (4.2)-(4.4) and initial state.

    Its kernels are the closed form of the paper's model (``model.kinematics``, ``model.dynamics``).
    """

    kind: Literal["paper"] = "paper"
    X: tuple[Pos, ...] = field((0.4, 0.36, 0.3), description="true link lengths X", unit="m")
    dynamics: Annotated[
        Annotated[RegressorDynamics, Tag("regressor")] | Annotated[PhysicalDynamics, Tag("physical")],
        kind_of("regressor"),
    ] = RegressorDynamics()
    q0: tuple[float, ...] = field((-math.pi / 2, math.pi / 2, 0.0), description="initial joint positions q(0)",
                                  unit="rad")
    qd0: tuple[float, ...] = field((0.0, 0.0, 0.0), description="initial joint velocities", unit="rad/s")

    @property
    def n(self) -> int:
        """The number of joints: 3."""
        return 3

    @property
    def q_init(self) -> tuple[float, ...]:
        """q(0) [rad]."""
        return self.q0

    @property
    def qd_init(self) -> tuple[float, ...]:
        """qd(0) [rad/s]."""
        return self.qd0

    @model_validator(mode="after")
    def _three_joints(self) -> PaperArm:
        for name in ("X", "q0", "qd0"):
            if len(getattr(self, name)) != 3:
                raise ValueError(
                    f"robot.{name} has {len(getattr(self, name))} entries; the dynamics (4.2)-(4.4) "
                    "are those of a planar 3R arm, so it needs 3 (robot: {kind: planar, links: [...]} takes n links)"
                )
        if isinstance(self.dynamics, PhysicalDynamics) and len(self.dynamics.inertias) != 3:
            raise ValueError("robot.dynamics.inertias needs 3 entries, one per link")
        return self


class PlanarLink(Spec):
    """One link of a planar arm, from its joint to the next joint (or the end effector)."""

    length: Pos = field(description="link length", unit="m")
    mass: Pos = field(description="link mass", unit="kg")
    com: float = field(ge=0, description="distance from the link's joint to its centre of mass, along the link",
                       unit="m")
    inertia: float = field(ge=0, description="inertia about the centre of mass, normal to the plane", unit="kg m^2")
    friction: Friction | None = Field(None, description="true friction and disturbance D of Eq. (2.3) at this "
                                      "link's joint; null: uncertainty.friction, as at every joint of the paper's arm")


class PlanarArm(Spec):
    """A planar arm of n >= 2 revolute joints in a vertical plane (gravity along -y), links from base to tip.

    Its kernels are the generic serial core (``model.serial``). With the three links of the paper's arm and the
    same ``uncertainty`` it is the paper's arm with ``dynamics: {kind: physical, ...}`` of those parameters.
    """

    kind: Literal["planar"] = "planar"
    links: tuple[PlanarLink, ...] = Field(description="the links, from base to tip (n >= 2)")
    gravity: float = field(9.81, ge=0, description="gravitational acceleration along -y", unit="m/s^2")
    q0: tuple[float, ...] | None = field(None, description="initial joint positions q(0); null: (-pi/2, pi/2, 0, "
                                         "..., 0)", unit="rad")
    qd0: tuple[float, ...] | None = field(None, description="initial joint velocities; null: zero", unit="rad/s")

    @property
    def n(self) -> int:
        """The number of joints."""
        return len(self.links)

    @property
    def X(self) -> tuple[float, ...]:
        """The link lengths [m], as the paper's X."""
        return tuple(link.length for link in self.links)

    @property
    def q_init(self) -> tuple[float, ...]:
        """q(0) [rad]: ``q0``, or (-pi/2, pi/2, 0, ..., 0)."""
        return self.q0 if self.q0 is not None else (-math.pi / 2, math.pi / 2) + (0.0,) * (self.n - 2)

    @property
    def qd_init(self) -> tuple[float, ...]:
        """qd(0) [rad/s]: ``qd0``, or zero."""
        return self.qd0 if self.qd0 is not None else (0.0,) * self.n

    @model_validator(mode="after")
    def _n_joints(self) -> PlanarArm:
        if len(self.links) < 2:
            raise ValueError(f"robot.links has {len(self.links)} link(s); a planar arm needs n >= 2 (the task is the "
                             "end-effector position, m = 2, and the paper's law needs a redundant arm: n >= 3)")
        for name in ("q0", "qd0"):
            value = getattr(self, name)
            if value is not None and len(value) != self.n:
                raise ValueError(f"robot.{name} has {len(value)} entries; this arm has n = {self.n} joints "
                                 f"(robot.links), so it needs {self.n}")
        return self


class UrdfArm(Spec):
    """A serial arm of revolute joints from a URDF: a packaged model by name or a file, with joints locked.

    Read at validation by ``config.urdf`` (the standard library: joints, limits, frames, the SRDF's postures); its
    chain is exported by Pinocchio at compile time only (``sim.urdf_chain``), onto the generic serial core. Needs
    the optional extra [robots] (Pinocchio, example-robot-data): ``pip install 'tsm-pipeline[robots]'``.
    """

    kind: Literal["urdf"] = "urdf"
    model: Literal[tuple(PACKAGED)] | None = Field(  # type: ignore[valid-type]
        None, description="a packaged model by name: panda (the Franka Emika Panda of example-robot-data, "
        "its two finger joints locked: 7 revolute joints); give model or path")
    path: str | None = Field(None, description="a URDF file (absolute, or relative to the working directory); give "
                             "model or path")
    srdf: str | None = Field(None, description="an SRDF file whose group states name postures (robot.posture); a "
                             "packaged model reads its package's")
    lock: tuple[str, ...] | None = Field(None, description="joints fixed at the posture (their value there, else "
                                         "0), by name; null: a packaged model's default (panda: panda_finger_joint1, "
                                         "panda_finger_joint2), none for a file. What is left must be a chain of "
                                         "revolute joints")
    ee_frame: str | None = Field(None, description="the end-effector frame (a link or joint name) on the last "
                                 "moving link; null: a packaged model's (panda: panda_hand_tcp, the SRDF's end "
                                 "effector), else the SRDF's end effector, else the last moving joint's child link")
    posture: str | None = Field(None, description="the SRDF group state that gives q(0) and the locked joints' "
                                "positions; null: a packaged model's (panda: default), else ready or default if the "
                                "SRDF has it, else none (q(0) the middle of each joint's range, locked joints at 0)")
    q0: tuple[float, ...] | None = field(None, description="initial joint positions q(0), in the chain's order; "
                                         "null: the posture's", unit="rad")
    qd0: tuple[float, ...] | None = field(None, description="initial joint velocities; null: zero", unit="rad/s")
    friction: tuple[Friction | None, ...] | None = Field(
        None, description="true friction and disturbance D of Eq. (2.3) per joint, base to tip (an entry null: "
        "uncertainty.friction); null: uncertainty.friction at every joint, as on the paper's arm")

    # --- what the files say (config.urdf; cached per file) ---

    def description(self) -> Description:
        """The URDF's (and SRDF's) Description; MissingExtra if a packaged model's distribution is not installed."""
        if self.model is not None:
            return describe(*packaged_files(self.model))
        return describe(self.path, self.srdf)

    @property
    def locked(self) -> tuple[str, ...]:
        """The joints fixed: ``lock``, or the packaged model's default."""
        return self.lock if self.lock is not None else (PACKAGED[self.model].lock if self.model else ())

    @property
    def posture_name(self) -> str | None:
        """The SRDF group state of q(0): ``posture``, the packaged model's, ready or default (if the SRDF has it)."""
        if self.posture is not None or self.model is not None:
            return self.posture or PACKAGED[self.model].posture
        return next((p for p in ("ready", "default") if p in self.description().postures), None)

    @property
    def frame(self) -> str:
        """The end-effector frame: ``ee_frame``, the packaged model's, the SRDF's end effector or the last child."""
        if self.ee_frame is not None or self.model is not None:
            return self.ee_frame or PACKAGED[self.model].ee_frame
        desc = self.description()
        return desc.end_effector or self.joints()[-1].child

    def joints(self) -> tuple[Joint, ...]:
        """The moving joints left after ``lock``, base to tip: the chain's joints."""
        return tuple(j for j in self.description().moving() if j.name not in self.locked)

    @property
    def n(self) -> int:
        """The number of joints of the chain (moving, not locked)."""
        return len(self.joints())

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints())

    def posture_values(self) -> dict[str, float]:
        """{joint: value} of the posture (empty without one)."""
        name = self.posture_name
        return dict(self.description().postures[name]) if name is not None else {}

    @property
    def q_init(self) -> tuple[float, ...]:
        """q(0) [rad]: ``q0``, or the posture's values (0 for a joint it does not list, as Pinocchio reads it), or
        without a posture the middle of each joint's range."""
        if self.q0 is not None:
            return self.q0
        if self.posture_name is None:
            return tuple(0.5 * (j.lower + j.upper) for j in self.joints())
        values = self.posture_values()
        return tuple(values.get(j.name, 0.0) for j in self.joints())

    @property
    def qd_init(self) -> tuple[float, ...]:
        """qd(0) [rad/s]: ``qd0``, or zero."""
        return self.qd0 if self.qd0 is not None else (0.0,) * self.n

    def start_position(self) -> tuple[float, float, float]:
        """The end-effector frame's origin at q(0) in the base frame [m], the locked joints at the posture (else 0)
        (``config.urdf.Description.frame_position``)."""
        positions = {**self.posture_values(), **dict(zip(self.joint_names, self.q_init, strict=True))}
        return tuple(float(x) for x in self.description().frame_position(self.frame, positions))

    def default_trajectory(self) -> dict[str, Any]:
        """The trajectory of a URDF arm given none: the paper's circle (4.6), radius 0.15 m at 1 rad/s, lifted into
        the horizontal plane through the end effector's start position p_0 (``start_position``), centred 0.15 m
        beyond it along the base x axis, from phase pi: it starts at p_0 (e^e(0) = 0) and turns counter-clockwise
        seen from above (docs/interpretation.md, item 17)."""
        x, y, z = self.start_position()
        return {"kind": "circle3d", "center": [x + 0.15, y, z], "normal": [0.0, 0.0, 1.0], "radius": 0.15,
                "omega": 1.0, "phase": math.pi}

    @property
    def position_limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(lower, upper) position limits of the chain's joints from the URDF's <limit> [rad]."""
        joints = self.joints()
        return tuple(j.lower for j in joints), tuple(j.upper for j in joints)

    @property
    def velocity_limits(self) -> tuple[float, ...]:
        """The URDF's velocity limits of the chain's joints [rad/s]."""
        return tuple(j.velocity for j in self.joints())

    @property
    def torque_limits(self) -> tuple[float, ...]:
        """The URDF's effort limits of the chain's joints [N m] (``hardware.torque_limit: urdf``)."""
        return tuple(j.effort for j in self.joints())

    @model_validator(mode="after")
    def _files(self) -> UrdfArm:
        if (self.model is None) == (self.path is None):
            raise ValueError("robot: {kind: urdf} takes a packaged model (robot.model: panda) or a URDF file "
                             "(robot.path: FILE), exactly one of them")
        if self.model is not None and self.srdf is not None:
            raise ValueError("robot.srdf: a packaged model reads its package's SRDF; give srdf with robot.path")
        require_pinocchio()
        desc = self.description()
        moving = {j.name: j for j in desc.moving()}
        unknown = [name for name in self.locked if name not in moving]
        if unknown:
            raise ValueError(f"robot.lock names {unknown}, not moving joints of {desc.name}; its moving joints are "
                             f"{', '.join(moving)}")
        joints = self.joints()
        if len(joints) < 2:
            raise ValueError(f"robot.lock leaves {len(joints)} moving joint(s) of {desc.name}; an arm needs n >= 2")
        for j in joints:
            if j.type != "revolute":
                raise ValueError(f"robot: joint {j.name} of {desc.name} is {j.type}; the generic core has revolute "
                                 "joints with limits only: add it to robot.lock")
        for k, j in enumerate(joints):  # the moving joints above each must be the ones before it: a chain
            above = [a for a in desc.ancestors(j.child)[:-1] if a in moving and a not in self.locked]
            if above != [x.name for x in joints[:k]]:
                raise ValueError(f"robot: the joints left after robot.lock do not form a chain ({j.name} hangs below "
                                 f"{above or 'the root'}, not below {[x.name for x in joints[:k]] or 'the root'}): "
                                 "lock the joints of the other branches")
        if self.posture is not None and self.posture not in desc.postures:
            raise ValueError(f"robot.posture = {self.posture!r} is not a group state of the SRDF "
                             f"({', '.join(desc.postures) or 'none'})")
        frame = self.frame
        if frame not in desc.frames():
            raise ValueError(f"robot.ee_frame = {frame!r} is not a link or joint of {desc.name}")
        if joints[-1].name not in desc.ancestors(desc.link_of(frame)):
            raise ValueError(f"robot.ee_frame = {frame!r} does not move with the last joint of the chain "
                             f"({joints[-1].name}): name a frame at or beyond it")
        for name in ("q0", "qd0", "friction"):
            value = getattr(self, name)
            if value is not None and len(value) != self.n:
                raise ValueError(f"robot.{name} has {len(value)} entries; this arm has n = {self.n} joints "
                                 f"({', '.join(self.joint_names)}), so it needs {self.n}")
        lower, upper = self.position_limits
        for i, (lo, q, hi) in enumerate(zip(lower, self.q_init, upper, strict=True)):
            if not lo - 1e-9 <= q <= hi + 1e-9:
                origin = "robot.q0" if self.q0 is not None else f"the posture {self.posture_name!r}"
                raise ValueError(f"{origin} puts joint {joints[i].name} at {q:g} rad, outside its limits "
                                 f"[{lo:g}, {hi:g}] rad of the URDF")
        return self


# The robot: the paper's arm (default, no kind needed), a planar arm of any n, or an arm from a URDF.
Robot = Annotated[
    Annotated[PaperArm, Tag("paper")] | Annotated[PlanarArm, Tag("planar")] | Annotated[UrdfArm, Tag("urdf")],
    kind_of("paper"),
]


# --- uncertainty -----------------------------------------------------------------------------


class FrictionBounds(Spec):
    """The controller's estimates of the friction constants in alpha_0, Eq. (2.4)."""

    d0_upper: float = field(2.0, ge=0, description="upper estimate of d0", unit="N m/rad")
    d1_upper: float = field(2.0, ge=0, description="upper estimate of d1", unit="N m s/rad")
    d2_upper: float = field(7.0, ge=0, description="upper estimate of d2", unit="N m")
    d3_upper: float = field(3.0, ge=0, description="upper estimate of d3", unit="N m")
    d4_lower: float = field(
        0.0, ge=0, description="LOWER estimate of d4 (the paper's 'd4 bar = 0', docs/interpretation.md)",
        unit="s^2/rad^2",
    )


class ModelBounds(Spec):
    """Known bounds of Theorem 1: (2.13), (2.15), (3.3). Section 4 calls them rough and conservative."""

    a: float = field(0.2, gt=0, description="estimate of lambda_min(J_hat M^-1 J_hat^T), Eq. (3.3) (a = a_e)",
                     unit=JMJ_UNIT)
    Lambda_max: float = field(6.0, gt=0, description="bound on ||M^-1||_F, Eq. (2.13)", unit="1/(kg m^2)")
    c1: float = field(10.0, ge=0, description="||C qd|| <= c1 ||qd||^2, Eq. (2.13)", unit="kg m^2")
    c2: float = field(240.0, ge=0, description="||G|| <= c2, Eq. (2.13)", unit="N m")
    c3: float = field(0.07, ge=0, description="||J||_F <= c3 + c4 ||q - q_rest||, Eq. (2.15)", unit=J_UNIT)
    c4: float = field(0.0007, ge=0, description="see c3", unit=DJ_UNIT)  # [J] per rad
    c5: float = field(0.00022, ge=0, description="||dJ/dq||_F <= c5 + c6 ||q - q_rest||, Eq. (2.15)", unit=DJ_UNIT)
    c6: float = field(0.000022, ge=0, description="see c5", unit="m/rad^3 (e^e rows), 1/rad^4 (e^a row)")
    friction: FrictionBounds = FrictionBounds()


class ComputedBounds(Spec):
    """Theorem 1's bounds estimated from the true arm over the region the run visits (``sim.bounds_estimate``,
    docs/interpretation.md, "Theorem 1's bounds for a new arm"). ``computed`` for short.
    """

    kind: Literal["computed"] = "computed"
    margin: float = field(0.2, ge=0, description="half width of the box around each reference posture (q(0), the "
                          "approach, the A-optimal exact tracker) that the region adds, per joint", unit="rad")
    samples: int = field(8, ge=0, description="seeded uniform postures per reference box (and X_hat per box (2.6) "
                         "beside its corners)", unit="1")
    safety: float = field(1.1, ge=1, description="each estimated upper bound is multiplied by it, a divided by it",
                          unit="1")
    seed: int = Field(0, ge=0, description="seed of the sampled postures and X_hat")
    friction: FrictionBounds | Literal["computed"] = Field(
        "computed", description="alpha_0's terms (2.4): 'computed' from the true friction (2.3) per joint (max d0_i, "
        "max d1_i, ||d2||, ||d3||, min d4_i), or given as values")


def _bounds_kind(value: object) -> str:
    if isinstance(value, dict):
        return value.get("kind", "values")
    return getattr(value, "kind", "values")


# Theorem 1's bounds: given as values (the paper's printed ones by default; ModelBounds has no kind, so that every
# stored id reads as before) or ``computed`` (ComputedBounds).
BoundsSection = Annotated[
    Annotated[ModelBounds, Tag("values")] | Annotated[ComputedBounds, Tag("computed")],
    Discriminator(_bounds_kind),
]


class NoNoise(Spec):
    kind: Literal["none"] = "none"


class WienerNoise(Spec):
    """Experiment 3 as read in docs/interpretation.md: eta_{k+1} = eta_k + scale sqrt(t_k) sqrt(h) xi_k."""

    kind: Literal["wiener"] = "wiener"
    scale: float = field(1e-3, ge=0, description="the 1e-3 of d eta = 1e-3 sqrt(t) X(t) dt",
                         unit="rad/s (q), m/s (e^e)")


class LiteralNoise(Spec):
    """Experiment 3 as printed: eta_{k+1} = eta_k + scale sqrt(t_k) h xi_k (practically no noise)."""

    kind: Literal["literal"] = "literal"
    scale: float = field(1e-3, ge=0, description="the 1e-3 of d eta = 1e-3 sqrt(t) X(t) dt",
                         unit="rad/s^1.5 (q), m/s^1.5 (e^e)")


class WhiteNoise(Spec):
    """White Gaussian measurement noise, independent at each control step."""

    kind: Literal["white"] = "white"
    std: float = field(ge=0, description="standard deviation on each channel", unit="rad (q), m (e^e), 1/rad (e^a)")


Noise = Annotated[
    Annotated[NoNoise, Tag("none")]
    | Annotated[WienerNoise, Tag("wiener")]
    | Annotated[LiteralNoise, Tag("literal")]
    | Annotated[WhiteNoise, Tag("white")],
    kind_of("none"),
]


RelativeError = Annotated[float, Field(gt=-1)]


class InertialError(Spec):
    """The inertial estimate of a planar or URDF arm, the relative error of each link parameter, base to tip (one entry
    per link): link i's estimated mass is m_i (1 + mass[i]), its centre of mass c_i (1 + com[i]) (a planar link's
    distance from its joint; each coordinate in its joint's frame on a URDF arm), its rotational inertia about the
    centre of mass I_i (1 + inertia[i]) (positive definite as I_i is).

    The model-based controllers' M_hat, C_hat and G_hat are those of the estimated links (as the paper arm's come
    from ``uncertainty.Y_hat``); a parameter left out (null) is estimated exactly.
    """

    mass: tuple[RelativeError, ...] | None = field(None, description="relative error of each link's mass estimate, "
                                                   "one per link (> -1); null: exact", unit="1")
    com: tuple[RelativeError, ...] | None = field(None, description="relative error of each link's centre-of-mass "
                                                  "estimate (a planar link's distance from its joint; a URDF link's "
                                                  "three coordinates), one per link (> -1); null: exact", unit="1")
    inertia: tuple[RelativeError, ...] | None = field(None, description="relative error of each link's inertia "
                                                      "estimate, one per link (> -1); null: exact", unit="1")


class Uncertainty(Spec):
    """What the controllers do not know exactly: kinematics, dynamics, friction, measurements."""

    X_hat: tuple[Pos, ...] = field((0.5, 0.28, 0.35), description="estimated link lengths X_hat (Section 4)", unit="m")
    X_lower: tuple[Pos, ...] = field(
        (0.3, 0.25, 0.25), description="lower bounds X_l of Eq. (2.6) (not given by the paper)", unit="m"
    )
    X_upper: tuple[Pos, ...] = field(
        (0.55, 0.45, 0.4), description="upper bounds X_u of Eq. (2.6) (not given by the paper)", unit="m"
    )
    Y_hat: tuple[float, ...] | None = field(
        None,
        description="best guess (Y_1..Y_9, d0, d1) of the model-based controllers: (4.5) and the task-space baselines "
        "(Y_1..Y_9 only); null means exact (Y_hat = Y, as in experiment 2)",
        unit=(*Y_UNITS, "N m/rad", "N m s/rad"),
    )
    friction: Friction = Friction()
    bounds: BoundsSection = Field(
        ModelBounds(), description="Theorem 1's bounds: values (the paper's printed ones by default, on any arm) or "
        "their estimate for the arm: 'computed' or {kind: computed, margin, samples, safety, seed, friction}")
    noise: Noise = NoNoise()
    placement_offsets: tuple[float, ...] | None = field(
        None, description="the estimated kinematics of a URDF arm: each joint's placement in its parent's frame offset "
        "by (x, y, z), joint 1 first (3 n entries), in J_hat; null: exact (a URDF arm's default is zeros, so that "
        "sample: can draw them)", unit="m")
    inertial_error: InertialError | None = Field(
        None, description="a planar or URDF arm's inertial estimate for the model-based controllers (the baselines' "
        "M_hat, C_hat, G_hat and the M_hat of the TSM's nominal b): a relative error per link parameter; null: exact "
        "(the true links; a URDF arm's default is zeros, so that sample: can draw them). The paper's arm takes Y_hat "
        "instead")

    @field_validator("bounds", mode="before")
    @classmethod
    def _computed_short(cls, value: Any) -> Any:
        if isinstance(value, str):
            if value != "computed":
                raise ValueError(f"uncertainty.bounds = {value!r}: write 'computed', {{kind: computed, ...}} or the "
                                 "values {a, Lambda_max, c1, ..., c6, friction}")
            return {"kind": "computed"}
        return value

    @model_validator(mode="after")
    def _consistent(self) -> Uncertainty:
        if self.Y_hat is not None and len(self.Y_hat) != 11:
            raise ValueError(f"uncertainty.Y_hat needs 11 entries (Y_1..Y_9, d0, d1), got {len(self.Y_hat)}")
        for i, (lo, x, hi) in enumerate(zip(self.X_lower, self.X_hat, self.X_upper, strict=False)):  # n: _lengths
            if not lo <= x <= hi:
                raise ValueError(f"uncertainty.X_hat[{i}] = {x} lies outside [X_lower, X_upper] = [{lo}, {hi}] (2.6)")
        return self


# --- objective, differentiator, controllers ---------------------------------------------------


class Objective(Spec):
    """Objective A(q) = c_A/2 <q - q_rest, K_A (q - q_rest)> of Eq. (2.9) and the null-space row."""

    c_A: float = field(1.0, gt=0, description="c_A", unit="1/rad^2")
    K_A: tuple[Pos, ...] = field((0.05, 0.05, 0.05), description="diagonal of K_A", unit="1")
    q_rest: tuple[float, ...] | None = field(None, description="rest posture; null means q(0), as in Section 4",
                                             unit="rad")
    null_space: Literal["normalized", "unnormalized"] = Field(
        "normalized", description="N of (2.8): unit vector (default) or the plain cross product of the rows of j"
    )


# The controller section: one branch per registered controller (``controllers.registry``), tagged by its kind.
Controller = controller_union()


# --- trajectory, simulation, run -------------------------------------------------------------


_PHI = ("desired end-effector angle in the plane of a pose task (task: {kind: pose}); null: the arm's angle at q(0) "
        "(the position task has none: leave it null)")
_ORIENTATION = ("desired orientation R_0 of a pose task (task: {kind: pose}) as a rotation vector theta k (base "
                "frame); null: the end effector's at q(0) (the position task has none: leave it null)")


class Circle(Spec):
    """The paper's circle, Eq. (4.6): p_d = center + radius (cos(omega t + phase), sin(omega t + phase)); for a pose
    task the desired angle phi_d = phi (+ omega t if ``turning``)."""

    kind: Literal["circle"] = "circle"
    center: Vec2 = field((0.4, 0.4), description="centre", unit="m")
    radius: float = field(0.15, gt=0, description="radius", unit="m")
    omega: float = field(1.0, description="angular rate", unit="rad/s")
    phase: float = field(0.0, description="phase at t = 0", unit="rad")
    phi: float | None = field(None, description=_PHI + " at t = 0", unit="rad")
    turning: bool = Field(False, description="a pose task's desired angle turns with the circle: phi_d = phi + omega t")


class SetPoint(Spec):
    """A constant end-effector target (and a constant angle phi for a pose task)."""

    kind: Literal["setpoint"] = "setpoint"
    point: Vec2 = field(description="target", unit="m")
    phi: float | None = field(None, description=_PHI, unit="rad")


class Lemniscate(Spec):
    """Lemniscate of Gerono: p_d = center + (a sin(omega t), a/2 sin(2 omega t)); a pose task's phi is constant."""

    kind: Literal["lemniscate"] = "lemniscate"
    center: Vec2 = field((0.4, 0.4), description="centre", unit="m")
    a: float = field(0.15, gt=0, description="half width", unit="m")
    omega: float = field(1.0, description="rate", unit="rad/s")
    phi: float | None = field(None, description=_PHI, unit="rad")


def _unit_normal(name: str, value: tuple[float, float, float]) -> tuple[float, float, float]:
    norm = math.sqrt(sum(x * x for x in value))
    if abs(norm - 1.0) > 1e-6:
        raise ValueError(f"trajectory.{name} = {list(value)} has length {norm:g}: the plane's normal must be a unit "
                         "vector (divide it by its length)")
    return value


class Circle3D(Spec):
    """The paper's circle lifted into a plane of the workspace (spatial arms): p_d = center + radius (cos(omega t +
    phase) u + sin(omega t + phase) v), u the base x axis projected into the plane (the y axis if the normal is along
    x), v = normal x u; a normal along z gives the paper's circle in a horizontal plane. A pose task's desired
    orientation is R_0, turning about the normal with the circle if ``turning``: R_d = Rot(normal, omega t) R_0."""

    kind: Literal["circle3d"] = "circle3d"
    center: Vec3 = field((0.4, 0.0, 0.4), description="centre", unit="m")
    normal: Vec3 = field((0.0, 0.0, 1.0), description="unit normal of the circle's plane", unit="1")
    radius: float = field(0.15, gt=0, description="radius (the paper's 0.15)", unit="m")
    omega: float = field(1.0, description="angular rate (the paper's 1)", unit="rad/s")
    phase: float = field(0.0, description="phase at t = 0", unit="rad")
    orientation: Vec3 | None = field(None, description=_ORIENTATION, unit="rad")
    turning: bool = Field(False, description="a pose task's desired orientation turns about the normal with the "
                          "circle: R_d = Rot(normal, omega t) R_0")

    @field_validator("normal")
    @classmethod
    def _unit(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        return _unit_normal("normal", value)


class Figure8(Spec):
    """The figure-8 of Nakanishi et al. (IJRR 2008), our reading: the 1:2 Lissajous curve p_d = center + a sin(omega t)
    u + b sin(2 omega t) v in a plane (u, v as ``circle3d``'s; the default normal x gives u = y, v = z, a vertical
    plane), 2a wide and 2b high, period 2 pi/omega (2 s by default); its state (p_d, p_d', p_d'') is 9 numbers. The
    size and period are our defaults. A pose task's desired orientation R_0 is constant."""

    kind: Literal["figure8"] = "figure8"
    center: Vec3 = field((0.4, 0.0, 0.4), description="centre", unit="m")
    normal: Vec3 = field((1.0, 0.0, 0.0), description="unit normal of the figure's plane", unit="1")
    a: float = field(0.1, gt=0, description="half width, along u (the figure is 2a wide)", unit="m")
    b: float = field(0.05, gt=0, description="half height, along v (the figure is 2b high)", unit="m")
    omega: float = field(math.pi, description="rate: the period is 2 pi/omega (2 s by default)", unit="rad/s")
    orientation: Vec3 | None = field(None, description=_ORIENTATION, unit="rad")

    @field_validator("normal")
    @classmethod
    def _unit(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        return _unit_normal("normal", value)


Trajectory = Annotated[
    Annotated[Circle, Tag("circle")] | Annotated[SetPoint, Tag("setpoint")] | Annotated[Lemniscate, Tag("lemniscate")]
    | Annotated[Circle3D, Tag("circle3d")] | Annotated[Figure8, Tag("figure8")],
    kind_of("circle"),
]
PLANAR_TRAJECTORIES = (Circle, SetPoint, Lemniscate)


def carries_orientation(trajectory: Any) -> bool:
    """Whether a trajectory section sets a pose task's desired orientation (phi, orientation or turning)."""
    return (getattr(trajectory, "phi", None) is not None or getattr(trajectory, "orientation", None) is not None
            or getattr(trajectory, "turning", False))


# --- task -------------------------------------------------------------------------------------


class PositionTask(Spec):
    """The end effector's position: (x, y) on a planar arm (m = 2, the paper's task), (x, y, z) on a spatial one
    (m = 3)."""

    kind: Literal["position"] = "position"

    def dimensions(self, planar: bool) -> tuple[int, int]:
        """(m, the position rows among them)."""
        return (2, 2) if planar else (3, 3)


class PoseTask(Spec):
    """The end effector's position and orientation: (x, y, phi) on a planar arm (m = 3, phi its angle in the plane),
    the position and orientation on a spatial one (m = 6; the orientation error is the vector part of the error
    quaternion, docs/interpretation.md, "Pose tasks"). The trajectory gives the desired orientation (its phi or
    orientation; by default the arm's at q(0))."""

    kind: Literal["pose"] = "pose"

    def dimensions(self, planar: bool) -> tuple[int, int]:
        """(m, the position rows among them)."""
        return (3, 2) if planar else (6, 3)


# The task: the end effector's position (default: every run before it had this task, its id unchanged) or pose.
Task = Annotated[Annotated[PositionTask, Tag("position")] | Annotated[PoseTask, Tag("pose")], kind_of("position")]


class Simulation(Spec):
    """Time grid and safeguards. Defaults of docs/interpretation.md: control period = integration step = 1e-5 s."""

    t_final: float = field(9.0, gt=0, description="horizon (Section 4: t in [0, 9])", unit="s")
    dt: float = field(1e-5, gt=0, description="RK4 integration step; must divide control_period", unit="s")
    control_period: float = field(1e-5, gt=0, description="zero-order-hold period of the control", unit="s")
    record_period: float = field(1e-3, gt=0, description="sampling period of the recorded time series", unit="s")
    seed: int = Field(0, ge=0, description="seed of the measurement noise")
    max_joint_speed: float = field(
        1e3, gt=0, description="a run whose |qd_i| exceeds this is stopped as diverged", unit="rad/s"
    )

    @model_validator(mode="after")
    def _grid(self) -> Simulation:
        def multiple(big: float, small: float) -> bool:
            ratio = big / small
            return abs(ratio - round(ratio)) < 1e-6 * max(1.0, ratio) and round(ratio) >= 1

        if not multiple(self.control_period, self.dt):
            raise ValueError(f"simulation.dt = {self.dt} must divide simulation.control_period = {self.control_period}")
        if not multiple(self.record_period, self.control_period):
            raise ValueError(
                f"simulation.record_period = {self.record_period} must be a multiple of "
                f"simulation.control_period = {self.control_period}"
            )
        if not multiple(self.t_final, self.control_period):
            raise ValueError(f"simulation.t_final = {self.t_final} must be a multiple of control_period")
        return self

    @property
    def substeps(self) -> int:
        return round(self.control_period / self.dt)

    @property
    def n_steps(self) -> int:
        return round(self.t_final / self.control_period)

    @property
    def record_every(self) -> int:
        return round(self.record_period / self.control_period)


class Hardware(Spec):
    """Effects of a real servo loop (issue 12), all off by default: sensor quantisation, torque saturation
    and computation delay. The control period (``simulation.control_period``) stays decoupled from the
    RK4 plant step (``simulation.dt``)."""

    encoder_resolution: Annotated[float, Field(gt=0)] | None = field(
        None, description="joint encoder resolution: q is read as the nearest multiple; null = exact", unit="rad"
    )
    task_sensor_resolution: Annotated[float, Field(gt=0)] | None = field(
        None, description="task-space sensor resolution: the end-effector position f_e(q) is read as the "
        "nearest multiple (e^e = read position - p_d); null = exact", unit="m"
    )
    torque_limit: tuple[Pos, ...] | Literal["urdf"] | None = field(
        None, description="saturation of the applied torque, one entry per joint, or urdf: the effort limits of a "
        "URDF arm; null = none", unit="N m"
    )
    delay: int = field(
        0, ge=0, unit="control periods", description="computation delay: the torque computed from the sample at t_k "
        "is applied from t_(k+delay); zero torque is applied before t_delay"
    )

    def torque_limits(self, robot: Any) -> tuple[float, ...] | None:
        """The saturation per joint [N m]: ``torque_limit``, with urdf read as the URDF arm's effort limits."""
        return robot.torque_limits if self.torque_limit == "urdf" else self.torque_limit


class Evaluation(Spec):
    """Where the scalar metrics are read (``sim.metrics``); defaults are the paper's Section 4 windows.

    Post-processing only: these fields change the stored metrics, never the simulated motion. The section was
    called ``metrics`` before issue 20: in the run index its columns (``evaluation.torque_window[0]``, ...) stand
    apart from the results (``metrics.max_abs_ee``, ...); run ids are unchanged (config.identity).
    """

    torque_window: Vec2 = field(paper.TORQUE_WINDOW, description="[a, b] of both torque-norm readings "
                                "(Section 4: [1, 9])", unit="s")
    error_window: Vec2 = field(paper.ERROR_WINDOW, description="[a, b] of max |e^e|, max |e^a|, the chattering "
                               "index and mean A (Section 4's figures: [5, 9])", unit="s")
    settling_threshold: float = field(paper.TRACKING_TOLERANCE, gt=0, description="||e^e|| below which a run has "
                                      "settled (Section 4: 1e-3)", unit="m")


class Recording(Spec):
    """What a run stores besides its metrics (issue 13). Storage only: the simulation and the metrics,
    computed in float64 from the full grid of ``simulation.record_period`` before anything is dropped or
    cast, are the same whatever these fields say.

    Metrics only (a Monte Carlo of many runs): ``{series: none, diagnostics: false}``.
    """

    series: Literal["all", "none"] | tuple[str, ...] = Field(
        "all", description="the recorded series to store (names of config.series.SERIES: t, q, qd, v, e, e_hat, s, "
        "A, v_peak, cum, v_cmd): 'all', 'none' (or []), or a list. t, their time axis, is stored with any series or "
        "with the diagnostics, listed or not")
    diagnostics: bool = Field(True, description="store the per-sample diagnostics of Theorem 1's hypotheses "
                              "(sim.contract.DIAGNOSTICS, 13 series on the grid of t)")
    dtype: Literal["float64", "float32"] = Field(
        "float64", description="storage type of the stored series and diagnostics (t stays float64: float32 would "
        "move samples across the metric windows' edges); float32 halves their size and keeps ~7 significant digits")

    @field_validator("series")
    @classmethod
    def _known(cls, value: str | tuple[str, ...]) -> str | tuple[str, ...]:
        if isinstance(value, str):
            return value
        unknown = [name for name in value if name not in SERIES_NAMES]
        if unknown:
            raise ValueError(f"recording.series names unknown series {unknown}: the recorded series are "
                             f"{', '.join(SERIES_NAMES)} (or write 'all' or 'none')")
        # one spelling per stored set, so that equal sets have equal run ids (and 'none' is an index column,
        # where an empty list would leave none): SERIES order, t with any series
        chosen = set(value) | ({"t"} if value else set())
        if not chosen:
            return "none"
        return "all" if len(chosen) == len(SERIES_NAMES) else tuple(n for n in SERIES_NAMES if n in chosen)

    def stored_series(self) -> tuple[str, ...]:
        """The names of the series a run stores, t included when the diagnostics need it."""
        names = {"all": SERIES_NAMES, "none": ()}.get(self.series, self.series)
        return ("t", *names) if self.diagnostics and "t" not in names else names


class RunConfig(Spec):
    """One simulated run. ``RunConfig()`` is the paper's Section 4 setting with controller (3.12)-(3.13)."""

    schema_version: Literal[1] = SCHEMA_VERSION
    robot: Robot = PaperArm()
    uncertainty: Uncertainty = Uncertainty()
    objective: Objective = Objective()
    controller: Controller = TSMController()
    task: Task = Field(PositionTask(), description="the task: the end effector's position (default) or its pose "
                       "(position and orientation; on the generic core)")
    trajectory: Trajectory = Circle()
    simulation: Simulation = Simulation()
    hardware: Hardware = Hardware()
    evaluation: Evaluation = Evaluation()
    recording: Recording = Recording()

    @model_validator(mode="before")
    @classmethod
    def _renamed_sections(cls, data: Any) -> Any:
        if isinstance(data, dict) and "metrics" in data:
            raise ValueError("the section metrics: is called evaluation: since issue 20 (its windows and threshold "
                             "are configuration, kept apart from the metric results metrics.* in the run index): "
                             "rename metrics: to evaluation:, and a path metrics.torque_window to "
                             "evaluation.torque_window")
        return data

    @model_validator(mode="after")
    def _windows(self) -> RunConfig:
        # a window must lie on the recorded grid [0, t_last] and hold a sample, so that no metric is NaN because of it
        sim = self.simulation
        t_last = sim.n_steps // sim.record_every * sim.record_period
        horizon = f"[0, {t_last:g}] s" + ("" if math.isclose(t_last, sim.t_final) else
                                          f" (the last recorded sample; simulation.t_final = {sim.t_final:g} s is "
                                          "not a multiple of simulation.record_period)")
        problems = []
        for name in ("torque_window", "error_window"):
            a, b = getattr(self.evaluation, name)
            if not a < b:
                problems.append(f"evaluation.{name} = [{a:g}, {b:g}] s is empty: write it [a, b] with a < b")
            elif a < 0 or b > t_last * (1 + 1e-12):
                problems.append(
                    f"evaluation.{name} = [{a:g}, {b:g}] s is not inside the recorded horizon {horizon}: set "
                    f"evaluation.{name} to [a, b] with 0 <= a < b <= {t_last:g}, e.g. [{min(max(a, 0), t_last / 2):g}, "
                    f"{t_last:g}], or lengthen simulation.t_final")
            elif b - a < sim.record_period * (1 - 1e-9):
                problems.append(f"evaluation.{name} = [{a:g}, {b:g}] s is shorter than simulation.record_period = "
                                f"{sim.record_period:g} s, so it may hold no recorded sample: widen it")
        if problems:
            raise ValueError("; ".join(problems))
        return self

    @model_validator(mode="after")
    def _delay(self) -> RunConfig:
        # zero torque is applied before t_delay: a delay of the whole run applies no command, and the run would
        # end "ok" with the arm falling under gravity (tsm validate warns when a metric window starts before t_delay)
        sim, delay = self.simulation, self.hardware.delay
        if delay >= sim.n_steps:
            raise ValueError(
                f"hardware.delay = {delay} control periods ({delay * sim.control_period:g} s) is not shorter than "
                f"the run, simulation.t_final = {sim.t_final:g} s = {sim.n_steps} periods of "
                f"simulation.control_period = {sim.control_period:g} s: no computed torque would ever be applied "
                f"(the torque is zero before t_delay); set hardware.delay below {sim.n_steps}, or lengthen "
                "simulation.t_final")
        return self

    @property
    def task_dimensions(self) -> tuple[int, int]:
        """(m, p): the task's dimension m (the components of e^e) and how many of them are positions (the first p)."""
        return self.task.dimensions(isinstance(self.robot, PaperArm | PlanarArm))

    @model_validator(mode="after")
    def _task_fits(self) -> RunConfig:
        # the task needs redundancy (m <= n - 1), a trajectory of the arm's space, and an orientation only if a pose
        planar = isinstance(self.robot, PaperArm | PlanarArm)
        m, _ = self.task_dimensions
        n, tr = self.robot.n, self.trajectory
        arm = "the paper's arm" if isinstance(self.robot, PaperArm) else "this arm"
        if planar != isinstance(tr, PLANAR_TRAJECTORIES):
            kinds = "circle, setpoint or lemniscate" if planar else "circle3d or figure8"
            raise ValueError(f"trajectory.kind = {tr.kind!r} is a {'3-D' if planar else 'planar'} motion and "
                             f"{arm} is {'planar' if planar else 'spatial'}: use {kinds}")
        if isinstance(self.task, PoseTask) and m > n - 1:
            what = "(x, y, phi)" if planar else "position and orientation"
            raise ValueError(f"task: {{kind: pose}} is the {what}, m = {m}: the law needs a redundant arm, n >= m + 1 "
                             f"= {m + 1} joints, and {arm} has n = {n}: add joints or use task: {{kind: position}}")
        if isinstance(self.task, PositionTask) and carries_orientation(tr):
            raise ValueError(f"trajectory.{'phi' if planar else 'orientation'} (or turning) is a pose task's desired "
                             "orientation, and task: {kind: position} (the default) has none: leave it out, or set "
                             "task: {kind: pose}")
        return self

    @model_validator(mode="before")
    @classmethod
    def _planar_defaults(cls, data: Any) -> Any:
        # a planar arm's per-joint estimates default by a rule of n (docs/interpretation.md, "Arms of any size"):
        # exact kinematics inside (2.6)'s box [0.7 X, 1.4 X], K_A = 0.05 per joint as in Section 4 (Theorem 1's
        # bounds stay the printed ones unless computed is asked for: docs/interpretation.md, item 15)
        if isinstance(data, dict) and (isinstance(data.get("robot"), UrdfArm) or (
                isinstance(data.get("robot"), dict) and data["robot"].get("kind") == "urdf")):
            return cls._urdf_defaults(data)
        if not isinstance(data, dict) or not isinstance(data.get("robot"), dict):
            return data
        robot = data["robot"]
        if robot.get("kind") != "planar" or not isinstance(robot.get("links"), list | tuple):
            return data
        try:
            X = [float(link["length"]) for link in robot["links"]]
        except (KeyError, TypeError, ValueError):
            return data  # the link's own validation names what is wrong
        out = dict(data)
        unc, obj = data.get("uncertainty", {}), data.get("objective", {})
        if isinstance(unc, dict):
            rule = {"X_hat": X, "X_lower": [0.7 * x for x in X], "X_upper": [1.4 * x for x in X]}
            out["uncertainty"] = {**rule, **unc}
        if isinstance(obj, dict):
            out["objective"] = {"K_A": [0.05] * len(X), **obj}
        return out

    @classmethod
    def _urdf_defaults(cls, data: dict[str, Any]) -> dict[str, Any]:
        # a URDF arm's per-joint defaults by the rule of n (docs/interpretation.md, "A URDF arm"): K_A = 0.05 per
        # joint as in Section 4, exact estimates written as zeros so that sample: can draw them, and with no
        # trajectory given the paper's circle from the start posture (UrdfArm.default_trajectory)
        robot = data["robot"]
        arm = robot if isinstance(robot, UrdfArm) else UrdfArm.model_validate(robot)  # its own errors show first
        n = arm.n
        out = dict(data)
        if data.get("trajectory") is None:  # the paper's circle lifted into a plane from the start posture
            out["trajectory"] = arm.default_trajectory()
        unc, obj = data.get("uncertainty", {}), data.get("objective", {})
        if isinstance(unc, dict):
            inertial = unc.get("inertial_error", {})
            if isinstance(inertial, dict):  # each relative error not given is zero
                inertial = {**dict.fromkeys(InertialError.model_fields, [0.0] * n), **inertial}
            out["uncertainty"] = {"placement_offsets": [0.0] * (3 * n), **unc, "inertial_error": inertial}
        if isinstance(obj, dict):
            out["objective"] = {"K_A": [0.05] * n, **obj}
        return out

    @model_validator(mode="after")
    def _lengths(self) -> RunConfig:
        n = self.robot.n
        urdf = isinstance(self.robot, UrdfArm)
        arm = {PaperArm: "the paper's arm", PlanarArm: "this arm (robot.links)"}.get(
            type(self.robot), f"this arm ({', '.join(getattr(self.robot, 'joint_names', ()))})")
        unc = self.uncertainty
        per_joint = {"objective.K_A": self.objective.K_A, "objective.q_rest": self.objective.q_rest}
        if not urdf:
            per_joint.update({"uncertainty.X_hat": unc.X_hat, "uncertainty.X_lower": unc.X_lower,
                              "uncertainty.X_upper": unc.X_upper})
        if not isinstance(self.hardware.torque_limit, str):
            per_joint["hardware.torque_limit"] = self.hardware.torque_limit
        if unc.inertial_error is not None:
            per_joint.update({f"uncertainty.inertial_error.{k}": getattr(unc.inertial_error, k)
                              for k in InertialError.model_fields})
        for name, value in per_joint.items():
            if value is not None and len(value) != n:
                raise ValueError(f"{name} has {len(value)} entries; {arm} has n = {n} joints, so it needs {n}, "
                                 "one per joint")
        if unc.placement_offsets is not None and len(unc.placement_offsets) != 3 * n:
            raise ValueError(f"uncertainty.placement_offsets has {len(unc.placement_offsets)} entries; {arm} has "
                             f"n = {n} joints, so it needs 3 n = {3 * n}: x, y, z of each joint's placement")
        if not urdf:
            if unc.placement_offsets is not None:
                raise ValueError("uncertainty.placement_offsets is a URDF arm's estimate (robot: {kind: urdf}); this "
                                 "arm's kinematic estimate is uncertainty.X_hat: omit placement_offsets")
            if self.hardware.torque_limit == "urdf":
                raise ValueError("hardware.torque_limit: urdf reads the limits of a URDF arm (robot: {kind: urdf}); "
                                 "give this arm's limits as values, one per joint")
        else:
            default = Uncertainty()
            for name in ("X_hat", "X_lower", "X_upper", "Y_hat"):
                if getattr(unc, name) != getattr(default, name):
                    raise ValueError(f"uncertainty.{name} is the paper arm's estimate (link lengths X, regressor "
                                     "Y); a URDF arm's estimates are uncertainty.placement_offsets and "
                                     f"uncertainty.inertial_error: omit {name}")
            return self
        if isinstance(self.robot, PlanarArm) and self.uncertainty.Y_hat is not None:
            raise ValueError("uncertainty.Y_hat is the paper arm's estimate (Y_1..Y_9, d0, d1 of (4.2)-(4.4)); a "
                             "planar arm's inertial estimate is uncertainty.inertial_error (a relative error per "
                             "link parameter, {mass: [...], com: [...], inertia: [...]}): omit Y_hat")
        if isinstance(self.robot, PaperArm) and self.uncertainty.inertial_error is not None:
            raise ValueError("uncertainty.inertial_error is a planar arm's inertial estimate (robot: {kind: planar, "
                             "links: [...]}); the paper's arm takes its regressor estimate uncertainty.Y_hat "
                             "(Y_1..Y_9, d0, d1): omit inertial_error")
        if (isinstance(unc.bounds, ComputedBounds) and isinstance(self.robot, PaperArm)
                and not isinstance(self.robot.dynamics, PhysicalDynamics)):
            raise ValueError("uncertainty.bounds: computed estimates the bounds from the arm's links, which the "
                             "regressor Y_1..Y_9 does not give: give robot.dynamics as {kind: physical, masses, com, "
                             "inertias}, or the bounds as values")
        for i, (lo, x, hi) in enumerate(zip(unc.X_lower, self.robot.X, unc.X_upper, strict=True)):
            if not lo <= x <= hi:
                raise ValueError(f"robot.X[{i}] = {x} lies outside [X_lower, X_upper] = [{lo}, {hi}] (2.6)")
        return self


def upgrade_config(data: dict[str, Any]) -> dict[str, Any]:
    """A configuration stored by an earlier version, in today's names: the section ``metrics`` (issue 9) is
    ``evaluation`` since issue 20. The store reads its records through this; a spec must use today's names."""
    if "metrics" in data and "evaluation" not in data:
        data = {("evaluation" if k == "metrics" else k): v for k, v in data.items()}
    return data


def as_config(config: RunConfig | dict[str, Any]) -> RunConfig:
    """A RunConfig from a RunConfig or a plain dict (validated)."""
    return config if isinstance(config, RunConfig) else RunConfig.model_validate(config)


def _rebuild_controller_union() -> None:
    """A controller registered at run time (``controllers.registry.register``) becomes a branch of ``controller:``."""
    global Controller
    Controller = controller_union()
    RunConfig.model_fields["controller"] = FieldInfo.from_annotated_attribute(Controller, TSMController())
    RunConfig.model_rebuild(force=True)


watch(_rebuild_controller_union)
