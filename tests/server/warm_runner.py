"""A job runner module with a warm-up hook, for the worker's warm-up tests: ``warm_up``
records each call and raises while ``FAIL`` is set."""

from __future__ import annotations

from service_runner import run_motion  # noqa: F401  (the runner the settings name)

CALLS: list[str] = []
FAIL = False


def warm_up() -> None:
    CALLS.append("warm_up")
    if FAIL:
        raise RuntimeError("the model could not be built")
