"""Dense linear algebra of the task's small matrices (m x m, m <= 6), in place and allocation-free.

LU with partial pivoting for the determinants of the generalised cross product and the solves with j_B of the
reduced-gradient basis (``model.null_space``; its h = j_B^-T g_B by the transposed solve), and the solve with
J J^T + mu^2 I of the baselines' pseudo-inverse (``control.redundancy_serial``), whose 2 x 2 case keeps the closed
form of the planar position task.
"""

from __future__ import annotations

from .jit import kernel


@kernel
def lu_factor(A, piv, m):
    """P A = L U in place (L unit lower, U upper in A; piv[i] the row swapped into i); returns det A.

    A zero pivot gives det 0 and leaves that column unreduced (a later solve divides by zero: inf/nan).
    """
    det = 1.0
    for c in range(m):
        best, row = abs(A[c, c]), c
        for i in range(c + 1, m):
            if abs(A[i, c]) > best:
                best, row = abs(A[i, c]), i
        piv[c] = row
        if row != c:
            det = -det
            for k in range(m):
                A[c, k], A[row, k] = A[row, k], A[c, k]
        d = A[c, c]
        det *= d
        if d == 0.0:
            continue
        for i in range(c + 1, m):
            f = A[i, c] / d
            A[i, c] = f
            for k in range(c + 1, m):
                A[i, k] -= f * A[c, k]
    return det


@kernel
def lu_solve(A, piv, b, m):
    """b <- A^-1 b after ``lu_factor(A, piv, m)``."""
    for c in range(m):
        r = piv[c]
        if r != c:
            b[c], b[r] = b[r], b[c]
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= A[i, k] * b[k]
        b[i] = acc
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, m):
            acc -= A[i, k] * b[k]
        b[i] = acc / A[i, i]


@kernel
def lu_solve_transposed(A, piv, b, m):
    """b <- A^-T b after ``lu_factor(A, piv, m)``: P A = L U, so A^T = U^T L^T P; solve U^T, then L^T, then undo the
    row swaps in reverse order."""
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc -= A[k, i] * b[k]
        b[i] = acc / A[i, i]
    for i in range(m - 1, -1, -1):
        acc = b[i]
        for k in range(i + 1, m):
            acc -= A[k, i] * b[k]
        b[i] = acc
    for c in range(m - 1, -1, -1):
        r = piv[c]
        if r != c:
            b[c], b[r] = b[r], b[c]


@kernel
def gram_solve(J, mu2, y, G, piv, m, n):
    """y <- (J J^T + mu2 I)^-1 y for the first m rows of J (m x n); G (m, m), piv (m,) are workspace.

    m = 2: the closed form ((a11 y0 - a01 y1)/det, (a00 y1 - a01 y0)/det) of the planar position task.
    """
    if m == 2:
        a00, a01, a11 = mu2, 0.0, mu2
        for k in range(n):
            a00 += J[0, k] * J[0, k]
            a01 += J[0, k] * J[1, k]
            a11 += J[1, k] * J[1, k]
        det = a00 * a11 - a01 * a01
        y0, y1 = y[0], y[1]
        y[0], y[1] = (a11 * y0 - a01 * y1) / det, (a00 * y1 - a01 * y0) / det
        return
    for i in range(m):
        for j in range(i, m):
            acc = mu2 if i == j else 0.0
            for k in range(n):
                acc += J[i, k] * J[j, k]
            G[i, j] = acc
            G[j, i] = acc
    lu_factor(G, piv, m)
    lu_solve(G, piv, y, m)
