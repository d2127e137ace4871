"""The report's figures as PNG bytes, drawn with matplotlib's Agg canvas (no pyplot state,
so request threads do not share a figure) and written without a date or software tag, so
the same data give the same bytes.

matplotlib is imported with the first figure, not with the API: it would add about a
second to every API process's start-up (measured with ``python -X importtime``).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from server.reports.session_data import Gap
from server.reports.tracking import Signals

DPI = 150
SIDES = ("right", "left")
_PNG_METADATA = {"Software": None}


if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _new_figure(**options: Any) -> Figure:
    """A figure on its own Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # see the module docstring
    from matplotlib.figure import Figure

    figure = Figure(**options)
    FigureCanvasAgg(figure)
    return figure


def _png(figure: Figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata=_PNG_METADATA)
    return buffer.getvalue()


def _panels(group: str, actuators: Sequence[str]) -> list[tuple[str, list[int]]]:
    members = [i for i, name in enumerate(actuators) if group in name]
    if group == "spine":
        return [("spine", members)]
    return [
        (f"{side} {group}", [i for i in members if actuators[i].startswith(side)]) for side in SIDES
    ]


def _label(actuator: str, group: str) -> str:
    for side in SIDES:
        actuator = actuator.removeprefix(f"{side}_")
    short = actuator.removeprefix(f"{group}_").replace("_", " ")
    return actuator.replace("_", " ") if short == "actuator" else short


def _shade(axis, gaps: Sequence[Gap]) -> None:
    for k, gap in enumerate(gaps):
        axis.axvspan(
            gap.from_s,
            gap.to_s,
            color="#d62728",
            alpha=0.15,
            lw=0,
            label="no samples (gap)" if k == 0 else None,
        )


def group_figure(signals: Signals, group: str, unit: str) -> bytes:
    """Reference (dashed) vs measured (solid) positions of one actuator group over motion
    time, right and left side by side (the spine in one panel), gaps shaded."""
    panels = _panels(group, signals.actuators)
    figure = _new_figure(figsize=(7.2, 2.5))
    # fixed margins: a layout engine draws every figure twice (a third of the time)
    figure.subplots_adjust(left=0.09, right=0.99, bottom=0.17, top=0.9, wspace=0.06)
    axes = figure.subplots(1, len(panels), sharey=True, squeeze=False)[0]
    colors = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf")
    for axis, (title, members) in zip(axes, panels, strict=True):
        for color, j in zip(colors, members, strict=False):
            name = _label(signals.actuators[j], group)
            axis.plot(signals.time_s, signals.measured[:, j], color=color, lw=1.2, label=name)
            axis.plot(signals.time_s, signals.reference[:, j], color=color, lw=1.0, ls="--")
        _shade(axis, signals.gaps)
        axis.set_title(f"{title} actuators", fontsize=9)
        axis.set_xlabel("time [s]", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(True, alpha=0.3)
        axis.legend(
            fontsize=6, loc="best", title="solid measured, dashed reference", title_fontsize=6
        )
    axes[0].set_ylabel(f"position [{unit}]", fontsize=8)
    return _png(figure)


def progress_figure(
    labels: Sequence[str],
    executed_percent: Sequence[float],
    completed: Sequence[bool],
    knee_max_mm: Sequence[float],
    hip_max_mrad: Sequence[float],
) -> bytes:
    """Per session: the share of the motion executed [%] (green completed, orange stopped)
    and the worst knee [mm] and hip [mrad] tracking error."""
    figure = _new_figure(figsize=(7.2, 3.4))
    figure.subplots_adjust(left=0.09, right=0.99, bottom=0.2, top=0.93, hspace=0.12)
    top, bottom = figure.subplots(2, 1, sharex=True)
    x = np.arange(len(labels))
    top.bar(x, executed_percent, color=["#2ca02c" if c else "#ff7f0e" for c in completed])
    top.set_ylabel("motion executed [%]", fontsize=8)
    top.set_ylim(0, 105)
    top.set_title("green: completed, orange: stopped", fontsize=8)
    bottom.plot(x, knee_max_mm, "o-", label="knee actuators, max |error| [mm]")
    bottom.plot(x, hip_max_mrad, "s-", label="hip motors, max |error| [mrad]")
    bottom.set_ylabel("tracking error", fontsize=8)
    bottom.legend(fontsize=7)
    bottom.set_xticks(x, labels, fontsize=7, rotation=30, ha="right")
    for axis in (top, bottom):
        axis.tick_params(labelsize=7)
        axis.grid(True, alpha=0.3)
    return _png(figure)
