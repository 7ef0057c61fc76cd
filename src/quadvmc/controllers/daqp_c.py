"""DAQP's C interface, called from Python and from compiled ticks.

The force QP (:mod:`quadvmc.controllers.force_qp`) is solved by DAQP. Its Python
interface (``daqp.Model``) costs about 5 us a tick in keyword parsing, buffer
acquisition and result copies around 1-2 us of solving, and it cannot be called from
a compiled tick. This module calls the same C functions of the same library
(DAQP's documented C interface: ``setup_daqp_main``, ``daqp_update_ldp``,
``daqp_solve``, ``free_daqp_workspace``, ``free_daqp_ldp``, ``allocate_daqp_settings``)
through ctypes from Python, and through symbols that numba links by name from compiled
code, in the order that ``daqp.Model`` calls them, so the solutions are the same to
the last bit (tested against ``daqp.Model``).

The structures are DAQP's C structures (``types.h``, ``api.h``) as ctypes mirrors,
which depend on DAQP's version: the binding is used with the version it mirrors,
:data:`DAQP_VERSION`, only; with any other :func:`available` is False and the QP goes
through ``daqp.Model`` instead.
"""

from __future__ import annotations

import ctypes
import weakref
from ctypes import POINTER, c_double, c_int, c_void_p
from importlib import metadata
from typing import Any

import numpy as np

DAQP_VERSION = "0.11.0"
"""The DAQP release whose C structures this module mirrors."""

UPDATE_RINV, UPDATE_M, UPDATE_V, UPDATE_D, UPDATE_SENSE = 1, 2, 4, 8, 16
"""DAQP's update masks (``constants.h``): the Hessian, A, f, the bounds, the sense."""


class Problem(ctypes.Structure):
    """``DAQPProblem``."""

    _fields_ = [
        ("n", c_int),
        ("m", c_int),
        ("ms", c_int),
        ("H", c_void_p),
        ("f", c_void_p),
        ("A", c_void_p),
        ("bupper", c_void_p),
        ("blower", c_void_p),
        ("sense", c_void_p),
        ("break_points", c_void_p),
        ("nh", c_int),
        ("problem_type", c_int),
    ]


class Settings(ctypes.Structure):
    """``DAQPSettings``."""

    _fields_ = [
        ("primal_tol", c_double),
        ("dual_tol", c_double),
        ("zero_tol", c_double),
        ("pivot_tol", c_double),
        ("progress_tol", c_double),
        ("cycle_tol", c_int),
        ("iter_limit", c_int),
        ("fval_bound", c_double),
        ("eps_prox", c_double),
        ("eta_prox", c_double),
        ("rho_soft", c_double),
        ("rel_subopt", c_double),
        ("abs_subopt", c_double),
        ("sing_tol", c_double),
        ("refactor_tol", c_double),
        ("time_limit", c_double),
        ("w_soft", c_double),
        ("eq_reduction", c_int),
        ("presolve", c_int),
    ]


class Result(ctypes.Structure):
    """``DAQPResult``."""

    _fields_ = [
        ("x", c_void_p),
        ("lam", c_void_p),
        ("fval", c_double),
        ("soft_slack", c_double),
        ("exitflag", c_int),
        ("iter", c_int),
        ("nodes", c_int),
        ("solve_time", c_double),
        ("setup_time", c_double),
    ]


RESULT_WORDS = 8
"""Size of ``DAQPResult`` in int64 words."""
EXITFLAG_INT32 = Result.exitflag.offset // 4
"""Index of the exit flag in a result read as int32 words."""
assert ctypes.sizeof(Result) == 8 * RESULT_WORDS and Result.exitflag.offset % 4 == 0

_P, _I = c_void_p, c_int


class Workspace(ctypes.Structure):
    """``DAQPWorkspace``: mirrored for its size and the ``sense`` and ``settings``
    pointers; everything else in it is DAQP's own."""

    _fields_ = [
        ("qp", _P),
        ("n", _I),
        ("m", _I),
        ("ms", _I),
        ("M", _P),
        ("dupper", _P),
        ("dlower", _P),
        ("Rinv", _P),
        ("v", _P),
        ("sense", _P),
        ("scaling", _P),
        ("RinvD", _P),
        ("x", _P),
        ("xold", _P),
        ("lam", _P),
        ("lam_star", _P),
        ("u", _P),
        ("fval", c_double),
        ("L", _P),
        ("D", _P),
        ("xldl", _P),
        ("zldl", _P),
        ("reuse_ind", _I),
        ("WS", _P),
        ("n_active", _I),
        ("iterations", _I),
        ("sing_ind", _I),
        ("prox_mask", _P),
        ("n_prox", _I),
        ("soft_slack", c_double),
        ("settings", POINTER(Settings)),
        ("bnb", _P),
        ("outer_iter", _I),
        ("hierarchy", _P),
        ("avi", _P),
        ("eq", _P),
        ("timer", _P),
        ("Mu", _P),
        ("rho_ls", _P),
        ("rho_us", _P),
        ("w_ls", _P),
        ("w_us", _P),
        ("state", _I),
    ]


_FUNCTIONS: dict[str, tuple[Any, list[Any]]] = {
    "setup_daqp_main": (c_int, [c_void_p, c_void_p, c_void_p, c_int]),
    "daqp_update_ldp": (c_int, [c_int, c_void_p, c_void_p]),
    "daqp_solve": (None, [c_void_p, c_void_p]),
    "allocate_daqp_settings": (None, [c_void_p]),
    "free_daqp_workspace": (None, [c_void_p]),
    "free_daqp_ldp": (None, [c_void_p]),
}


def _load() -> tuple[Any, Any]:
    """DAQP's library with the functions' signatures set, and the C library's ``free``
    (for the settings DAQP allocated, as daqp.Model frees them); (None, None) where the
    installed DAQP is not :data:`DAQP_VERSION` (or either is not found)."""
    try:
        if metadata.version("daqp") != DAQP_VERSION:
            return None, None
        import daqp

        lib = ctypes.CDLL(daqp.__file__)
        for name, (restype, argtypes) in _FUNCTIONS.items():
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
        libc_free = ctypes.CDLL(None).free
        libc_free.restype, libc_free.argtypes = None, [c_void_p]
    except (ImportError, OSError, AttributeError, TypeError, metadata.PackageNotFoundError):
        return None, None
    return lib, libc_free


_lib, _libc_free = _load()


def available() -> bool:
    """Whether the binding can be used (DAQP :data:`DAQP_VERSION` installed)."""
    return _lib is not None


def update_ldp(mask: int, work: int, problem: int) -> int:
    """``daqp_update_ldp(mask, work, problem)`` (addresses); DAQP's exit flag."""
    return int(_lib.daqp_update_ldp(int(mask), int(work), int(problem)))


def solve(result: int, work: int) -> None:
    """``daqp_solve(result, work)`` (addresses)."""
    _lib.daqp_solve(int(result), int(work))


def _register_for_numba() -> None:
    """Compiled callers of :func:`update_ldp` and :func:`solve` call DAQP's functions
    by symbol name (so that numba's on-disk cache stays valid across processes)."""
    from quadvmc import jit

    if not jit.ENABLED or _lib is None:
        return
    from numba import types

    def address(name: str) -> int:
        value = ctypes.cast(getattr(_lib, name), c_void_p).value
        assert value is not None
        return value

    jit.bind_c_function(
        update_ldp,
        "daqp_update_ldp",
        address("daqp_update_ldp"),
        types.int32(types.int32, types.voidptr, types.voidptr),
    )
    jit.bind_c_function(
        solve, "daqp_solve", address("daqp_solve"), types.void(types.voidptr, types.voidptr)
    )


_register_for_numba()


def _free(work: Workspace) -> None:
    """``daqp.Model``'s deallocation of a workspace's contents."""
    _lib.free_daqp_workspace(ctypes.addressof(work))
    _lib.free_daqp_ldp(ctypes.addressof(work))


class Solver:
    """One DAQP problem of fixed size on DAQP's C interface, as ``daqp.Model`` runs it
    (``setup``, ``update``, ``solve``, ``settings``), plus the addresses that compiled
    code needs to update and solve it (:attr:`addresses`).

    The arrays given to :meth:`setup` are kept, not copied: the problem is what they
    hold when :meth:`update` (or a compiled update) runs.

    Raises:
        RuntimeError: The binding is not available (:func:`available`).
    """

    def __init__(self, result: np.ndarray | None = None) -> None:
        """``result``: memory for DAQP's result (:data:`RESULT_WORDS` int64, C-ordered)
        where compiled code reads the exit flag; None: the solver's own."""
        if _lib is None:
            raise RuntimeError(f"DAQP's C binding needs daqp {DAQP_VERSION}")
        self._work = Workspace()  # zeroed, as daqp.Model's calloc
        self._problem = Problem()
        self._work_addr = ctypes.addressof(self._work)
        self._problem_addr = ctypes.addressof(self._problem)
        _lib.allocate_daqp_settings(self._work_addr)
        self._has_model = False
        self._has_solved = False
        self._keep: tuple[np.ndarray, ...] = ()
        self.x = np.zeros(0)
        self.lam = np.zeros(0)
        if result is None:
            result = np.zeros(RESULT_WORDS, dtype=np.int64)
        if (
            result.dtype != np.int64
            or result.shape != (RESULT_WORDS,)
            or not result.flags.c_contiguous
        ):
            raise ValueError(f"DAQP result memory: expected {RESULT_WORDS} C-ordered int64")
        self._result_memory = result
        self._result = Result.from_buffer(result)  # type: ignore[arg-type]
        weakref.finalize(self, _free, self._work)

    @property
    def addresses(self) -> tuple[int, int]:
        """(workspace, problem) addresses, for :func:`update_ldp` and :func:`solve`."""
        return self._work_addr, self._problem_addr

    @property
    def settings(self) -> Settings:
        """DAQP's settings of this workspace (change them in place)."""
        return self._work.settings[0]

    def set_iter_limit(self, n: int) -> None:
        """DAQP's iteration limit (``settings.iter_limit``)."""
        self._work.settings[0].iter_limit = n

    def setup(
        self,
        H: np.ndarray,
        f: np.ndarray,
        A: np.ndarray,
        bupper: np.ndarray,
        blower: np.ndarray,
        sense: np.ndarray,
        x: np.ndarray | None = None,
    ) -> int:
        """``daqp.Model.setup`` (no simple bounds, no hierarchy, no warm start given):
        C-ordered float64 arrays and an int32 ``sense``; DAQP's setup flag (< 0: failed).
        ``x``: where the solution goes ((n,) float64; None: an array of the solver's)."""
        for name, a, dtype in (
            ("H", H, np.float64),
            ("f", f, np.float64),
            ("A", A, np.float64),
            ("bupper", bupper, np.float64),
            ("blower", blower, np.float64),
            ("sense", sense, np.intc),
        ):
            if a.dtype != dtype or not a.flags.c_contiguous:
                raise ValueError(f"DAQP setup: {name} must be a C-ordered {np.dtype(dtype)} array")
        mA, n = A.shape
        m = bupper.shape[0]
        for name, a, shape in (
            ("H", H, (n, n)),
            ("f", f, (n,)),
            ("bupper", bupper, (m,)),
            ("blower", blower, (m,)),
            ("sense", sense, (m,)),
        ):
            if a.shape != shape or m < mA:
                raise ValueError(f"DAQP setup: {name} has shape {a.shape}, expected {shape}")
        if x is None:
            x = np.zeros(n)
        elif x.dtype != np.float64 or x.shape != (n,) or not x.flags.c_contiguous:
            raise ValueError(f"DAQP setup: x must be a C-ordered float64 array of {n}")
        self._keep = (H, f, A, bupper, blower, sense, x)
        self.x = x
        self.lam = np.zeros(m)
        w = self._work
        old = Settings.from_buffer_copy(w.settings[0])
        if self._has_model:
            _lib.free_daqp_workspace(self._work_addr)  # the settings too
            _lib.free_daqp_ldp(self._work_addr)
        else:
            _libc_free(ctypes.cast(w.settings, c_void_p))
            w.settings = None
        _lib.allocate_daqp_settings(self._work_addr)
        w.settings[0] = old
        p = self._problem
        p.n, p.m, p.ms = n, m, m - mA
        p.H, p.f, p.A = H.ctypes.data, f.ctypes.data, A.ctypes.data
        p.bupper, p.blower, p.sense = bupper.ctypes.data, blower.ctypes.data, sense.ctypes.data
        p.break_points, p.nh, p.problem_type = None, 0, 0
        t = c_double(0.0)
        flag = int(_lib.setup_daqp_main(self._problem_addr, self._work_addr, ctypes.byref(t), 0))
        if flag < 0:
            _lib.allocate_daqp_settings(self._work_addr)
            w.settings[0] = old
            self._has_model = False
            return flag
        w.settings[0] = old
        self._has_model = True
        self._has_solved = False
        r = self._result
        r.x, r.lam = self.x.ctypes.data, (self.lam.ctypes.data if m > 0 else None)
        return flag

    def update(self, bupper: np.ndarray | None = None, blower: np.ndarray | None = None) -> int:
        """``daqp.Model.update(H=H, f=f)`` of the arrays given to :meth:`setup` (their
        contents now), and the bounds where given (both; kept, as in :meth:`setup`);
        the active set of the last solve is kept (a warm start). DAQP's exit flag."""
        self._check_model()
        mask = UPDATE_RINV | UPDATE_V
        if bupper is not None and blower is not None:
            m = self._problem.m
            for a in (bupper, blower):
                if a.dtype != np.float64 or a.shape != (m,) or not a.flags.c_contiguous:
                    raise ValueError(f"DAQP update: bounds must be C-ordered float64 of {m}")
            H, f, A, _, _, sense, x = self._keep
            self._keep = (H, f, A, bupper, blower, sense, x)
            self._problem.bupper, self._problem.blower = bupper.ctypes.data, blower.ctypes.data
            mask |= UPDATE_D
        self._problem.sense = self._work.sense if self._has_solved else self._keep[5].ctypes.data
        return update_ldp(mask | UPDATE_SENSE, self._work_addr, self._problem_addr)

    def solve(self) -> tuple[np.ndarray, int]:
        """``daqp.Model.solve``: the solution (a view of :attr:`x`, overwritten by the next
        solve) and DAQP's exit flag (> 0: solved)."""
        self._check_model()
        r = self._result
        solve(ctypes.addressof(r), self._work_addr)
        self._has_solved = True
        # compiled updates keep the warm start: the problem's sense is the workspace's
        self._problem.sense = self._work.sense
        return self.x, int(r.exitflag)

    @property
    def result_address(self) -> int:
        """Address of the result that :meth:`solve` fills (x in :attr:`x`)."""
        return ctypes.addressof(self._result)

    def _check_model(self) -> None:
        if not self._has_model:
            raise RuntimeError("DAQP problem not set up: call setup() first")


class ModelSolver:
    """:class:`Solver`'s interface over ``daqp.Model`` (DAQP's Python interface), for
    an installed DAQP other than :data:`DAQP_VERSION`; it makes the same calls the
    binding mirrors, so the solutions are the same."""

    def __init__(self) -> None:
        import daqp

        self._model = daqp.Model()
        self._Hf: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._x = np.zeros(0)

    def setup(
        self,
        H: np.ndarray,
        f: np.ndarray,
        A: np.ndarray,
        bupper: np.ndarray,
        blower: np.ndarray,
        sense: np.ndarray,
        x: np.ndarray | None = None,
    ) -> int:
        """``daqp.Model.setup``; DAQP's setup flag (< 0: failed)."""
        self._Hf = (H, f)
        self._x = np.zeros(H.shape[0]) if x is None else x
        return int(self._model.setup(H, f, A, bupper, blower, sense)[0])

    def set_iter_limit(self, n: int) -> None:
        """DAQP's iteration limit."""
        self._model.settings = {"iter_limit": n}

    def update(self, bupper: np.ndarray | None = None, blower: np.ndarray | None = None) -> int:
        """``daqp.Model.update(H=H, f=f)`` of the set-up arrays, with the bounds where
        given."""
        H, f = self._Hf
        if bupper is not None and blower is not None:
            return int(self._model.update(H=H, f=f, bupper=bupper, blower=blower))
        return int(self._model.update(H=H, f=f))

    def solve(self) -> tuple[np.ndarray, int]:
        """``daqp.Model.solve``: the solution (also written into the set-up's x) and
        DAQP's exit flag."""
        x, _, flag, _ = self._model.solve()
        self._x[:] = x
        return self._x, int(flag)
