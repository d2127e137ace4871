"""Plots like the paper's (Figs. 7-13): joint trajectories of the primary joints, as PNG.

Sit/stand: knees and hips; walk: knees, hips and ankles (paper Sec. IV-B). Joint space
always; actuator space too when the hybrid model maps the joints to the actuators.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from solver.trajectory.trajectory import Trajectory

SIDES = ("right", "left")
GROUPS: dict[str, tuple[str, ...]] = {
    "knee": ("knee",),
    "hip": ("hip_roll", "hip_pitch", "hip_yaw"),
    "ankle": ("ankle_roll", "ankle_pitch", "ankle_yaw"),
}


def plotted_groups(kind: str) -> tuple[str, ...]:
    """Joint groups plotted for a motion kind (the paper's primary joints)."""
    return ("knee", "hip", "ankle") if kind == "walk" else ("knee", "hip")


def _figure(
    title: str, time_s: NDArray, curves: dict[str, dict[str, NDArray]], unit: str, path: Path
) -> Path:
    """One figure, right and left side by side, one curve per joint of the group."""
    figure, axes = plt.subplots(1, 2, figsize=(9, 3.2), sharey=True)
    for axis, side in zip(axes, SIDES, strict=True):
        for label, values in curves[side].items():
            axis.plot(time_s, values, label=label)
        axis.set_title(f"{side} {title}")
        axis.set_xlabel("time [s]")
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7)
    axes[0].set_ylabel(unit)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def joint_space_plots(traj: Trajectory, out_dir: Path, stem: str) -> list[Path]:
    """Joint-space PNGs of the plotted groups; returns the written paths."""
    paths = []
    for group in plotted_groups(traj.kind):
        curves = {
            side: {kind: traj.joint_positions(f"{side}_{kind}") for kind in GROUPS[group]}
            for side in SIDES
        }
        unit = "stroke [m]" if group == "knee" else "angle [rad]"
        paths.append(
            _figure(
                f"{group} joint{'s' if group != 'knee' else ''}",
                traj.time_s,
                curves,
                unit,
                out_dir / f"{stem}_{group}_joints.png",
            )
        )
    return paths


def actuator_space_plots(
    traj: Trajectory, positions: NDArray, names: tuple[str, ...], out_dir: Path, stem: str
) -> list[Path]:
    """Actuator-space PNGs from actuator positions (N+1, 20) named as Table I."""
    paths = []
    for group in plotted_groups(traj.kind):
        curves = {
            side: {
                name.removeprefix(f"{side}_"): positions[:, i]
                for i, name in enumerate(names)
                if name.startswith(f"{side}_{group}")
            }
            for side in SIDES
        }
        unit = "position [m]" if group == "knee" else "angle [rad]"
        paths.append(
            _figure(
                f"{group} actuators",
                traj.time_s,
                curves,
                unit,
                out_dir / f"{stem}_{group}_actuators.png",
            )
        )
    return paths


def downsample(traj: Trajectory, points: int = 200) -> dict[str, list[float]]:
    """Series for light-weight plots: "t" and each plotted joint, at most ``points`` samples."""
    step = max(1, int(np.ceil(len(traj.time_s) / points)))
    series = {"t": traj.time_s[::step].tolist()}
    for group in ("knee", "hip", "ankle"):
        for side in SIDES:
            for kind in GROUPS[group]:
                name = f"{side}_{kind}"
                series[name] = traj.joint_positions(name)[::step].tolist()
    return series


def contact_plots(
    traj: Trajectory,
    local_wrench: NDArray,
    half_size_m: NDArray,
    margin_m: float,
    out_dir: Path,
    stem: str,
) -> list[Path]:
    """``<stem>_cop.png``: each loaded sole's CoP (x forward, y left, in its sole frame [m])
    over time, with the sole edges and the CoP margin; ``<stem>_normal_force.png``: each
    sole's normal force [N]. local_wrench: (N, n_soles, 6) LOCAL sole wrenches; half_size_m:
    the sole's half length and half width [m]."""
    mid_s = 0.5 * (traj.time_s[:-1] + traj.time_s[1:])
    fz = local_wrench[:, :, 2]
    loaded = traj.in_contact & (fz >= 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.stack([-local_wrench[:, :, 4], local_wrench[:, :, 3]], axis=-1) / fz[..., None]
    figure, axes = plt.subplots(2, len(traj.sole_frames), figsize=(9, 5), sharex=True)
    for column, name in enumerate(traj.sole_frames):
        for row, (axis_name, half) in enumerate(zip(("x", "y"), half_size_m, strict=True)):
            axis = axes[row, column]
            axis.plot(mid_s, np.where(loaded[:, column], cop[:, column, row], np.nan), "b.-", ms=2)
            for edge, style in ((half, "k-"), (half - margin_m, "r--")):
                axis.plot(mid_s[[0, -1]], [edge, edge], style, lw=0.8)
                axis.plot(mid_s[[0, -1]], [-edge, -edge], style, lw=0.8)
            axis.set_title(f"{name} CoP {axis_name} (edge black, margin red)", fontsize=8)
            axis.set_ylabel("m")
            axis.grid(True, alpha=0.3)
        axes[1, column].set_xlabel("time [s]")
    figure.tight_layout()
    cop_path = out_dir / f"{stem}_cop.png"
    figure.savefig(cop_path, dpi=110)
    plt.close(figure)
    figure, axis = plt.subplots(figsize=(9, 3.2))
    for column, name in enumerate(traj.sole_frames):
        axis.step(mid_s, np.where(traj.in_contact[:, column], fz[:, column], 0.0), label=name)
    axis.set_xlabel("time [s]")
    axis.set_ylabel("normal force [N]")
    axis.grid(True, alpha=0.3)
    axis.legend(fontsize=7)
    figure.tight_layout()
    force_path = out_dir / f"{stem}_normal_force.png"
    figure.savefig(force_path, dpi=110)
    plt.close(figure)
    return [cop_path, force_path]
