"""The least-torque perfect tracker: the joint motion that tracks p_d exactly and needs the least torque.

On the torque window [t0, t1], over joint motions q(t) of a ``SerialArm`` (any n, m),

    minimise   (1/2) sqrt(int ||v||^2 dt)   (the L2 reading)   or   (1/2) int ||v|| dt   (the integral reading)
    subject to f_e(q(t), X) = p_d(t) on [t0, t1] (2.5),  v = M qdd + C qd + G + D   (2.1), (2.3)
               q_lower <= q(t) <= q_upper,  |qd_i(t)| <= qd_max_i      (``Constraints``; each may be absent)

with the state at t0 free. Joint-space collocation, so nothing breaks where a parameterisation of the
self-motion would (the stretched elbow of a 3R): q(t) is a B-spline of degree k on N uniform intervals
(N + k coefficients per joint), the task is an equality constraint at the N + k Greville abscissae (what
leaves (n - m)(N + k) degrees of freedom, the self-motion), the torque norm is integrated by Gauss-Legendre
on each interval, and the joint bounds are linear inequalities on the coefficients and on the coefficients
of qd (the convex-hull property of B-splines: they bound q(t) and qd(t) everywhere, conservatively by
O(h^2)).

The solver is a feasible Newton SQP of our own on scipy.sparse KKT solves (docs/interpretation.md, "Torque
floors", says why not scipy.optimize): the Hessian of the Lagrangian from finite differences of the arm's
torque (per quadrature point, so the cost is a fixed number of vectorised torque evaluations whatever the
arm), a Levenberg-Marquardt shift steered by the ratio of actual to predicted decrease, every trial step
projected back onto the task manifold, the linear inequalities by a log barrier whose weight falls to
zero, with a fraction-to-the-boundary rule. The integral reading is minimised by the same Newton steps
on int ||v|| (its Hessian is that of iteratively reweighted least squares, weights 1/||v||, less the
rank-one term along v, plus the curvature term). The friction's sign(qd) is smoothed to tanh(qd / delta)
(``SerialArm.torque``'s ``smooth``); the reported numbers are the optimal spline evaluated with the exact
sign (sign(0) = 0) on a fine grid. Pure functions of arrays and parameters; no I/O.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .metrics import torque_norms

if TYPE_CHECKING:  # the arm's module imports the compiled model; this one runs without it (the report's check)
    from .arm import SerialArm

READINGS = ("l2", "integral")  # the two readings of the paper's torque norm (docs/interpretation.md)
SMOOTHING_RATE = 0.5  # delta of tanh(qd / delta) per second of knot spacing [rad/s^2]: delta -> 0 with the knots
MARGIN_RATE = 0.01  # bounds tightened by this times the knot spacing [rad/s, rad/s^2]: room for the next level


@dataclass(frozen=True)
class Constraints:
    """The admissible joint motions besides the task: joint bounds [rad] and joint-speed limits [rad/s].

    Each array has one entry per joint; +-inf (or None for the whole array) means no bound.
    """

    name: str
    q_lower: np.ndarray | None = None
    q_upper: np.ndarray | None = None
    qd_max: np.ndarray | None = None

    def tightened(self, margin: float) -> Constraints:
        """The same set with every bound moved inwards by ``margin`` (rad, rad/s)."""
        def move(b, by):
            return None if b is None else np.asarray(b, float) + by
        return replace(self, q_lower=move(self.q_lower, margin), q_upper=move(self.q_upper, -margin),
                       qd_max=move(self.qd_max, -margin))

    def holds(self, q: np.ndarray, qd: np.ndarray, slack: float = 0.0) -> bool:
        """Whether the samples q, qd (K, n) respect the bounds, each widened by ``slack`` (rad, rad/s)."""
        ok = True
        if self.q_lower is not None:
            ok &= bool(np.all(q >= np.asarray(self.q_lower) - slack))
        if self.q_upper is not None:
            ok &= bool(np.all(q <= np.asarray(self.q_upper) + slack))
        if self.qd_max is not None:
            ok &= bool(np.all(np.abs(qd) <= np.asarray(self.qd_max) + slack))
        return ok


@dataclass(frozen=True)
class Motion:
    """A joint motion q(t) as a B-spline: ``knots`` (N + 2k + 1,), ``coefficients`` (N + k, n), degree k."""

    knots: np.ndarray
    coefficients: np.ndarray
    degree: int

    @property
    def window(self) -> tuple[float, float]:
        return float(self.knots[0]), float(self.knots[-1])

    @property
    def intervals(self) -> int:
        return len(self.knots) - 2 * self.degree - 1

    def __call__(self, t: np.ndarray, nu: int = 0) -> np.ndarray:
        """The nu-th time derivative of q at the times t, (K, n)."""
        return _bspline()(self.knots, self.coefficients, self.degree, extrapolate=False)(np.asarray(t, float), nu)


@dataclass(frozen=True)
class Tracker:
    """A least-torque tracker: its motion, both torque-norm readings of it (exact friction), how well it tracks."""

    reading: str  # the reading that was minimised
    constraints: Constraints
    motion: Motion
    integral: float  # (1/2) int ||v|| dt over the window, exact sign(qd) [N m s]
    l2: float  # (1/2) sqrt(int ||v||^2 dt) [N m s^1/2]
    smoothed: float  # the minimised reading with the last smoothing of sign(qd)
    task_error: float  # max ||f_e(q(t)) - p_d(t)|| on the evaluation grid [m]
    iterations: int  # KKT solves (Newton steps, rejected ones included) over the whole continuation
    t: np.ndarray = field(repr=False)  # the evaluation grid [s]
    tau: np.ndarray = field(repr=False)  # v on it (K, n) [N m]

    @property
    def value(self) -> float:
        """The minimised reading."""
        return self.l2 if self.reading == "l2" else self.integral


# --- B-spline collocation ------------------------------------------------------------------------


def _bspline():
    """scipy's BSpline, imported where a spline is evaluated: scipy.interpolate takes 0.25 s to import, which a
    report that reads its floors back from its cache does not need."""
    from scipy.interpolate import BSpline

    return BSpline


def uniform_knots(window: tuple[float, float], intervals: int, degree: int) -> np.ndarray:
    """Clamped uniform knots on ``window``: ``intervals`` pieces, end knots repeated degree + 1 times."""
    inner = np.linspace(window[0], window[1], intervals + 1)
    return np.concatenate([np.full(degree, inner[0]), inner, np.full(degree, inner[-1])])


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """The Greville abscissae: the mean of each basis function's inner knots (one per coefficient)."""
    nc = len(knots) - degree - 1
    return np.array([knots[j + 1:j + degree + 1].mean() for j in range(nc)])


def _band(knots: np.ndarray, degree: int, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """For each x: the first of its degree + 1 nonzero basis functions, and their values and 2 derivatives."""
    nc = len(knots) - degree - 1
    first = np.clip(np.searchsorted(knots, x, side="right") - degree - 1, 0, nc - degree - 1)
    basis = _bspline()(knots, np.eye(nc), degree, extrapolate=False)
    cols = first[:, None] + np.arange(degree + 1)
    rows = np.arange(x.size)[:, None]
    return first, [np.nan_to_num(basis(x, nu))[rows, cols] for nu in range(3)]


def _scatter(first: np.ndarray, blocks: np.ndarray, n: int, nc: int) -> sp.csr_matrix:
    """Sparse matrix from per-point blocks on the point's degree + 1 coefficients.

    ``blocks`` (P, kk, r, n): rows p r + a, columns (first_p + j) n + b (a Jacobian of per-point vectors);
    ``blocks`` (P, kk, kk, n, n): rows and columns (first_p + j) n + a, summed over p (a Hessian).
    """
    P, kk = blocks.shape[:2]
    off = np.arange(kk)
    if blocks.ndim == 4:
        r = blocks.shape[2]
        rows = np.arange(P)[:, None, None, None] * r + np.arange(r)[None, None, :, None]
        cols = (first[:, None, None, None] + off[None, :, None, None]) * n + np.arange(n)[None, None, None, :]
        shape = (P * r, nc * n)
    else:
        j = first[:, None, None, None, None] + off[None, :, None, None, None]
        lcol = first[:, None, None, None, None] + off[None, None, :, None, None]
        rows = j * n + np.arange(n)[None, None, None, :, None]
        cols = lcol * n + np.arange(n)[None, None, None, None, :]
        shape = (nc * n, nc * n)
    rows, cols = np.broadcast_arrays(rows, cols, blocks)[:2]
    return sp.csr_matrix((blocks.ravel(), (rows.ravel(), cols.ravel())), shape=shape)


_H1, _H2 = 1e-6, 1e-4  # finite-difference steps of first and second derivatives in q [rad] and qd [rad/s]


def _torque_model(arm: SerialArm, z: np.ndarray, smooth: float, rho_of: Callable[[np.ndarray], np.ndarray]):
    """v(z) at the points z = (q, qd, qdd) (P, 3n), its Jacobian T = dv/dz (P, n, 3n), and the Hessian of
    rho . v(z) (P, 3n, 3n) at the fixed weights rho = ``rho_of(v)`` (P, n).

    Central differences in q and qd; v is affine in qdd (M(q) qdd), so steps in qdd are exact. The second
    derivatives skip the pairs that vanish (qdd with qdd, qd with qdd: M does not depend on qd).
    """
    P, n3 = z.shape
    n = n3 // 3
    step = np.r_[np.full(2 * n, _H1), np.ones(n)]
    pert = [np.zeros(n3)]
    for i in range(2 * n):
        e = np.zeros(n3)
        e[i] = step[i]
        pert += [e, -e]
    for i in range(2 * n, n3):
        e = np.zeros(n3)
        e[i] = 1.0
        pert.append(e)
    pairs = []
    h2 = np.r_[np.full(2 * n, _H2), np.ones(n)]
    block = np.arange(n3) // n  # 0: q, 1: qd, 2: qdd
    for i in range(n3):
        for j in range(i, n3):
            if block[j] == 2 and block[i] >= 1:  # qd-qdd and qdd-qdd: zero
                continue
            pairs.append((i, j))
            for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)) if i != j else ((1, 0), (-1, 0)):
                e = np.zeros(n3)
                e[i] += si * h2[i]
                e[j] += sj * h2[j]
                pert.append(e)
    pert = np.array(pert)
    zz = (z[None, :, :] + pert[:, None, :]).reshape(-1, n3)
    v = arm.torque(zz[:, :n], zz[:, n:2 * n], zz[:, 2 * n:], smooth).reshape(len(pert), P, n)
    v0 = v[0]
    T = np.empty((P, n, n3))
    for i in range(2 * n):
        T[:, :, i] = (v[1 + 2 * i] - v[2 + 2 * i]) / (2 * _H1)
    for i in range(2 * n, n3):
        T[:, :, i] = v[1 + 4 * n + (i - 2 * n)] - v0
    rho = rho_of(v0)
    f = np.einsum("kpa,pa->kp", v, rho)
    R = np.zeros((P, n3, n3))
    k = 1 + 5 * n
    for i, j in pairs:
        if i == j:
            R[:, i, i] = (f[k] - 2.0 * f[0] + f[k + 1]) / h2[i] ** 2
            k += 2
        else:
            R[:, i, j] = R[:, j, i] = (f[k] - f[k + 1] - f[k + 2] + f[k + 3]) / (4.0 * h2[i] * h2[j])
            k += 4
    return v0, T, R


@dataclass(frozen=True)
class _Problem:
    """The collocated problem on one knot vector (everything that does not change between iterations)."""

    arm: SerialArm
    knots: np.ndarray
    degree: int
    target: Callable[[np.ndarray], np.ndarray]
    gauss: int

    def __post_init__(self):
        k, kn = self.degree, self.knots
        nodes, weights = np.polynomial.legendre.leggauss(self.gauss)
        left, right = kn[k:-k - 1], kn[k + 1:-k]
        half = 0.5 * (right - left)
        quad = (0.5 * (left + right))[:, None] + half[:, None] * nodes[None, :]  # the quadrature points
        object.__setattr__(self, "w", (half[:, None] * weights[None, :]).ravel())  # and their weights
        object.__setattr__(self, "cost_band", _band(kn, k, quad.ravel()))
        s = greville(kn, k)
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "p_d", np.asarray(self.target(s), float))
        object.__setattr__(self, "con_band", _band(kn, k, s))

    @property
    def nc(self) -> int:
        return len(self.knots) - self.degree - 1

    def _eval(self, band, C, nu):
        first, vals = band
        idx = first[:, None] + np.arange(self.degree + 1)
        return np.einsum("pj,pjn->pn", vals[nu], C[idx])

    def state(self, x: np.ndarray) -> np.ndarray:
        """(q, qd, qdd) at the quadrature points, (P, 3n)."""
        C = x.reshape(self.nc, self.arm.n)
        return np.hstack([self._eval(self.cost_band, C, nu) for nu in range(3)])

    def objective(self, x: np.ndarray, reading: str, smooth: float, derivatives: bool = False):
        """F = int ||v||^2 / 2 (l2) or int ||v|| (integral) by the quadrature; with ``derivatives`` also its
        gradient (nc n,) and Hessian (sparse) in the coefficients."""
        n, z = self.arm.n, self.state(x)
        if not derivatives:
            v = self.arm.torque(z[:, :n], z[:, n:2 * n], z[:, 2 * n:], smooth)
            nv2 = np.einsum("pn,pn->p", v, v)
            return (0.5 * float(self.w @ nv2) if reading == "l2" else float(self.w @ np.sqrt(nv2))), None, None
        if reading == "l2":
            def rho_of(v):
                return self.w[:, None] * v
        else:
            def rho_of(v):
                return self.w[:, None] * v / np.linalg.norm(v, axis=1)[:, None]
        v, T, R = _torque_model(self.arm, z, smooth, rho_of)
        nv = np.linalg.norm(v, axis=1)
        if reading == "l2":
            F = 0.5 * float(self.w @ nv**2)
            gz = self.w[:, None] * np.einsum("pa,pai->pi", v, T)
            Hz = self.w[:, None, None] * np.einsum("pai,paj->pij", T, T) + R
        else:
            F = float(self.w @ nv)
            u = v / nv[:, None]
            uT = np.einsum("pa,pai->pi", u, T)
            gz = self.w[:, None] * uT
            Hz = (self.w / nv)[:, None, None] * (np.einsum("pai,paj->pij", T, T) - uT[:, :, None] * uT[:, None, :]) + R
        first, vals = self.cost_band
        b = np.stack(vals, axis=1)  # (P, 3, kk)
        gx = np.zeros((self.nc, n))
        np.add.at(gx, first[:, None] + np.arange(self.degree + 1),
                  np.einsum("pdj,pda->pja", b, gz.reshape(-1, 3, n)))
        blocks = np.einsum("pdj,pdaeb,pel->pjlab", b, Hz.reshape(-1, 3, n, 3, n), b)
        return F, gx.ravel(), _scatter(first, blocks, n, self.nc)

    def task(self, x: np.ndarray, jac: bool):
        """h = f_e(q(s)) - p_d(s) at the Greville abscissae s, and its Jacobian dh/dx."""
        n = self.arm.n
        q = self._eval(self.con_band, x.reshape(self.nc, n), 0)
        h = (self.arm.forward(q) - self.p_d).ravel()
        if not jac:
            return h, None
        blocks = self.con_band[1][0][:, :, None, None] * self.arm.jacobian(q)[:, None]
        return h, _scatter(self.con_band[0], blocks, n, self.nc)

    def task_curvature(self, x: np.ndarray, lam: np.ndarray) -> sp.csr_matrix:
        """sum_a lam_a d2 h_a / dx2 (central differences of the arm's Jacobian)."""
        n = self.arm.n
        q = self._eval(self.con_band, x.reshape(self.nc, n), 0)
        L = lam.reshape(-1, self.arm.m)
        eye = np.eye(n)
        hq = np.stack([np.einsum("pa,pab->pb", L, self.arm.jacobian(q + _H1 * eye[c])
                                 - self.arm.jacobian(q - _H1 * eye[c])) / (2 * _H1) for c in range(n)], axis=2)
        hq = 0.5 * (hq + np.transpose(hq, (0, 2, 1)))
        first, vals = self.con_band
        blocks = vals[0][:, :, None, None, None] * vals[0][:, None, :, None, None] * hq[:, None, None]
        return _scatter(first, blocks, n, self.nc)

    def inequalities(self, constraints: Constraints) -> tuple[sp.csr_matrix, np.ndarray]:
        """G x <= g: the joint bounds on the coefficients, the speed limits on the coefficients of qd."""
        n, nc, k, kn = self.arm.n, self.nc, self.degree, self.knots
        eye = sp.identity(nc * n, format="csr")
        parts, rhs = [], []
        for bound, sign in ((constraints.q_upper, 1.0), (constraints.q_lower, -1.0)):
            if bound is not None:
                b = np.tile(np.asarray(bound, float), nc)
                keep = np.isfinite(b)
                parts.append(sign * eye[keep])
                rhs.append(sign * b[keep])
        if constraints.qd_max is not None:
            # qd = sum_j d_j B_(j, k-1), d_j = k (c_(j+1) - c_j) / (t_(j+k+1) - t_(j+1))
            scale = k / (kn[k + 1:nc + k] - kn[1:nc])
            D = sp.diags([-scale, scale], [0, 1], shape=(nc - 1, nc), format="csr")
            Dn = sp.kron(D, sp.identity(n), format="csr")
            b = np.tile(np.asarray(constraints.qd_max, float), nc - 1)
            keep = np.isfinite(b)
            parts += [Dn[keep], -Dn[keep]]
            rhs += [b[keep], b[keep]]
        if not parts:
            return sp.csr_matrix((0, nc * n)), np.zeros(0)
        return sp.vstack(parts, format="csr"), np.concatenate(rhs)


def _kkt_solve(K: sp.spmatrix, rhs: np.ndarray) -> np.ndarray | None:
    """K^-1 rhs by sparse LU, or None where K is singular (the caller shortens or damps the step instead)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", spla.MatrixRankWarning)
        sol = spla.spsolve(K.tocsc(), rhs)
    return sol if np.all(np.isfinite(sol)) else None


def _project(prob: _Problem, x, G, g, iters: int = 40):
    """The nearest point of the task manifold inside G x < g, or None: Newton steps on h(x) = 0 of least norm
    in the metric I + 1e-4 G^T diag(1/slack^2) G (coefficients close to a bound hardly move), each shortened
    to stay strictly inside the inequalities."""
    for _ in range(iters):
        h, B = prob.task(x, True)
        if np.abs(h).max() <= 1e-12:
            return x
        slack = g - G @ x
        W = sp.identity(x.size) + 1e-4 * (G.T @ sp.diags(1.0 / slack**2) @ G)
        sol = _kkt_solve(sp.bmat([[W, B.T], [B, None]]), np.concatenate([np.zeros(x.size), -h]))
        if sol is None:
            return None
        dx = sol[:x.size]
        Gdx = G @ dx
        out = Gdx > 0
        x = x + (min(1.0, 0.9 * float(np.min(slack[out] / Gdx[out]))) if out.any() else 1.0) * dx
    return x if np.abs(prob.task(x, False)[0]).max() <= 1e-10 else None


def _solve(prob: _Problem, x, reading, smooth, G, g, mu, tol, max_iter):
    """Feasible Newton SQP on F - mu sum log(g - G x) subject to the task, from a strictly feasible x.

    Each step solves the KKT system of the quadratic model (the Hessian of the Lagrangian by finite
    differences, with a Levenberg-Marquardt shift), is shortened to stay inside the inequalities and
    projected back onto the task manifold; the shift follows the ratio of actual to predicted decrease.
    """
    def barrier(z):
        sz = g - G @ z
        if np.any(sz <= 0):
            return math.inf
        return prob.objective(z, reading, smooth)[0] - mu * float(np.log(sz).sum())

    lam = np.zeros(prob.nc * prob.arm.m)
    damping, its = 1e-8, 0
    phi = barrier(x)
    for _ in range(max_iter):
        F, grad, H = prob.objective(x, reading, smooth, True)
        h, B = prob.task(x, True)
        slack = g - G @ x
        grad = grad + mu * (G.T @ (1.0 / slack))
        H = (H + mu * (G.T @ sp.diags(1.0 / slack**2) @ G) + prob.task_curvature(x, lam)).tocsr()
        scale = np.abs(H.diagonal())
        scale = sp.diags(np.maximum(scale, 1e-6 * scale.max()))
        while True:
            its += 1
            sol = _kkt_solve(sp.bmat([[H + damping * scale, B.T], [B, None]]), -np.concatenate([grad, h]))
            if sol is None:  # singular: damp more
                damping = max(damping * 10.0, 1e-8)
                if damping > 1e8:
                    return x, its
                continue
            dx, lam_new = sol[:x.size], sol[x.size:]
            Gdx = G @ dx
            out = Gdx > 0
            step = min(1.0, 0.99 * float(np.min(slack[out] / Gdx[out]))) if out.any() else 1.0
            dx = step * dx
            pred = -(float(grad @ dx) + 0.5 * float(dx @ (H @ dx)))
            trial = _project(prob, x + dx, G, g) if pred > 0 else None
            phi_t = barrier(trial) if trial is not None else math.inf
            rho = (phi - phi_t) / pred if pred > 0 else -1.0
            if rho > 1e-4:
                x, phi, lam = trial, phi_t, lam_new
                damping = max(damping / 10.0, 1e-12) if rho > 0.75 else damping
                break
            damping = max(damping * 10.0, 1e-8)
            if damping > 1e8:
                return x, its
        if pred <= tol * abs(phi):
            break
    return x, its


def fit_motion(t: np.ndarray, q: np.ndarray, window: tuple[float, float], intervals: int, degree: int) -> Motion:
    """The least-squares B-spline of ``q`` (K, n) sampled at ``t`` (the optimiser's initial motion)."""
    knots = uniform_knots(window, intervals, degree)
    sel = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    basis = _bspline().design_matrix(np.clip(t[sel], window[0], window[1]), knots, degree)
    normal = (basis.T @ basis).tocsc()
    return Motion(knots, spla.spsolve(normal, basis.T @ q[sel]).reshape(-1, q.shape[1]), degree)


def _strictly_inside(motion: Motion, constraints: Constraints, margin: float = 1e-6) -> Motion:
    """Clip the coefficients into the joint bounds (an initial motion just outside them)."""
    C = motion.coefficients.copy()
    if constraints.q_lower is not None:
        C = np.maximum(C, np.asarray(constraints.q_lower) + margin)
    if constraints.q_upper is not None:
        C = np.minimum(C, np.asarray(constraints.q_upper) - margin)
    return replace(motion, coefficients=C)


def evaluate(arm: SerialArm, motion: Motion, target: Callable[[np.ndarray], np.ndarray], dt: float = 1e-3,
             smooth: float = 0.0) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """(t, v, integral, l2, task error) of a motion on a uniform grid of step ``dt`` over its window.

    The torque is Eq. (2.1) with the friction's exact sign (``smooth`` = 0); both readings as the runs'
    metrics are taken (``metrics.torque_norms``: the trapezoid of ||v|| and ||v||^2 on the grid).
    """
    t0, t1 = motion.window
    t = np.linspace(t0, t1, int(round((t1 - t0) / dt)) + 1)
    q, qd, qdd = (motion(t, nu) for nu in range(3))
    v = arm.torque(q, qd, qdd, smooth)
    nv = np.linalg.norm(v, axis=1)
    steps = np.diff(t)
    cum = np.column_stack([np.concatenate([[0.0], np.cumsum(0.5 * (nv[1:] + nv[:-1]) * steps)]),
                           np.concatenate([[0.0], np.cumsum(0.5 * (nv[1:] ** 2 + nv[:-1] ** 2) * steps)])])
    integral, l2 = torque_norms(t, cum, (t0, t1))
    err = float(np.linalg.norm(arm.forward(q) - np.asarray(target(t), float), axis=1).max())
    return t, v, integral, l2, err


def least_torque(arm: SerialArm, target: Callable[[np.ndarray], np.ndarray], initial: Motion,
                 constraints: Constraints, reading: str = "l2", intervals: int | None = None,
                 smoothing: Sequence[float] = (0.01,), gauss: int = 4, tol: float = 1e-10, max_iter: int = 300,
                 dt: float = 1e-3) -> Tracker:
    """The least-torque perfect tracker of ``arm`` along ``target`` (t (K,) -> p_d(t) (K, m)), from ``initial``.

    ``initial`` sets the window and the degree, and the intervals unless ``intervals`` is given (it is then
    refitted); it must respect the speed limits, and is clipped into the joint bounds and projected onto the
    task. The smoothing delta [rad/s] of sign(qd) is continued through ``smoothing``; at each delta the
    barrier weight falls until its bias is below 1e-9 of the objective. Returns the optimal motion with
    both readings evaluated exactly (sign(0) = 0) on a grid of step ``dt`` [s].
    """
    if reading not in READINGS:
        raise ValueError(f"reading must be one of {READINGS}, got {reading!r}")
    motion = initial
    if intervals is not None and intervals != initial.intervals:
        t = np.linspace(*initial.window, 8 * intervals * (initial.degree + 1) + 1)
        motion = fit_motion(t, initial(t), initial.window, intervals, initial.degree)
    motion = _strictly_inside(motion, constraints)
    prob = _Problem(arm, motion.knots, motion.degree, target, gauss)
    G, g = prob.inequalities(constraints)
    x = motion.coefficients.ravel().copy()
    if g.size and np.any(G @ x >= g):
        raise ValueError(f"the initial motion violates the constraint set {constraints.name!r} "
                         "(its joint speeds exceed qd_max): start from one that respects it")
    x = _project(prob, x, G, g)
    if x is None:
        raise ValueError(f"the initial motion cannot be brought onto the task inside the constraint set "
                         f"{constraints.name!r}: start from one closer to p_d")
    its = 0
    for smooth in smoothing:
        F = prob.objective(x, reading, smooth)[0]
        mu = 1e-4 * F / g.size if g.size else 0.0
        while True:
            x, k = _solve(prob, x, reading, smooth, G, g, mu, tol, max_iter)
            its += k
            if mu * g.size <= 1e-9 * F:
                break
            mu *= 0.01
    F = prob.objective(x, reading, smoothing[-1])[0]
    smoothed = 0.5 * math.sqrt(2.0 * F) if reading == "l2" else 0.5 * F
    best = Motion(motion.knots, x.reshape(prob.nc, arm.n), motion.degree)
    t, v, integral, l2, err = evaluate(arm, best, target, dt)
    return Tracker(reading, constraints, best, integral, l2, smoothed, err, its, t, v)


def refine(arm: SerialArm, target: Callable[[np.ndarray], np.ndarray], initial: Motion, constraints: Constraints,
           reading: str, levels: Sequence[int], rate: float = SMOOTHING_RATE, margin_rate: float = MARGIN_RATE,
           **options) -> list[Tracker]:
    """The least-torque tracker on each number of intervals of ``levels``, each level from the previous optimum.

    On N intervals of spacing h the smoothing is delta = ``rate`` h and the bounds are tightened by
    ``margin_rate`` h: both vanish with h, and the tightening leaves the next, finer level room to bring the
    refined motion onto its new collocation points without leaving the set.
    """
    out: list[Tracker] = []
    motion = initial
    t0, t1 = initial.window
    for n in levels:
        h = (t1 - t0) / n
        tr = least_torque(arm, target, motion, constraints.tightened(margin_rate * h), reading, intervals=n,
                          smoothing=(rate * h,), **options)
        out.append(replace(tr, constraints=constraints))
        motion = tr.motion
    return out
