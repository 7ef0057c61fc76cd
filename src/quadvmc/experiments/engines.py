"""Where episodes run: the worker processes of ``reproduce`` and the bench.

:func:`worker_init` makes a worker ignore Ctrl-C (the parent decides) and exit when
its parent dies; :func:`stop_pool` cancels pending work and stops the workers.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

__all__ = ["PARENT_POLL_S", "STOP_GRACE_S", "stop_pool", "worker_init"]

PARENT_POLL_S = 0.1
"""How often [s] a worker checks that the process that started it is alive."""

STOP_GRACE_S = 2.0
"""How long [s] stopped workers get to write their partial results before SIGKILL."""


def _watch_parent(parent_pid: int, poll: float = PARENT_POLL_S) -> None:
    """In a worker: when the parent dies, stop the run (SIGTERM to itself), then exit."""
    import os
    import signal

    while os.getppid() == parent_pid:
        time.sleep(poll)
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(STOP_GRACE_S)
    os._exit(143)  # the run did not stop in time


def worker_init(parent_pid: int) -> None:
    """Initializer of worker processes (``reproduce``'s, the benchmarks').

    Ctrl-C goes to the whole process group: the workers ignore SIGINT and leave
    the decision to the parent, which stops them with SIGTERM. A thread watches
    the parent, so that a worker whose parent was killed (SIGKILL) stops too.
    """
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def stop_pool(pool: Any, grace: float = STOP_GRACE_S) -> None:
    """Cancel pending runs and stop the workers (SIGTERM, then SIGKILL after ``grace``)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    deadline = time.monotonic() + grace
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        if p.is_alive():
            p.kill()
            p.join(1.0)
