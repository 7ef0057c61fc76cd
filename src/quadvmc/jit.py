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

import os
from collections.abc import Callable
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


def python_version(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The interpreted function behind a kernel (the kernel itself without numba)."""
    return getattr(fn, "py_func", fn)
