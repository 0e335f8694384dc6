"""PNG figures of a trace in the manner of the paper's Fig. 9-11."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .simulate import SIDES, Trace  # noqa: E402

SIDE_NAME = {"l": "left", "r": "right"}


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_trace(trace: Trace, out_dir: Path, title: str) -> list[Path]:
    out_dir = Path(out_dir)
    t = trace["t"]
    written = []

    fig, ax = plt.subplots(figsize=(9, 3.2))
    ax.plot(trace["x"], trace["y_ref"], "k--", lw=1, label="path")
    ax.plot(trace["x"], trace["y"], lw=1.2, label="trajectory")
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_title(f"{title}: track")
    ax.legend(), ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "track.png"))

    fig, ax = plt.subplots(figsize=(9, 3.2))
    ax.plot(t, trace["delta"], lw=1)
    ax.set_xlabel("t (s)"), ax.set_ylabel("front wheel angle (rad)")
    ax.set_title(f"{title}: steering"), ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / "steering.png"))

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, side in zip(axes, SIDES):
        ax.plot(t, trace[f"omega_ref_{side}"], "k--", lw=1, label="reference (model DM speed)")
        ax.plot(t, trace[f"omega_dyno_{side}"], lw=1, label="dyno")
        ax.plot(t, trace[f"omega_dm_{side}"], lw=1, alpha=0.8, label="DM on bench")
        ax.set_ylabel(f"{SIDE_NAME[side]} (rad/s)"), ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8), axes[0].set_title(f"{title}: speeds")
    axes[-1].set_xlabel("t (s)")
    written.append(_save(fig, out_dir / "speeds.png"))

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, side in zip(axes, SIDES):
        ax.plot(t, trace[f"T_theory_{side}"], "k--", lw=1, label="theoretical load (22)")
        ax.plot(t, trace[f"T_model_{side}"], ":", lw=1, label="model DM load")
        ax.plot(t, trace[f"T_shaft_{side}"], lw=0.8, alpha=0.9, label="bench load (shaft)")
        ax.set_ylabel(f"{SIDE_NAME[side]} (N*m)"), ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8), axes[0].set_title(f"{title}: DM loads")
    axes[-1].set_xlabel("t (s)")
    written.append(_save(fig, out_dir / "loads.png"))

    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for side in SIDES:
        axes[0].plot(t, trace[f"kp_{side}"], lw=1, label=SIDE_NAME[side])
        axes[1].plot(t, trace[f"ki_{side}"], lw=1, label=SIDE_NAME[side])
        axes[2].plot(t, trace[f"dydu_{side}"], lw=0.8, label=SIDE_NAME[side])
    for ax, label in zip(axes, ("Kp (N*m*s/rad)", "Ki (N*m/rad)", "dy/du (rad/s/N*m)")):
        ax.set_ylabel(label), ax.grid(alpha=0.3), ax.legend(fontsize=8)
    axes[0].set_title(f"{title}: PI gains and RBF identification")
    axes[-1].set_xlabel("t (s)")
    written.append(_save(fig, out_dir / "gains.png"))

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    for ax, side in zip(axes, SIDES):
        ax.plot(t, -trace[f"T_cmd_{side}"], lw=0.8, label="load command (-T_cmd)")
        ax.plot(t, trace[f"inertia_torque_{side}"], lw=1, label="inertia part of (32)")
        ax.plot(t, trace[f"adhesion_torque_{side}"], lw=1, label="adhesion part of (32)")
        ax.set_ylabel(f"{SIDE_NAME[side]} (N*m)"), ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(f"{title}: maximum-adhesion limit (32)")
    axes[-1].set_xlabel("t (s)")
    written.append(_save(fig, out_dir / "adhesion_limit.png"))
    return written
