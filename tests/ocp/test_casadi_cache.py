"""The casadi function cache never loads a stale or unreadable function."""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca

from solver.ocp.casadi_cache import FunctionCache, package_digest


def _doubling() -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function("f", [x], [2 * x])


def test_unreadable_cached_file_is_deleted_and_rebuilt(tmp_path) -> None:
    cache = FunctionCache(tmp_path)
    cache.get("stage", _doubling)
    (stored,) = tmp_path.glob("*.casadi")
    stored.write_bytes(b"truncated")
    rebuilt = cache.get("stage", _doubling)
    assert float(rebuilt(3.0)) == 6.0
    assert stored.read_bytes() != b"truncated"
    assert not list(tmp_path.glob("*.tmp"))  # the temp file of the write is gone


def test_package_digest_changes_with_any_module_of_the_package(tmp_path) -> None:
    (tmp_path / "__init__.py").write_text("")
    (tmp_path / "spatial.py").write_text("X = 1\n")
    package = SimpleNamespace(__file__=str(tmp_path / "__init__.py"))
    before = package_digest(package)
    (tmp_path / "spatial.py").write_text("X = 2\n")
    assert package_digest(package) != before
