"""The plan-a-motion forms, generated from the solver's own parameter definitions.

One source of truth: names, types, defaults, ranges, units and help text come from
``solver.ocp.params.parameter_specs``; the browser draws whatever this returns, so a new
solver parameter appears in the form by itself. Only the motion and backend descriptions,
which are words for the therapist, live here.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

MOTION_LABELS: dict[str, tuple[str, str]] = {
    "sit": ("Sit down", "From standing to sitting on the knee seats (paper Sec. III-C-1)."),
    "stand": ("Stand up", "From sitting back to standing (paper Sec. III-C-1)."),
    "walk": ("Walk", "A static walk: support and swing phases per step (paper Sec. III-C-2)."),
}
BACKEND_HELP: dict[str, str] = {
    "fddp": "Crocoddyl Box-FDDP: the fast solver, a few seconds per motion.",
    "casadi": "CasADi with IPOPT: hard limits as constraints; slower (the first solve "
    "builds its derivatives, up to a minute).",
}


def motion_types() -> list[dict[str, Any]]:
    """Every motion type with its parameter specifications and the solver backends."""
    from solver.ocp import BACKENDS
    from solver.ocp.params import PARAMS_OF, parameter_specs

    backends = [{"name": name, "help": BACKEND_HELP.get(name, "")} for name in BACKENDS]
    return [
        {
            "name": kind,
            "label": MOTION_LABELS.get(kind, (kind, ""))[0],
            "description": MOTION_LABELS.get(kind, (kind, ""))[1],
            "parameters": [asdict(spec) for spec in parameter_specs(kind)],
            "backends": backends,
            "default_backend": BACKENDS[0],
        }
        for kind in PARAMS_OF
    ]
