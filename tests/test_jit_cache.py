"""quadvmc's numba caches are dropped when any source changes (numba itself checks
only the kernel's own file, so a kernel calling an edited kernel of another module
would keep the old code)."""

from __future__ import annotations

import os
from pathlib import Path

from quadvmc.jit import STAMP_NAME, drop_stale_caches


def _package(tmp_path: Path) -> tuple[Path, Path]:
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.py").write_text("y = 2\n")
    cache = pkg / "sub" / "__pycache__" / "b.kernel-3.py311.nbc"
    return pkg, cache


def test_caches_survive_while_the_sources_stay(tmp_path: Path) -> None:
    pkg, cache = _package(tmp_path)
    assert drop_stale_caches(pkg)  # first use: no stamp yet
    assert (pkg / "__pycache__" / STAMP_NAME).is_file()
    cache.write_bytes(b"machine code")
    assert not drop_stale_caches(pkg)
    assert cache.is_file()


def test_editing_another_module_drops_every_cache(tmp_path: Path) -> None:
    pkg, cache = _package(tmp_path)
    drop_stale_caches(pkg)
    cache.write_bytes(b"machine code")
    index = cache.with_suffix(".nbi")
    index.write_bytes(b"index")
    a = pkg / "a.py"
    a.write_text("x = 10\n")  # another file than the cached kernel's
    st = a.stat()
    os.utime(a, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert drop_stale_caches(pkg)
    assert not cache.exists() and not index.exists()
    assert not drop_stale_caches(pkg)
