"""Run directories: what quadvmc wrote, who is writing, and how far a run got.

A run directory (of ``simulate`` or ``reproduce``) holds, besides its results:

* ``.quadvmc-run.json``, the manifest: every file and subdirectory quadvmc
  created there. ``--force`` removes only those; a non-empty directory without a
  manifest is not a quadvmc run and is never touched.
* ``status.json``: ``state`` (running, complete, fell, interrupted, failed),
  ``time_s`` (the simulated time reached), ``pid``, ``updated`` (Unix time) and an
  optional ``message``; rewritten atomically (a temporary file, then
  :func:`os.replace`), so a reader never sees half of it. A run killed with
  SIGKILL leaves ``running`` with the time it had reached.

While a run is open its directory is locked (:func:`fcntl.flock` on the
directory itself, so no lock file is left in a user's directory); a second run
into the same directory is refused. The lock dies with its process.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from quadvmc.errors import ParameterError, RunInterrupted

try:  # POSIX; elsewhere runs are not locked
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "FINAL_STATES",
    "MANIFEST_NAME",
    "STATES",
    "STATUS_NAME",
    "RunDir",
    "SignalStop",
    "absorb_signal",
    "atomic_output",
    "changed_since_written",
    "late_signal",
    "open_run_dir",
    "read_status",
]

MANIFEST_NAME = ".quadvmc-run.json"
"""The manifest: files and subdirectories quadvmc created in a run directory."""

STATUS_NAME = "status.json"
"""The run's state, rewritten atomically as it goes."""

STATES: tuple[str, ...] = ("running", "complete", "fell", "interrupted", "failed")
"""Values of ``status.json``'s ``state``."""

FINAL_STATES: tuple[str, ...] = ("complete", "fell")
"""States of a run that reached its end (``reproduce --resume`` keeps these)."""

_TMP_SUFFIX = ".tmp"
_INTERNAL = (MANIFEST_NAME, STATUS_NAME)


class _SignalHold:
    """Between a run's final status and the release of its lock, SIGINT and SIGTERM
    are noted, not acted on (the run is complete; stopping it there would leave a
    status that lies). Handlers that quadvmc installs ask :meth:`absorb` first."""

    def __init__(self) -> None:
        self.depth = 0
        self.late: int | None = None  # a signal that arrived while held

    def enter(self) -> None:
        self.depth += 1

    def leave(self) -> None:
        self.depth = max(0, self.depth - 1)

    def absorb(self, signum: int) -> bool:
        """True (and the signal noted) while a final status is being sealed."""
        if self.depth > 0:
            self.late = signum
            return True
        return False


_HOLD = _SignalHold()


def late_signal() -> int | None:
    """A signal that arrived after a run's final status and before its lock was
    released (ignored then, since the run was complete), or None."""
    return _HOLD.late


def absorb_signal(signum: int) -> bool:
    """Whether a signal handler should ignore ``signum`` now (see :func:`late_signal`)."""
    return _HOLD.absorb(signum)


def _partial(path: Path) -> Path:
    """The temporary name of an output being written (hidden, same suffix for ffmpeg
    and matplotlib, which pick the format from it)."""
    return path.with_name(f".{path.stem}.partial{path.suffix}")


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed onto ``path`` only when
    the block finishes without error, so a failure keeps the previous good file.

    Raises:
        SetupError: The directory is missing or not writable, or the disk is full.
    """
    from quadvmc.errors import SetupError

    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise SetupError(
            f"cannot write {path}: {parent} is not a directory",
            "create the directory or choose another output path",
        )
    if path.is_dir():
        raise SetupError(f"cannot write {path}: it is a directory", "name a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise SetupError(
            f"cannot write {path}: {parent} is not writable", "choose a writable output path"
        )
    tmp = _partial(path)
    try:
        tmp.touch()  # the place is writable (not /proc, not a read-only mount)
    except OSError as exc:
        raise SetupError(
            f"cannot write {path}: {exc.strerror}", "choose a writable output path"
        ) from None
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if exc.errno == errno.ENOSPC:
            raise SetupError(
                f"cannot write {path}: the disk is full",
                "free space there or choose another output path",
            ) from None
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _write_atomic(path: Path, text: str, durable: bool = True) -> None:
    """Write ``text`` to ``path`` through a temporary file and :func:`os.replace`;
    ``durable``: on the disk (fsync) before the replace, not only in the OS's cache
    (which a killed process does not lose, a power failure may)."""
    tmp = path.with_name(path.name + _TMP_SUFFIX)
    with open(tmp, "w") as fh:
        fh.write(text)
        if durable:
            fh.flush()
            os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_status(path: str | Path) -> dict[str, Any] | None:
    """The ``status.json`` of a run directory, or None if absent or unreadable."""
    try:
        data = json.loads((Path(path) / STATUS_NAME).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _read_manifest(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads((path / MANIFEST_NAME).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        # a manifest we cannot read: treat as 'not ours' (nothing is removed)
        return None
    if not isinstance(data, dict) or not isinstance(data.get("files"), list):
        return None
    data.setdefault("dirs", [])
    return data


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def changed_since_written(run_dir: str | Path, name: str) -> bool:
    """Whether a text file that quadvmc wrote into a run directory was changed since
    (False when the manifest keeps no digest of it: a run from before digests)."""
    manifest = _read_manifest(Path(run_dir))
    digests = manifest.get("digests") if manifest is not None else None
    if not isinstance(digests, dict) or name not in digests:
        return False
    try:
        return _digest((Path(run_dir) / name).read_bytes()) != digests[name]
    except OSError:
        return True


def _safe_relative(name: object) -> bool:
    """A manifest entry is a plain relative path inside the directory."""
    if not isinstance(name, str) or not name or os.path.isabs(name):
        return False
    return ".." not in Path(name).parts


class RunDir:
    """An open, locked run directory (made by :func:`open_run_dir`).

    Attributes:
        path: The directory (symlinks resolved).
        given: The path as the caller gave it (for messages).
    """

    def __init__(
        self, path: Path, given: str, fd: int | None, kind: str, manifest: dict[str, Any]
    ) -> None:
        self.path = path
        self.given = given
        self._fd = fd
        self.kind = kind
        self._files: list[str] = [str(f) for f in manifest.get("files", [])]
        self._dirs: list[str] = [str(d) for d in manifest.get("dirs", [])]
        digests = manifest.get("digests", {})
        self._digests: dict[str, str] = dict(digests) if isinstance(digests, dict) else {}
        self._held = False
        self._write_manifest()

    # -------------------------------------------------------------- manifest
    def _write_manifest(self) -> None:
        data: dict[str, Any] = {
            "quadvmc": 1,
            "kind": self.kind,
            "files": self._files,
            "dirs": self._dirs,
        }
        if self._digests:
            data["digests"] = self._digests
        _write_atomic(self.path / MANIFEST_NAME, json.dumps(data, indent=1) + "\n")

    def file(self, name: str) -> Path:
        """Record ``name`` (relative) as written by quadvmc and return its path.

        Recorded before the file is created, so a run killed while writing it
        still lists it.
        """
        if not _safe_relative(name):
            raise ParameterError("file", name, "expected a relative path inside the run")
        if not _inside(self.path, self.path / name):
            raise ParameterError(
                "out",
                self.given,
                f"{self.path / name}'s directory is a symlink out of the run; "
                "remove it or choose another --out",
            )
        if name not in self._files:
            self._files.append(name)
            self._write_manifest()
        return self.path / name

    def subdir(self, name: str) -> Path:
        """Create (and record) a subdirectory, and its parents, inside the run."""
        if not _safe_relative(name):
            raise ParameterError("dir", name, "expected a relative path inside the run")
        parts = Path(name).parts
        changed = False
        for i in range(1, len(parts) + 1):
            rel = str(Path(*parts[:i]))
            d = self.path / rel
            if d.is_symlink() and not _inside(self.path, d / "x"):
                raise ParameterError(
                    "out",
                    self.given,
                    f"{d} is a symlink out of the run; remove it or choose "
                    "another --out (quadvmc writes only inside its run directory)",
                )
            if not d.exists():
                d.mkdir()
                if rel not in self._dirs:
                    self._dirs.append(rel)
                    changed = True
        if changed:
            self._write_manifest()
        return self.path / name

    def write_text(self, name: str, text: str) -> Path:
        """Record and write a text file (its digest kept in the manifest, so that a
        later edit of it can be told: :func:`changed_since_written`)."""
        p = self.file(name)
        _write_atomic(p, text, durable=False)
        self._digests[name] = _digest(text.encode())
        self._write_manifest()
        return p

    # ---------------------------------------------------------------- status
    def set_status(self, state: str, time_s: float | None = None, **extra: Any) -> None:
        """Rewrite ``status.json`` atomically; the end states also durably (fsync), the
        progress of a ``running`` run without the fsync (a few milliseconds each)."""
        if state not in STATES:
            raise ParameterError("state", state, f"expected one of {STATES}")
        data = {"state": state, "time_s": time_s, "pid": os.getpid(), "updated": time.time()}
        data.update(extra)
        _write_atomic(self.path / STATUS_NAME, json.dumps(data) + "\n", state != "running")
        if state in FINAL_STATES and not self._held:
            # from here to close() a signal would make the status lie: it waits
            self._held = True
            _HOLD.enter()

    def status(self) -> dict[str, Any] | None:
        """The current ``status.json``."""
        return read_status(self.path)

    # ------------------------------------------------------------------ lock
    def close(self) -> None:
        """Release the lock."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor releases the flock
            self._fd = None
        if self._held:
            self._held = False
            _HOLD.leave()

    @contextlib.contextmanager
    def job(self) -> Iterator[RunDir]:
        """Around a whole job (``reproduce``, ``bench``) in this directory: a stop by a
        signal leaves status ``interrupted`` (``--resume`` finishes it), any other
        error ``failed`` with its message; the lock is released either way."""
        try:
            yield self
        except RunInterrupted:
            with contextlib.suppress(OSError):
                self.set_status("interrupted", message="stopped by a signal; --resume finishes it")
            raise
        except BaseException as exc:
            with contextlib.suppress(OSError):
                self.set_status("failed", message=f"{type(exc).__name__}: {exc}")
            raise
        finally:
            self.close()

    def __enter__(self) -> RunDir:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _describe(status: dict[str, Any] | None) -> str:
    """A short account of what a run directory holds, from its status."""
    if status is None:
        return "holds a quadvmc run"
    state = status.get("state")
    t = status.get("time_s")
    at = f" at t = {t:.2f} s" if isinstance(t, (int, float)) else ""
    if state == "interrupted":
        return f"holds a run that was interrupted{at}"
    if state == "running":
        # we hold the lock, so no process is writing it: it was killed
        return f"holds a run that stopped without finishing{at} (killed)"
    if state == "failed":
        return f"holds a run that failed{at}"
    if state == "fell":
        return f"holds a finished run (the robot fell{at})"
    return "holds a finished quadvmc run"


def _lock(fd: int) -> bool:
    """Take the exclusive lock; False if another process holds it."""
    if fcntl is None:  # pragma: no cover - Windows
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _inside(path: Path, p: Path) -> bool:
    """``p``'s parent, symlinks resolved, is ``path`` or below it (a symlinked
    ``figures/`` pointing at a user's folder is not)."""
    parent = Path(os.path.realpath(p.parent))
    return parent == path or path in parent.parents


def _removals(path: Path, manifest: dict[str, Any]) -> tuple[list[Path], list[Path]]:
    """Files and directories (deepest first) that clearing a run would remove; only
    what lies inside the run, through no symlinked parent."""
    path = Path(os.path.realpath(path))
    files: list[Path] = []
    dirs: list[Path] = []
    for sub in sorted(
        (d for d in manifest.get("dirs", []) if _safe_relative(d)),
        key=lambda d: len(Path(d).parts),
        reverse=True,
    ):
        d = path / sub
        if d.is_symlink() or not d.is_dir() or not _inside(path, d):
            continue
        inner = _read_manifest(d)
        if inner is not None:
            f2, d2 = _removals(d, inner)
            files += f2
            dirs += d2
        dirs.append(d)
    names = [f for f in manifest.get("files", []) if _safe_relative(f)]
    names += list(_INTERNAL)
    names += [n + _TMP_SUFFIX for n in names] + [str(_partial(Path(n))) for n in names]
    for name in names:
        p = path / name
        if (p.is_symlink() or p.is_file()) and _inside(path, p):
            files.append(p)
    return files, dirs


def _clear(path: Path, manifest: dict[str, Any], given: str) -> None:
    """Remove what quadvmc wrote; refuse before removing anything if any of it cannot go."""
    files, dirs = _removals(path, manifest)
    for p in files:
        if not os.access(p.parent, os.W_OK | os.X_OK):
            raise ParameterError(
                "out", given, f"cannot remove {p} (its directory is not writable); nothing removed"
            )
    for p in files:
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
    for d in dirs:
        # a directory that still holds a user's files stays
        with contextlib.suppress(OSError):
            d.rmdir()


def open_run_dir(
    out_dir: str | Path,
    *,
    force: bool = False,
    resume: bool = False,
    kind: str = "run",
    hint: str = "--force",
) -> RunDir:
    """Create or reuse a run directory, lock it, and record it as quadvmc's.

    Args:
        out_dir: The directory; a symlink is followed (the target is used).
        force: Replace an earlier quadvmc run there (only the files it wrote).
        resume: Keep an earlier quadvmc run there (``reproduce --resume``).
        kind: "run", "reproduce" or "bench" (saved in the manifest).
        hint: How to name the overwrite option in messages.

    Raises:
        ParameterError: ``out_dir`` is a file, cannot be created or written, is
            non-empty without being a quadvmc run, holds a run and neither
            ``force`` nor ``resume`` is given, or another run holds its lock.
    """
    given = str(out_dir)
    path = Path(os.path.realpath(out_dir))
    if path.exists() and not path.is_dir():
        raise ParameterError("out", given, "exists and is not a directory")
    created = not path.exists()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError("out", given, f"cannot create the directory: {exc.strerror}") from None
    fd: int | None = None
    locked = False
    try:
        if not os.access(path, os.W_OK | os.X_OK):
            raise ParameterError("out", given, "the directory is not writable")
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        if not _lock(fd):
            st = read_status(path) or {}
            pid = f" (pid {st['pid']})" if "pid" in st else ""
            raise ParameterError(
                "out",
                given,
                f"another quadvmc run{pid} is writing into this directory; "
                "wait for it to finish or choose another --out",
            )
        locked = True
        entries = os.listdir(path)
        manifest = _read_manifest(path)
        if entries and manifest is None:
            raise ParameterError(
                "out",
                given,
                "directory is not empty and is not a quadvmc run directory (no "
                f"{MANIFEST_NAME}); quadvmc writes only into a new, empty or earlier "
                "quadvmc run directory, and never removes files it did not write",
            )
        if manifest is not None and not resume:
            if not force:
                resumable = manifest.get("kind") in ("reproduce", "bench")
                extra = "--resume to finish it, or " if resumable else ""
                raise ParameterError(
                    "out",
                    given,
                    f"directory exists and {_describe(read_status(path))} (use {extra}{hint} "
                    "to replace it: only the files quadvmc wrote are removed)",
                )
            _clear(path, manifest, given)
            manifest = None
        keep = manifest if manifest is not None else {"files": [], "dirs": []}
        return RunDir(path, given, fd, kind, keep)
    except BaseException:
        # leave nothing that blocks the next attempt; but a directory another run
        # holds (we did not get the lock) is theirs, even if we created it
        if locked and created:
            with contextlib.suppress(OSError):
                for leftover in (MANIFEST_NAME, MANIFEST_NAME + _TMP_SUFFIX):
                    (path / leftover).unlink(missing_ok=True)
                path.rmdir()
        if fd is not None:
            os.close(fd)
        raise


# ------------------------------------------------------------------ signals
class SignalStop:
    """While active, SIGINT and SIGTERM set :attr:`signum` instead of stopping the process.

    A loop polls :attr:`signum` and stops cleanly. Installed only in the main
    thread (Python's rule), and not over a signal that is ignored (``SIG_IGN``,
    as in ``reproduce``'s workers for SIGINT). The previous handlers come back on
    exit.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict[int, Any] = {}

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if absorb_signal(signum):
            return
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> SignalStop:
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                old = signal.getsignal(s)
                if old is signal.SIG_IGN:
                    continue
                self._old[s] = old
                signal.signal(s, self._handle)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        for s, old in self._old.items():
            signal.signal(s, old if old is not None else signal.SIG_DFL)
        self._old.clear()
