"""A serial arm as the least-torque tracker (``least_torque``) sees it, and the paper's planar 3R behind it.

The optimiser needs four things of an arm, each at many samples at once (arrays with a leading axis K):

    forward(q)                  f_e(q, X), (K, m)                                   Eq. (2.5)
    jacobian(q)                 j = df_e/dq, (K, m, n)
    torque(q, qd, qdd, smooth)  v = M(q) qdd + C(q, qd) qd + G(q) + D(q, qd), (K, n)   Eq. (2.1)

with n joints and m task coordinates. ``smooth`` [rad/s] replaces the discontinuous sign(qd) of the
friction by the smooth tanh(qd / smooth) (0: the exact sign with sign(0) = 0), so that a
gradient-based optimiser can work on it (docs/interpretation.md, "Torque floors").

``PaperArm`` is the adapter for today's closed-form 3R of ``tsm_pipeline.model``: it evaluates the
model's own scalar expressions of M, C, G (Eqs 4.2-4.4) and of the tail sums (2.5) on arrays (their
plain Python bodies, which numpy broadcasts), so no equation is written twice; only the friction (2.3)
is written here again, vectorised, because its sign is smoothed.

``ChainArm`` is the adapter for any chain of the generic core (``model.chain.Chain``: a planar n-R, a URDF
arm): the position of the end effector, planar (x, y) or spatial (x, y, z), and the torque by a batched
Newton-Euler recursion in numpy, written from the chain's constants with vectors of the base frame and
moments about each joint's origin. It shares no code with the compiled kernels of ``model.serial`` (spatial
vectors about the base origin), so each is the other's oracle (tests/test_chain_arm.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..config.schemas import RunConfig, as_config
from ..model import dynamics as dyn
from ..model import kinematics as kin
from ..model.chain import Chain
from ..model.extended import PLANAR_POSITION, SPATIAL_POSITION
from .arm_chain import true_chain
from .compile import friction_vector, task_space, true_regressor


class SerialArm(Protocol):
    """What ``least_torque`` needs of an arm with ``n`` joints and ``m`` task coordinates (module docstring)."""

    n: int
    m: int

    def forward(self, q: np.ndarray) -> np.ndarray: ...

    def jacobian(self, q: np.ndarray) -> np.ndarray: ...

    def torque(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, smooth: float = 0.0) -> np.ndarray: ...


def _py(f):
    """The plain Python body of a compiled model function (itself under NUMBA_DISABLE_JIT=1)."""
    return getattr(f, "py_func", f)


def smooth_sign(x: np.ndarray, smooth: float) -> np.ndarray:
    """sign(x) with sign(0) = 0 for ``smooth`` = 0, else tanh(x / smooth) (smooth, odd, exponentially close)."""
    return np.sign(x) if smooth == 0.0 else np.tanh(x / smooth)


@dataclass(frozen=True)
class PaperArm:
    """The paper's planar 3R in a vertical plane, on arrays: f_e of (2.5), the torque of (2.1) with M and G of
    (4.2), (4.4), the Christoffel C and the friction (2.3); true link lengths X, regressor Y, friction d, q(0)."""

    X: np.ndarray  # (3,) link lengths [m]
    Y: np.ndarray  # (9,) Y_1..Y_9 of Eqs (4.2), (4.4)
    d: np.ndarray  # (5,) d0..d4 of Eq. (2.3)
    q_init: np.ndarray  # (3,) q(0) [rad], the reference of the friction's d0 term
    n: int = 3
    m: int = 2

    @classmethod
    def from_config(cls, config: RunConfig | dict) -> PaperArm:
        """The true arm of a run: robot.X, its dynamics, uncertainty.friction and robot.q0."""
        cfg = as_config(config)
        return cls(X=np.asarray(cfg.robot.X, float), Y=true_regressor(cfg), d=friction_vector(cfg),
                   q_init=np.asarray(cfg.robot.q0, float))

    def _tails(self, q: np.ndarray):
        theta = np.cumsum(q, axis=1)
        c, s = np.cos(theta), np.sin(theta)
        return _py(kin.tail_sums)(((c[:, 0], c[:, 1], c[:, 2]), (s[:, 0], s[:, 1], s[:, 2])), self.X)

    def forward(self, q: np.ndarray) -> np.ndarray:
        """f_e(q, X) = (Sx[0], Sy[0]), Eq. (2.5); q (K, 3) -> (K, 2) [m]."""
        Sx, Sy = self._tails(np.asarray(q, float))
        return np.column_stack([Sx[0], Sy[0]])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """j[:, :, k] = (-Sy[k], Sx[k]), the Jacobian of Eq. (2.5); (K, 2, 3) [m/rad]."""
        Sx, Sy = self._tails(np.asarray(q, float))
        return np.stack([-np.column_stack(Sy), np.column_stack(Sx)], axis=1)

    def friction(self, q: np.ndarray, qd: np.ndarray, smooth: float = 0.0) -> np.ndarray:
        """D = d0 (q - q(0)) + d1 qd + (d2 + d3 exp(-d4 ||qd||^2)) sign(qd), Eq. (2.3), sign smoothed by ``smooth``."""
        d0, d1, d2, d3, d4 = self.d
        fs = d2 + d3 * np.exp(-d4 * np.einsum("ki,ki->k", qd, qd))
        return d0 * (q - self.q_init) + d1 * qd + fs[:, None] * smooth_sign(qd, smooth)

    def torque(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, smooth: float = 0.0) -> np.ndarray:
        """v = M qdd + C qd + G + D, Eq. (2.1) with (4.2)-(4.4) and (2.3); (K, 3) each -> (K, 3) [N m]."""
        q, qd, qdd = (np.asarray(a, float) for a in (q, qd, qdd))
        q1, q2, q3 = q.T
        c2, s2, c3, s3 = np.cos(q2), np.sin(q2), np.cos(q3), np.sin(q3)
        c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
        m11, m12, m13, m22, m23, m33 = _py(dyn.mass_entries)(self.Y, c2, c3, c23)
        g = _py(dyn.gravity_entries)(self.Y, np.cos(q1), np.cos(q1 + q2), np.cos(q1 + q2 + q3))
        # C qd = Mdot qd - 1/2 (qd^T M_i qd)_i with M_i = dM/dq_i (M_1 = 0), as model.dynamics builds it
        a11, a12, a13, b11, b12, b13, b22, b23 = _py(dyn.mass_partials)(self.Y, s2, s3, s23)
        u1, u2, u3 = qd.T
        M2 = ((a11, a12, a13), (a12, 0.0, 0.0), (a13, 0.0, 0.0))
        M3 = ((b11, b12, b13), (b12, b22, b23), (b13, b23, 0.0))
        M2u = [M2[i][0] * u1 + M2[i][1] * u2 + M2[i][2] * u3 for i in range(3)]
        M3u = [M3[i][0] * u1 + M3[i][1] * u2 + M3[i][2] * u3 for i in range(3)]
        quad = (0.0, u1 * M2u[0] + u2 * M2u[1] + u3 * M2u[2], u1 * M3u[0] + u2 * M3u[1] + u3 * M3u[2])
        h = [M2u[i] * u2 + M3u[i] * u3 - 0.5 * quad[i] for i in range(3)]
        a1, a2, a3 = qdd.T
        v = np.column_stack([m11 * a1 + m12 * a2 + m13 * a3 + h[0] + g[0],
                             m12 * a1 + m22 * a2 + m23 * a3 + h[1] + g[1],
                             m13 * a1 + m23 * a2 + m33 * a3 + h[2] + g[2]])
        return v + self.friction(q, qd, smooth)

    def mirror_elbow(self, q: np.ndarray) -> np.ndarray:
        """The other elbow branch at the same end-effector and last-link angle phi = q1 + q2 + q3.

        The wrist (the base of link 3) stays; links 1-2 are reflected across the line from the base to it:
        q1' = q1 + 2 atan2(X2 sin q2, X1 + X2 cos q2), q2' = -q2, q3' = phi - q1' - q2'.
        """
        q = np.asarray(q, float)
        q1 = q[:, 0] + 2.0 * np.arctan2(self.X[1] * np.sin(q[:, 1]), self.X[0] + self.X[1] * np.cos(q[:, 1]))
        phi = q.sum(axis=1)
        return np.column_stack([q1, -q[:, 1], phi - q1 + q[:, 1]])

    def fixed_last_link(self, p: np.ndarray, phi: float, elbow: float) -> np.ndarray | None:
        """The motion that holds the last link's angle phi = q1 + q2 + q3 while f_e(q) = p (K, 2), on the branch
        sign(q2) = ``elbow``: the 2R inverse kinematics of the wrist p - X3 (cos phi, sin phi); None where the
        wrist is out of reach at some sample."""
        w = np.asarray(p, float) - self.X[2] * np.array([np.cos(phi), np.sin(phi)])
        c2 = (np.einsum("ki,ki->k", w, w) - self.X[0] ** 2 - self.X[1] ** 2) / (2.0 * self.X[0] * self.X[1])
        if np.any(np.abs(c2) >= 1.0):
            return None
        q2 = np.copysign(np.arccos(c2), elbow)
        q1 = np.unwrap(np.arctan2(w[:, 1], w[:, 0])
                       - np.arctan2(self.X[1] * np.sin(q2), self.X[0] + self.X[1] * np.cos(q2)))
        return np.column_stack([q1, q2, phi - q1 - q2])


def _rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rot(axis, angle) (K, 3, 3) for the unit ``axis`` (3,) at the angles (K,), Rodrigues."""
    x, y, z = axis
    S = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    c, s = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None]
    return np.eye(3) + s * S + (1.0 - c) * (S @ S)


@dataclass(frozen=True)
class ChainArm:
    """A chain of the generic core on arrays: the end effector's position (planar (x, y), m = 2, or spatial
    (x, y, z), m = 3) of the forward kinematics (2.5), its Jacobian, the torque of (2.1) by Newton-Euler and the
    friction (2.3) with constants per joint; d (5, n), q(0) the reference of the friction's d0 term."""

    chain: Chain
    d: np.ndarray  # (5, n) d0..d4 of Eq. (2.3) per joint
    q_init: np.ndarray  # (n,) q(0) [rad]
    m: int = 2  # 2: planar position (x, y); 3: spatial position (x, y, z)

    @property
    def n(self) -> int:
        return self.chain.n

    @classmethod
    def from_config(cls, config: RunConfig | dict) -> ChainArm:
        """The true arm of a run on the generic core (``arm_chain.true_chain``) for its position task."""
        cfg = as_config(config)
        space = task_space(cfg)
        if space not in (PLANAR_POSITION, SPATIAL_POSITION):
            raise ValueError("ChainArm tracks the end effector's position (a planar or a spatial position task), "
                             f"not this run's {cfg.task.kind!r} task")
        chain, d = true_chain(cfg)
        return cls(chain=chain, d=d, q_init=np.asarray(cfg.robot.q_init, float), m=2 if space == PLANAR_POSITION else 3)

    def frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(R (K, n, 3, 3), p (K, n, 3), z (K, n, 3), p_e (K, 3)): every joint frame, axis and the end effector's
        position, base_T_i = base_T_(i-1) placement_i Rot(axis_i, q_i) (``model.chain``), Eq. (2.5)."""
        ch, q = self.chain, np.asarray(q, float)
        K = q.shape[0]
        R, p = np.broadcast_to(np.eye(3), (K, 3, 3)), np.zeros((K, 3))
        Rs, ps, zs = np.empty((K, ch.n, 3, 3)), np.empty((K, ch.n, 3)), np.empty((K, ch.n, 3))
        for i in range(ch.n):
            p = p + R @ ch.joint_p[i]
            B = R @ ch.joint_R[i]
            zs[:, i] = B @ ch.axis[i]  # the joint's rotation fixes its axis
            R = B @ _rotations(ch.axis[i], q[:, i])
            Rs[:, i], ps[:, i] = R, p
        return Rs, ps, zs, p + R @ ch.ee_p

    def forward(self, q: np.ndarray) -> np.ndarray:
        """f_e(q): the end effector's position, its first m coordinates, Eq. (2.5); q (K, n) -> (K, m) [m]."""
        return self.frames(q)[3][:, :self.m]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """j[:, :, k] = (z_k x (p_e - p_k)), its first m rows: the Jacobian of Eq. (2.5); (K, m, n) [m/rad]."""
        _, p, z, pe = self.frames(q)
        return np.transpose(np.cross(z, pe[:, None, :] - p), (0, 2, 1))[:, :self.m]

    def friction(self, q: np.ndarray, qd: np.ndarray, smooth: float = 0.0) -> np.ndarray:
        """D_i = d0_i (q_i - q_i(0)) + d1_i qd_i + (d2_i + d3_i exp(-d4_i ||qd||^2)) sign(qd_i), Eq. (2.3), the sign
        smoothed by ``smooth``."""
        d0, d1, d2, d3, d4 = self.d
        fs = d2 + d3 * np.exp(-d4 * np.einsum("ki,ki->k", qd, qd)[:, None])
        return d0 * (q - self.q_init) + d1 * qd + fs * smooth_sign(qd, smooth)

    def torque(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, smooth: float = 0.0) -> np.ndarray:
        """v = M qdd + C qd + G + D, Eq. (2.1) with (2.3), by recursive Newton-Euler; (K, n) each -> (K, n) [N m].

        From the base, with a_0 = -g (gravity as an acceleration of the base): w_i = w_(i-1) + z_i qd_i,
        alpha_i = alpha_(i-1) + z_i qdd_i + w_(i-1) x z_i qd_i, the joint origin's acceleration
        a_i = a_(i-1) + alpha_(i-1) x d_i + w_(i-1) x (w_(i-1) x d_i) (d_i = p_i - p_(i-1)) and the centre of
        mass's a_i + alpha_i x r_i + w_i x (w_i x r_i) (r_i = c_i - p_i); the link's force F_i = m_i a_c and
        moment about c_i N_i = I_i alpha_i + w_i x I_i w_i. From the tip, f_i = F_i + f_(i+1) and the moment
        about p_i n_i = N_i + r_i x F_i + n_(i+1) + d_(i+1) x f_(i+1); tau_i = z_i . n_i.
        """
        ch = self.chain
        q, qd, qdd = (np.asarray(a, float) for a in (q, qd, qdd))
        Rs, ps, zs, _ = self.frames(q)
        K = q.shape[0]
        w, al, a, prev = np.zeros((K, 3)), np.zeros((K, 3)), np.broadcast_to(-ch.gravity, (K, 3)), np.zeros((K, 3))
        F, N, r = np.empty((K, ch.n, 3)), np.empty((K, ch.n, 3)), np.empty((K, ch.n, 3))
        for i in range(ch.n):
            d = ps[:, i] - prev
            a = a + np.cross(al, d) + np.cross(w, np.cross(w, d))
            z = zs[:, i]
            al = al + z * qdd[:, i, None] + np.cross(w, z) * qd[:, i, None]
            w = w + z * qd[:, i, None]
            R = Rs[:, i]
            r[:, i] = R @ ch.com[i]
            F[:, i] = ch.mass[i] * (a + np.cross(al, r[:, i]) + np.cross(w, np.cross(w, r[:, i])))
            I = R @ ch.inertia[i] @ np.transpose(R, (0, 2, 1))
            N[:, i] = np.einsum("kab,kb->ka", I, al) + np.cross(w, np.einsum("kab,kb->ka", I, w))
            prev = ps[:, i]
        tau = np.empty((K, ch.n))
        f, nm = np.zeros((K, 3)), np.zeros((K, 3))
        for i in range(ch.n - 1, -1, -1):
            lever = ps[:, i + 1] - ps[:, i] if i + 1 < ch.n else np.zeros((K, 3))
            nm = N[:, i] + np.cross(r[:, i], F[:, i]) + nm + np.cross(lever, f)
            f = F[:, i] + f
            tau[:, i] = np.einsum("ka,ka->k", zs[:, i], nm)
        return tau + self.friction(q, qd, smooth)
