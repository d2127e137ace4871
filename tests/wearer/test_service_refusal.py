"""Through the real service: a walk with too little support is refused with a 422 that
names ``body_weight_support`` and the binding actuator; with the least support it queues."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "server"))  # the service test harness
from service_harness import prepare_service

from server.settings import DEFAULT_PARAMS_CHECKER
from solver.feasibility import analyse_motion
from solver.model import Wearer, build_model
from solver.ocp import parse_params

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def therapist(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    """A running API server whose parameter check is the solver's, logged in as a therapist."""
    service = prepare_service(
        tmp_path_factory.mktemp("wearer-service"), params_checker=DEFAULT_PARAMS_CHECKER
    )
    service.start_server()
    with service.login("ther_a") as client:
        yield client
    service.stop()


def test_an_unsupported_walk_is_refused_naming_the_parameter_and_the_actuator(
    therapist: httpx.Client,
) -> None:
    created = therapist.post(
        "/patients", json={"code": "BWS-1", "height_m": 1.70, "body_mass_kg": 70}
    )
    assert created.status_code == 201, created.text
    patient_id = created.json()["id"]
    least = analyse_motion(
        build_model(Wearer(1.70, 70.0)), parse_params("walk", {})
    ).min_body_weight_support
    assert least is not None and least > 0.0
    body = {"patient_id": patient_id, "type": "walk", "params": {"body_weight_support": 0.1}}
    refused = therapist.post("/motions", json=body, timeout=120)
    assert refused.status_code == 422, refused.text
    [error] = refused.json()["detail"]
    assert error["loc"] == ["body", "params", "body_weight_support"]
    assert "knee_actuator force 662 N (Table I)" in error["msg"]
    assert f"at least {least:.2f}" in error["msg"]
    body["params"] = {"body_weight_support": least}
    accepted = therapist.post("/motions", json=body, timeout=120)
    assert accepted.status_code == 201, accepted.text
