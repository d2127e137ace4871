"""The casadi function cache never loads a stale or unreadable function, saved or compiled."""

from __future__ import annotations

import hashlib
import logging
import subprocess
import sys
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from solver.native.library import verified
from solver.ocp.casadi_cache import (
    FunctionCache,
    Request,
    compile_in_background,
    package_digest,
    pending_writes,
    wait_for_background_compiles,
    write_pending,
)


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


def test_a_deferred_function_is_found_in_memory_until_it_is_written(tmp_path) -> None:
    write_pending()  # what earlier tests left
    builds = []

    def build() -> ca.Function:
        builds.append(1)
        return _doubling()

    first = FunctionCache(tmp_path, defer_writes=True).get("stage", build)
    assert not list(tmp_path.glob("*")) and pending_writes() == 1
    # another cache of this process (a second solve) finds it and counts it as saved
    other = FunctionCache(tmp_path, defer_writes=True)
    assert other.get("stage", build) is first and len(builds) == 1
    assert other._saved("stage")
    written = write_pending()
    (stored,) = tmp_path.glob("*")
    assert (written.files, written.size_b) == (1, stored.stat().st_size)
    assert stored.suffix == ".casadi" and float(ca.Function.load(str(stored))(3.0)) == 6.0
    assert pending_writes() == 0 and write_pending().files == 0
    assert float(FunctionCache(tmp_path).get("stage", build)(4.0)) == 8.0 and len(builds) == 1


def test_a_deferred_write_that_cannot_be_made_is_dropped_and_logged(tmp_path, caplog) -> None:
    write_pending()
    gone, blocked = tmp_path / "gone", tmp_path / "blocked"
    FunctionCache(gone, defer_writes=True).get("stage", _doubling)
    FunctionCache(blocked, defer_writes=True).get("stage", _doubling)
    gone.rmdir()  # a temporary cache removed before the write
    target = blocked / f"{FunctionCache(blocked)._stem('stage')}.casadi"
    target.mkdir()  # what the rename would replace is a folder: the write fails
    with caplog.at_level(logging.WARNING, logger="solver.ocp.casadi_cache"):
        written = write_pending()
    assert written.files == 0 and pending_writes() == 0
    assert f"could not save {target.name} to the cache" in caplog.text
    assert not gone.exists() and [p.name for p in blocked.iterdir()] == [target.name]


def test_package_digest_changes_with_any_module_of_the_package(tmp_path) -> None:
    (tmp_path / "__init__.py").write_text("")
    (tmp_path / "spatial.py").write_text("X = 1\n")
    package = SimpleNamespace(__file__=str(tmp_path / "__init__.py"))
    before = package_digest(package)
    (tmp_path / "spatial.py").write_text("X = 2\n")
    assert package_digest(package) != before


def _request(name: str = "triple") -> Request:
    x = ca.SX.sym("x", 3)
    return Request(name, name, lambda: ca.Function(name, [x], [3 * x, ca.sin(x) * x[0]]))


def test_a_compiled_function_is_loaded_from_its_library(tmp_path) -> None:
    (function,) = FunctionCache(tmp_path, compiled=True, first_use=True).many([_request()])
    assert function.class_name() == "External"
    (library,) = tmp_path.glob("*.so")
    assert library.with_name(library.name + ".sha256").exists()
    (again,) = FunctionCache(tmp_path, compiled=True, first_use=True).many([_request()])
    assert float(again([1.0, 2.0, 3.0])[0][2]) == 9.0
    assert list(tmp_path.glob("*.so")) == [library]  # loaded, not compiled again


def test_without_compilation_the_casadi_function_is_returned(tmp_path) -> None:
    (function,) = FunctionCache(tmp_path).many([_request()])
    assert function.class_name() == "SXFunction"
    assert not list(tmp_path.glob("*.so"))


@pytest.mark.parametrize("keep_sidecar", [False, True])
def test_a_corrupted_library_is_rebuilt(tmp_path, keep_sidecar: bool) -> None:
    FunctionCache(tmp_path, compiled=True, first_use=True).many([_request()])
    (library,) = tmp_path.glob("*.so")
    library.write_bytes(b"\x7fELF truncated")
    sidecar = library.with_name(library.name + ".sha256")
    if keep_sidecar:  # the sidecar matches, so only casadi's loader can refuse it
        sidecar.write_text(hashlib.sha256(library.read_bytes()).hexdigest() + "\n")
    (function,) = FunctionCache(tmp_path, compiled=True, first_use=True).many([_request()])
    np.testing.assert_allclose(np.asarray(function([1.0, 2.0, 3.0])[0]).ravel(), [3, 6, 9])
    assert library.read_bytes()[:4] == b"\x7fELF" and len(library.read_bytes()) > 1000


_BUILDER = """
import sys
from pathlib import Path
import casadi as ca
from solver.ocp.casadi_cache import FunctionCache, Request

x = ca.SX.sym("x", 40)
expression = x
for _ in range(60):  # a few thousand operations: gcc takes a moment, the builds overlap
    expression = ca.sin(expression) * ca.cos(ca.sum1(expression)) + x
request = Request("chain", "chain", lambda: ca.Function("chain", [x], [expression]))
(function,) = FunctionCache(Path(sys.argv[1]), compiled=True, first_use=True).many([request])
print(repr(float(ca.sum1(function(ca.DM.ones(40) * 0.1)))))
"""


def test_two_processes_compiling_at_once_both_get_a_working_function(tmp_path) -> None:
    script = tmp_path / "builder.py"
    script.write_text(_BUILDER)
    cache = tmp_path / "cache"
    runs = [
        subprocess.Popen(
            [sys.executable, str(script), str(cache)], stdout=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    outputs = [run.communicate(timeout=300)[0].strip() for run in runs]
    assert [run.returncode for run in runs] == [0, 0]
    assert outputs[0] == outputs[1] and float(outputs[0]) != 0.0
    libraries = list(cache.glob("*.so"))
    assert len(libraries) == 1 and verified(libraries[0])
    assert not [p for p in cache.iterdir() if p.is_dir() or p.suffix == ".tmp"]  # no leftovers


def test_a_function_is_compiled_from_its_second_use_on(tmp_path) -> None:
    (first,) = FunctionCache(tmp_path, compiled=True).many([_request()])
    assert first.class_name() == "SXFunction" and not list(tmp_path.glob("*.so"))
    (second,) = FunctionCache(tmp_path, compiled=True).many([_request()])
    assert second.class_name() == "External" and len(list(tmp_path.glob("*.so"))) == 1


def test_the_cache_that_built_a_function_does_not_compile_it(tmp_path) -> None:
    cache = FunctionCache(tmp_path, compiled=True)  # one solve: its actuator rounds reuse it
    assert [f.class_name() for f in cache.many([_request()]) + cache.many([_request()])] == [
        "SXFunction",
        "SXFunction",
    ]
    assert not list(tmp_path.glob("*.so"))


def test_the_stage_key_names_the_imported_code_not_the_file_on_disk(monkeypatch) -> None:
    """A stage module edited on disk after import (a deployment under a running worker) does
    not change the key: the functions this process builds are the imported code's."""
    from solved import problem

    from solver.ocp import casadi_stage
    from solver.ocp.schedule import BOTH_FEET

    before = casadi_stage._cache_key(problem("sit"), BOTH_FEET)
    assert casadi_stage.CODE_DIGEST in before
    # what reading the sources again would give after an edit
    monkeypatch.setattr(casadi_stage, "source_digest", lambda *modules: "edited")
    monkeypatch.setattr(casadi_stage, "package_digest", lambda package: "edited")
    assert casadi_stage._cache_key(problem("sit"), BOTH_FEET) == before


def test_a_second_use_compiles_in_the_background_and_a_later_use_loads_it(tmp_path) -> None:
    def use() -> ca.Function:
        (function,) = FunctionCache(tmp_path, compiled=True, background=True).many([_request()])
        return function

    assert use().class_name() == "SXFunction"  # the first use builds it
    second = use()  # the second use: returned at once, its library compiled meanwhile
    assert second.class_name() == "SXFunction"
    wait_for_background_compiles(timeout_s=120.0)
    assert compile_in_background() == []
    (library,) = tmp_path.glob("*.so")
    assert verified(library)
    third = use()
    assert third.class_name() == "External"
    assert float(third([1.0, 2.0, 3.0])[0][2]) == float(second([1.0, 2.0, 3.0])[0][2]) == 9.0
    assert list(tmp_path.glob("*.so")) == [library]  # loaded, not compiled again
