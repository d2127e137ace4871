"""Through the real service, a walk for a 1.75 m, 70 kg patient: with too little support it
is refused with a 422 that names ``body_weight_support`` and the binding actuator; with the
least support (a motion parameter) a real worker plans it and its validation passes; a
1.95 m, 110 kg patient's stand too fast for the ankles is refused naming ``duration_s``."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "server"))  # the service test harness
from service_flow import wait_for_job
from service_harness import Service, prepare_service

from server.settings import DEFAULT_JOB_RUNNER, DEFAULT_PARAMS_CHECKER
from solver.feasibility import analyse_motion
from solver.model import Wearer, build_model
from solver.ocp import parse_params
from solver.trajectory import from_bytes

pytestmark = pytest.mark.slow

HEIGHT_M, MASS_KG = 1.75, 70.0
# fddp plans this walk in 130 iterations (about 15 s on a quiet 2-core host); the worker
# also builds the hybrid model and validates (actuator-space inverse dynamics, the MuJoCo
# replay). At load average 15 the solve alone was still running after 900 s.
PLAN_TIMEOUT_S = 1800


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """A running API server with the solver's parameter check and one worker running the
    solver (``solver.jobs:run_motion``)."""
    svc = prepare_service(
        tmp_path_factory.mktemp("wearer-service"),
        params_checker=DEFAULT_PARAMS_CHECKER,
        job_runner=DEFAULT_JOB_RUNNER,
        lease_s="30",
    )
    svc.start_server()
    svc.start_worker("wearer-worker")
    yield svc
    svc.stop()


def _least_support() -> float:
    answer = analyse_motion(build_model(Wearer(HEIGHT_M, MASS_KG)), parse_params("walk", {}))
    assert answer.min_body_weight_support is not None
    return answer.min_body_weight_support


def test_a_walk_is_refused_below_the_least_support_and_planned_with_it(service: Service) -> None:
    least = _least_support()
    assert least > 0.3  # docs/wearer.md: 0.38, the stance knee actuator
    with service.login("ther_a") as therapist:
        created = therapist.post(
            "/patients", json={"code": "BWS-1", "height_m": HEIGHT_M, "body_mass_kg": MASS_KG}
        )
        assert created.status_code == 201, created.text
        patient_id = created.json()["id"]
        body = {
            "patient_id": patient_id,
            "type": "walk",
            "params": {"backend": "fddp", "body_weight_support": 0.1},
        }
        refused = therapist.post("/motions", json=body, timeout=120)
        assert refused.status_code == 422, refused.text
        [error] = refused.json()["detail"]
        assert error["loc"] == ["body", "params", "body_weight_support"]
        assert "knee_actuator force 662 N (Table I)" in error["msg"]
        assert f"at least {least:.2f}" in error["msg"]

        body["params"] = {"backend": "fddp", "body_weight_support": least}
        accepted = therapist.post("/motions", json=body, timeout=120)
        assert accepted.status_code == 201, accepted.text
        job = wait_for_job(therapist, accepted.json()["job_id"], PLAN_TIMEOUT_S)
        assert job["state"] == "succeeded", job
        trajectory = therapist.get(f"/trajectories/{job['trajectory_id']}").raise_for_status()
        trajectory = trajectory.json()
        assert trajectory["patient_id"] == patient_id
        assert trajectory["summary"]["backend"] == "fddp" and trajectory["summary"]["converged"]
        failed = [n for n, c in trajectory["validation"]["checks"].items() if not c["passed"]]
        assert trajectory["validation_passed"] and failed == [], failed
        checks = trajectory["validation"]["checks"]
        assert checks["actuator_force_violation"]["value"] == 0.0
        assert checks["replay_fell"]["value"] == 0.0
        file = therapist.get(f"/trajectories/{trajectory['id']}/file").raise_for_status()
    planned = from_bytes(file.content)
    assert planned.kind == "walk" and planned.params["body_weight_support"] == least
    # Planned with the patient in the robot: the model of a 1.75 m, 70 kg wearer.
    assert planned.model_identity == build_model(Wearer(HEIGHT_M, MASS_KG)).identity


def test_a_stand_too_fast_for_a_heavy_patient_is_refused_naming_the_duration(
    service: Service,
) -> None:
    """The 1.95 m, 110 kg patient's stand at its least support (0.26) in the default 1.5 s
    asks 110 % of the ankle motors' 28 Nm along its reference: a 422 on ``duration_s`` with
    the least duration; planned at that duration, a real worker's stand passes validation."""
    exo = build_model(Wearer(1.95, 110.0))
    answer = analyse_motion(exo, parse_params("stand", {"body_weight_support": 0.26}))
    assert not answer.feasible and answer.min_duration_s is not None
    with service.login("ther_a") as therapist:
        created = therapist.post(
            "/patients", json={"code": "BWS-2", "height_m": 1.95, "body_mass_kg": 110.0}
        )
        assert created.status_code == 201, created.text
        body = {
            "patient_id": created.json()["id"],
            "type": "stand",
            "params": {"backend": "fddp", "body_weight_support": 0.26},
        }
        refused = therapist.post("/motions", json=body, timeout=120)
        assert refused.status_code == 422, refused.text
        [error] = refused.json()["detail"]
        assert error["loc"] == ["body", "params", "duration_s"]
        assert "ankle_motor" in error["msg"] and "28 Nm (Table I)" in error["msg"]
        assert f"at least {answer.min_duration_s:g} s is needed" in error["msg"]

        body["params"]["duration_s"] = answer.min_duration_s
        accepted = therapist.post("/motions", json=body, timeout=120)
        assert accepted.status_code == 201, accepted.text
        job = wait_for_job(therapist, accepted.json()["job_id"], PLAN_TIMEOUT_S)
        assert job["state"] == "succeeded", job
        trajectory = therapist.get(f"/trajectories/{job['trajectory_id']}").raise_for_status()
        checks = trajectory.json()["validation"]["checks"]
        assert [n for n, c in checks.items() if not c["passed"]] == []
        assert checks["actuator_force_violation"]["value"] == 0.0
