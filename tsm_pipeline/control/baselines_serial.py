"""The task-space baselines osc and jt_pd over n joints on arrays: the laws of ``control.osc`` and ``control.jt_pd``
for a serial chain (the generic core).

Both laws read J_hat = j(q, X_hat), the end-effector rows of the Jacobian of the chain with the estimated link
lengths (``chain_hat``), and its rate J_hat-dot(q, u) u (``model.serial.frame_bias_acceleration``), and the model
terms M_hat qdd + C_hat(q, u) u + G_hat by the RNEA of the chain ``chain_m`` (the true chain: an arm on the
generic core has no inertial estimate yet, as ``uncertainty.Y_hat: null`` on the paper's arm). The
pseudo-inverse is J_hat# y = J_hat^T (J_hat J_hat^T + mu^2 I)^-1 y (2 x 2), P = I - J_hat# J_hat:

- osc (Nakanishi et al. 2008): qdd_r = J_hat# (pdd_d - K_d e-dot - K_p e - J_hat-dot qd) + P xi,
  xi = -K_dn qd - k_A grad A, v = M_hat qdd_r + C_hat qd + G_hat; with ``torque_null`` P xi is added to the
  torque instead;
- jt_pd (Cheah et al. 2003, with our feed-forward): qd_d = J_hat# pd_d, qdd_d = J_hat# (pdd_d - J_hat-dot(q,
  qd_d) qd_d), v = -J_hat^T (K_p e + K_v e-dot) - K_q (qd - qd_d) + M_hat qdd_d + C_hat(q, qd_d) qd_d + G_hat
  - P k_N grad A.

For n = 3 with the paper arm's physical parameters they are the closed forms' laws (tests/test_baselines_serial.py).
Vectors are arrays of n; ``u``, ``a`` are work vectors of n the caller owns; the torque is written into ``v``.
"""

from __future__ import annotations

from ..model.jit import kernel
from ..model.serial import forward_kinematics, frame_bias_acceleration, frame_jacobian, link_inertias, rnea


@kernel
def _pinv2(J, mu2, y0, y1, n):
    """(J J^T + mu2 I)^-1 y for the 2 x n J (the end-effector rows of a Jacobian), a 2-tuple."""
    a00, a01, a11 = mu2, 0.0, mu2
    for k in range(n):
        a00 += J[0, k] * J[0, k]
        a01 += J[0, k] * J[1, k]
        a11 += J[1, k] * J[1, k]
    det = a00 * a11 - a01 * a01
    return (a11 * y0 - a01 * y1) / det, (a00 * y1 - a01 * y0) / det


@kernel
def _transpose_into(J, b0, b1, out, n):
    """out = J^T (b0, b1) for the 2 x n J."""
    for k in range(n):
        out[k] = J[0, k] * b0 + J[1, k] * b1


@kernel
def _null_project_into(J, mu2, xi, out, n):
    """out = P xi = xi - J_hat# (J_hat xi), the part of xi that J_hat does not see."""
    j0 = j1 = 0.0
    for k in range(n):
        j0 += J[0, k] * xi[k]
        j1 += J[1, k] * xi[k]
    y0, y1 = _pinv2(J, mu2, j0, j1, n)
    for k in range(n):
        out[k] = xi[k] - (J[0, k] * y0 + J[1, k] * y1)


@kernel
def estimated_jacobian(chain_hat, data_hat, q, qd):
    """J_hat (data_hat.J, rows 0-1) and J_hat-dot(q, qd) qd (data_hat.a_ee[0:2]) of the chain with X_hat at q."""
    forward_kinematics(chain_hat, data_hat, q)
    frame_jacobian(chain_hat, data_hat)
    frame_bias_acceleration(chain_hat, data_hat, qd)


@kernel
def model_torque_into(chain_m, data_m, q, u, a, out, n):
    """out = M_hat(q) a + C_hat(q, u) u + G_hat(q) by the RNEA of ``chain_m``, Eq. (2.1)."""
    forward_kinematics(chain_m, data_m, q)
    link_inertias(chain_m, data_m)
    rnea(chain_m, data_m, u, a, 1.0)
    for k in range(n):
        out[k] = data_m.tau[k]


@kernel
def osc_serial_law(chain_hat, data_hat, chain_m, data_m, q, qd, e, ed, pdd, gains, obj, n, v, u, a):
    """Torque v of the operational-space law over n joints (module docstring; ``control.osc.osc_law``).

    ``e``, ``ed`` the seen task error and its rate (e^e: the first two components), ``pdd`` = p_d'' (2-tuple),
    ``gains`` the Osc record (its Y_hat is not read: ``chain_m`` is the model), ``obj`` the TaskObjective of A.
    """
    estimated_jacobian(chain_hat, data_hat, q, qd)
    J = data_hat.J
    b0 = pdd[0] - gains.Kd * ed[0] - gains.Kp * e[0] - data_hat.a_ee[0]
    b1 = pdd[1] - gains.Kd * ed[1] - gains.Kp * e[1] - data_hat.a_ee[1]
    y0, y1 = _pinv2(J, gains.mu2, b0, b1, n)
    _transpose_into(J, y0, y1, a, n)  # the task part J_hat# (xdd_r - J_hat-dot qd)
    for k in range(n):  # xi = -K_dn qd - k_A grad A, grad A = c_A K_A (q - q_rest) of (2.9)
        u[k] = -gains.Kdn * qd[k] - gains.kA * obj.cK[k] * (q[k] - obj.q_rest[k])
    _null_project_into(J, gains.mu2, u, v, n)  # v holds P xi for now
    if gains.torque_null:
        for k in range(n):
            u[k] = v[k]
        model_torque_into(chain_m, data_m, q, qd, a, v, n)
        for k in range(n):
            v[k] += u[k]
        return
    for k in range(n):
        a[k] += v[k]
    model_torque_into(chain_m, data_m, q, qd, a, v, n)


@kernel
def jt_pd_serial_law(chain_hat, data_hat, chain_m, data_m, q, qd, e, ed, pt, gains, obj, n, v, u, a):
    """Torque v of the approximate-Jacobian transpose law with feed-forward over n joints (module docstring;
    ``control.jt_pd.jt_pd_law``). ``pt`` = (p_d, p_d', p_d''), ``gains`` the JtPd record (Y_hat not read)."""
    _, ped, pedd = pt
    forward_kinematics(chain_hat, data_hat, q)
    frame_jacobian(chain_hat, data_hat)
    J = data_hat.J
    y0, y1 = _pinv2(J, gains.mu2, ped[0], ped[1], n)
    _transpose_into(J, y0, y1, u, n)  # qd_d = J_hat# pd_d
    frame_bias_acceleration(chain_hat, data_hat, u)  # J_hat-dot(q, qd_d) qd_d
    y0, y1 = _pinv2(J, gains.mu2, pedd[0] - data_hat.a_ee[0], pedd[1] - data_hat.a_ee[1], n)
    _transpose_into(J, y0, y1, a, n)  # qdd_d
    model_torque_into(chain_m, data_m, q, u, a, v, n)  # v holds the feed-forward for now
    f0, f1 = gains.Kp * e[0] + gains.Kv * ed[0], gains.Kp * e[1] + gains.Kv * ed[1]
    for k in range(n):
        v[k] -= J[0, k] * f0 + J[1, k] * f1 + gains.Kq * (qd[k] - u[k])
        a[k] = gains.k_null * obj.cK[k] * (q[k] - obj.q_rest[k])  # k_N grad A
    _null_project_into(J, gains.mu2, a, u, n)
    for k in range(n):
        v[k] -= u[k]
