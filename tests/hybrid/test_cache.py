"""The compiled-library cache survives corrupt files (review finding 3, /tmp/rev/cache_*).

A truncated library used to kill the process in the dynamic loader (SIGBUS, exit 135) and a
zero-length one raised a raw OSError. Loading that could crash runs in a subprocess.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from solver.hybrid import HybridModel
from solver.hybrid.compiled import verified

ROOT = Path(__file__).resolve().parents[2]
LOAD = ("import sys; from pathlib import Path; from solver.hybrid import build_hybrid_model; "
        "h = build_hybrid_model(build_dir=Path(sys.argv[1])); print(h.counts()['constraints'])")


def _sidecar(library: Path) -> Path:
    return library.with_name(library.name + ".sha256")


def _cached_copy(hybrid: HybridModel, build_dir: Path) -> Path:
    """The session's verified library and its sidecar, copied into ``build_dir``."""
    target = build_dir / hybrid.library.name
    shutil.copy(hybrid.library, target)
    shutil.copy(_sidecar(hybrid.library), _sidecar(target))
    assert verified(target)
    return target


def _truncate(library: Path) -> None:
    data = library.read_bytes()
    library.write_bytes(data[:len(data) // 2])


def _empty(library: Path) -> None:
    library.write_bytes(b"")


@pytest.mark.parametrize("corrupt", [_truncate, _empty], ids=["truncated", "zero-length"])
def test_a_corrupt_library_fails_verification_and_is_removed(
        hybrid: HybridModel, tmp_path: Path, corrupt: Callable[[Path], None]) -> None:
    target = _cached_copy(hybrid, tmp_path)
    corrupt(target)
    assert not verified(target)
    assert list(tmp_path.iterdir()) == []


def test_a_library_without_sidecar_is_not_trusted(hybrid: HybridModel, tmp_path: Path) -> None:
    target = _cached_copy(hybrid, tmp_path)
    _sidecar(target).unlink()
    assert not verified(target)
    assert not target.exists()


def _load_in_subprocess(build_dir: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", LOAD, str(build_dir)], capture_output=True,
                          text=True, timeout=600, cwd=ROOT, env=env, check=False)


def test_truncated_library_is_rebuilt_not_loaded(hybrid: HybridModel, tmp_path: Path) -> None:
    """Half a library with its old sidecar: was a bus error, now a rebuild."""
    target = _cached_copy(hybrid, tmp_path)
    _truncate(target)
    result = _load_in_subprocess(tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "102"
    assert verified(target) and target.stat().st_size > 0


def test_library_the_loader_rejects_is_rebuilt(hybrid: HybridModel, tmp_path: Path) -> None:
    """A zero-length library whose sidecar matches it: dlopen raises OSError -> rebuild."""
    target = _cached_copy(hybrid, tmp_path)
    _empty(target)
    _sidecar(target).write_text(hashlib.sha256(b"").hexdigest() + "\n")
    result = _load_in_subprocess(tmp_path)
    assert result.returncode == 0, result.stderr
    assert verified(target) and target.stat().st_size > 0
