"""Figures of a robustness campaign: captures over the target's Z offset, and distributions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .figures import _plt, _save


def campaign_figures(records: list[dict[str, Any]], out_dir: str | Path, cqi_limit: float,
                     label: str = "fixed action") -> list[Path]:
    """``captures_vs_z.png`` (histogram of successes and failures over Z offset, 1 m bins) and
    ``distributions.png`` (box plots of settled CQI and fuel per MU, successes vs failures; the
    scenario's CQI limit ``cqi_limit`` dashed)."""
    plt = _plt()
    out_dir = Path(out_dir)
    z = np.array([r["z_offset_m"] for r in records])
    ok = np.array([bool(r.get("outcome", {}).get("success", False)) for r in records])
    lo, hi = np.floor(z.min()), np.ceil(z.max())
    bins = np.arange(lo, hi + 1.0, 1.0) if hi > lo else np.array([lo - 0.5, lo + 0.5])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.hist([z[ok], z[~ok]], bins=bins, stacked=True, color=["tab:green", "tab:red"],
            label=[f"capture ({ok.sum()})", f"no capture ({(~ok).sum()})"])
    ax.set_xlabel("target Z offset from nominal (m)")
    ax.set_ylabel("scenarios")
    ax.set_title(f"{label}: {ok.mean() * 100:.0f} % captures over {len(z)} scenarios")
    ax.legend()
    fig.tight_layout()
    paths = [_save(fig, out_dir / "captures_vs_z.png")]

    flown = [r["outcome"] for r in records if "outcome" in r]
    cqi = np.array([o["cqi_settled"] if o["cqi_settled"] is not None else np.nan for o in flown])
    fuel = np.array([o["fuel_per_mu_kg"] for o in flown])
    succ = np.array([o["success"] for o in flown], bool)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, values, name in ((axes[0], cqi, "settled CQI"), (axes[1], fuel, "fuel per MU (kg)")):
        groups = [values[succ & np.isfinite(values)], values[~succ & np.isfinite(values)]]
        ax.boxplot([g if len(g) else [np.nan] for g in groups], tick_labels=["capture", "no capture"])
        ax.set_ylabel(name)
        if name == "settled CQI":
            ax.axhline(cqi_limit, color="k", ls="--", lw=0.8)
            ax.set_yscale("log")
    fig.suptitle(label)
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "distributions.png"))
    return paths
