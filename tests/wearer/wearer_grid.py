"""The wearer grid of the tests: models, problems and feasibility answers, each built once.

The grid spans the patients the robot is for (docs/wearer.md): the shortest and lightest,
the tallest and heaviest, the two mixed corners and a middle one. Problems do not depend on
the support (it enters the stages, not the reference postures), so one build per wearer and
motion serves every support the tests ask about.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

from solver.feasibility import Feasibility, analyse_problem
from solver.model import ExoModel, Wearer, build_model
from solver.ocp import build_problem, parse_params
from solver.ocp.problem import Problem

GRID = ((1.50, 45.0), (1.50, 110.0), (1.75, 70.0), (1.95, 45.0), (1.95, 110.0))
MOTIONS = ("sit", "stand", "walk")
# Coarse but valid motions: the shortest walk the tests need (one step) at the largest time
# step, so a solve stays in seconds on a loaded 2-core machine.
COARSE = {
    "sit": {"time_step_s": 0.05},
    "stand": {"time_step_s": 0.05},
    "walk": {"steps": 1, "time_step_s": 0.05},
}


# The feasibility tests load the reference postures only: two steps hold every posture of
# the default four (each foot swings once), at half the inverse-kinematics cost.
ANALYSED = {"sit": {}, "stand": {}, "walk": {"steps": 2}}


@cache
def exo_of(height_m: float, mass_kg: float) -> ExoModel:
    """The model loaded with one wearer."""
    return build_model(Wearer(height_m, mass_kg))


@cache
def problem_of(height_m: float, mass_kg: float, kind: str, coarse: bool = False) -> Problem:
    """The motion's problem for a wearer, without support (``coarse``: for solving)."""
    values = COARSE[kind] if coarse else ANALYSED[kind]
    return build_problem(exo_of(height_m, mass_kg), parse_params(kind, values))


def with_support(problem: Problem, support: float) -> Problem:
    """The same problem planned with body-weight support ``support``."""
    return replace(problem, params=replace(problem.params, body_weight_support=support))


@cache
def answer(height_m: float, mass_kg: float, kind: str, support: float = 0.0) -> Feasibility:
    """The feasibility answer for a wearer, motion and support."""
    return analyse_problem(with_support(problem_of(height_m, mass_kg, kind), support))


@cache
def planned(height_m: float, mass_kg: float, kind: str, coarse: bool = False) -> Problem:
    """The motion as the analysis asks it planned: at its least support, and a sit or stand
    too fast for that support at its least duration (docs/wearer.md, "How fast")."""
    problem = problem_of(height_m, mass_kg, kind, coarse)
    least = analyse_problem(problem).min_body_weight_support
    assert least is not None, f"{kind} for {height_m} m, {mass_kg} kg out of reach"
    supported = with_support(problem, least)
    pace = analyse_problem(supported)
    if pace.feasible or pace.field != "duration_s":
        return supported
    assert pace.min_duration_s is not None, pace.detail
    params = replace(supported.params, duration_s=pace.min_duration_s)
    return build_problem(problem.exo, params)
