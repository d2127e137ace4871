"""The feasibility answer over the wearer grid, its refusal sentence, and `exo feasibility`."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest
from wearer_grid import GRID, MOTIONS, answer, planned, problem_of, with_support

from server.cli.main import main
from solver.errors import (
    Infeasible,
    InsufficientDuration,
    InsufficientSupport,
    InvalidParameters,
)
from solver.feasibility import (
    DYNAMIC_FORCE_SHARE,
    STATIC_FORCE_SHARE,
    analyse_motion,
    analyse_problem,
    require_feasible,
)
from solver.feasibility.analysis import DURATION_STEP_S
from solver.feasibility.reference_load import blend_state, reference_actuator_forces
from solver.feasibility.static_load import (
    affine_actuator_forces,
    sole_jacobians,
    static_actuator_forces,
    static_joint_torques,
)
from solver.jobs import check_params
from solver.model import actuators, build_model
from solver.model.harness import Harness
from solver.ocp import build_problem, parse_params
from solver.ocp.params import MAX_BODY_WEIGHT_SUPPORT

BELOW = 0.02  # how far under the least support the refusal is tested


@pytest.mark.parametrize("kind", MOTIONS)
@pytest.mark.parametrize("height_m, mass_kg", GRID)
def test_every_motion_is_feasible_with_its_least_support_and_refused_below(
    height_m: float, mass_kg: float, kind: str
) -> None:
    least = answer(height_m, mass_kg, kind).min_body_weight_support
    assert least is not None and 0.0 <= least <= MAX_BODY_WEIGHT_SUPPORT
    assert analyse_problem(planned(height_m, mass_kg, kind)).feasible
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
    """The 1.95 m / 110 kg stand: refused for its support, then at its least support for its
    default 1.5 s (too fast for its ankles), feasible at its least duration."""
    argv = ["feasibility", "stand", "--wearer-height", "1.95", "--wearer-mass", "110", "--json"]
    assert main(argv) == 3
    refused = json.loads(capsys.readouterr().out)
    assert refused["feasible"] is False and refused["static_force_share"] == STATIC_FORCE_SHARE
    least = refused["min_body_weight_support"]
    assert least == answer(1.95, 110.0, "stand").min_body_weight_support
    assert "(Table I)" in refused["limiting"]
    assert main([*argv, "--body-weight-support", str(least)]) == 3
    too_fast = json.loads(capsys.readouterr().out)
    assert too_fast["feasible"] is False and too_fast["duration_s"] == 1.5
    assert too_fast["dynamic_force_share"] == DYNAMIC_FORCE_SHARE
    assert "ankle_motor" in too_fast["limiting"] and too_fast["limiting_share"] > 1.0
    slowest = too_fast["min_duration_s"]
    assert 1.5 < slowest <= 2.0 and f"at least {slowest:g} s" in too_fast["detail"]
    assert main([*argv, "--body-weight-support", str(least), "--duration-s", str(slowest)]) == 0
    planned = json.loads(capsys.readouterr().out)
    assert planned["feasible"] is True and planned["min_duration_s"] == slowest


def test_exo_feasibility_refuses_a_support_out_of_range(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["feasibility", "sit", "--body-weight-support", "0.95"]) == 2
    assert "body_weight_support" in capsys.readouterr().err


def test_the_bare_robot_needs_no_support() -> None:
    for kind in MOTIONS:
        bare = analyse_motion(build_model(), parse_params(kind, {}))
        assert bare.feasible and bare.min_body_weight_support == 0.0


def test_a_stand_too_fast_for_the_ankles_is_refused_naming_the_duration() -> None:
    """At its least support the 1.95 m / 110 kg stand's reference asks 110 % of the ankle
    motors' 28 Nm at 1.5 s: refused with InsufficientDuration (field ``duration_s``, the
    least duration as ``required``), by the solve path and by the service's checker."""
    heavy = with_support(problem_of(1.95, 110.0, "stand"), 0.26)
    refused = analyse_problem(heavy)
    assert not refused.feasible and refused.field == "duration_s"
    assert refused.min_body_weight_support == 0.26 and refused.limiting_share > 1.0
    with pytest.raises(InsufficientDuration) as caught:
        require_feasible(heavy)
    assert caught.value.field == "duration_s" and caught.value.required == refused.min_duration_s
    assert caught.value.limit == refused.limiting and "ankle_motor" in caught.value.limit
    assert f"at least {refused.min_duration_s:g} s is needed" in str(caught.value)
    wearer = {"height_m": 1.95, "body_mass_kg": 110.0}
    with pytest.raises(InvalidParameters) as checked:
        check_params("stand", {"body_weight_support": 0.26}, wearer=wearer)
    assert checked.value.field == "duration_s" and isinstance(checked.value, Infeasible)
    slowest = {"body_weight_support": 0.26, "duration_s": refused.min_duration_s}
    check_params("stand", slowest, wearer=wearer)
    # one duration step shorter is refused: the least duration is the least on its grid
    shorter = dict(slowest, duration_s=round(refused.min_duration_s - DURATION_STEP_S, 2))
    with pytest.raises(InsufficientDuration):
        check_params("stand", shorter, wearer=wearer)


def test_the_reference_load_is_the_static_load_at_rest_and_scales_with_one_over_t_squared() -> None:
    """Independent checks of :mod:`solver.feasibility.reference_load`: at both ends of the
    blend (zero speed and acceleration) it is the static load of static_load; the same stand
    built at twice the duration has the same static part and a quarter of the dynamic one;
    blend_state's speed and acceleration are the central differences of its positions."""
    stand = problem_of(1.95, 110.0, "stand")
    (phase,) = stand.phases
    load = reference_actuator_forces(stand)
    nq = stand.exo.model.nq
    for index, q in ((0, stand.x0[:nq]), (-1, phase.posture_target)):
        u0, slope = affine_actuator_forces(stand.exo, q, phase.soles, phase.spec.contacts)
        assert np.allclose(load.unsupported[index], u0, atol=1e-6)
        assert np.allclose(load.slope[index], slope, atol=1e-6)
        assert np.abs(load.dynamic[index]).max() < 1e-6
    assert np.abs(load.dynamic).max() > 10.0  # the middle of the blend is loaded
    slow = build_problem(stand.exo, dataclasses.replace(stand.params, duration_s=3.0))
    slower = reference_actuator_forces(slow)
    assert np.allclose(slower.unsupported, load.unsupported, atol=1e-6)
    assert np.allclose(4.0 * slower.dynamic, load.dynamic, rtol=1e-6, atol=1e-6)
    model, step = stand.exo.model, 1e-5
    for t_s in (0.2, 0.75, 1.3):
        q, v, a = blend_state(model, stand.x0[:nq], phase.posture_target, 1.5, t_s)
        before, _, _ = blend_state(model, stand.x0[:nq], phase.posture_target, 1.5, t_s - step)
        after, _, _ = blend_state(model, stand.x0[:nq], phase.posture_target, 1.5, t_s + step)
        ahead = pin.difference(model, q, after) / step
        behind = pin.difference(model, before, q) / step
        assert np.allclose((ahead + behind) / 2.0, v, atol=1e-6)
        assert np.allclose((ahead - behind) / step, a, atol=1e-4)


def test_the_balanced_static_load_leaves_no_force_on_the_floating_base() -> None:
    """With the harness pulling behind the sitting CoM, the soles take its moment too: what
    gravity and the harness leave after the joint torques, g(q) - tau_h - [0; tau_y], is a
    sole wrench J^T lambda exactly, base rows included (Pinocchio's generalised gravity, the
    harness's force and the sole Jacobians; without the balancing it was not: 27.6 N of
    one actuator's slope in the support at this start)."""
    stand = problem_of(1.95, 110.0, "stand")
    exo, (phase,) = stand.exo, stand.phases
    q = stand.x0[: exo.model.nq]
    data = exo.model.createData()
    pin.computeJointJacobians(exo.model, data, q)
    pin.updateFramePlacements(exo.model, data)
    jacobians = sole_jacobians(exo, data, phase.spec.contacts)
    gravity = pin.computeGeneralizedGravity(exo.model, data, q)
    for support in (0.0, 0.3):
        tau_y = static_joint_torques(exo, q, phase.soles, phase.spec.contacts, support)
        harness = Harness.of(exo, support).generalized_force(exo, q)
        residual = gravity - harness - np.concatenate([np.zeros(6), tau_y])
        carried = np.linalg.lstsq(jacobians.T, residual, rcond=None)[0]
        assert np.allclose(jacobians.T @ carried, residual, atol=1e-6)


def test_a_blend_posture_out_of_reach_is_infeasible_not_a_crash(monkeypatch) -> None:
    """The ends of a sit's blend are checked for reach when the problem is built, the
    postures between them by the reference load: a refusal there is an Infeasible naming
    the stroke (a job's failure, a 422 never), not the hybrid model's own error."""
    from solver.feasibility import reference_load
    from solver.hybrid import ActuatorOutOfRange

    real = reference_load.shared_kinematic_model

    class MidBlendRefusal:
        def __init__(self, exo) -> None:
            self.model, self.calls = real(exo), 0

        def actuator_jacobian(self, y):
            self.calls += 1
            if self.calls == reference_load.SAMPLES // 2:
                raise ActuatorOutOfRange("right_knee_actuator", 0.2, 0.0, 0.1)
            return self.model.actuator_jacobian(y)

    monkeypatch.setattr(reference_load, "shared_kinematic_model", MidBlendRefusal)
    sit = problem_of(1.75, 70.0, "sit")
    answer = analyse_problem(sit)
    assert not answer.feasible and answer.limiting_share is None
    assert answer.limiting == "right_knee_actuator stroke (Table I)"
    assert answer.min_body_weight_support is None and answer.duration_s == 1.5
    with pytest.raises(Infeasible) as caught:
        require_feasible(sit)
    assert not isinstance(caught.value, InvalidParameters)  # not a parameter's fault


def test_a_blend_that_needs_more_support_at_rest_is_refused_naming_the_support(
    monkeypatch,
) -> None:
    """A posture between the blend's ends that needs more than Table I at rest cannot be
    relieved by a longer motion: the refusal names body_weight_support with the least
    support along the blend (a synthetic reference load; none of the grid's blends does)."""
    from solver.feasibility import analysis
    from solver.feasibility.reference_load import ReferenceLoad

    stand = problem_of(1.75, 70.0, "stand")
    real = reference_actuator_forces(stand)
    knee = [spec.name for spec in actuators()].index("right_knee_actuator")
    unsupported, slope = real.unsupported.copy(), real.slope.copy()
    dynamic, middle = real.dynamic.copy(), len(real.times_s) // 2
    limit = actuators()[knee].limit
    unsupported[middle, knee], slope[middle, knee] = 1.1 * limit, -limit  # s = 0.1 holds it
    dynamic[middle, knee] = 0.0
    crafted = ReferenceLoad(real.duration_s, real.times_s, unsupported, slope, dynamic)
    monkeypatch.setattr(analysis, "reference_actuator_forces", lambda problem: crafted)
    answer = analyse_problem(stand)
    assert not answer.feasible and answer.field == "body_weight_support"
    assert answer.min_body_weight_support == pytest.approx(0.1, abs=1e-9)
    assert "right_knee_actuator" in answer.limiting and "no duration" in answer.detail
    with pytest.raises(InsufficientSupport):
        require_feasible(stand)


def test_concurrent_analyses_agree_with_sequential_ones() -> None:
    """The API checks motions in its thread pool; the analysis shares one hybrid model (its
    warm start and last Jacobian in its buffers), so it runs under SHARED_MODEL_LOCK: four
    threads analysing different wearers' stands give the sequential answers exactly."""
    from concurrent.futures import ThreadPoolExecutor

    wearers = [(1.95, 110.0, 0.26), (1.50, 45.0, 0.0), (1.75, 70.0, 0.1), (1.95, 45.0, 0.0)]
    problems = [with_support(problem_of(h, m, "stand"), s) for h, m, s in wearers]
    sequential = [analyse_problem(p).to_dict() for p in problems]
    with ThreadPoolExecutor(4) as pool:
        for _ in range(2):
            assert list(pool.map(lambda p: analyse_problem(p).to_dict(), problems)) == sequential
