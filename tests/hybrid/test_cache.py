"""The compiled-library cache survives corrupt files and never serves a stale library.

Review findings 3 and 4 (/tmp/rev/cache*.py). A truncated library used to kill the process
in the dynamic loader (SIGBUS, exit 135) and a zero-length one raised a raw OSError; loading
that could crash runs in a subprocess.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import casadi
import pytest

from solver.hybrid import HybridModel, cycle_driver_c, explicit_model
from solver.hybrid.build import generate
from solver.hybrid.compiled import generate_source, library_key, verified

ROOT = Path(__file__).resolve().parents[2]
LOAD = (
    "import sys; from pathlib import Path; from solver.hybrid import build_hybrid_model; "
    "h = build_hybrid_model(build_dir=Path(sys.argv[1])); print(h.counts()['constraints'])"
)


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
    library.write_bytes(data[: len(data) // 2])


def _empty(library: Path) -> None:
    library.write_bytes(b"")


@pytest.mark.parametrize("corrupt", [_truncate, _empty], ids=["truncated", "zero-length"])
def test_a_corrupt_library_fails_verification_and_is_removed(
    hybrid: HybridModel, tmp_path: Path, corrupt: Callable[[Path], None]
) -> None:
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
    return subprocess.run(
        [sys.executable, "-c", LOAD, str(build_dir)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
        env=env,
        check=False,
    )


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


def _key_of_current_generator(hybrid: HybridModel) -> str:
    """The cache key build_hybrid_model computes, from freshly generated functions."""
    _, functions, cycle = generate(hybrid.exo)
    source = generate_source(functions.all) + cycle
    return library_key(source, shutil.which("gcc") or shutil.which("cc") or "cc")


def test_key_is_the_hash_of_the_generated_source(
    hybrid: HybridModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Review finding 4: changing gamma_sx (generator code) left the key unchanged."""
    key = _key_of_current_generator(hybrid)
    assert hybrid.library.name == f"libhybrid_{key}.so"
    original = explicit_model.gamma_sx
    monkeypatch.setattr(explicit_model, "gamma_sx", lambda lay, y: original(lay, y) * 2)
    assert _key_of_current_generator(hybrid) != key


def test_editing_a_driver_c_file_changes_the_key(
    hybrid: HybridModel, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The driver's C is read from its .c files at build time and every byte is in the key."""
    key = _key_of_current_generator(hybrid)
    package = Path(cycle_driver_c.__file__).parent
    for name in cycle_driver_c.DRIVER_FILES:
        text = (package / name).read_text()
        assert text in generate(hybrid.exo)[2]
        (tmp_path / name).write_text(text + ("/* edited */\n" if name == "rnea.c" else ""))
    monkeypatch.setattr(cycle_driver_c, "files", lambda _: tmp_path)
    assert _key_of_current_generator(hybrid) != key


def test_key_covers_compiler_flags_and_casadi_version(monkeypatch: pytest.MonkeyPatch) -> None:
    key = library_key("int f(void);", "/usr/bin/gcc")
    assert library_key("int f(void);", "/usr/bin/gcc") == key
    assert library_key("int f(void); ", "/usr/bin/gcc") != key
    assert library_key("int f(void);", "/usr/bin/clang") != key
    assert library_key("int f(void);", "/usr/bin/gcc", ("-O3", "-fPIC", "-shared")) != key
    monkeypatch.setattr(casadi, "__version__", "0.0.0")
    assert library_key("int f(void);", "/usr/bin/gcc") != key
