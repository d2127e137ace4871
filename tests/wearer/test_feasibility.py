"""The feasibility answer over the wearer grid, its refusal sentence, and `exo feasibility`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from wearer_grid import GRID, MOTIONS, answer, problem_of, with_support

from server.cli.main import main
from solver.errors import Infeasible, InsufficientSupport, InvalidParameters
from solver.feasibility import STATIC_FORCE_SHARE, analyse_motion, require_feasible
from solver.feasibility.static_load import affine_actuator_forces, static_actuator_forces
from solver.jobs import check_params
from solver.model import actuators, build_model
from solver.ocp import parse_params
from solver.ocp.params import MAX_BODY_WEIGHT_SUPPORT

BELOW = 0.02  # how far under the least support the refusal is tested


@pytest.mark.parametrize("kind", MOTIONS)
@pytest.mark.parametrize("height_m, mass_kg", GRID)
def test_every_motion_is_feasible_with_its_least_support_and_refused_below(
    height_m: float, mass_kg: float, kind: str
) -> None:
    least = answer(height_m, mass_kg, kind).min_body_weight_support
    assert least is not None and 0.0 <= least <= MAX_BODY_WEIGHT_SUPPORT
    assert answer(height_m, mass_kg, kind, least).feasible
    if least < BELOW:
        return
    refused = answer(height_m, mass_kg, kind, round(least - BELOW, 2))
    assert not refused.feasible and refused.min_body_weight_support == least
    name = refused.limiting.split(" ")[0]
    assert name in {spec.name for spec in actuators()}
    assert refused.limiting.endswith("(Table I)") and name in refused.detail
    with pytest.raises(InsufficientSupport) as caught:
        require_feasible(with_support(problem_of(height_m, mass_kg, kind), least - BELOW))
    assert caught.value.field == "body_weight_support" and caught.value.required == least
    assert name in str(caught.value) and f"at least {least:.2f}" in str(caught.value)


def test_a_walk_needs_support_and_the_knee_binds_first() -> None:
    """The physics of docs/wearer.md: single support puts the weight on one knee actuator."""
    walk = answer(1.75, 70.0, "walk")
    assert walk.min_body_weight_support > 0.3
    assert "knee_actuator force 662 N" in walk.limiting
    assert answer(1.75, 70.0, "sit").min_body_weight_support == 0.0


def test_static_forces_are_affine_in_the_support() -> None:
    problem = problem_of(1.75, 70.0, "walk")
    phase = problem.phases[1]
    q, soles, contacts = phase.posture_target, phase.soles, phase.spec.contacts
    u0, slope = affine_actuator_forces(problem.exo, q, soles, contacts)
    direct = static_actuator_forces(problem.exo, q, soles, contacts, 0.37)
    assert np.allclose(u0 + 0.37 * slope, direct, atol=1e-6)


def test_the_sentence_reaches_the_service_checker() -> None:
    wearer = {"height_m": 1.75, "body_mass_kg": 70.0}
    with pytest.raises(InvalidParameters) as caught:
        check_params("walk", {"body_weight_support": 0.1}, wearer=wearer)
    assert isinstance(caught.value, Infeasible)
    assert caught.value.field == "body_weight_support"
    assert "knee_actuator force 662 N (Table I)" in caught.value.reason
    least = answer(1.75, 70.0, "walk").min_body_weight_support
    backend, parsed = check_params("walk", {"body_weight_support": least}, wearer=wearer)
    assert backend == "fddp" and parsed.body_weight_support == least
    check_params("walk", {"body_weight_support": 0.1})  # no wearer: only the parser


def test_exo_feasibility_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["feasibility", "stand", "--wearer-height", "1.95", "--wearer-mass", "110", "--json"]
    assert main(argv) == 3
    refused = json.loads(capsys.readouterr().out)
    assert refused["feasible"] is False and refused["static_force_share"] == STATIC_FORCE_SHARE
    least = refused["min_body_weight_support"]
    assert least == answer(1.95, 110.0, "stand").min_body_weight_support
    assert "(Table I)" in refused["limiting"]
    assert main([*argv, "--body-weight-support", str(least)]) == 0
    assert json.loads(capsys.readouterr().out)["feasible"] is True


def test_exo_feasibility_refuses_a_support_out_of_range(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["feasibility", "sit", "--body-weight-support", "0.95"]) == 2
    assert "body_weight_support" in capsys.readouterr().err


def test_the_bare_robot_needs_no_support() -> None:
    for kind in MOTIONS:
        bare = analyse_motion(build_model(), parse_params(kind, {}))
        assert bare.feasible and bare.min_body_weight_support == 0.0
