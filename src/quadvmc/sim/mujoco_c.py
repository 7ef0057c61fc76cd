"""MuJoCo's C step, called from compiled code.

The closed loop's per-tick work on the simulator side (the command written to the
actuators, the physics step, the divergence check, the sensors' gather) is one
compiled call, :func:`quadvmc.sim.env.advance_into`, when that call can reach
MuJoCo's own ``mj_step``: the C function of the library the ``mujoco`` package loads
(``libmujoco``), by symbol name (:func:`quadvmc.jit.bind_c_function`), on the model's
and data's C structures (their addresses, ``MjModel._address`` and ``MjData._address``
of the Python bindings). It is the same function that ``mujoco.mj_step`` calls, on the
same structures, so the simulation is the same to the last bit (tested).

:func:`available` says whether it can be used: the library found, the addresses
offered by the bindings, and one step through the binding checked to advance a
scratch ``MjData`` exactly as ``mujoco.mj_step`` does. Where it cannot, the simulator
makes the same calls one by one from Python.
"""

from __future__ import annotations

import ctypes
import functools
import sys
from pathlib import Path
from typing import Any

__all__ = ["available", "data_address", "mj_step", "model_address"]


def mj_step(model: int, data: int) -> None:
    """``mj_step(m, d)`` on the structures at these addresses (ctypes from Python; a
    direct call from compiled code once :func:`available` has bound it)."""
    lib = _library()
    if lib is None:
        raise RuntimeError("MuJoCo's C library was not found")
    lib.mj_step(ctypes.c_void_p(int(model)), ctypes.c_void_p(int(data)))


def model_address(model: Any) -> int:
    """The address of an ``mujoco.MjModel``'s C structure (``mjModel*``)."""
    return int(model._address)


def data_address(data: Any) -> int:
    """The address of an ``mujoco.MjData``'s C structure (``mjData*``)."""
    return int(data._address)


def _library_file(package_dir: Path) -> Path | None:
    """The MuJoCo shared library inside the ``mujoco`` package's directory."""
    patterns = {"win32": "mujoco*.dll", "darwin": "libmujoco*.dylib"}
    found = sorted(package_dir.glob(patterns.get(sys.platform, "libmujoco.so*")))
    return found[0] if found else None


@functools.cache
def _library() -> Any:
    """MuJoCo's C library (the one the bindings load), or None."""
    try:
        import mujoco

        path = _library_file(Path(mujoco.__file__).resolve().parent)
        if path is None:
            return None
        lib = ctypes.CDLL(str(path))
        lib.mj_step.restype, lib.mj_step.argtypes = None, [ctypes.c_void_p, ctypes.c_void_p]
    except (ImportError, OSError, AttributeError):
        return None
    return lib


@functools.cache
def available() -> bool:
    """Whether compiled code can step MuJoCo itself (see the module's docstring).

    The check steps a scratch ``MjData`` of a small model both ways and compares them
    bit for bit; it runs once per process. Compiled code passes the addresses as
    64-bit integers (the calling convention of a pointer on the 64-bit platforms
    MuJoCo's wheels are built for).
    """
    import numpy as np

    from quadvmc import jit

    lib = _library()
    if lib is None or not jit.ENABLED or ctypes.sizeof(ctypes.c_void_p) != 8:
        return False
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string(_CHECK_XML)
        a, b = mujoco.MjData(m), mujoco.MjData(m)
        mujoco.mj_step(m, a)
        mj_step(model_address(m), data_address(b))
        same = a.time == b.time and np.array_equal(a.qpos, b.qpos)
        same = same and np.array_equal(a.qvel, b.qvel)
    except (AttributeError, TypeError, ValueError, OSError):
        return False
    if not same:
        return False
    from numba import types

    address = ctypes.cast(lib.mj_step, ctypes.c_void_p).value
    if not address:
        return False
    jit.bind_c_function(mj_step, "mj_step", address, types.void(types.int64, types.int64))
    return True


_CHECK_XML = """<mujoco><worldbody><geom type="plane" size="1 1 .1"/>
<body pos="0 0 .2"><freejoint/><geom size=".05"/></body></worldbody></mujoco>"""
