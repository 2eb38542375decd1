"""The sensitivity study's figure: ranked Sobol' indices with their 95 % intervals, one panel per
output (drawn from the study's summary; nothing is computed here)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .figures import _plt

TITLES = {"log10_cqi": "log10 settled CQI", "locked_pairs": "locked pairs N_L", "capture": "capture (P)"}


def sensitivity_figure(summary: dict[str, Any], out_dir: str | Path) -> Path:
    """Horizontal bars of the total (ST) and first-order (S1) index of every factor, ranked by ST, with
    the bootstrap 95 % half-widths as error bars; one panel per output."""
    import numpy as np

    plt = _plt()
    outputs = list(summary["indices"])
    names = [f["name"] for f in summary["factors"]]
    fig, panels = plt.subplots(1, len(outputs), figsize=(4.2 * len(outputs), 0.32 * len(names) + 1.6), squeeze=False)
    for ax, output in zip(panels[0], outputs):
        ix = summary["indices"][output]
        order = sorted(names, key=lambda n: ix["ST"][n])
        y = np.arange(len(order))
        ax.barh(y + 0.2, [ix["ST"][n] for n in order], 0.4, xerr=[ix["ST_conf"][n] for n in order],
                color="tab:red", label="total ST", capsize=2)
        ax.barh(y - 0.2, [ix["S1"][n] for n in order], 0.4, xerr=[ix["S1_conf"][n] for n in order],
                color="tab:blue", label="first-order S1", capsize=2)
        ax.set_yticks(y, order, fontsize=8)
        ax.axvline(0.0, color="k", lw=0.5)
        ax.set_xlabel("Sobol' index")
        ax.set_title(TITLES.get(output, output), fontsize=10)
    panels[0][0].legend(loc="lower right", fontsize=8)
    fig.suptitle(f"Sensitivity around {summary['around']['psi_deg']} deg, θ {summary['around']['theta_deg']} deg: "
                 f"{summary['missions']} full-model missions (N = {summary['base_samples']}, seed {summary['seed']})",
                 fontsize=9)
    fig.tight_layout()
    path = Path(out_dir) / "sensitivity.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
