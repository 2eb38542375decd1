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
    """``captures_vs_z.png``: captures and misses over the target's Z position for each contender;
    ``capture_positions.png``: box plots of the Z positions where each captured (the paper's Fig. dist)."""
    plt = _plt()
    out_dir = Path(out_dir)
    names = [("policy", "PPO policy"), ("fixed_optimum", "fixed Case 1 optimum"), ("expert", "IPOPT expert")]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    bins = np.arange(-55.0, -44.0, 1.0)
    for ax, (key, label) in zip(axes, names):
        z = np.array(result[key]["z_position_m"])
        ok = np.array(result[key]["success"], bool)
        ax.hist([z[ok], z[~ok]], bins=bins, stacked=True, color=["tab:green", "tab:red"],
                label=[f"capture ({ok.sum()})", f"no capture ({(~ok).sum()})"])
        ax.set_title(f"{label}: {100 * ok.mean():.0f} %")
        ax.set_xlabel("target Z position (m)")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("scenarios")
    fig.tight_layout()
    paths = [_save(fig, out_dir / "captures_vs_z.png")]
    fig, ax = plt.subplots(figsize=(6, 4))
    data = [np.array(result[k]["z_position_m"])[np.array(result[k]["success"], bool)] for k, _ in names]
    ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=[label for _, label in names])
    ax.set_ylabel("target Z position of the captures (m)")
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "capture_positions.png"))
    return paths
