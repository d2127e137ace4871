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
