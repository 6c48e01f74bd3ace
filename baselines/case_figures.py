"""Figures of the case benchmark in the thesis's style (matplotlib, written to PNG files)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from baselines.cases import CaseResult  # noqa: E402

AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
AXIS_NAMES = ("x", "y", "z")


def tracking_figure(result: CaseResult, path: Path) -> None:
    """End-effector velocity (top) and position change (bottom) against the dashed reference."""
    record = result.record
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    start = record.ee_position[0]
    for axis, color, name in zip(range(3), AXIS_COLORS, AXIS_NAMES, strict=True):
        top.plot(record.times, 100 * record.ee_velocity[:, axis], color=color, label=f"{name}")
        top.plot(record.times, 100 * record.reference_velocity[:, axis], "--", color=color)
        bottom.plot(
            record.times,
            100 * (record.ee_position[:, axis] - start[axis]),
            color=color,
            label=f"{name}",
        )
        bottom.plot(
            record.times,
            100 * (record.reference_position[:, axis] - start[axis]),
            "--",
            color=color,
        )
    top.set_ylabel("velocity in F_I [cm/s]")
    bottom.set_ylabel("position change in F_I [cm]")
    bottom.set_xlabel("time [s]")
    top.legend(loc="upper right", ncol=3, fontsize="small")
    top.set_title(
        f"Case {result.case.key}: {result.case.setting}\n(dashed: reference)", fontsize="medium"
    )
    for axes in (top, bottom):
        axes.grid(alpha=0.3)
    _save(figure, path)


def thrusters_figure(result: CaseResult, path: Path) -> None:
    """Commanded force of each thruster [N] (the thesis's Figure 4.7)."""
    record = result.record
    figure, axes = plt.subplots(figsize=(8, 3.5))
    for index in range(record.thrusts.shape[1]):
        axes.plot(record.times, record.thrusts[:, index], label=f"t{index + 1}")
    axes.set_xlabel("time [s]")
    axes.set_ylabel("thrust [N]")
    axes.set_title(f"Case {result.case.key}: commanded thruster forces")
    axes.legend(ncol=7, fontsize="small", loc="upper right")
    axes.grid(alpha=0.3)
    _save(figure, path)


def rms_figure(results: Sequence[CaseResult], path: Path) -> None:
    """RMS of the position error norm, usm-gym against the thesis (the thesis's Figure 5.1)."""
    labels = [
        f"Case {r.case.key}\n{r.case.title.replace(' + ', chr(10) + '+ ').replace(', ', chr(10))}"
        for r in results
    ]
    ours = [100 * r.metrics["rms_position_error_m"] for r in results]
    thesis = [100 * (r.case.thesis_value or np.nan) for r in results]
    positions = np.arange(len(results))
    figure, axes = plt.subplots(figsize=(10, 4.2))
    axes.bar(positions - 0.2, ours, 0.4, label="usm-gym (MuJoCo)")
    axes.bar(positions + 0.2, thesis, 0.4, label="thesis (Vortex)")
    axes.set_xticks(positions, labels, fontsize="small")
    axes.set_ylabel("RMS of position error norm [cm]")
    axes.set_yscale("log")
    axes.legend()
    axes.grid(alpha=0.3, axis="y")
    _save(figure, path)


def energy_figure(results: Sequence[CaseResult], path: Path) -> None:
    """Energy drawn per case, thrusters against joint motors (log scale; zero is marked)."""
    positions = np.arange(len(results))
    figure, axes = plt.subplots(figsize=(8, 3.8))
    for offset, key, label in (
        (-0.2, "thruster_energy", "thrusters"),
        (0.2, "joint_energy", "joint motors"),
    ):
        energy = np.array([r.metrics[key] for r in results])
        bars = axes.bar(
            positions + offset, np.where(energy > 0.0, energy, np.nan), 0.4, label=label
        )
        for x in positions[energy <= 0.0]:
            axes.annotate(
                "0",
                (x + offset, 0.0),
                xycoords=("data", "axes fraction"),
                xytext=(0, 3),
                textcoords="offset points",
                ha="center",
                color=bars.patches[0].get_facecolor(),
                fontsize="small",
            )
    axes.set_xticks(
        positions, [f"Case {r.case.key}" for r in results], fontsize="small", rotation=30
    )
    axes.set_ylabel("energy over the case [J]")
    axes.set_yscale("log")
    axes.legend()
    axes.grid(alpha=0.3, axis="y")
    _save(figure, path)


def snapshots_figure(result: CaseResult, path: Path) -> None:
    """The configuration every 2 s from a fixed side camera (the thesis's Figures 4.8, 4.10)."""
    frames = result.record.frames
    columns = min(len(frames), 5)
    rows = int(np.ceil(len(frames) / columns))
    figure, grid = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.0 * rows), squeeze=False)
    for axes in grid.flat:
        axes.axis("off")
    for axes, (time, image) in zip(grid.flat, frames, strict=False):
        axes.imshow(image)
        axes.set_title(f"t = {time:g} s", fontsize="small")
    figure.suptitle(f"Case {result.case.key}: {result.case.setting}", fontsize="medium")
    _save(figure, path)


def _save(figure: plt.Figure, path: Path) -> None:
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
