"""Where episodes run: the worker processes of ``reproduce`` and the bench.

:func:`worker_init` makes a worker ignore Ctrl-C (the parent decides) and exit when
its parent dies; :func:`stop_pool` cancels pending work and stops the workers.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Sequence
from typing import Any

from quadvmc.errors import SetupError

__all__ = [
    "ENGINES",
    "PARENT_POLL_S",
    "STOP_GRACE_S",
    "LocalEngine",
    "RayEngine",
    "engine_type",
    "stop_pool",
    "worker_init",
]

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
    """Cancel pending runs and stop the workers (SIGTERM, then SIGKILL after ``grace``).

    The workers are this process's multiprocessing children (``active_children``, the
    public way to reach them): quadvmc runs one pool at a time.
    """
    import multiprocessing

    procs = multiprocessing.active_children()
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


# ------------------------------------------------------------------ bench engines
Rows = list[dict[str, Any]]


def _batches(items: Sequence[Any], size: int) -> list[list[Any]]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


LOCAL_MAX_RETRIES = 3
"""How often the local engine replaces a pool whose worker died (then it gives up)."""


class LocalEngine:
    """A process pool over the machine's cores ("spawn"; :func:`worker_init`).

    Each batch of episodes is one task; its rows are handed back as it finishes. A
    worker that dies (killed, out of memory) breaks the pool: the tasks not finished
    run again on a new pool, up to :data:`LOCAL_MAX_RETRIES` times.
    SIGINT/SIGTERM in the parent (``stop.signum`` set) cancels the pending tasks and
    stops the workers (SIGTERM, SIGKILL after :data:`STOP_GRACE_S`); a worker whose
    parent dies stops by itself (:func:`worker_init`). One worker runs in-process.

    Args:
        workers: Processes (default: the CPU count).
        address: Unused (the Ray engine's).
        batch_size: Episodes per task (default 1).
    """

    def __init__(
        self, workers: int | None = None, address: str | None = None, batch_size: int | None = None
    ) -> None:
        import os

        if address is not None:
            from quadvmc.errors import ParameterError

            raise ParameterError("--address", address, "only the ray engine joins a cluster")
        self.workers = workers if workers is not None else max(1, os.cpu_count() or 1)
        self.batch_size = batch_size or 1
        self._pool: Any = None

    def _ensure_pool(self) -> Any:
        import multiprocessing
        import os
        from concurrent.futures import ProcessPoolExecutor

        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=worker_init,
                initargs=(os.getpid(),),
            )
        return self._pool

    def run(
        self,
        work: Callable[[list[Any]], Rows],
        episodes: Sequence[Any],
        done: Callable[[Rows], None],
        stop: Any,
    ) -> None:
        """Run ``work`` on batches of ``episodes`` (a module-level function, so that it
        reaches the workers), calling ``done(rows)`` per finished batch, until finished
        or ``stop.signum`` is set."""
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        from quadvmc.errors import SimulationError

        batches = _batches(episodes, self.batch_size)
        if self.workers == 1:
            for b in batches:
                if stop.signum is not None:
                    return
                done(work(b))
            return
        todo = list(batches)
        breaks = 0
        try:
            while todo and stop.signum is None:
                pool = self._ensure_pool()
                futs = {pool.submit(work, b): i for i, b in enumerate(todo)}
                pending, lost = set(futs), []
                while pending and stop.signum is None:
                    finished, pending = wait(
                        pending, timeout=PARENT_POLL_S, return_when=FIRST_COMPLETED
                    )
                    for fut in finished:
                        try:
                            rows = fut.result()
                        except BrokenProcessPool:
                            lost.append(todo[futs[fut]])
                        else:
                            done(rows)
                if not lost or stop.signum is not None:
                    break
                # a worker died (killed, out of memory): every unfinished task failed
                # with the pool; a new pool runs them again
                breaks += 1
                if breaks > LOCAL_MAX_RETRIES:
                    raise SimulationError(
                        f"the worker pool broke {breaks} times (a worker process died); "
                        "the finished episodes are in the table: --resume continues"
                    )
                self.close(cancel=True)
                todo = lost + [todo[futs[f]] for f in pending]
        except BaseException:
            self.close(cancel=True)
            raise
        if stop.signum is not None:
            self.close(cancel=True)

    def close(self, cancel: bool = False) -> None:
        """Stop the workers (``cancel``: without waiting for pending work)."""
        if self._pool is not None:
            if cancel:
                stop_pool(self._pool)
            else:
                self._pool.shutdown(wait=True)
            self._pool = None


RAY_MAX_RETRIES = 3
"""How often Ray reruns a task whose worker died."""


class RayEngine:
    """Ray (``pip install quadvmc[ray]``): a local instance, or a cluster at ``address``.

    Episodes go in batches (default 4) per task, to amortise Ray's task overhead
    (~1 ms, ``docs/bench.md``); a task whose worker process dies is retried up to
    :data:`RAY_MAX_RETRIES` times, so every episode arrives once. The rows are the
    local engine's (the same function runs the same episodes).

    Args:
        workers: Concurrent tasks (default: the cluster's CPUs).
        address: A cluster address (``ray://host:10001`` or ``auto``), None for a local
            instance.
        batch_size: Episodes per task.
    """

    def __init__(
        self, workers: int | None = None, address: str | None = None, batch_size: int | None = None
    ) -> None:
        try:
            import ray
        except ImportError:
            from quadvmc.errors import ParameterError

            raise ParameterError(
                "--engine", "ray", "Ray is not installed: pip install 'quadvmc[ray]'"
            ) from None
        self._ray = ray
        self.address = address
        self.batch_size = batch_size or 4
        self.workers = workers
        self._started = False
        self._refs: list[Any] = []

    def _init(self) -> None:
        import os

        ray = self._ray
        if not ray.is_initialized():
            src = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
            path = os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": False,
                "runtime_env": {"env_vars": {"PYTHONPATH": path}},
            }
            if self.address is None:
                kwargs["num_cpus"] = self.workers
            try:
                ray.init(address=self.address, **kwargs)
            except Exception as exc:  # Ray raises plain Exception, ConnectionError, ...
                where = f"at {self.address}" if self.address else "locally"
                raise SetupError(
                    f"Ray could not start {where}: {type(exc).__name__}: {exc}",
                    "check the cluster address and that Ray's ports are free (ray stop "
                    "ends a stale local instance), or run with --engine local",
                ) from None
            self._started = True

    def run(
        self,
        work: Callable[[list[Any]], Rows],
        episodes: Sequence[Any],
        done: Callable[[Rows], None],
        stop: Any,
    ) -> None:
        """As :meth:`LocalEngine.run`, on Ray."""
        self._init()
        ray = self._ray
        task = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES, retry_exceptions=False)(work)
        pending = [task.remote(b) for b in _batches(episodes, self.batch_size)]
        self._refs = pending
        while pending and stop.signum is None:
            finished, pending = ray.wait(pending, num_returns=1, timeout=PARENT_POLL_S)
            for ref in finished:
                done(ray.get(ref))
        if stop.signum is not None:
            for ref in pending:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)

    def close(self, cancel: bool = False) -> None:
        """Shut the local Ray instance down (a cluster is left running)."""
        if self._started:
            self._ray.shutdown()
            self._started = False


ENGINES: dict[str, type] = {"local": LocalEngine, "ray": RayEngine}
"""Bench engines by name (``--engine``)."""


def engine_type(name: str) -> type:
    """The engine class of a name; ParameterError naming the known ones otherwise."""
    try:
        return ENGINES[name]
    except (KeyError, TypeError):
        from quadvmc.errors import ParameterError

        raise ParameterError("--engine", name, f"expected one of {tuple(ENGINES)}") from None
