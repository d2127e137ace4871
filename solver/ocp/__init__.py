"""Motion generation as optimal control (paper Sec. III): sit, stand and static walk.

``build_problem(exo, parse_params(kind, values))`` builds, ``solve(problem, backend)`` solves.
"""

from solver.ocp.params import (
    Params,
    SitParams,
    StandParams,
    WalkParams,
    parse_params,
)
from solver.ocp.problem import (
    Problem,
    build_problem,
    build_sit_problem,
    build_stand_problem,
    build_walk_problem,
)
from solver.ocp.progress import Progress
from solver.ocp.solve import BACKENDS, solve

__all__ = [
    "BACKENDS",
    "Params",
    "Problem",
    "Progress",
    "SitParams",
    "StandParams",
    "WalkParams",
    "build_problem",
    "build_sit_problem",
    "build_stand_problem",
    "build_walk_problem",
    "parse_params",
    "solve",
]
