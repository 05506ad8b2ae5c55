"""Desired end-effector trajectories with analytic first and second derivatives.

Each trajectory is a kind code and a parameter vector, so the compiled simulator can evaluate it.
The planar kinds (the paper's arm and planar arms; ``desired_motion`` gives their position, 2-tuples):

- ``CIRCLE``, params (cx, cy, r, omega, phase, phi_0, turning): the paper's Eq. (4.6) is (0.4, 0.4, 0.15, 1, 0),
  p_d = (cx + r cos(omega t + phase), cy + r sin(omega t + phase)); a planar pose task's desired end-effector
  angle is phi_d = phi_0 + turning omega t (turning 0 or 1).
- ``SETPOINT``, params (px, py, 0, 0, 0, phi_0): a constant point (regulation), phi_d = phi_0.
- ``LEMNISCATE``, params (cx, cy, a, omega, 0, phi_0): the lemniscate of Gerono,
  p_d = (cx + a sin(omega t), cy + a/2 sin(2 omega t)), a smooth closed figure-eight; phi_d = phi_0.

The 3-D kinds (spatial arms), in a plane through c spanned by the orthonormal u, v (normal n = u x v), with a
desired orientation R_d(t) (R_0 a rotation, row-major):

- ``CIRCLE_3D``, params (c (3), u (3), v (3), r, omega, phase, R_0 (9), turning): the paper's circle lifted into
  the plane, p_d = c + r (cos(omega t + phase) u + sin(omega t + phase) v); R_d = Rot(n, turning omega t) R_0, so
  omega_d = turning omega n, omega_d' = 0.
- ``FIGURE8``, params (c (3), u (3), v (3), a, b, omega, R_0 (9)): the figure-8 of Nakanishi et al. (IJRR 2008) as
  the 1:2 Lissajous curve p_d = c + a sin(omega t) u + b sin(2 omega t) v: 2a wide along u, 2b high along v,
  period 2 pi/omega (the state is (p_d, p_d', p_d''), 9 numbers; the schema's defaults a = 0.1 m, b = 0.05 m,
  omega = pi rad/s, a 2 s period, are ours); R_d = R_0 constant.

``desired_task`` gives the motion of any kind for the generic core's task: position, velocity, acceleration
(3-tuples), R_d (9-tuple), omega_d, omega_d' (3-tuples) and (phi_d, phi_d', phi_d'') of the planar pose.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel, leaf
from .records import vec

CIRCLE = 0
SETPOINT = 1
LEMNISCATE = 2
CIRCLE_3D = 3
FIGURE8 = 4

PLANAR_KINDS = (CIRCLE, SETPOINT, LEMNISCATE)
N_PARAMS = 22  # the length of the generic core's parameter vector (the paper arm's record reads the first 5)


@kernel
def desired_motion(kind, params, t):
    """(p_d^e(t), its time derivative, its second time derivative) of a planar kind, 2-tuples in m, m/s, m/s^2."""
    if kind == CIRCLE:
        cx, cy, r, w, ph = params[0], params[1], params[2], params[3], params[4]
        ca, sa = math.cos(w * t + ph), math.sin(w * t + ph)
        return (cx + r * ca, cy + r * sa), (-r * w * sa, r * w * ca), (-r * w * w * ca, -r * w * w * sa)
    if kind == SETPOINT:
        return (params[0], params[1]), (0.0, 0.0), (0.0, 0.0)
    cx, cy, a, w = params[0], params[1], params[2], params[3]
    s1, c1 = math.sin(w * t), math.cos(w * t)
    s2, c2 = math.sin(2.0 * w * t), math.cos(2.0 * w * t)
    return ((cx + a * s1, cy + 0.5 * a * s2), (a * w * c1, a * w * c2),
            (-a * w * w * s1, -2.0 * a * w * w * s2))


@kernel
def rotation_about(n, theta):
    """Rot(n, theta) = cos I + sin S(n) + (1 - cos) n n^T (Rodrigues) for the unit n, row-major 9-tuple."""
    c, s = math.cos(theta), math.sin(theta)
    C = 1.0 - c
    x, y, z = n
    return (c + x * x * C, x * y * C - z * s, x * z * C + y * s,
            y * x * C + z * s, c + y * y * C, y * z * C - x * s,
            z * x * C - y * s, z * y * C + x * s, c + z * z * C)


@kernel
def _in_plane(params, a, b):
    """c + a u + b v of a 3-D kind's plane (params[0:9] = c, u, v)."""
    return (params[0] + a * params[3] + b * params[6], params[1] + a * params[4] + b * params[7],
            params[2] + a * params[5] + b * params[8])


@kernel
def _along(params, a, b):
    """a u + b v (a direction in the plane)."""
    return (a * params[3] + b * params[6], a * params[4] + b * params[7], a * params[5] + b * params[8])


@leaf
def spatial_motion(kind, params, t):
    """``desired_task`` of a 3-D kind (compiled once, called: the planar runs' loops do not carry it)."""
    zero = (0.0, 0.0, 0.0)
    R0 = (params[12], params[13], params[14], params[15], params[16], params[17], params[18], params[19], params[20])
    if kind == CIRCLE_3D:
        r, w, ph = params[9], params[10], params[11]
        ca, sa = math.cos(w * t + ph), math.sin(w * t + ph)
        u, v = (params[3], params[4], params[5]), (params[6], params[7], params[8])
        n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
        rate = params[21] * w
        Rn = rotation_about(n, rate * t)
        R = (Rn[0] * R0[0] + Rn[1] * R0[3] + Rn[2] * R0[6], Rn[0] * R0[1] + Rn[1] * R0[4] + Rn[2] * R0[7],
             Rn[0] * R0[2] + Rn[1] * R0[5] + Rn[2] * R0[8],
             Rn[3] * R0[0] + Rn[4] * R0[3] + Rn[5] * R0[6], Rn[3] * R0[1] + Rn[4] * R0[4] + Rn[5] * R0[7],
             Rn[3] * R0[2] + Rn[4] * R0[5] + Rn[5] * R0[8],
             Rn[6] * R0[0] + Rn[7] * R0[3] + Rn[8] * R0[6], Rn[6] * R0[1] + Rn[7] * R0[4] + Rn[8] * R0[7],
             Rn[6] * R0[2] + Rn[7] * R0[5] + Rn[8] * R0[8])
        return (_in_plane(params, r * ca, r * sa), _along(params, -r * w * sa, r * w * ca),
                _along(params, -r * w * w * ca, -r * w * w * sa), R, (rate * n[0], rate * n[1], rate * n[2]), zero,
                zero)
    a, b, w = params[9], params[10], params[11]
    s1, c1 = math.sin(w * t), math.cos(w * t)
    s2, c2 = math.sin(2.0 * w * t), math.cos(2.0 * w * t)
    return (_in_plane(params, a * s1, b * s2), _along(params, a * w * c1, 2.0 * b * w * c2),
            _along(params, -a * w * w * s1, -4.0 * b * w * w * s2), R0, zero, zero, zero)


@kernel
def desired_task(kind, params, t):
    """(p, p', p'', R_d, omega_d, omega_d', (phi_d, phi_d', phi_d'')) at t of any kind (module docstring).

    Units m, m/s, m/s^2, 1, rad/s, rad/s^2, (rad, rad/s, rad/s^2). A planar kind's position is ``desired_motion``'s
    with z = 0 and its orientation the rotation by phi_d about z; a 3-D kind's phi is zero.
    """
    if kind == CIRCLE or kind == SETPOINT or kind == LEMNISCATE:
        p, pd, pdd = desired_motion(kind, params, t)
        rate = params[6] * params[3] if kind == CIRCLE else 0.0
        phi = params[5] + rate * t
        c, s = math.cos(phi), math.sin(phi)
        return ((p[0], p[1], 0.0), (pd[0], pd[1], 0.0), (pdd[0], pdd[1], 0.0),
                (c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, rate), (0.0, 0.0, 0.0), (phi, rate, 0.0))
    return spatial_motion(kind, params, t)


def desired(kind: int, params, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_d, dp_d/dt, d2p_d/dt2) of a planar kind at time t [s], each (2,)."""
    p, pd, pdd = desired_motion(int(kind), vec(params), float(t))
    return np.array(p), np.array(pd), np.array(pdd)


def desired_pose(kind: int, params, t: float) -> dict[str, np.ndarray]:
    """``desired_task`` at t [s] as arrays: p, v, a (3,), R (3, 3), omega, omega_dot (3,), phi (3,)."""
    params = vec(np.pad(np.asarray(params, float), (0, N_PARAMS - len(params))))
    p, v, a, R, w, dw, phi = desired_task(int(kind), params, float(t))
    return {"p": np.array(p), "v": np.array(v), "a": np.array(a), "R": np.array(R).reshape(3, 3),
            "omega": np.array(w), "omega_dot": np.array(dw), "phi": np.array(phi)}


def plane_basis(normal) -> tuple[np.ndarray, np.ndarray]:
    """(u, v): the plane's in-plane axes for a unit normal n: u the base x axis projected into the plane and
    normalised (the y axis when n is along x), v = n x u; n = z gives u = x, v = y (the paper's plane)."""
    n = np.asarray(normal, float)
    axis = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = axis - (axis @ n) * n
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)
