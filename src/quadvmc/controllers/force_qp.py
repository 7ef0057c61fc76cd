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
workspace, its licence, and because it is deterministic: ProxQP (BSD-2) was tried
first and its results differed by ~1e-8 N between two solver objects fed the same
problems, which the chaotic trot turns into different runs for the same seed.
quadprog is GPL. DAQP is called through its public Python interface (``daqp.Model``:
``setup`` once per number of feet, then ``update`` and ``solve``); the problem's
terms before it and the check of its solution after it are compiled
(:func:`qp_prepare`, :func:`qp_finish`), so that a controller's tick is two kernels
around the solver's call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadvmc.controllers.common import Field, record
from quadvmc.errors import ParameterError, ShapeError, check_nonnegative, check_positive
from quadvmc.jit import index_names, kernel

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

Qp = index_names("Qp", ("damping", "smoothing", "scale", "mu", "fz_min", "fz_max"))
"""The QP's settings array read by compiled code: alpha + beta [1/N^2], beta [1/N^2],
the force scale [N], mu [-], fz_min [N], fz_max [N]."""

Count = index_names("Count", ("solves", "fallbacks", "status"))
"""The QP's counters array: solves, fallbacks, the last status code."""

STATUS_NAMES = ("none", "no stance", "solved", "fallback")
""":attr:`ForceDistributionQP.last_status` by its code (``counts[Count.status]``)."""
NO_STANCE, SOLVED, FALLBACK = 1, 2, 3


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
def qp_prepare(
    r: np.ndarray,
    stance: np.ndarray,
    n: int,
    S: np.ndarray,
    wrench: np.ndarray,
    f_prev: np.ndarray,
    buf: np.ndarray,
    params: np.ndarray,
) -> None:
    """The problem of n >= 1 stance feet (:func:`qp_terms`) into their block of ``buf``
    (:func:`qp_block`), before the solver's call.

    Args:
        r, stance, S, wrench, f_prev: As :func:`qp_terms`.
        n: Number of stance feet.
        buf: The QP's float array.
        params: The QP's settings (:data:`Qp`).
    """
    o_rs, o_A, o_H, o_g, o_C, _, _, _, _ = qp_block(n)
    m = 3 * n
    qp_terms(
        r, stance, S, wrench, f_prev, params[Qp.damping], params[Qp.smoothing],
        params[Qp.scale], buf[o_rs:o_A].reshape(n, 3), buf[o_A:o_H].reshape(6, m),
        buf[o_H:o_g].reshape(m, m), buf[o_g:o_C],
    )  # fmt: skip


@kernel
def qp_finish(
    flag: int,
    n: int,
    stance: np.ndarray,
    wrench: np.ndarray,
    buf: np.ndarray,
    counts: np.ndarray,
    params: np.ndarray,
    lo: float,
    hi: float,
    f_prev: np.ndarray,
    out: np.ndarray,
) -> int:
    """After the solver's call: the forces (4, 3) [N] of the solution in n feet's block
    of ``buf`` into ``out`` and ``f_prev`` if DAQP's exit flag is positive and the
    solution keeps the constraints (:func:`accept_forces`), else
    :func:`fallback_forces_into` with fz in [lo, hi] [N]; zero forces for n = 0.
    ``counts`` (:data:`Count`) is updated. Returns the status code (:data:`STATUS_NAMES`).
    """
    if n == 0:
        for i in range(4):
            for k in range(3):
                out[i, k] = 0.0
        status = NO_STANCE
    else:
        _, _, _, _, o_C, o_l, o_u, o_x, end = qp_block(n)
        scale = params[Qp.scale]
        ok = flag > 0 and accept_forces(
            buf[o_x:end], buf[o_C:o_l].reshape(5 * n, 3 * n), buf[o_l:o_u], buf[o_u:o_x],
            stance, scale, out,
        )  # fmt: skip
        if ok:
            status = SOLVED
        else:
            fallback_forces_into(wrench[3:], stance, params[Qp.mu], lo, hi, out)
            counts[Count.fallbacks] += 1
            status = FALLBACK
    counts[Count.solves] += 1
    counts[Count.status] = status
    for i in range(4):
        for k in range(3):
            f_prev[i, k] = out[i, k]
    return status


QP_BUF_SIZE = sum(24 * k * k + 37 * k for k in range(1, N_FEET + 1))
"""Length of the QP's float array: the blocks of 1 ... N_FEET feet (:func:`qp_block`;
plain arithmetic here, so that importing compiles nothing)."""

QP_DATA: tuple[Field, ...] = (
    ("buf", np.float64, (QP_BUF_SIZE,)),
    ("counts", np.int64, (len(Count),)),
    ("f_prev", np.float64, (N_FEET, 3)),
    ("params", np.float64, (len(Qp),)),
    ("S", np.float64, (6,)),
)
"""The QP's arrays in one record (:func:`~quadvmc.controllers.common.record`), which a
compiled tick takes as one argument: the problems' blocks (:func:`qp_block`), the
counters (:data:`Count`), the last forces [N], the settings (:data:`Qp`), the row
weights S of the wrench's residual (moments, then forces)."""


class ForceDistributionQP:
    """The force QP of the module docstring.

    The variables are the forces of the stance feet only (3 n for n feet): swing
    feet are left out rather than bounded to zero, which would make the friction
    rows degenerate. One ``daqp.Model`` per n (1-4) is set up on first use and then
    updated and warm-started every tick (set up afresh after a failed solve: the
    failed active set is not reused). :meth:`solve` is the whole solve; a compiled
    tick calls :func:`qp_prepare`, then :meth:`solve_prepared`, then :func:`qp_finish`
    and :meth:`finished` itself.
    """

    def __init__(self, params: ForceQpParams) -> None:
        self.params = params
        self.data = record(QP_DATA)
        d = self.data[0]
        self.S = d["S"]
        self.S[:] = (*params.moment_weights, *params.force_weights)
        self._models: dict[int, Any] = {}
        self._ready: dict[int, bool] = {}
        self._bounds: dict[tuple[int, float, float], tuple[np.ndarray, np.ndarray]] = {}
        self._set_bounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.buf, self.counts = d["buf"], d["counts"]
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
        self._sense = {n: np.zeros(5 * n, dtype=np.int32) for n in self._blocks}
        self.f_prev = d["f_prev"]
        self.kernel_params = d["params"]
        """The settings array of :func:`qp_prepare` and :func:`qp_finish` (:data:`Qp`)."""
        kp = self.kernel_params
        kp[Qp.damping] = params.regularization + params.smoothing
        kp[Qp.smoothing] = params.smoothing
        kp[Qp.scale] = FORCE_SCALE
        kp[Qp.mu], kp[Qp.fz_min], kp[Qp.fz_max] = params.mu, params.fz_min, params.fz_max

    @property
    def solves(self) -> int:
        """Solves so far (fallbacks and feet-less ticks included)."""
        return int(self.counts[Count.solves])

    @property
    def fallbacks(self) -> int:
        """Solves that fell back to :func:`fallback_forces`."""
        return int(self.counts[Count.fallbacks])

    @property
    def last_status(self) -> str:
        """How the last solve ended: "none" (no solve yet), "no stance", "solved",
        "fallback"."""
        return STATUS_NAMES[int(self.counts[Count.status])]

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

    def reset(self) -> None:
        """Forget the last solution (the counters too)."""
        self.f_prev[:] = 0.0
        self.counts[:] = 0

    def solve_prepared(self, n: int, lo: float | None = None, hi: float | None = None) -> int:
        """DAQP's solve of n >= 1 feet's problem that :func:`qp_prepare` wrote, fz in
        [lo, hi] [N] (None: the parameters' bounds); the solution goes into the block's
        x. Returns DAQP's exit flag (> 0: solved; a failed set-up's flag otherwise)."""
        p = self.params
        bounds = self._bounds_for(n, p.fz_min if lo is None else lo, p.fz_max if hi is None else hi)
        l_, u_ = bounds
        b = self._blocks[n]
        model = self._models.get(n)
        if model is None:
            import daqp

            model = self._models[n] = daqp.Model()
            self._ready[n] = False
        if not self._ready[n]:
            flag = int(model.setup(b["H"], b["g"], b["C"], u_, l_, self._sense[n])[0])
            if flag <= 0:  # bounds that admit no solution fail here
                return flag
            model.settings = {"iter_limit": p.max_iter}
            self._ready[n] = True
            self._set_bounds[n] = bounds
        elif self._set_bounds.get(n) is bounds:
            model.update(H=b["H"], f=b["g"])
        else:
            model.update(H=b["H"], f=b["g"], bupper=u_, blower=l_)
            self._set_bounds[n] = bounds
        x, _, flag, _ = model.solve()
        b["x"][:] = x
        return int(flag)

    def finished(self, n: int, status: int) -> None:
        """Note :func:`qp_finish`'s status: after a fallback n feet's model is set up
        afresh."""
        if status == FALLBACK:
            self._ready[n] = False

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
            fz_min, fz_max: Override the normal force bounds for this solve [N].
            weights: Override S (6,), moment rows then force rows.
            n_stance: How many of ``stance`` are True, where the caller knows it
                (checked).
        """
        p = self.params
        mask = np.asarray(stance, dtype=np.bool_)
        r = np.ascontiguousarray(r, dtype=float)
        wrench = np.ascontiguousarray(wrench, dtype=float)
        S = self.S if weights is None else np.ascontiguousarray(weights, dtype=float)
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
        lo = p.fz_min if fz_min is None else fz_min
        hi = p.fz_max if fz_max is None else fz_max
        out = np.empty((N_FEET, 3))
        flag = 0
        if n > 0:
            qp_prepare(r, mask, n, S, wrench, self.f_prev, self.buf, self.kernel_params)
            flag = self.solve_prepared(n, lo, hi)
        status = qp_finish(flag, n, mask, wrench, self.buf, self.counts, self.kernel_params,
                           lo, hi, self.f_prev, out)  # fmt: skip
        self.finished(n, status)
        return out
