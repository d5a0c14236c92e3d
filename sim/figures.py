"""The experiments' figures, numbered as the paper's (Figs 2-5, 7-10). PNG, matplotlib Agg."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["joint_figures", "task_figures"]

_COLORS = {"MPC": "tab:orange", "MPC-I": "tab:blue", "MPC-I_NIK": "tab:blue", "MPC-I_IK": "tab:red"}


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90, metadata={"Software": None})
    plt.close(fig)
    return path


def _grid(title):
    fig, axes = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    fig.suptitle(title)
    return fig, axes.ravel()


def joint_figures(runs: dict, scenario, objective: dict, out: Path, tag: str) -> list[Path]:
    """Figs 2-5 for one plant: ``runs`` maps "MPC"/"MPC-I" to traces, ``objective`` to (21) values."""
    paths = []
    t = next(iter(runs.values())).t
    desired = np.array([scenario.at(s) for s in t])
    fig, axes = _grid(f"Fig. 2: joint angles, scenario J, {tag} plant")
    for j, ax in enumerate(axes):
        ax.plot(t, np.degrees(desired[:, j]), "k--", lw=1, label="desired")
        for name, tr in runs.items():
            ax.plot(tr.t, np.degrees(tr.q[:, j]), color=_COLORS[name], lw=1, label=name)
        ax.set_ylabel(f"θ{j + 1} [deg]")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[-2].set_xlabel("t [s]")
    paths.append(_save(fig, out / f"fig2_joint_angles_{tag}.png"))

    fig, axes = _grid(f"Fig. 3: joint torques, scenario J, {tag} plant")
    for j, ax in enumerate(axes):
        for name, tr in runs.items():
            ax.plot(tr.t[:-1], tr.tau[:, j], color=_COLORS[name], lw=1, label=name)
        ax.set_ylabel(f"τ{j + 1} [N·m]")
    axes[0].legend(fontsize=8)
    paths.append(_save(fig, out / f"fig3_torques_{tag}.png"))

    fig, axes = _grid(f"Fig. 4: joint errors θd − θ, scenario J, {tag} plant")
    for j, ax in enumerate(axes):
        for name, tr in runs.items():
            ax.plot(tr.t, np.degrees(desired[:, j] - tr.q[:, j]), color=_COLORS[name], lw=1, label=name)
        ax.set_ylabel(f"e{j + 1} [deg]")
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    paths.append(_save(fig, out / f"fig4_joint_errors_{tag}.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    for name, values in objective.items():
        ax.semilogy(runs[name].t[:-1], np.maximum(values, 1e-30), color=_COLORS[name], lw=1, label=name)
    ax.set_title(f"Fig. 5: objective (21), scenario J, {tag} plant")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("J")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / f"fig5_objective_{tag}.png"))
    return paths


def task_figures(
    runs: dict, errors: dict, conversion: dict, times: dict, exp_d, exp_c: dict, out: Path, tag: str
) -> list[Path]:
    """Figs 7-10 for one plant: exponential coordinates, E_a/E_p, conversion error, conversion time."""
    paths = []
    t = next(iter(runs.values())).t
    fig, axes = _grid(f"Fig. 7: exponential coordinates S = log(T), scenario F, {tag} plant")
    labels = ["S_a1 [rad]", "S_a2 [rad]", "S_a3 [rad]", "S_p1 [m]", "S_p2 [m]", "S_p3 [m]"]
    for c, ax in enumerate(axes):
        ax.plot(t, exp_d[:, c], "k--", lw=1, label="desired")
        for name, s in exp_c.items():
            ax.plot(t, s[:, c], color=_COLORS[name], lw=1, label=name)
        ax.set_ylabel(labels[c])
    axes[0].legend(fontsize=8)
    paths.append(_save(fig, out / f"fig7_exp_coords_{tag}.png"))

    for number, data, what, fname in (
        (8, errors, "tracking error (79)-(80)", "task_errors"),
        (9, conversion, "conversion error of (69)", "conversion_error"),
    ):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        for name, (e_a, e_p) in data.items():
            tt = t[: len(e_a)]
            axes[0].semilogy(tt, np.maximum(e_a, 1e-30), color=_COLORS[name], lw=1, label=name)
            axes[1].semilogy(tt, np.maximum(e_p, 1e-30), color=_COLORS[name], lw=1, label=name)
        axes[0].set_ylabel("E_a = ‖S_ad − S_ac‖² [rad²]")
        axes[1].set_ylabel("E_p = ‖S_pd − S_pc‖² [m²]")
        for ax in axes:
            ax.set_xlabel("t [s]")
            ax.grid(alpha=0.3)
            ax.legend()
        fig.suptitle(f"Fig. {number}: {what}, scenario F, {tag} plant")
        paths.append(_save(fig, out / f"fig{number}_{fname}_{tag}.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    names = list(times)
    ax.boxplot([np.asarray(times[k]) * 1e6 for k in names], showfliers=False)
    ax.set_xticks(range(1, len(names) + 1), names, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("time per step [µs]")
    ax.set_title(f"Fig. 10: per-step time of the conversion (task → joint), {tag} plant")
    ax.grid(alpha=0.3, axis="y")
    paths.append(_save(fig, out / f"fig10_conversion_time_{tag}.png"))
    return paths
