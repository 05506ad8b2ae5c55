"""The null-space basis of the task rows j (m, n) of a serial chain and its q-derivatives, Eq. (2.8), any m < n.

j holds the m task rows of ``model.serial``'s frame Jacobian (``model.extended``: (x, y), (x, y, phi), (x, y, z) or
the six rows, linear then angular); r = n - m is the degree of redundancy.

- r = 1: N(q) is the generalised cross product of the rows of j, N_k = det[j; e_k^T] = (-1)^(m+k) det j_(-k)
  (j without column k), so j N = 0 and ||N||^2 = det(j j^T) (Cauchy-Binet). It is multilinear in the rows of j,
  and with P = j^+ = j^T (j j^T)^-1 (docs/interpretation.md, "Redundancy of any degree"):
      dN/dq_l = tr(P dj_l) N - P dj_l N,
      d2N/dq_l dq_p = [tr(P d2j_lp) - tr(P dj_p P dj_l)] N + tr(P dj_l) dN_p + P dj_p P dj_l N - P d2j_lp N
                      - P dj_l dN_p,
  (dj_l = dj/dq_l; the derivative of N = det(F) F^-1 e_m, F = [j; y^T], for a fixed y with y . N != 0, evaluated
  at y = N, where F^-1[:, :m] = j^+). For m = 2 (n = 3) N = j_row0 x j_row1, the closed form of
  ``model.kinematics.null_space``. ``normalized`` divides by ||N||.
- r > 1: the reduced-gradient basis j = [j_B | j_R], j_B the m columns of the basic joints (``TaskObjective.basic``:
  the first m for the planar position task; for m > 2 chosen once per run, ``model.extended.basic_joints``),
  Z(q) = [-j_B^-1 j_R; I_r] (n, r; rows in the joints' order), so j Z = 0 and Z has rank r wherever det j_B != 0
  (its singular set). dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0] and
  d2Z/dq_l dq_p = [-j_B^-1 (dj_B/dq_p dZ_B/dq_l + dj_B/dq_l dZ_B/dq_p + d2j/dq_l dq_p Z); 0] (Z_B the top m rows).
  With h = j_B^-T g_B (g = grad A), the extended task's rows d e^a/dq act on a vector without dZ: g_B . dZ_B[:, a] x =
  -h . D(x) Z[:, a] with D(x) = sum_l (dj/dq_l) x_l, so e^a-dot = Z^T (cK qd - D(qd)^T h) for the sensor and
  ((d e^a/dq)^T y)_k = cK_k (Z y)_k - h . (dj/dq_k) Z y for the transpose law (``reduced_gradient_rate``,
  ``reduced_gradient_transpose``); dZ itself (``full``) only where d e^a/dq is read as a matrix.

The second derivative of j for revolute joints, with lo = min(k, l), hi = max(k, l), ``model.serial``'s
dJ_lin[:, k, l] = z_lo x J_lin[:, hi] and dz_k/dq_l = [l < k] z_l x z_k:

    d2 J_lin[:, k] / dq_l dq_p = [p < lo] (z_p x z_lo) x J_lin[:, hi] + z_lo x dJ_lin[:, hi, p],
    d2 z_k / dq_l dq_p = [l < k] ([p < l] (z_p x z_l) x z_k + [p < k] z_l x (z_p x z_k)).

The m = 2 kernels (the planar position task) are the closed forms of 2 x 2 algebra; the others take LU
(``model.small_linalg``); ``model.extended`` compiles into a loop the ones of its task only. ``rows`` are the task's
rows of the frame Jacobian (``TaskObjective.rows``). They read the frames of ``model.serial`` from a ``ChainData``
and j from the first m rows of ``TaskData.J``, and write into the ``TaskData``; none allocates.
"""

from __future__ import annotations

import math

from .jit import kernel
from .serial import jacobian_derivative_along
from .small_linalg import lu_factor, lu_solve, lu_solve_transposed
from .spatial import ZERO, add, cross, row3


@kernel
def _cross_rows(a0, a1, a2, b0, b1, b2):
    """(a0, a1, a2) x (b0, b1, b2)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def jacobian_second(data, k, l, p):
    """d2 J_lin[:, k] / dq_l dq_p of a revolute chain (module docstring), after ``kinematic_hessian``."""
    lo, hi = min(k, l), max(k, l)
    zlo = row3(data.z, lo)
    term = cross(zlo, (data.dJ[0, hi, p], data.dJ[1, hi, p], data.dJ[2, hi, p]))
    if p < lo:
        term = add(term, cross(cross(row3(data.z, p), zlo), (data.J[0, hi], data.J[1, hi], data.J[2, hi])))
    return term


@kernel
def angular_second(data, k, l, p):
    """d2 z_k / dq_l dq_p, the angular rows' second derivative (module docstring)."""
    if l >= k:
        return ZERO
    zl, zk, zp = row3(data.z, l), row3(data.z, k), row3(data.z, p)
    term = ZERO
    if p < l:
        term = cross(cross(zp, zl), zk)
    if p < k:
        term = add(term, cross(zl, cross(zp, zk)))
    return term


@kernel
def task_second(data, rows, m, n, l, p, D2):
    """D2[i, k] = d2 j_ik / dq_l dq_p for the m task rows."""
    for k in range(n):
        lin = jacobian_second(data, k, l, p)
        ang = angular_second(data, k, l, p)
        for i in range(m):
            row = rows[i]
            D2[i, k] = lin[row] if row < 3 else ang[row - 3]


# ---------------------------------------------------------------------------------------------
# m = 2: the planar position task.


@kernel
def cross_null_row(data, task, normalized):
    """N = j_row0 x j_row1 and dN[:, 0, l] = dN/dq_l (n = 3, r = 1), Eq. (2.8); unit N if ``normalized``."""
    J, dJ, Z, dZ = data.J, data.dJ, task.Z, task.dZ
    N = _cross_rows(J[0, 0], J[0, 1], J[0, 2], J[1, 0], J[1, 1], J[1, 2])
    for l in range(3):
        d = add(_cross_rows(dJ[0, 0, l], dJ[0, 1, l], dJ[0, 2, l], J[1, 0], J[1, 1], J[1, 2]),
                _cross_rows(J[0, 0], J[0, 1], J[0, 2], dJ[1, 0, l], dJ[1, 1, l], dJ[1, 2, l]))
        for i in range(3):
            dZ[i, 0, l] = d[i]
    if not normalized:
        for i in range(3):
            Z[i, 0] = N[i]
        return
    nu = math.sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2])
    inv = 1.0 / nu
    task.nu[0] = nu
    for i in range(3):
        Z[i, 0] = N[i] * inv
    for l in range(3):  # d(N/nu) = (I - Nu Nu^T) dN / nu
        proj = Z[0, 0] * dZ[0, 0, l] + Z[1, 0] * dZ[1, 0, l] + Z[2, 0] * dZ[2, 0, l]
        task.nu[1 + l] = proj  # d nu / dq_l
        for i in range(3):
            dZ[i, 0, l] = (dZ[i, 0, l] - Z[i, 0] * proj) * inv


@kernel
def reduced_gradient_basis_2(data, task, n, full):
    """Z = [-j_B^-1 j_R; I], h = j_B^-T g_B and, if ``full``, dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0] (m = 2,
    r = n - 2 > 1, module docstring); g = task.g."""
    J, dJ, Z, dZ, g, h = data.J, data.dJ, task.Z, task.dZ, task.g, task.h
    r = n - 2
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    b00, b01, b10, b11 = J[1, 1] / det, -J[0, 1] / det, -J[1, 0] / det, J[0, 0] / det
    for a in range(r):
        c0, c1 = J[0, 2 + a], J[1, 2 + a]
        Z[0, a] = -(b00 * c0 + b01 * c1)
        Z[1, a] = -(b10 * c0 + b11 * c1)
        for i in range(2, n):
            Z[i, a] = 1.0 if i == 2 + a else 0.0
    h[0], h[1] = b00 * g[0] + b10 * g[1], b01 * g[0] + b11 * g[1]
    if not full:
        return
    for l in range(n):
        for a in range(r):
            # (dj/dq_l) Z[:, a] = dj_B Z_B + dj_R[:, a]
            x0 = dJ[0, 0, l] * Z[0, a] + dJ[0, 1, l] * Z[1, a] + dJ[0, 2 + a, l]
            x1 = dJ[1, 0, l] * Z[0, a] + dJ[1, 1, l] * Z[1, a] + dJ[1, 2 + a, l]
            dZ[0, a, l] = -(b00 * x0 + b01 * x1)
            dZ[1, a, l] = -(b10 * x0 + b11 * x1)  # rows 2.. of dZ stay 0 (``task_data`` allocates zeros)


@kernel
def cross_null_row_d2(data, task, normalized):
    """d2N[:, 0, l, p] of N = j_row0 x j_row1 (n = 3), after ``cross_null_row``; quotient rule if ``normalized``.

    d2(a x b) = d2a x b + da_l x db_p + da_p x db_l + a x d2b, a and b the rows of j.
    """
    J, dJ, Z, dZ, d2Z = data.J, data.dJ, task.Z, task.dZ, task.d2Z
    for l in range(3):
        for p in range(l, 3):
            s0, s1, s2 = jacobian_second(data, 0, l, p), jacobian_second(data, 1, l, p), jacobian_second(data, 2, l, p)
            d = add(add(_cross_rows(s0[0], s1[0], s2[0], J[1, 0], J[1, 1], J[1, 2]),
                        _cross_rows(dJ[0, 0, l], dJ[0, 1, l], dJ[0, 2, l], dJ[1, 0, p], dJ[1, 1, p], dJ[1, 2, p])),
                    add(_cross_rows(dJ[0, 0, p], dJ[0, 1, p], dJ[0, 2, p], dJ[1, 0, l], dJ[1, 1, l], dJ[1, 2, l]),
                        _cross_rows(J[0, 0], J[0, 1], J[0, 2], s0[1], s1[1], s2[1])))
            for i in range(3):
                d2Z[i, 0, l, p] = d[i]
                d2Z[i, 0, p, l] = d[i]
    if not normalized:
        return
    # Z, dZ hold Nu = N/nu and dNu; rebuild N = nu Nu, dN = nu dNu + Nu dnu and differentiate N/nu twice.
    nu = task.nu[0]
    for l in range(3):
        for p in range(l, 3):
            dnu_l, dnu_p = task.nu[1 + l], task.nu[1 + p]
            N_dN = 0.0  # dN_l . dN_p + N . d2N
            for i in range(3):
                dNl = nu * dZ[i, 0, l] + Z[i, 0] * dnu_l
                dNp = nu * dZ[i, 0, p] + Z[i, 0] * dnu_p
                N_dN += dNl * dNp + nu * Z[i, 0] * d2Z[i, 0, l, p]
            d2nu = N_dN / nu - dnu_l * dnu_p / nu
            for i in range(3):
                dNl = nu * dZ[i, 0, l] + Z[i, 0] * dnu_l
                dNp = nu * dZ[i, 0, p] + Z[i, 0] * dnu_p
                x = (d2Z[i, 0, l, p] / nu - (dNl * dnu_p + dNp * dnu_l + nu * Z[i, 0] * d2nu) / nu**2
                     + 2.0 * Z[i, 0] * dnu_l * dnu_p / nu**2)
                d2Z[i, 0, l, p] = x
                d2Z[i, 0, p, l] = x


@kernel
def reduced_gradient_basis_2_d2(data, task, n, Binv):
    """d2Z[:, a, l, p] of the reduced-gradient basis (m = 2, module docstring), after ``reduced_gradient_basis_2``."""
    dJ, Z, dZ, d2Z = data.dJ, task.Z, task.dZ, task.d2Z
    b00, b01, b10, b11 = Binv
    r = n - 2
    for l in range(n):
        for p in range(l, n):
            for a in range(r):
                x0 = (dJ[0, 0, p] * dZ[0, a, l] + dJ[0, 1, p] * dZ[1, a, l]
                      + dJ[0, 0, l] * dZ[0, a, p] + dJ[0, 1, l] * dZ[1, a, p])
                x1 = (dJ[1, 0, p] * dZ[0, a, l] + dJ[1, 1, p] * dZ[1, a, l]
                      + dJ[1, 0, l] * dZ[0, a, p] + dJ[1, 1, l] * dZ[1, a, p])
                for k in range(n):  # (d2j/dq_l dq_p) Z[:, a]
                    if Z[k, a] != 0.0:
                        s = jacobian_second(data, k, l, p)
                        x0 += s[0] * Z[k, a]
                        x1 += s[1] * Z[k, a]
                v0, v1 = -(b00 * x0 + b01 * x1), -(b10 * x0 + b11 * x1)
                d2Z[0, a, l, p] = d2Z[0, a, p, l] = v0
                d2Z[1, a, l, p] = d2Z[1, a, p, l] = v1
                for i in range(2, n):
                    d2Z[i, a, l, p] = d2Z[i, a, p, l] = 0.0


# ---------------------------------------------------------------------------------------------
# Any m: the generalised cross product (r = 1) and the reduced-gradient basis (r > 1).


@kernel
def gcp_null_row(data, task, rows, m, n):
    """N (task.N) and dN[:, l] = dN/dq_l (task.dN) of the generalised cross product of the m rows of j (r = 1), and
    P = j^+ (task.P), T_l = tr(P dj_l), V_l = dj_l N for the second derivative (module docstring)."""
    J, A, piv, N, P, y = task.J, task.lu, task.piv, task.N, task.P, task.y
    for k in range(n):  # N_k = (-1)^(m+k) det j_(-k)
        for i in range(m):
            c2 = 0
            for c in range(n):
                if c != k:
                    A[i, c2] = J[i, c]
                    c2 += 1
        d = lu_factor(A, piv, m)
        N[k] = d if (m + k) % 2 == 0 else -d
    G = task.G  # j j^T, then P^T = (j j^T)^-1 j column by column
    for i in range(m):
        for i2 in range(i, m):
            acc = 0.0
            for c in range(n):
                acc += J[i, c] * J[i2, c]
            G[i, i2] = acc
            G[i2, i] = acc
    lu_factor(G, piv, m)
    for c in range(n):
        for i in range(m):
            y[i] = J[i, c]
        lu_solve(G, piv, y, m)
        for i in range(m):
            P[c, i] = y[i]
    for l in range(n):
        t = 0.0
        for i in range(m):
            row = rows[i]
            v = 0.0
            for c in range(n):
                d = data.dJ[row, c, l]
                t += P[c, i] * d
                v += d * N[c]
            task.V[l, i] = v
        task.T[l] = t
        for k in range(n):
            acc = t * N[k]
            for i in range(m):
                acc -= P[k, i] * task.V[l, i]
            task.dN[k, l] = acc


@kernel
def gcp_basis(task, normalized, n):
    """Z[:, 0] = N (or N/||N||) and dZ[:, 0, l] its derivative, after ``gcp_null_row``; task.nu = (||N||, d||N||/dq)."""
    N, dN, Z, dZ = task.N, task.dN, task.Z, task.dZ
    if not normalized:
        for k in range(n):
            Z[k, 0] = N[k]
            for l in range(n):
                dZ[k, 0, l] = dN[k, l]
        return
    nu2 = 0.0
    for k in range(n):
        nu2 += N[k] * N[k]
    nu = math.sqrt(nu2)
    task.nu[0] = nu
    for k in range(n):
        Z[k, 0] = N[k] / nu
    for l in range(n):  # d(N/nu) = (I - Nu Nu^T) dN / nu; d nu/dq_l = Nu . dN_l
        task.nu[1 + l] = 0.0
        for k in range(n):
            task.nu[1 + l] += Z[k, 0] * dN[k, l]
        for k in range(n):
            dZ[k, 0, l] = (dN[k, l] - Z[k, 0] * task.nu[1 + l]) / nu


@kernel
def gcp_basis_d2(data, task, rows, normalized, m, n):
    """d2Z[:, 0, l, p] of the generalised cross product (module docstring), after ``gcp_null_row`` and ``gcp_basis``;
    the quotient rule of N/||N|| if ``normalized``."""
    N, dN, P, T, V, B, D2, x, d2Z = task.N, task.dN, task.P, task.T, task.V, task.B, task.D2, task.y, task.d2Z
    for l in range(n):  # B_l = dj_l P (m x m)
        for i in range(m):
            row = rows[i]
            for i2 in range(m):
                acc = 0.0
                for c in range(n):
                    acc += data.dJ[row, c, l] * P[c, i2]
                B[l, i, i2] = acc
    for l in range(n):
        for p in range(l, n):
            task_second(data, rows, m, n, l, p, D2)
            tr2 = 0.0  # tr(P d2j) - tr(P dj_p P dj_l)
            for i in range(m):
                for c in range(n):
                    tr2 += P[c, i] * D2[i, c]
                for i2 in range(m):
                    tr2 -= B[p, i, i2] * B[l, i2, i]
            for i in range(m):  # x = dj_p P dj_l N - d2j N - dj_l dN_p
                row = rows[i]
                acc = 0.0
                for i2 in range(m):
                    acc += B[p, i, i2] * V[l, i2]
                for c in range(n):
                    acc -= D2[i, c] * N[c] + data.dJ[row, c, l] * dN[c, p]
                x[i] = acc
            for k in range(n):
                val = tr2 * N[k] + T[l] * dN[k, p]
                for i in range(m):
                    val += P[k, i] * x[i]
                d2Z[k, 0, l, p] = val
                d2Z[k, 0, p, l] = val
    if not normalized:
        return
    nu = task.nu[0]
    for l in range(n):
        for p in range(l, n):
            dnu_l, dnu_p = task.nu[1 + l], task.nu[1 + p]
            acc = 0.0  # dN_l . dN_p + N . d2N
            for k in range(n):
                acc += dN[k, l] * dN[k, p] + N[k] * d2Z[k, 0, l, p]
            d2nu = acc / nu - dnu_l * dnu_p / nu
            for k in range(n):
                val = (d2Z[k, 0, l, p] / nu - (dN[k, l] * dnu_p + dN[k, p] * dnu_l + N[k] * d2nu) / nu**2
                       + 2.0 * N[k] * dnu_l * dnu_p / nu**3)
                d2Z[k, 0, l, p] = val
                d2Z[k, 0, p, l] = val


@kernel
def reduced_gradient_basis(data, task, rows, basic, m, n, full):
    """Z = [-j_B^-1 j_R; I], h = j_B^-T g_B and, if ``full``, dZ/dq_l = [-j_B^-1 (dj/dq_l) Z; 0] (r = n - m > 1,
    module docstring), j_B's LU in task.lu; the basic joints are basic[:m] (j_B = j[:, basic[:m]]), the others
    basic[m:] (row basic[m + a] of Z is e_a); g = task.g."""
    J, A, piv, Z, dZ, y, h = task.J, task.lu, task.piv, task.Z, task.dZ, task.y, task.h
    r = n - m
    for i in range(m):
        for c in range(m):
            A[i, c] = J[i, basic[c]]
    lu_factor(A, piv, m)
    for a in range(r):
        for i in range(m):
            y[i] = J[i, basic[m + a]]
        lu_solve(A, piv, y, m)
        for i in range(m):
            Z[basic[i], a] = -y[i]
        for i in range(m, n):
            Z[basic[i], a] = 1.0 if i == m + a else 0.0
    for i in range(m):
        h[i] = task.g[basic[i]]
    lu_solve_transposed(A, piv, h, m)
    if not full:
        return
    for l in range(n):
        for a in range(r):
            for i in range(m):  # (dj/dq_l) Z[:, a] = dj_B Z_B + dj_R[:, a]
                row = rows[i]
                acc = data.dJ[row, basic[m + a], l]
                for c in range(m):
                    acc += data.dJ[row, basic[c], l] * Z[basic[c], a]
                y[i] = acc
            lu_solve(A, piv, y, m)
            for i in range(m):
                dZ[basic[i], a, l] = -y[i]  # the rows basic[m:] stay 0 (``task_data`` allocates zeros)


@kernel
def _row_weights(h, rows, m):
    """(wl, wa): h spread on the frame Jacobian's linear and angular rows (h_i on row rows[i])."""
    l0 = l1 = l2 = a0 = a1 = a2 = 0.0
    for i in range(m):
        r, hi = rows[i], h[i]
        if r == 0:
            l0 += hi
        elif r == 1:
            l1 += hi
        elif r == 2:
            l2 += hi
        elif r == 3:
            a0 += hi
        elif r == 4:
            a1 += hi
        else:
            a2 += hi
    return (l0, l1, l2), (a0, a1, a2)


@kernel
def reduced_gradient_rate(data, task, rows, basic, cK, x, m, n, out, at):
    """out[at + a] = (d e^a_a/dq) x of the reduced-gradient basis (r = n - m > 1) without dZ, after
    ``reduced_gradient_basis``: with D(x) = sum_l (dj/dq_l) x_l, so that g_B . dZ_B[:, a] x = -h . D(x) Z[:, a],

        (d e^a/dq) x = Z^T (cK x - D(x)^T h),   cK x the diagonal Hessian of A times x (Eq. (2.9)).

    For x = qd this is the e^a-dot of Eq. (2.10); D(x)^T h in O(n m) from the frames
    (``serial.jacobian_derivative_along``), instead of dZ's n r solves over the kinematic Hessian.
    """
    u, h, Z = task.u, task.h, task.Z
    wl, wa = _row_weights(h, rows, m)
    jacobian_derivative_along(data, wl, wa, x, n, False, u)
    for c in range(n):
        u[c] = cK[c] * x[c] - u[c]
    for a in range(n - m):
        acc = u[basic[m + a]]
        for i in range(m):
            acc += Z[basic[i], a] * u[basic[i]]
        out[at + a] = acc


@kernel
def reduced_gradient_transpose(data, task, rows, basic, cK, y, m, n, out):
    """out += (d e^a/dq)^T y[m:] of the reduced-gradient basis (r = n - m > 1) without dZ, after
    ``reduced_gradient_basis``: with z = Z y[m:] (the r components of y after its m task rows),

        ((d e^a/dq)^T y)_k = cK_k z_k - h . (dj/dq_k) z,

    the e^a rows of the transpose law v = J^T u (3.13) without forming them (``model.extended.transpose_times``);
    h . (dj/dq_k) z in O(n m) from the frames (``serial.jacobian_derivative_along``). out is not z's array.
    """
    z, h, Z, d = task.u, task.h, task.Z, task.T
    for i in range(m, n):
        z[basic[i]] = y[i]
    for i in range(m):
        acc = 0.0
        for a in range(n - m):
            acc += Z[basic[i], a] * y[m + a]
        z[basic[i]] = acc
    wl, wa = _row_weights(h, rows, m)
    jacobian_derivative_along(data, wl, wa, z, n, True, d)
    for k in range(n):
        out[k] += cK[k] * z[k] - d[k]


@kernel
def reduced_gradient_basis_d2(data, task, rows, basic, m, n):
    """d2Z[:, a, l, p] of the reduced-gradient basis (module docstring), after ``reduced_gradient_basis``."""
    A, piv, Z, dZ, d2Z, D2, y = task.lu, task.piv, task.Z, task.dZ, task.d2Z, task.D2, task.y
    r = n - m
    for l in range(n):
        for p in range(l, n):
            task_second(data, rows, m, n, l, p, D2)
            for a in range(r):
                for i in range(m):
                    row = rows[i]
                    acc = D2[i, basic[m + a]]
                    for c in range(m):
                        k = basic[c]
                        acc += data.dJ[row, k, p] * dZ[k, a, l] + data.dJ[row, k, l] * dZ[k, a, p] + D2[i, k] * Z[k, a]
                    y[i] = acc
                lu_solve(A, piv, y, m)
                for i in range(m):
                    d2Z[basic[i], a, l, p] = d2Z[basic[i], a, p, l] = -y[i]
                for i in range(m, n):
                    d2Z[basic[i], a, l, p] = d2Z[basic[i], a, p, l] = 0.0
