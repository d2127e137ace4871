"""Benchmark one real-time cycle of the full hybrid model (issue 3, "Speed").

One cycle = position, velocity and acceleration resolution of all 7 submechanisms
(warm-started along a 1 kHz trajectory) + inverse dynamics in actuation space (fixed base:
the 1 kHz loop; floating base with two sole wrenches: the OCP check). Also times a
monolithic resolution (all 102 constraints in one Newton system with dense LU, as a generic
closed-loop solver would, one factorisation per Newton step and one at the solution) and
prints the ratio, and prints each figure beside the one of main before the compiled cycle
("today" in issue 15) and the issue's aim. Run: python bench/hybrid_cycle.py [--cycles N]

Instruction counts (the machine is shared, wall time is noisy): ``--marked N`` runs N
fixed-base cycles between two ``os.getppid()`` calls, so that
``valgrind --tool=callgrind --dump-before=getppid python bench/hybrid_cycle.py --marked 200``
writes the N cycles alone into the dump ``callgrind.out.<pid>.2`` (divide its total by N).
"""

from __future__ import annotations

import os

# one core: keep BLAS (the monolithic solver's LU) single-threaded, set before numpy loads
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import lu_factor, lu_solve  # noqa: E402

from solver.hybrid import (  # noqa: E402
    HybridModel,
    actuation_inverse_dynamics,
    actuation_inverse_dynamics_fixed,
    build_hybrid_model,
    sample_reachable,
)

RATE_HZ = 1000.0
# issue 15, measured on main before the compiled cycle, and the aims (us)
TODAY_US = {"fixed": ("76-102", "169-209"), "floating": ("148", "-")}
AIM_US = {"fixed": (40.0, 120.0), "floating": (70.0, None)}


def trajectory(hybrid: HybridModel, cycles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth reachable motion: every joint oscillates about a reachable centre."""
    lower, upper = hybrid.independent_limits
    centre = sample_reachable(hybrid.exo, 1, seed=11, margin=0.02)[0] * 0.3
    amplitude = 0.15 * (upper - lower)
    omega = 2 * np.pi * np.linspace(0.2, 0.7, 20)  # rad/s, 0.2-0.7 Hz
    t = np.arange(cycles)[:, None] / RATE_HZ
    y = centre + amplitude * np.sin(omega * t)
    return y, amplitude * omega * np.cos(omega * t), -amplitude * omega**2 * np.sin(omega * t)


def percentiles_us(samples_ns: np.ndarray) -> str:
    """Median and p99 of wall-clock and thread-CPU times (2 x count, ns), in microseconds."""
    wall, cpu = samples_ns / 1e3
    return (
        f"wall median {np.median(wall):7.1f} p99 {np.percentile(wall, 99):8.1f} us | "
        f"cpu median {np.median(cpu):7.1f} p99 {np.percentile(cpu, 99):7.1f} us"
    )


def against_aim(name: str, samples_ns: np.ndarray) -> str:
    """Wall median and p99 beside today's figures and the aims of issue 15."""
    wall = samples_ns[0] / 1e3
    median, p99 = np.median(wall), np.percentile(wall, 99)
    (today_median, today_p99), (aim_median, aim_p99) = TODAY_US[name], AIM_US[name]
    text = f"median {median:6.1f} us (today {today_median}, aim <= {aim_median:g}"
    text += ", met)" if median <= aim_median else ", missed)"
    if aim_p99 is not None:
        text += f", p99 {p99:6.1f} us (today {today_p99}, aim <= {aim_p99:g}"
        text += ", met)" if p99 <= aim_p99 else ", missed)"
    return text


def time_cycles(step: Callable[[int], object], count: int) -> np.ndarray:
    """Wall-clock and thread-CPU time of ``step(k)``, k = 0 .. count-1: (2 x count) ns.

    On a shared machine the wall-clock tail is preemption by other processes; the thread CPU
    time is what the cycle itself costs (what a dedicated real-time core would see).
    """
    out = np.empty((2, count))
    wall, cpu = time.perf_counter_ns, time.thread_time_ns
    for k in range(count):
        start_wall, start_cpu = wall(), cpu()
        step(k)
        out[1, k] = cpu() - start_cpu
        out[0, k] = wall() - start_wall
    return out


def monolithic_resolution(
    hybrid: HybridModel,
    y: np.ndarray,
    yd: np.ndarray,
    ydd: np.ndarray,
    state: dict[str, np.ndarray],
) -> np.ndarray:
    """q, qd, qdd from Newton on all 102 constraints at once (dense K_u, LAPACK LU).

    As fair as the modular path: the same first-order predictor, one LU factorisation per
    Newton step and one at the solution, reused for both G = -K_u^-1 K_y and g = K_u^-1 k.
    """
    free, fixed = state["free"], state["fixed"]
    q = state["q"].copy()
    q[free] += state["G_u"] @ (y - state["y"])  # the same first-order predictor
    q[fixed] = y
    for _ in range(30):
        phi, K, _ = hybrid.implicit_constraints(q)
        if np.linalg.norm(phi) < 1e-12:
            break
        q[free] -= lu_solve(lu_factor(K[:, free], check_finite=False), phi, check_finite=False)
    factors = lu_factor(K[:, free], check_finite=False)  # K at the solution, factorised once
    G_u = -lu_solve(factors, K[:, fixed], check_finite=False)
    qd = np.empty_like(q)
    qd[fixed], qd[free] = yd, G_u @ yd
    _, _, k = hybrid.implicit_constraints(q, qd)
    qdd = np.empty_like(q)
    qdd[fixed], qdd[free] = ydd, G_u @ ydd + lu_solve(factors, k, check_finite=False)
    state.update(q=q, y=y, G_u=G_u)
    return qdd


def marked(hybrid: HybridModel, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray, n: int) -> None:
    """``n`` fixed-base cycles between two os.getppid() calls (callgrind's dump markers)."""
    for k in range(min(100, len(y))):  # warm: imports, caches, the first solutions
        actuation_inverse_dynamics_fixed(hybrid, y[k], yd[k], ydd[k])
    os.getppid()
    for k in range(n):
        actuation_inverse_dynamics_fixed(hybrid, y[k % len(y)], yd[k % len(y)], ydd[k % len(y)])
    os.getppid()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=20_000)
    parser.add_argument("--marked", type=int, default=0, help="cycles between two markers")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    hybrid = build_hybrid_model()
    y, yd, ydd = trajectory(hybrid, args.cycles)
    for k in range(0, args.cycles, 50):  # the whole motion is reachable
        hybrid.actuator_positions(y[k])
    hybrid.resolve(y[0])
    if args.marked:
        marked(hybrid, y, yd, ydd, args.marked)
        return
    base = (np.array([0, 0, 0.9, 0, 0, 0, 1.0]), np.zeros(6), np.zeros(6))
    wrenches = {
        "right_sole": np.array([0, 0, 170.0, 0, 0, 0]),
        "left_sole": np.array([0, 0, 170.0, 0, 0, 0]),
    }
    extra = [0]

    def cycle(k: int) -> None:
        actuation_inverse_dynamics_fixed(hybrid, y[k], yd[k], ydd[k])
        extra[0] += hybrid.last_iterations > 1

    def floating(k: int) -> None:
        actuation_inverse_dynamics(hybrid, *base, y[k], yd[k], ydd[k], wrenches)

    def resolve(k: int) -> None:
        hybrid.resolve(y[k], yd[k], ydd[k], check_actuators=False)

    print(f"hybrid model: {hybrid.counts()}  library {hybrid.library.name}")
    print(f"{args.cycles} cycles along a 1 kHz trajectory, one core")
    fixed = time_cycles(cycle, args.cycles)
    print(f"  cycle, fixed base (7 resolutions + actuation ID): {percentiles_us(fixed)}")
    print(f"    cycles needing a second Newton step: {extra[0]}")
    print(f"    K_u dense-LU fallbacks: {int(hybrid.cycle.f['lu_fallbacks'][0])}")
    moving = time_cycles(floating, args.cycles)
    print(f"  cycle, floating base + 2 sole wrenches:           {percentiles_us(moving)}")
    modular = time_cycles(resolve, args.cycles)
    print(f"  resolution only, modular (7 submechanisms):       {percentiles_us(modular)}")
    names = hybrid.joint_names
    fixed_idx = np.array([names.index(n) for n in hybrid.independent_names])
    free_idx = np.array([i for i in range(len(names)) if i not in set(fixed_idx)])
    hybrid.resolve(y[0])
    state = {
        "q": hybrid.resolve(y[0]).q,
        "y": y[0].copy(),
        "free": free_idx,
        "fixed": fixed_idx,
        "G_u": hybrid.last_G[free_idx, :].copy(),
    }
    mono_cycles = min(args.cycles, 10_000)
    mono = time_cycles(
        lambda k: monolithic_resolution(hybrid, y[k], yd[k], ydd[k], state), mono_cycles
    )
    print(f"  resolution only, monolithic (102 x 102 Newton):   {percentiles_us(mono)}")
    reference = hybrid.resolve(y[mono_cycles - 1], yd[mono_cycles - 1], ydd[mono_cycles - 1])
    assert np.allclose(state["q"], reference.q, atol=1e-9)
    ratio_wall = np.median(mono[0]) / np.median(modular[0])
    ratio_cpu = np.median(mono[1]) / np.median(modular[1])
    print(f"  monolithic / modular (median): {ratio_wall:.1f}x wall, {ratio_cpu:.1f}x cpu")
    print("  against issue 15 (wall):")
    print(f"    fixed base:    {against_aim('fixed', fixed)}")
    print(f"    floating base: {against_aim('floating', moving)}")
    print(f"  load average during the run: {os.getloadavg()[0]:.1f} (2 cores)")


if __name__ == "__main__":
    main()
