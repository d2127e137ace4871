"""The suite's own set-up: how its tests share work across processes.

``bash test.sh`` runs the suite in two worker processes (pytest-xdist). The scheduler below
hands each worker whole units: a folder whose tests share a session-wide fixture
(``SHARED_FOLDERS``) is one unit, any other test module is its own, so that a fixture built
once per module or per folder is still built once. (pytest-xdist's own ``loadgroup`` marks
do not take effect with pytest 9, whose node ids xdist can no longer rename.) The solves that
several folders share (tests/ocp/solved.py) go through a folder of the run made here, so that
each default motion is solved once per run, not once per worker.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from typing import Any

import pytest
from hypothesis import settings

# Hypothesis's per-example deadline (200 ms) is a timing check, not a correctness one: on a
# shared 2-core host at load 9-13 an example that parses the drive's EDS took longer and
# failed a codec property that holds (tests/hardware/test_codec.py, twice on 2026-12-17).
# Speed is measured by the benchmarks; the examples keep their counts and their assertions.
settings.register_profile("suite", deadline=None)
settings.load_profile("suite")

# The solution store (solver.jobs, read at its import: this module is imported before any
# test module) is off in the suite, so that a job's solve does not depend on what earlier
# runs on the machine left in the user's cache; tests/ocp/test_fddp_store.py passes folders
# of its own. Server and worker processes the tests start inherit it (their harnesses pass
# every variable on but the EXO_ ones).
os.environ.setdefault("RECUPERA_FDDP_LIBRARY_DIR", "")

# Folders whose tests share session-scoped fixtures: a running `exo up` and a browser
# (console), the compiled hybrid model and its samples (hybrid).
SHARED_FOLDERS = ("console", "hybrid")
SHARED_DIR_VARIABLE = "EXO_TEST_SHARED_DIR"  # read by tests/ocp/solved.py
_SHARED_KEY = pytest.StashKey[str]()


def pytest_configure(config: pytest.Config) -> None:
    """In the controlling process, the run's shared folder (worker processes inherit it)."""
    if hasattr(config, "workerinput") or os.environ.get(SHARED_DIR_VARIABLE):
        return
    path = tempfile.mkdtemp(prefix="exo-test-shared-")
    os.environ[SHARED_DIR_VARIABLE] = path
    config.stash[_SHARED_KEY] = path


def pytest_unconfigure(config: pytest.Config) -> None:
    path = config.stash.get(_SHARED_KEY, None)
    if path is not None:
        shutil.rmtree(path, ignore_errors=True)
        os.environ.pop(SHARED_DIR_VARIABLE, None)


def unit_of(nodeid: str) -> str:
    """The unit a test runs in: its shared folder, else its module."""
    module = nodeid.split("::", 1)[0]
    parts = module.split("/")
    if len(parts) > 2 and parts[0] == "tests" and parts[1] in SHARED_FOLDERS:
        return "/".join(parts[:2])
    return module


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config: pytest.Config, log: Any) -> Any:
    """Whole units per worker (see the module docstring)."""
    from xdist.scheduler import LoadScopeScheduling  # only when pytest-xdist runs

    class SharedFixtureScheduling(LoadScopeScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return unit_of(nodeid)

    return SharedFixtureScheduling(config, log)
