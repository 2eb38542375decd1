"""Figures of the learning task: the reward curves of training runs and the capture distributions of
the robustness study (the paper's reward and distribution figures)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .figures import _plt, _save


def reward_curves(runs: dict[str, list[dict[str, Any]]], path: str | Path, window: int = 64) -> Path:
    """Mean reward per ``window`` episodes against episodes flown, one line per run (episodes.jsonl rows)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4))
    for label, eps in runs.items():
        r = np.array([e["reward"] if e["reward"] is not None else np.nan for e in eps], float)
        if len(r) == 0:
            continue
        n = len(r) // window
        if n == 0:
            x, y = [len(r)], [np.nanmean(r)]
        else:
            y = np.nanmean(r[: n * window].reshape(n, window), axis=1)
            x = (np.arange(n) + 1) * window
        ax.plot(x, y, marker=".", label=label)
    ax.axhline(12.0, color="grey", ls=":", lw=0.8)
    ax.set_xlabel("full-model episodes (expert flights included)")
    ax.set_ylabel(f"mean reward per {window} episodes")
    ax.set_title("Training reward (a capture scores ~12.4, a miss below 0)")
    ax.legend()
    fig.tight_layout()
    return _save(fig, Path(path))


def distribution_figures(result: dict[str, Any], out_dir: str | Path) -> list[Path]:
    """The capture maps of a policy comparison (:func:`ocnet.solvers.rl.evaluate.compare`'s result):
    ``captures_vs_z.png``, captures and misses over the target's Z position for each contender, and,
    when more of the table varied, ``capture_map.png``: one row per contender, one column per varied
    parameter; ``capture_positions.png``: box plots of the Z positions where each captured (the
    paper's Fig. dist)."""
    from ocnet.problems.targets import TABLE

    plt = _plt()
    out_dir = Path(out_dir)
    names = list(result["contenders"].items())
    table = {t.name: t for t in TABLE}
    vary = result["targets"]["vary"]
    paths = []
    figures = [(("z_position_m",), "captures_vs_z.png")]
    if tuple(vary) != ("z_position_m",):
        figures.append((tuple(vary), "capture_map.png"))
    for dims, name in figures:
        fig, axes = plt.subplots(len(dims), len(names), figsize=(2.8 * len(names), 2.9 * len(dims)), sharey="row",
                                 squeeze=False)
        for row, dim in enumerate(dims):
            t = table[dim]
            lo, hi = result["targets"]["ranges"].get(dim, (-t.half_range, t.half_range))
            bins = np.linspace(t.nominal + lo, t.nominal + hi, 11)
            for ax, (key, label) in zip(axes[row], names):
                x = np.array(result[key]["per_target"][dim])
                ok = np.array(result[key]["per_target"]["success"], bool)
                ax.hist([x[ok], x[~ok]], bins=bins, stacked=True, color=["tab:green", "tab:red"],
                        label=[f"capture ({ok.sum()})", f"no capture ({(~ok).sum()})"])
                if row == 0:
                    ax.set_title(f"{label}: {100 * ok.mean():.0f} %", fontsize=9)
                ax.set_xlabel(f"{t.description} ({t.unit})", fontsize=8)
                if row == 0 and key == names[0][0]:
                    ax.legend(fontsize=7)
            axes[row][0].set_ylabel("targets")
        fig.tight_layout()
        paths.append(_save(fig, out_dir / name))
    fig, ax = plt.subplots(figsize=(1.6 * len(names) + 2, 4))
    data = [np.array(result[k]["per_target"]["z_position_m"])[np.array(result[k]["per_target"]["success"], bool)]
            for k, _ in names]
    ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=[label for _, label in names])
    ax.tick_params(axis="x", labelsize=8)
    ax.set_ylabel("target Z position of the captures (m)")
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "capture_positions.png"))
    return paths


GAIN_PANELS = (((0, 0), "X position (N/m)"), ((0, 2), "X velocity (N per m/s)"), ((1, 1), "Y position (N/m)"),
               ((1, 3), "Y velocity (N per m/s)"), ((2, 4), "approach speed (N per m/s)"))
"""(row, column) of a gain matrix (inputs x GAIN_STATES) and its label: the five diagonal gains."""


def feedback_gains(times_s: np.ndarray, lqr: np.ndarray, learnt: dict[str, np.ndarray], path: str | Path) -> Path:
    """The LQR's scheduled gains (S, 3, 5) against each policy's learnt gains (the same shape, from
    :meth:`~ocnet.solvers.control.policy.PolicyGuidance.learnt_gains`) along the nominal burn."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(GAIN_PANELS), figsize=(13, 3.2), sharex=True)
    for ax, ((i, j), label) in zip(axes, GAIN_PANELS):
        ax.plot(times_s, lqr[:, i, j], "k-o", ms=3, label="LQR (expert)")
        for name, g in learnt.items():
            ax.plot(times_s, g[:, i, j], "--s", ms=3, label=name)
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("time since ignition (s)")
    axes[0].set_ylabel("gain")
    axes[0].legend(fontsize=8)
    fig.suptitle("Gains: the LQR's and what the feedback policy learnt (−∂correction/∂deviation)", fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))
