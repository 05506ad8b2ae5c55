"""The records of a serial chain of n revolute joints (the generic core of ``model.serial``) and their builders.

Featherstone's and Pinocchio's vocabulary, and Pinocchio's Model/Data split:

- ``Chain`` holds the constants: for each joint i (base to tip) its fixed placement in its parent's
  frame (``joint_R``, ``joint_p``: the parent of joint 0 is the base), its axis in its own frame, and
  the link it carries (mass, centre of mass and rotational inertia about the centre of mass, in the
  joint's frame); the gravity vector in the base frame; and the end-effector frame's fixed placement in
  the last joint's frame. Joint i's frame is then  base_T_i = base_T_(i-1) * placement_i * Rot(axis_i, q_i).
- ``ChainData`` holds preallocated arrays: what the kernels compute (frames, inertias, M, the torques,
  the Jacobians) and their scratch space, so no kernel allocates.

Both are named tuples of float arrays (C order) plus the joint count ``n``; numba passes them by
reference. Units: m, kg, kg m^2, m/s^2, rad.
"""

from __future__ import annotations

from collections import namedtuple
from collections.abc import Sequence

import numpy as np

Chain = namedtuple(
    "Chain",
    [
        "n",  # int, number of revolute joints
        "joint_R",  # (n, 3, 3) rotation of joint i's placement in its parent's frame
        "joint_p",  # (n, 3) translation of joint i's placement in its parent's frame [m]
        "axis",  # (n, 3) unit axis of joint i in its own frame
        "mass",  # (n,) mass of link i [kg]
        "com",  # (n, 3) centre of mass of link i in joint i's frame [m]
        "inertia",  # (n, 3, 3) rotational inertia of link i about its centre of mass, joint i's axes [kg m^2]
        "gravity",  # (3,) gravitational acceleration in the base frame [m/s^2]
        "ee_R",  # (3, 3) rotation of the end-effector frame in the last joint's frame
        "ee_p",  # (3,) translation of the end-effector frame in the last joint's frame [m]
        # derived by the builders, so the kernels take the short path of the common joints and of planar chains
        "axis_kind",  # (n,) int: RX, RY, RZ (the axis is +x, +y or +z exactly) or UNALIGNED
        "rotated",  # (n,) bool: joint_R[i] is not the identity
        "planar",  # bool: every axis is RZ and no placement is rotated, so the chain moves in planes z = const
    ],
)

RX, RY, RZ, UNALIGNED = 0, 1, 2, 3

ChainData = namedtuple(
    "ChainData",
    [
        # forward kinematics, in the base frame (model.serial.forward_kinematics)
        "R",  # (n, 3, 3) rotation of joint frame i
        "p",  # (n, 3) origin of joint frame i [m]
        "z",  # (n, 3) axis of joint i
        "s",  # (n, 3) p x z: the linear part of joint i's motion axis (z, p x z) at the base origin [m]
        "ee_R",  # (3, 3) rotation of the end-effector frame
        "ee_p",  # (3,) position of the end-effector [m]
        # link inertias (model.serial.link_inertias)
        "c",  # (n, 3) centre of mass of link i [m]
        "Io",  # (n, 10) spatial inertia of link i about the base origin (model.spatial's 10-tuple)
        # outputs
        "tau",  # (n,) joint torques of the last RNEA [N m]
        "M",  # (n, n) joint-space inertia matrix [kg m^2]
        "L",  # (n, n) its Cholesky factor (lower triangle)
        "Li",  # (n,) 1 / diag(L)
        "J",  # (6, n) end-effector Jacobian, base-aligned: rows (linear; angular)
        "a_ee",  # (6,) J-dot qd: the end-effector's classical acceleration at qdd = 0 (linear; angular)
        "dJ",  # (6, n, n) dJ[:, k, l] = d J[:, k] / d q_l
        # scratch
        "f",  # (n, 6) spatial force of each link in the RNEA (moment about the base origin; force)
        "D",  # (n,) friction torque [N m]
        "qs",  # (n,) RK4 stage posture [rad]
        "vs",  # (n,) RK4 stage velocity [rad/s]
        "qdd",  # (n,) RK4 stage acceleration [rad/s^2]
        "dq",  # (n,) RK4 weighted sum of the stage velocities [rad/s]
        "dv",  # (n,) RK4 weighted sum of the stage accelerations [rad/s^2]
    ],
)


def _array(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    a = np.ascontiguousarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _rotation(value, name: str) -> np.ndarray:
    R = _array(value, (3, 3), name)
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
        raise ValueError(f"{name} must be a rotation matrix (orthonormal, det +1)")
    return R


def _placement(value, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of a placement given as a pin.SE3 (``rotation``, ``translation``) or as a pair (R, p)."""
    if hasattr(value, "rotation") and hasattr(value, "translation"):
        value = (value.rotation, value.translation)
    R, p = value
    return _rotation(R, f"{name} rotation"), _array(p, (3,), f"{name} translation")


def _body(value, name: str) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, lever, inertia about the centre of mass) of a pin.Inertia or of a triple."""
    if hasattr(value, "mass") and hasattr(value, "lever") and hasattr(value, "inertia"):
        value = (value.mass, value.lever, value.inertia)
    m, c, I = value
    m = float(m)
    I = _array(I, (3, 3), f"{name} inertia")
    if not m >= 0.0:
        raise ValueError(f"{name} mass must be >= 0, got {m}")
    if not np.allclose(I, I.T, atol=1e-12 * max(1.0, np.abs(I).max())):
        raise ValueError(f"{name} inertia must be symmetric")
    return m, _array(c, (3,), f"{name} lever"), 0.5 * (I + I.T)


def serial_chain(
    placements: Sequence,
    axes: Sequence,
    inertias: Sequence,
    gravity=(0.0, 0.0, -9.81),
    ee_placement=None,
) -> Chain:
    """A Chain from per-joint placements, axes and link inertias, as a ``pin.Model`` holds them.

    - ``placements[i]``: joint i's fixed placement in its parent's frame, a ``pin.SE3`` (``rotation``,
      ``translation``) or a pair (R, p); ``model.jointPlacements[1:]`` of a serial Pinocchio model.
    - ``axes[i]``: joint i's axis in its own frame (any direction, normalised here): (1, 0, 0) for
      Pinocchio's RX, (0, 1, 0) RY, (0, 0, 1) RZ, the ``axis`` of a revolute-unaligned joint.
    - ``inertias[i]``: link i in joint i's frame, a ``pin.Inertia`` (``mass`` [kg], ``lever`` = centre
      of mass [m], ``inertia`` about the centre of mass [kg m^2]) or a triple; ``model.inertias[1:]``.
    - ``gravity``: the gravitational acceleration in the base frame [m/s^2], ``model.gravity.linear``.
    - ``ee_placement``: the end-effector frame in the last joint's frame (a frame's ``placement``);
      default: the last joint's frame itself.
    """
    n = len(placements)
    if n < 1 or len(axes) != n or len(inertias) != n:
        raise ValueError(f"placements, axes and inertias need one entry per joint (n >= 1); got {n}, "
                         f"{len(axes)} and {len(inertias)}")
    joint_R, joint_p, axis = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3))
    mass, com, inertia = np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3))
    for i in range(n):
        joint_R[i], joint_p[i] = _placement(placements[i], f"joint {i} placement")
        a = _array(axes[i], (3,), f"joint {i} axis")
        if not np.linalg.norm(a) > 0.0:
            raise ValueError(f"joint {i} axis must be a nonzero vector")
        axis[i] = a / np.linalg.norm(a)
        mass[i], com[i], inertia[i] = _body(inertias[i], f"link {i}")
    ee_R, ee_p = (np.eye(3), np.zeros(3)) if ee_placement is None else _placement(ee_placement, "ee_placement")
    axis_kind = np.array([next((k for k in (RX, RY, RZ) if np.array_equal(a, np.eye(3)[k])), UNALIGNED) for a in axis],
                         dtype=np.int64)
    rotated = np.array([not np.array_equal(R, np.eye(3)) for R in joint_R], dtype=bool)
    return Chain(n=n, joint_R=joint_R, joint_p=joint_p, axis=axis, mass=mass, com=com, inertia=inertia,
                 gravity=_array(gravity, (3,), "gravity"), ee_R=ee_R, ee_p=ee_p, axis_kind=axis_kind, rotated=rotated,
                 planar=bool(np.all(axis_kind == RZ) and not rotated.any()))


def planar_chain(lengths, masses, coms, inertias, gravity=9.81) -> Chain:
    """A planar n-R arm as a Chain: revolute z joints, joint i+1 at (l_i, 0, 0) of joint i, the tip at (l_n, 0, 0).

    ``coms[i]``: distance [m] from joint i to link i's centre of mass along the link (the x axis);
    ``inertias[i]``: its inertia [kg m^2] about the centre of mass, normal to the plane (a 3x3 matrix
    gives the whole rotational inertia instead); ``gravity``: g [m/s^2] along -y of the base, as the
    paper's arm moves in a vertical plane (``model.dynamics.regressor_from_physical``), or a 3-vector.
    """
    lengths = np.asarray(lengths, dtype=float)
    n = lengths.shape[0] if lengths.ndim == 1 else 0
    if n < 1:
        raise ValueError(f"lengths must list one link length per joint (n >= 1), got {lengths.tolist()}")
    masses, coms = np.broadcast_to(np.asarray(masses, float), (n,)), np.broadcast_to(np.asarray(coms, float), (n,))
    inertias = np.asarray(inertias, dtype=float)
    if inertias.shape == (n,):
        inertias = np.einsum("i,jk->ijk", inertias, np.diag([0.0, 0.0, 1.0]))
    placements = [(np.eye(3), np.zeros(3))] + [(np.eye(3), np.array([l, 0.0, 0.0])) for l in lengths[:-1]]
    bodies = [(masses[i], (coms[i], 0.0, 0.0), inertias[i]) for i in range(n)]
    g = np.asarray(gravity, dtype=float)
    g = np.array([0.0, -float(g), 0.0]) if g.ndim == 0 else g
    return serial_chain(placements, [(0.0, 0.0, 1.0)] * n, bodies, g, (np.eye(3), np.array([lengths[-1], 0.0, 0.0])))


def chain_data(chain: Chain) -> ChainData:
    """Preallocated workspace of a chain's kernels (``ChainData``)."""
    n = chain.n
    return ChainData(
        R=np.zeros((n, 3, 3)), p=np.zeros((n, 3)), z=np.zeros((n, 3)), s=np.zeros((n, 3)),
        ee_R=np.eye(3), ee_p=np.zeros(3), c=np.zeros((n, 3)), Io=np.zeros((n, 10)),
        tau=np.zeros(n), M=np.zeros((n, n)), L=np.zeros((n, n)), Li=np.zeros(n), J=np.zeros((6, n)), a_ee=np.zeros(6),
        dJ=np.zeros((6, n, n)), f=np.zeros((n, 6)), D=np.zeros(n),
        qs=np.zeros(n), vs=np.zeros(n), qdd=np.zeros(n), dq=np.zeros(n), dv=np.zeros(n),
    )


def friction_coefficients(d, n: int) -> np.ndarray:
    """Friction constants (d0..d4) of Eq. (2.3) per joint: a (5, n) array from one set (5,) or one per joint (5, n)."""
    d = np.asarray(d, dtype=float)
    if d.shape == (5,):
        d = np.repeat(d[:, None], n, axis=1)
    if d.shape != (5, n):
        raise ValueError(f"friction constants must have shape (5,) or (5, {n}) (rows d0..d4), got {d.shape}")
    return np.ascontiguousarray(d)
