"""Figures of the closing phase: how far the net is from the target and how many pairs are locked, for
a few flights of one mission side by side (computation in :mod:`ocnet.diagnosis`)."""

from __future__ import annotations

from pathlib import Path

from ..outcome import Outcome


def closing_figure(flights: dict[str, Outcome], path: str | Path) -> Path:
    """One panel of the net-to-target distance and one of the locked pairs over time, one line per
    labelled recorded flight; written to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (dist, pairs) = plt.subplots(1, 2, figsize=(10, 3.8))
    for label, out in flights.items():
        tr = out.trajectory
        dist.plot(tr.time_s, tr.com_distance_m, label=f"{label} ({'capture' if out.success else 'miss'})")
        pairs.plot(tr.time_s, tr.pair_locked.sum(axis=1), label=label)
        if out.closing_time_s is not None:
            dist.axvline(out.closing_time_s, color="0.8", lw=0.8)
    dist.set_xlabel("time (s)")
    dist.set_ylabel("net centre to target centre (m)")
    dist.set_yscale("log")
    pairs.set_xlabel("time (s)")
    pairs.set_ylabel("locked drawstring pairs")
    dist.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
