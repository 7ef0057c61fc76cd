"""Distribution of a desired body wrench over the stance feet by a small QP.

For stance-foot forces f_i (the force of the ground on foot i, in world axes) the
wrench on the body about its CoM is ``[sum r_i x f_i; sum f_i]`` (order [m; f]),
r_i the foot's position relative to the CoM. The QP (as unitree_guide's
BalanceCtrl, with our weights) is::

    min_f  ||A f - b||^2_S + alpha ||f||^2 + beta ||f - f_prev||^2
    s.t.   |f_x,i| <= mu f_z,i,  |f_y,i| <= mu f_z,i           (friction pyramid)
           fz_min <= f_z,i <= fz_max  (stance),   f_i = 0  (swing)

over the stance feet's forces; one DAQP workspace per number of stance feet is
set up once, then updated every tick (its active set carries over: a warm start).
A solve that does not end optimal, returns non-finite values or violates the
constraints falls back to :func:`fallback_forces` and is counted.

DAQP (``daqp``, MIT, a dual active-set solver) was chosen for speed with a reused
workspace (about 7 us for two feet on the reference machine), its licence, and
because it is deterministic: ProxQP (BSD-2) was tried first and its results
differed by ~1e-8 N between two solver objects fed the same problems, which the
chaotic trot turns into different runs for the same seed. quadprog is GPL.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.errors import ParameterError, check_nonnegative, check_positive
from quadvmc.jit import kernel

N_FEET = 4
_INF = 1e20
FORCE_SCALE = 100.0
"""The QP is solved for f / FORCE_SCALE [N], its cost divided by the largest
diagonal entry: forces of hundreds of newtons and weights of hundreds would
otherwise make the absolute tolerance meaningless and the solver slow."""


@dataclass(frozen=True)
class ForceQpParams:
    """Settings of :class:`ForceDistributionQP`.

    Attributes:
        moment_weights: S for the moment rows (x, y, z) [1/(N m)^2]; high, so that
            the QP holds attitude first (on two diagonal feet sideways force and
            roll about the support line are tied, and attitude must win).
        force_weights: S for the force rows (x, y, z) [1/N^2].
        regularization: alpha [1/N^2], keeps forces small and the problem convex.
        smoothing: beta [1/N^2], ties a solution to the last one.
        mu: Friction coefficient used in the pyramid [-] (below the floor's, for margin).
        fz_min: Least normal force of a stance foot [N] (keeps it loaded).
        fz_max: Largest normal force of a stance foot [N].
        max_iter: Solver iteration limit.
    """

    moment_weights: tuple[float, float, float] = (450.0, 450.0, 450.0)
    force_weights: tuple[float, float, float] = (20.0, 20.0, 50.0)
    regularization: float = 1e-3
    smoothing: float = 1e-3
    mu: float = 0.25
    fz_min: float = 10.0
    fz_max: float = 800.0
    max_iter: int = 200

    def __post_init__(self) -> None:
        for name in ("moment_weights", "force_weights"):
            w = getattr(self, name)
            if len(w) != 3:
                raise ParameterError(f"qp.{name}", w, "expected three weights")
            object.__setattr__(self, name, tuple(float(v) for v in w))
            for v in getattr(self, name):
                check_nonnegative(f"qp.{name}", v)
        check_positive("qp.regularization", self.regularization)
        check_nonnegative("qp.smoothing", self.smoothing)
        check_positive("qp.mu", self.mu)
        check_nonnegative("qp.fz_min", self.fz_min)
        check_positive("qp.fz_max", self.fz_max)
        if self.fz_min > self.fz_max:
            raise ParameterError("qp.fz_min", self.fz_min, f"exceeds fz_max {self.fz_max}")
        if not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ParameterError("qp.max_iter", self.max_iter, "expected a positive integer")


def friction_pyramid(mu: float, n: int = N_FEET) -> np.ndarray:
    """Constraint rows C (5 n, 3 n): per foot four pyramid faces and the normal force."""
    C = np.zeros((5 * n, 3 * n))
    for i in range(n):
        r, c = 5 * i, 3 * i
        C[r, c], C[r, c + 2] = 1.0, -mu
        C[r + 1, c], C[r + 1, c + 2] = -1.0, -mu
        C[r + 2, c + 1], C[r + 2, c + 2] = 1.0, -mu
        C[r + 3, c + 1], C[r + 3, c + 2] = -1.0, -mu
        C[r + 4, c + 2] = 1.0
    return C


def wrench_matrix(r: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """A (6, 3 n): the body wrench [m; f] of foot forces, n feet at r (n, 3) from the CoM.

    Args:
        r: Foot positions (n, 3) [m] relative to the CoM.
        out: A (6, 3 n) array to fill in place.
    """
    rs = np.ascontiguousarray(r, dtype=float)
    if out is None:
        out = np.zeros((6, 3 * len(rs)))
    fill_wrench_matrix(rs, out)
    return out


@kernel
def fill_wrench_matrix(r: np.ndarray, out: np.ndarray) -> None:
    """Fill A (6, 3 n) for n feet at r (n, 3): rows m = r x f, then f (identity blocks)."""
    for j in range(r.shape[0]):
        c = 3 * j
        rx, ry, rz = r[j, 0], r[j, 1], r[j, 2]
        for row in range(6):
            for k in range(3):
                out[row, c + k] = 0.0
        # m = r x f
        out[0, c + 1], out[0, c + 2] = -rz, ry
        out[1, c + 0], out[1, c + 2] = rz, -rx
        out[2, c + 0], out[2, c + 1] = -ry, rx
        out[3, c + 0] = out[4, c + 1] = out[5, c + 2] = 1.0


@kernel
def qp_terms(
    r: np.ndarray,
    stance: np.ndarray,
    S: np.ndarray,
    wrench: np.ndarray,
    f_prev: np.ndarray,
    damping: float,
    smoothing: float,
    scale: float,
    rs: np.ndarray,
    A: np.ndarray,
    H: np.ndarray,
    g: np.ndarray,
) -> None:
    """The scaled QP of the module docstring over the n stance feet, in place.

    With A the wrench matrix of the stance feet: H = A^T S A + damping I and
    g = -(A^T S wrench + smoothing f_prev), for x = f / scale, both divided by the
    largest diagonal entry of H (:data:`FORCE_SCALE`).

    Args:
        r: All feet (4, 3) [m] relative to the CoM.
        stance: (4,) bool, the feet in the QP (n of them).
        S: Row weights (6,), moment rows then force rows.
        wrench: Desired wrench [m; f] (6,).
        f_prev: Last forces of all feet (4, 3) [N].
        damping: alpha + beta, added to the diagonal.
        smoothing: beta, the pull toward ``f_prev``.
        scale: Force scale [N] of the variables.
        rs: (n, 3) work array; A: (6, 3 n) work array, the wrench matrix.
        H: (3 n, 3 n) output; g: (3 n,) output.
    """
    j = 0
    for i in range(r.shape[0]):
        if stance[i]:
            for k in range(3):
                rs[j, k] = r[i, k]
                g[3 * j + k] = smoothing * f_prev[i, k]
            j += 1
    fill_wrench_matrix(rs, A)
    m = A.shape[1]
    hmax = 0.0
    for a in range(m):
        ga = 0.0
        for k in range(6):
            ga += A[k, a] * S[k] * wrench[k]
        g[a] += ga
        for b in range(a, m):
            h = 0.0
            for k in range(6):
                h += A[k, a] * S[k] * A[k, b]
            H[a, b] = h
            H[b, a] = h
        H[a, a] += damping
        if H[a, a] > hmax:
            hmax = H[a, a]
    c = 1.0 / (scale * scale * hmax)
    for a in range(m):
        g[a] *= -scale * c
        for b in range(m):
            H[a, b] *= scale * scale * c


@kernel
def accept_forces(
    x: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    stance: np.ndarray,
    scale: float,
    out: np.ndarray,
) -> bool:
    """Check a solution x (3 n,) (scaled) against the constraints lower <= C x <= upper
    (:func:`friction_pyramid`), with a tolerance of 1e-3 of the largest |x| (at least
    1e-3 / scale); if they hold, write the forces (4, 3) [N] into ``out`` (zero for
    the feet not in stance). False for a violation or a NaN."""
    tol = 1.0 / scale
    for a in range(x.shape[0]):
        if not abs(x[a]) <= tol:  # also NaN
            tol = abs(x[a])
    if not math.isfinite(tol):
        return False
    tol *= 1e-3
    for row in range(C.shape[0]):
        v = 0.0
        for a in range(x.shape[0]):
            v += C[row, a] * x[a]
        if v - upper[row] > tol or lower[row] - v > tol:
            return False
    j = 0
    for i in range(out.shape[0]):
        for k in range(3):
            out[i, k] = 0.0
        if stance[i]:
            for k in range(3):
                out[i, k] = x[3 * j + k] * scale
            j += 1
    return True


def fallback_forces(
    F_des: np.ndarray, stance: np.ndarray, mu: float, fz_min: float, fz_max: float
) -> np.ndarray:
    """The documented fallback: the desired force split equally over the stance
    feet, each projected into its bounds and friction pyramid (no moment control).

    Returns:
        Foot forces (4, 3) [N] in world axes; zero for swing feet.
    """
    f = np.zeros((N_FEET, 3))
    idx = np.flatnonzero(stance)
    if idx.size == 0:
        return f
    share = np.asarray(F_des, dtype=float) / idx.size
    lo, hi = min(fz_min, fz_max), max(fz_min, fz_max)
    fz = min(hi, max(lo, float(share[2]))) if math.isfinite(float(share[2])) else lo
    fxy = np.nan_to_num(share[:2])
    n = float(np.hypot(*fxy))
    lim = mu * fz / math.sqrt(2.0)  # inside the pyramid for any direction
    if n > lim > 0 or lim <= 0:
        fxy = fxy * (lim / n) if n > 0 and lim > 0 else np.zeros(2)
    f[idx] = (float(fxy[0]), float(fxy[1]), fz)
    return f


class ForceDistributionQP:
    """The force QP of the module docstring.

    The variables are the forces of the stance feet only (3 n for n feet): swing
    feet are left out rather than bounded to zero, which would make the friction
    rows degenerate. One DAQP workspace per n (1-4) is set up on first use and
    then updated and warm-started every tick.
    """

    def __init__(self, params: ForceQpParams) -> None:
        import daqp

        self.params = params
        self._daqp = daqp
        self._S = np.array((*params.moment_weights, *params.force_weights))
        self._solvers: dict[int, Any] = {}
        self._ready: dict[int, bool] = {}
        self._bounds: dict[tuple[int, float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._set_bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._A = {n: np.zeros((6, 3 * n)) for n in range(1, N_FEET + 1)}
        self._H = {n: np.zeros((3 * n, 3 * n)) for n in range(1, N_FEET + 1)}
        self._g = {n: np.zeros(3 * n) for n in range(1, N_FEET + 1)}
        self._rs = {n: np.zeros((n, 3)) for n in range(1, N_FEET + 1)}
        self._C = {n: friction_pyramid(params.mu, n) for n in range(1, N_FEET + 1)}
        # per n: the work arrays of qp_terms (rs, A, H, g) and the default bounds
        self._work = {n: (self._rs[n], self._A[n], self._H[n], self._g[n]) for n in self._A}
        self._default_bounds = {
            n: self._bounds_for(n, params.fz_min, params.fz_max) for n in self._A
        }
        self._damping = params.regularization + params.smoothing
        self.f_prev = np.zeros((N_FEET, 3))
        self.solves = 0
        self.fallbacks = 0
        self.last_status = "none"

    def _bounds_for(self, n: int, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
        """The constraint bounds (lower, upper) (5 n,) for n feet, fz in [lo, hi] [N]
        (scaled), made once per (n, lo, hi)."""
        bounds = self._bounds.get((n, lo, hi))
        if bounds is None:
            s = FORCE_SCALE
            l_ = np.full(5 * n, -_INF)
            u_ = np.zeros(5 * n)
            l_[4::5] = lo / s
            u_[4::5] = hi / s
            bounds = self._bounds[(n, lo, hi)] = (l_, u_)
        return bounds

    def _solver(self, n: int) -> Any:
        qp = self._solvers.get(n)
        if qp is None:
            qp = self._daqp.Model()
            self._solvers[n] = qp
            self._ready[n] = False
        return qp

    def reset(self) -> None:
        """Forget the last solution (the counters too)."""
        self.f_prev = np.zeros((N_FEET, 3))
        self.solves = self.fallbacks = 0

    def solve(
        self,
        r: np.ndarray,
        stance: np.ndarray,
        wrench: np.ndarray,
        *,
        fz_min: float | None = None,
        fz_max: float | None = None,
        weights: np.ndarray | None = None,
        n_stance: int | None = None,
    ) -> np.ndarray:
        """Foot forces (4, 3) [N] (world axes, ground on foot) that best give ``wrench``.

        Args:
            r: Foot positions (4, 3) [m] relative to the CoM, world axes.
            stance: (4,) bool, feet that may push.
            wrench: Desired body wrench [m; f] (6,) [N m, N] in world axes.
            fz_min, fz_max: Override the normal force bounds for this solve.
            weights: Override S (6,), moment rows then force rows.
            n_stance: How many of ``stance`` are True, where the caller knows it
                (saves counting them).
        """
        p = self.params
        mask = stance if type(stance) is np.ndarray and stance.dtype == np.bool_ else (
            np.asarray(stance, dtype=np.bool_)
        )  # fmt: skip
        n = int(np.count_nonzero(mask)) if n_stance is None else n_stance
        self.solves += 1
        if n == 0:
            self.f_prev = np.zeros((N_FEET, 3))
            self.last_status = "no stance"
            return self.f_prev.copy()
        s = FORCE_SCALE
        rs, A, H, g = self._work[n]
        qp_terms(
            np.asarray(r, dtype=float),
            mask,
            self._S if weights is None else np.asarray(weights, dtype=float),
            np.asarray(wrench, dtype=float),
            self.f_prev,
            self._damping,
            p.smoothing,
            s,
            rs,
            A,
            H,
            g,
        )
        C = self._C[n]
        if fz_min is None and fz_max is None:
            lo, hi = p.fz_min, p.fz_max
            bounds = self._default_bounds[n]
        else:
            lo = p.fz_min if fz_min is None else fz_min
            hi = p.fz_max if fz_max is None else fz_max
            bounds = self._bounds_for(n, lo, hi)
        l_, u_ = bounds
        qp = self._solver(n)
        ok = True
        if not self._ready[n]:
            setup = qp.setup(H, g, C, u_, l_, np.zeros(5 * n, dtype=np.int32))
            ok = int(setup[0]) > 0  # bounds that admit no solution fail here
            if ok:
                qp.settings = {"iter_limit": self.params.max_iter}
                self._ready[n] = True
                self._set_bounds[n] = bounds
        elif self._set_bounds.get(n) is bounds:
            qp.update(H=H, f=g)
        else:
            qp.update(H=H, f=g, bupper=u_, blower=l_)
            self._set_bounds[n] = bounds
        out = np.empty((N_FEET, 3))
        if ok:
            xs, _, flag, _ = qp.solve()
            ok = flag > 0 and accept_forces(xs, C, l_, u_, mask, s, out)
        if not ok:
            self.fallbacks += 1
            self.last_status = "fallback"
            out = fallback_forces(wrench[3:], mask, p.mu, lo, hi)
            self._ready[n] = False  # set up afresh: the failed active set is not reused
        else:
            self.last_status = "solved"
        self.f_prev = out
        return out.copy()
