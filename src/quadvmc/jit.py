"""Optional compilation of the scalar kernels with numba.

The per-tick maths (leg closed forms, the gait's eq. (42)-(44), the estimator, the
virtual model's torques, Newton-Euler) is written once, as plain Python functions of
floats and float arrays, and decorated with :func:`kernel`. With numba installed (a
dependency, installed from a wheel) a kernel is compiled on its first call and cached
on disk (``cache=True``: later processes load the machine code instead of compiling);
without numba, or with the environment variable ``QUADVMC_NO_JIT=1`` set before
quadvmc is imported, the same source runs in the interpreter. The tests run both and
compare them (:func:`python_version` gives the interpreted one of a compiled kernel).

Kernels take and return only floats, ints, bools, tuples of them and float64 arrays,
and report failures through their return values (numba cannot raise an exception that
carries data); the public methods around them check inputs and raise quadvmc's errors.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import hashlib
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

JIT_ENV = "QUADVMC_NO_JIT"
"""Environment variable: set to 1 to run every kernel in the interpreter."""


def _load_numba() -> Any:
    if os.environ.get(JIT_ENV, "") not in ("", "0"):
        return None
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return None
    return numba


STAMP_NAME = ".quadvmc-kernels-stamp"
"""File beside quadvmc's numba caches (in the package's ``__pycache__``) that names
the sources they were compiled from."""


def source_stamp(package_dir: Path) -> str:
    """A digest of every ``.py`` file of the package (relative path, mtime, size)."""
    h = hashlib.sha256()
    for f in sorted(package_dir.rglob("*.py")):
        st = f.stat()
        h.update(f"{f.relative_to(package_dir)}:{st.st_mtime_ns}:{st.st_size};".encode())
    return h.hexdigest()


def drop_stale_caches(package_dir: Path) -> bool:
    """Remove quadvmc's numba cache files if any source changed since they were made.

    numba keys a kernel's cache by its own file's timestamp only, so a kernel that
    calls a kernel of another module would keep running the old callee after that
    module is edited. Editing any quadvmc source therefore drops every quadvmc
    cache (they are rebuilt on first use). Returns whether caches were dropped.
    Caches that numba keeps elsewhere (an installed, read-only package) are not
    touched: their sources do not change.
    """
    stamp_file = package_dir / "__pycache__" / STAMP_NAME
    try:
        stamp = source_stamp(package_dir)
        if stamp_file.is_file() and stamp_file.read_text() == stamp:
            return False
        for pattern in ("*.nbi", "*.nbc"):
            for f in package_dir.rglob(pattern):
                with contextlib.suppress(OSError):  # another process got there first
                    f.unlink()
        stamp_file.parent.mkdir(exist_ok=True)
        stamp_file.write_text(stamp)
    except OSError:  # a read-only install: nothing to do
        return False
    return True


def clear_caches() -> bool:
    """:func:`drop_stale_caches` of the quadvmc package (``quadvmc clear-cache``, run by
    the Makefile's install targets); whether caches were dropped."""
    return drop_stale_caches(Path(__file__).resolve().parent)


_numba = _load_numba()

ENABLED: bool = _numba is not None
"""Whether kernels are compiled (numba importable and not switched off)."""


def kernel(fn: F) -> F:
    """Compile ``fn`` with numba (``njit``, cached on disk), or return it unchanged.

    The function must be numba-compatible: scalar maths, float64 arrays, tuples.
    """
    if _numba is None:
        return fn
    compiled: F = _numba.njit(cache=True, nogil=True)(fn)
    return compiled


def index_names(name: str, names: Any) -> Any:
    """An ``IntEnum`` ``name`` of ``names`` numbered 0, 1, ...: the positions of the
    values of a float array that compiled code reads by name (``params[Qp.mu]``);
    numba takes each member as a constant, so reading by name costs nothing.

    ``names`` is a sequence of strings or a dataclass (its fields, in order).
    """
    if dataclasses.is_dataclass(names):
        names = [f.name for f in dataclasses.fields(names)]
    return enum.IntEnum(name, list(names), start=0)


def python_version(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The interpreted function behind a kernel (the kernel itself without numba)."""
    return getattr(fn, "py_func", fn)


# ----------------------------------------------------------------- math helpers
_VELTKAMP = 134217729.0  # 2**27 + 1, Dekker's splitting constant
_DBL_MIN = 2.2250738585072014e-308


@kernel
def _two_product(x: float, y: float) -> tuple[float, float]:
    """(fl(x y), the exact rounding error of it): Dekker's mul12, error free."""
    t = x * _VELTKAMP
    xh = t - (t - x)
    xl = x - xh
    t = y * _VELTKAMP
    yh = t - (t - y)
    yl = y - yh
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@kernel
def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2) [same unit as x, y], bit for bit as CPython's ``math.hypot``.

    C's ``hypot`` (which numba calls for ``math.hypot``) differs from CPython's in the
    last bit for about 0.6 % of inputs; this is CPython 3.11's ``vector_norm`` for two
    coordinates (lossless scaling and squaring, compensated sum, one differential
    correction), so compiled and interpreted kernels give the same numbers.
    """
    ax, ay = abs(x), abs(y)
    if math.isnan(ax) or math.isnan(ay):
        return math.inf if (math.isinf(ax) or math.isinf(ay)) else math.nan
    mx = ax if ax > ay else ay
    if math.isinf(mx):
        return mx
    if mx == 0.0:
        return mx
    factor = 1.0
    max_e = math.frexp(mx)[1]
    if max_e < -1023:  # subnormals: make them normal first
        ax, ay, mx = ax / _DBL_MIN, ay / _DBL_MIN, mx / _DBL_MIN
        factor = _DBL_MIN
        max_e = math.frexp(mx)[1]
    scale = math.ldexp(1.0, -max_e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (ax, ay):
        v *= scale
        hi, lo = _two_product(v, v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _two_product(-h, h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    r = csum - 1.0 + (frac1 + frac2)
    h += r / (2.0 * h)
    return factor * (h / scale)
