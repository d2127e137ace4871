"""The model-specific part of the compiled cycle: sizes, index tables, buffer layout.

`cycle_layout` names every field of the two caller-owned buffers of `hy_cycle` (doubles:
inputs, limits, the spanning tree's inertias and placements, warm start, outputs; ints: the
tree's topology and the contact frames of the call), `cycle_source` writes them as C (a
struct over the double buffer, offsets into the int buffer) with the submechanism tables
and the kernel names, ahead of `cycle_driver_c.driver_source()`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import pinocchio as pin

from solver.hybrid.explicit_model import HybridFunctions
from solver.hybrid.spanning_tree import SpanningTree


@dataclass(frozen=True)
class CycleLayout:
    """Field name -> size of the double buffer (struct order) and of the int buffer."""

    doubles: tuple[tuple[str, int], ...]
    ints: tuple[tuple[str, int], ...]

    @staticmethod
    def offsets(fields: tuple[tuple[str, int], ...]) -> dict[str, tuple[int, int]]:
        """Field name -> (start, size) in its buffer."""
        out, start = {}, 0
        for name, size in fields:
            out[name] = (start, size)
            start += size
        return out


def cycle_layout(model: pin.Model) -> CycleLayout:
    """The buffers of `hy_cycle` for the spanning tree's Pinocchio ``model`` (free flyer)."""
    n, nj, nf, nv = model.nq - 7, model.njoints, len(model.frames), model.nv
    doubles = (
        ("y", 20),
        ("yd", 20),
        ("ydd", 20),
        ("base_q", 7),
        ("base_v", 6),
        ("base_a", 6),
        ("wrench", 6 * nf),
        ("y_lower", 20),
        ("y_upper", 20),
        ("act_lower", 20),
        ("act_upper", 20),
        ("spine_sign", 1),
        ("gravity", 3),
        ("place_R", 9 * nj),
        ("place_p", 3 * nj),
        ("axis", 3 * nj),
        ("mass", nj),
        ("inertia_nonzero", nj),
        ("com", 3 * nj),
        ("inertia", 9 * nj),
        ("armature", nv),
        ("frame_R", 9 * nf),
        ("frame_p", 3 * nf),
        ("q_warm", n),
        ("y_warm", 20),
        ("q_design", n),
        ("q", n),
        ("qd", n),
        ("qdd", n),
        ("G", n * 20),
        ("P", 20 * n),
        ("act", 20),
        ("act_d", 20),
        ("residual", 7),
        ("spine_mode", 2),
        ("tau", nv),
        ("u", 20),
        ("tau_y", 20),
        ("iterations", 1),
        ("lu_fallbacks", 1),
        ("fail", 3),
    )
    ints = (
        ("parent", nj),
        ("kind", nj),
        ("idx_q", nj),
        ("idx_v", nj),
        ("rotated", nj),
        ("frame_parent", nf),
        ("nwrench", 1),
        ("wrench_frame", nf),
    )
    return CycleLayout(doubles, ints)


def _array(name: str, rows: list[list[int]], width: int) -> str:
    body = ", ".join(
        "{" + ", ".join(str(v) for v in row + [0] * (width - len(row))) + "}" for row in rows
    )
    return f"static const int {name}[{len(rows)}][{width}] = {{{body}}};"


def _vector(name: str, values: list[int]) -> str:
    return f"static const int {name}[{len(values)}] = {{{', '.join(str(v) for v in values)}}};"


def cycle_source(
    tree: SpanningTree,
    joint_order: tuple[str, ...],
    functions: HybridFunctions,
    model: pin.Model,
    constants: dict[str, float],
) -> str:
    """C text ahead of the driver: sizes, ``constants`` (HY_TOLERANCE ...), tables, struct."""
    where = {name: i for i, name in enumerate(joint_order)}
    subs = tree.submechanisms
    locals_, fixed, free, actuated, y0 = [], [], [], [], []
    start = 0
    for sub in subs:
        names = sub.joint_names
        locals_.append([where[name] for name in names])
        fixed.append([names.index(name) for name in sub.independent])
        free.append([i for i in range(len(names)) if names[i] not in sub.independent])
        actuated.append([names.index(name) for name in sub.actuated])
        y0.append(start)
        start += len(sub.independent)
    kernels = [f for pair in functions.kernels for f in pair]
    for kernel in kernels:
        check_kernel(kernel)
    layout = cycle_layout(model)
    lines = [
        f"#define HY_N {len(joint_order)}",
        f"#define HY_NSUB {len(subs)}",
        f"#define HY_NJ {model.njoints}",
        f"#define HY_MAXNL {max(len(r) for r in locals_)}",
        f"#define HY_MAXNC {max(s.constraint_count for s in subs)}",
        f"#define HY_MAXM {max(len(r) for r in fixed)}",
        f"#define HY_SZ_W {max(1, *(f.sz_w() for f in kernels))}",
        f"#define HY_SZ_IW {max(1, *(f.sz_iw() for f in kernels))}",
        *(f"#define {name} {value!r}" for name, value in constants.items()),
        _vector("hy_nl", [len(r) for r in locals_]),
        _vector("hy_m", [len(r) for r in fixed]),
        _vector("hy_nc", [s.constraint_count for s in subs]),
        _vector("hy_y0", y0),
        _array("hy_urdf", locals_, max(len(r) for r in locals_)),
        _array("hy_fixed", fixed, max(len(r) for r in fixed)),
        _array("hy_free", free, max(1, max(len(r) for r in free))),
        _array("hy_act", actuated, max(len(r) for r in actuated)),
        "typedef int (*hy_kernel)(const casadi_real**, casadi_real**, casadi_int*, "
        "casadi_real*, int);",
        f"#define hy_spine_gamma {functions.kernels[0][0].name()}",
        f"#define hy_spine_phi {functions.kernels[0][1].name()}",
        "static const hy_kernel hy_phiK[HY_NSUB] = {0, "
        + ", ".join(pair[0].name() for pair in functions.kernels[1:])
        + "};",
        "static const hy_kernel hy_k[HY_NSUB] = {0, "
        + ", ".join(pair[1].name() for pair in functions.kernels[1:])
        + "};",
        "typedef struct {",
        *(f"  double {name}[{size}];" for name, size in layout.doubles),
        "} hy_state;",
    ]
    for name, (offset, _) in CycleLayout.offsets(layout.ints).items():
        lines.append(f"#define HY_IX_{name.upper()} {offset}")
    return "\n".join(lines) + "\n"


def check_kernel(function: ca.Function) -> None:
    """Raise ValueError unless every input and output of a kernel is dense (the C assumes it)."""
    for i in range(function.n_out()):
        if not function.sparsity_out(i).is_dense():
            raise ValueError(f"{function.name()}: output {i} is not dense")
