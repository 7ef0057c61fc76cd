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
workspace, its licence, and
because it is deterministic: ProxQP (BSD-2) was tried first and its results
differed by ~1e-8 N between two solver objects fed the same problems, which the
chaotic trot turns into different runs for the same seed. quadprog is GPL. A set-up
workspace is updated and solved through DAQP's C interface from compiled code
(:mod:`quadvmc.controllers.daqp_c`, the same functions ``daqp.Model`` calls, the same
solutions bit for bit): its Python interface took about 5 us a tick around 1-3 us of
solving.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers import daqp_c
from quadvmc.controllers.daqp_c import (
    EXITFLAG_INT32,
    UPDATE_RINV,
    UPDATE_SENSE,
    UPDATE_V,
    solve,
    update_ldp,
)
from quadvmc.errors import ParameterError, ShapeError, check_nonnegative, check_positive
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
    F = np.asarray(F_des, dtype=float)
    st = np.asarray(stance, dtype=np.bool_)
    if F.shape != (3,):
        raise ShapeError("F_des", "shape (3,)", F.shape)
    if st.shape != (N_FEET,):
        raise ShapeError("stance", f"shape ({N_FEET},)", st.shape)
    f = np.empty((N_FEET, 3))
    fallback_forces_into(F, st, mu, fz_min, fz_max, f)
    return f


@kernel
def fallback_forces_into(
    F_des: np.ndarray, stance: np.ndarray, mu: float, fz_min: float, fz_max: float, out: np.ndarray
) -> None:
    """:func:`fallback_forces` into ``out`` (4, 3) [N]."""
    n_st = 0
    for i in range(out.shape[0]):
        out[i, 0] = out[i, 1] = out[i, 2] = 0.0
        n_st += 1 if stance[i] else 0
    if n_st == 0:
        return
    sx, sy, sz = F_des[0] / n_st, F_des[1] / n_st, F_des[2] / n_st
    lo, hi = min(fz_min, fz_max), max(fz_min, fz_max)
    fz = min(hi, max(lo, sz)) if math.isfinite(sz) else lo
    fx, fy = _finite(sx), _finite(sy)
    n = float(np.hypot(fx, fy))  # C's hypot, compiled or not
    lim = mu * fz / math.sqrt(2.0)  # inside the pyramid for any direction
    if n > lim > 0 or lim <= 0:
        if n > 0 and lim > 0:
            fx, fy = fx * (lim / n), fy * (lim / n)
        else:
            fx = fy = 0.0
    for i in range(out.shape[0]):
        if stance[i]:
            out[i, 0], out[i, 1], out[i, 2] = fx, fy, fz


@kernel
def _finite(v: float) -> float:
    """``np.nan_to_num`` of one float: NaN to 0, +-inf to +-the largest float."""
    if math.isnan(v):
        return 0.0
    if math.isinf(v):
        return 1.7976931348623157e308 if v > 0 else -1.7976931348623157e308
    return v


# The per-n data of the QP lie in one float64 array, a block per number of stance feet
# n (1-4) in the order of QP_PARTS, so that compiled code reaches them in one argument.
QP_PARTS = ("rs", "A", "H", "g", "C", "lower", "upper", "x")
"""The arrays of a block: qp_terms' work arrays (rs (n, 3), A (6, 3 n)), H (3 n, 3 n),
g (3 n,), the constraint rows C (5 n, 3 n), their default bounds (5 n,) each, and the
solution x (3 n,)."""

STATUS_NAMES = ("none", "no stance", "solved", "fallback")
""":attr:`ForceDistributionQP.last_status` by its code (the counters' third entry)."""
NO_STANCE, SOLVED, FALLBACK = 1, 2, 3
_SLOT0, _SLOT = 3, 4  # ints: solves, fallbacks, status; then per n: work, problem, result, ready
NEEDS_SETUP = -1


@kernel
def qp_block(n: int) -> tuple[int, int, int, int, int, int, int, int, int]:
    """Offsets in the QP's float array of n feet's block: rs, A, H, g, C, lower, upper,
    x (:data:`QP_PARTS`), and its end."""
    start = 0
    for k in range(1, n):
        start += 24 * k * k + 37 * k
    rs = start
    A = rs + 3 * n
    H = A + 18 * n
    g = H + 9 * n * n
    C = g + 3 * n
    lower = C + 15 * n * n
    upper = lower + 5 * n
    x = upper + 5 * n
    return rs, A, H, g, C, lower, upper, x, x + 3 * n


@kernel
def qp_step(
    r: np.ndarray,
    stance: np.ndarray,
    n: int,
    S: np.ndarray,
    wrench: np.ndarray,
    f_prev: np.ndarray,
    buf: np.ndarray,
    ints: np.ndarray,
    results: np.ndarray,
    params: np.ndarray,
    out: np.ndarray,
) -> int:
    """One solve of :meth:`ForceDistributionQP.solve` with the default bounds, where
    n feet's workspace is set up (DAQP's C interface, :mod:`quadvmc.controllers.daqp_c`).

    Args:
        r, stance, S, wrench, f_prev: As :func:`qp_terms` (f_prev updated).
        n: Number of stance feet.
        buf: The QP's float array (:func:`qp_block`).
        ints: Counters (solves, fallbacks, status code), then per n (work, problem,
            result addresses, state: 1 ready, 0 not, -1 to be set up afresh after a
            failed solve).
        results: (5, 16) int32: each n's DAQP result.
        params: (alpha + beta, beta, force scale [N], mu, fz_min [N], fz_max [N]).
        out: (4, 3) out: the forces [N].

    Returns:
        The status code (:data:`STATUS_NAMES`), or -1 (:data:`NEEDS_SETUP`) with
        nothing changed but the work arrays when n feet's workspace is not ready.
    """
    if n == 0:
        for i in range(4):
            for k in range(3):
                f_prev[i, k] = out[i, k] = 0.0
        ints[0] += 1
        ints[2] = NO_STANCE
        return NO_STANCE
    o_rs, o_A, o_H, o_g, o_C, o_l, o_u, o_x, end = qp_block(n)
    m = 3 * n
    rs = buf[o_rs:o_A].reshape(n, 3)
    A = buf[o_A:o_H].reshape(6, m)
    H = buf[o_H:o_g].reshape(m, m)
    g = buf[o_g:o_C]
    scale = params[2]
    qp_terms(r, stance, S, wrench, f_prev, params[0], params[1], scale, rs, A, H, g)
    slot = _SLOT0 + _SLOT * (n - 1)
    if ints[slot + 3] != 1:
        return NEEDS_SETUP
    update_ldp(UPDATE_RINV | UPDATE_V | UPDATE_SENSE, ints[slot], ints[slot + 1])
    solve(ints[slot + 2], ints[slot])
    ok = results[n, EXITFLAG_INT32] > 0 and accept_forces(
        buf[o_x:end], buf[o_C:o_l].reshape(5 * n, m), buf[o_l:o_u], buf[o_u:o_x], stance,
        scale, out,
    )  # fmt: skip
    ints[0] += 1
    if ok:
        ints[2] = SOLVED
    else:
        fallback_forces_into(wrench[3:], stance, params[3], params[4], params[5], out)
        ints[1] += 1
        ints[2] = FALLBACK
        ints[slot + 3] = -1  # set up afresh: the failed active set is not reused
    for i in range(4):
        for k in range(3):
            f_prev[i, k] = out[i, k]
    return ints[2]


class ForceDistributionQP:
    """The force QP of the module docstring.

    The variables are the forces of the stance feet only (3 n for n feet): swing
    feet are left out rather than bounded to zero, which would make the friction
    rows degenerate. One DAQP workspace per n (1-4) is set up on first use and
    then updated and warm-started every tick. With DAQP's C binding
    (:func:`quadvmc.controllers.daqp_c.available`) the solves of a set-up workspace
    run in the compiled :func:`qp_step`, which a controller's compiled tick can also
    call (:attr:`kernel_args`); otherwise through ``daqp.Model``.
    """

    def __init__(self, params: ForceQpParams) -> None:
        self.params = params
        self._c = daqp_c.available()
        self._S = np.array((*params.moment_weights, *params.force_weights))
        self._solvers: dict[int, Any] = {}
        self._ready: dict[int, bool] = {}
        self._bounds: dict[tuple[int, float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._set_bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.buf = np.zeros(qp_block(N_FEET + 1)[0])
        self.ints = np.zeros(_SLOT0 + _SLOT * N_FEET, dtype=np.int64)
        self._results = np.zeros((N_FEET + 1, daqp_c.RESULT_WORDS), dtype=np.int64)
        self.results = self._results.view(np.int32)
        self._blocks: dict[int, dict[str, np.ndarray]] = {}
        for n in range(1, N_FEET + 1):
            o = qp_block(n)
            shapes = ((n, 3), (6, 3 * n), (3 * n, 3 * n), (3 * n,), (5 * n, 3 * n),
                      (5 * n,), (5 * n,), (3 * n,))  # fmt: skip
            self._blocks[n] = {
                name: self.buf[o[i] : o[i + 1]].reshape(shape)
                for i, (name, shape) in enumerate(zip(QP_PARTS, shapes, strict=True))
            }
            b = self._blocks[n]
            b["C"][:] = friction_pyramid(params.mu, n)
            lo, hi = self._bounds_for(n, params.fz_min, params.fz_max)
            b["lower"][:], b["upper"][:] = lo, hi
            self._bounds[(n, params.fz_min, params.fz_max)] = (b["lower"], b["upper"])
        # per n: the work arrays of qp_terms (rs, A, H, g), C and the default bounds
        self._work = {
            n: tuple(b[k] for k in ("rs", "A", "H", "g")) for n, b in self._blocks.items()
        }
        self._C = {n: b["C"] for n, b in self._blocks.items()}
        self._default_bounds = {
            n: self._bounds[(n, params.fz_min, params.fz_max)] for n in self._blocks
        }
        self._damping = params.regularization + params.smoothing
        self.f_prev = np.zeros((N_FEET, 3))
        self._params = np.array(
            (self._damping, params.smoothing, FORCE_SCALE, params.mu, params.fz_min,
             params.fz_max)
        )  # fmt: skip

    @property
    def solves(self) -> int:
        """Solves so far (fallbacks and feet-less ticks included)."""
        return int(self.ints[0])

    @property
    def fallbacks(self) -> int:
        """Solves that fell back to :func:`fallback_forces`."""
        return int(self.ints[1])

    @property
    def last_status(self) -> str:
        """How the last solve ended: "none" (no solve yet), "no stance", "solved",
        "fallback"."""
        return STATUS_NAMES[int(self.ints[2])]

    @property
    def kernel_args(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(S, f_prev, buf, ints, results, params): :func:`qp_step`'s arguments after
        n but for the wrench, with the default weights S (the arrays are changed in
        place, so the tuple stays valid)."""
        return self._S, self.f_prev, self.buf, self.ints, self.results, self._params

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
            if self._c:
                slot = _SLOT0 + _SLOT * (n - 1)
                qp = daqp_c.Solver(self._results[n])
                self.ints[slot : slot + 3] = (*qp.addresses, qp.result_address)
            else:
                qp = daqp_c.ModelSolver()
            self._solvers[n] = qp
            self._ready[n] = False
        return qp

    def reset(self) -> None:
        """Forget the last solution (the counters too)."""
        self.f_prev[:] = 0.0
        self.ints[0:3] = 0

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
                (checked).
        """
        p = self.params
        mask = np.asarray(stance, dtype=np.bool_)
        r = np.ascontiguousarray(r, dtype=float)
        wrench = np.ascontiguousarray(wrench, dtype=float)
        S = self._S if weights is None else np.ascontiguousarray(weights, dtype=float)
        # the compiled code reads these as given: wrong shapes are refused here
        for name, a, shape in (
            ("stance", mask, (N_FEET,)),
            ("r", r, (N_FEET, 3)),
            ("wrench", wrench, (6,)),
            ("weights", S, (6,)),
        ):
            if a.shape != shape:
                raise ShapeError(name, f"shape {shape}", a.shape)
        n = int(np.count_nonzero(mask))
        if n_stance is not None and n_stance != n:
            raise ParameterError("n_stance", n_stance, f"the stance has {n} feet")
        out = np.empty((N_FEET, 3))
        if n == 0 or (fz_min is None and fz_max is None):
            code = qp_step(r, mask, n, S, wrench, self.f_prev, self.buf, self.ints,
                           self.results, self._params, out)  # fmt: skip
            if code != NEEDS_SETUP:
                return out.copy()
            lo, hi = p.fz_min, p.fz_max
        else:
            lo = p.fz_min if fz_min is None else fz_min
            hi = p.fz_max if fz_max is None else fz_max
        return self.solve_set_up(r, mask, n, S, wrench, lo, hi, out)

    def solve_set_up(
        self,
        r: np.ndarray,
        mask: np.ndarray,
        n: int,
        S: np.ndarray,
        wrench: np.ndarray,
        lo: float,
        hi: float,
        out: np.ndarray,
    ) -> np.ndarray:
        """The solve :func:`qp_step` leaves to Python: a workspace to set up, or normal
        force bounds [lo, hi] [N] other than the defaults (n >= 1 feet of ``mask``);
        the forces (4, 3) [N] in ``out`` and a copy of them."""
        p, s = self.params, FORCE_SCALE
        rs, A, H, g = self._work[n]
        qp_terms(r, mask, S, wrench, self.f_prev, self._damping, p.smoothing, s, rs, A, H, g)
        C = self._C[n]
        bounds = self._bounds_for(n, lo, hi)
        l_, u_ = bounds
        qp = self._solver(n)
        slot = _SLOT0 + _SLOT * (n - 1)
        if self.ints[slot + 3] == -1:  # a compiled solve failed: set up afresh
            self._ready[n] = False
        ok = True
        if not self._ready[n]:
            sense = np.zeros(5 * n, dtype=np.int32)
            ok = qp.setup(H, g, C, u_, l_, sense, self._blocks[n]["x"]) > 0
            if ok:  # bounds that admit no solution fail here
                qp.set_iter_limit(p.max_iter)
                self._ready[n] = True
                self._set_bounds[n] = bounds
        elif self._set_bounds.get(n) is bounds:
            qp.update()
        else:
            qp.update(u_, l_)
            self._set_bounds[n] = bounds
        if ok:
            xs, flag = qp.solve()
            ok = flag > 0 and accept_forces(xs, C, l_, u_, mask, s, out)
        self.ints[0] += 1
        if not ok:
            self.ints[1] += 1
            self.ints[2] = FALLBACK
            fallback_forces_into(wrench[3:], mask, p.mu, lo, hi, out)
            self._ready[n] = False  # set up afresh: the failed active set is not reused
        else:
            self.ints[2] = SOLVED
        # compiled solves only where the workspace is set up with the default bounds
        default = self._set_bounds.get(n) is self._default_bounds[n]
        self.ints[slot + 3] = 1 if self._c and self._ready[n] and default else 0
        self.f_prev[:] = out
        return out.copy()
