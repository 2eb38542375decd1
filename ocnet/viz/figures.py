"""Paper-style figures of a recorded mission: 3-D snapshots, CQI over time, MU tracks, animation.

matplotlib is imported inside each function (with the non-interactive Agg backend), so importing
ocnet never pays for it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ..model.frames import quat_matrix
from ..outcome import Trajectory
from ..scenario import Scenario

SNAPSHOT_TIMES_S = (15.0, 17.0, 20.0, 28.0)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_target(ax, scenario: Scenario, centre: np.ndarray, quat: np.ndarray) -> None:
    r = 0.5 * scenario.target.diameter_m
    h = 0.5 * scenario.target.length_m
    u = np.linspace(0, 2 * np.pi, 24)
    a = np.linspace(-h, h, 2)
    U, A = np.meshgrid(u, a)
    body = np.stack([r * np.cos(U), A, r * np.sin(U)], axis=-1)  # body y is the axis
    world = body @ quat_matrix(quat).T + centre
    ax.plot_surface(world[..., 0], world[..., 1], world[..., 2], color="0.55", alpha=0.45, linewidth=0)


MU_COLOURS = ("tab:red", "tab:green", "tab:purple", "tab:brown")


def _draw_net(ax, tr: Trajectory, k: int, legend: bool = False) -> None:
    n = tr.nodes_per_side
    g = tr.net_pos[k].reshape(n, n, 3)
    for j in range(n):
        ax.plot(g[j, :, 0], g[j, :, 1], g[j, :, 2], color="tab:blue", lw=0.4)
    for i in range(n):
        ax.plot(g[:, i, 0], g[:, i, 1], g[:, i, 2], color="tab:blue", lw=0.4)
    mu = tr.mu_pos[k]
    for q in range(4):
        ax.scatter(*mu[q], color=MU_COLOURS[q], s=14, label=f"MU {q + 1}" if legend else None)


def _clip_to_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The end of segment a → b where it leaves the box [lo, hi] (``a`` inside it)."""
    d = b - a
    t = 1.0
    for ax_ in range(3):
        if d[ax_] > 0:
            t = min(t, (hi[ax_] - a[ax_]) / d[ax_])
        elif d[ax_] < 0:
            t = min(t, (lo[ax_] - a[ax_]) / d[ax_])
    return a + max(t, 0.0) * d


def _draw_tether(ax, tr: Trajectory, k: int, lo: np.ndarray, hi: np.ndarray, legend: bool = False) -> None:
    """The main tether from the net's centre node towards the chaser — through the discretised
    tether's masses paid out so far, where the model has them — drawn, with the chaser, as far as the
    panel reaches."""
    n = tr.nodes_per_side
    centre = tr.net_pos[k][(n // 2) * n + n // 2].astype(float)
    chaser = tr.chaser_pos[k].astype(float)
    line = [centre]
    if tr.tether_pos is not None:
        line.extend(tr.tether_pos[k][: int(tr.tether_paid_out[k])].astype(float))
    inside = [p for p in line if np.all(p >= lo) and np.all(p <= hi)]
    last = inside[-1] if inside else centre
    line = inside + [_clip_to_box(last, chaser, lo, hi)]
    ax.plot(*np.stack(line).T, color="k", lw=0.8, label="tether (to the chaser)" if legend else None)

    if np.all(chaser >= lo) and np.all(chaser <= hi):
        ax.scatter(*chaser, color="k", marker="s", s=30, label="chaser" if legend else None)


def _box(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A cube around ``pts`` (one scale on every axis)."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = (lo + hi) / 2, max((hi - lo).max() / 2, 1.0)
    return mid - half, mid + half


def _set_equal(ax, pts: np.ndarray | None = None, box: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    lo, hi = box if box is not None else _box(pts)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")


def snapshots(tr: Trajectory, scenario: Scenario, path: str | Path,
              times_s: Sequence[float] = SNAPSHOT_TIMES_S) -> Path:
    """3-D views of net, MUs, tether and target at the given times (the paper's t = 15, 17, 20, 28 s),
    every panel on the same axes — one scale, one box around the net and the target at all of them —
    so the panels compare; the tether runs towards the chaser, out of the box."""
    plt = _plt()
    ks = [tr.sample_at(t) for t in times_s]
    box = _box(np.concatenate([np.concatenate([tr.net_pos[k], tr.mu_pos[k], tr.target_pos[k][None]]) for k in ks]))
    fig = plt.figure(figsize=(4.2 * len(ks), 4.8))
    for c, k in enumerate(ks):
        ax = fig.add_subplot(1, len(ks), c + 1, projection="3d")
        _draw_net(ax, tr, k, legend=c == 0)
        _draw_tether(ax, tr, k, *box, legend=c == 0)
        _draw_target(ax, scenario, tr.target_pos[k], tr.target_quat[k])
        _set_equal(ax, box=box)
        ax.view_init(elev=15, azim=-60)
        ax.set_title(f"t = {tr.time_s[k]:.1f} s")
    fig.legend(loc="lower center", ncol=6, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return _save(fig, path)


def cqi_history(tr: Trajectory, path: str | Path, limit: float) -> Path:
    """CQI (log scale, with the success limit) above the net–target COM distance, over time, with the
    phase events marked on both (two panels: the limit line never crosses the other quantity's curve)."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 5.2), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    ax.plot(tr.time_s, tr.cqi, label="CQI")
    ax.axhline(limit, color="k", ls="--", lw=0.8, label=f"success limit {limit:g}")
    ax.set_yscale("log")
    ax.set_ylabel("CQI")
    ax2.plot(tr.time_s, tr.com_distance_m, color="tab:orange", lw=0.9)
    ax2.set_ylabel("net–target\nCOM distance (m)")
    ax2.set_xlabel("time (s)")
    for e in tr.events:
        if e.kind in ("ignition", "closing_distance", "closing_cap", "closest_approach"):
            for a in (ax, ax2):
                a.axvline(e.time_s, color="tab:gray", ls=":", lw=0.8)
            ax.text(e.time_s, ax.get_ylim()[1], " " + e.kind.replace("_", " "), rotation=90, va="top", fontsize=7)
    ax.legend(loc="upper right")
    fig.tight_layout()
    return _save(fig, path)


def mu_tracks(tr: Trajectory, scenario: Scenario, path: str | Path) -> Path:
    """Tracks of the four MUs in 3-D, with the target at its final pose."""
    plt = _plt()
    fig = plt.figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="3d")
    for i in range(4):
        ax.plot(tr.mu_pos[:, i, 0], tr.mu_pos[:, i, 1], tr.mu_pos[:, i, 2], color=MU_COLOURS[i], label=f"MU {i + 1}")
    _draw_target(ax, scenario, tr.target_pos[-1], tr.target_quat[-1])
    _set_equal(ax, np.concatenate([tr.mu_pos.reshape(-1, 3), tr.target_pos]))
    ax.legend()
    ax.set_title("MU trajectories")
    fig.tight_layout()
    return _save(fig, path)


def animate_mission(tr: Trajectory, scenario: Scenario, path: str | Path, fps: int = 10, every: int = 1) -> Path:
    """A GIF of the whole mission (one frame per ``every`` samples), view following the net."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="3d")
    frames = list(range(0, len(tr.time_s), max(1, every)))

    def draw(k: int):
        ax.cla()
        _draw_net(ax, tr, k)
        _draw_target(ax, scenario, tr.target_pos[k], tr.target_quat[k])
        _set_equal(ax, np.concatenate([tr.net_pos[k], tr.mu_pos[k], tr.target_pos[k][None]]))
        ax.view_init(elev=15, azim=-60)
        ax.set_title(f"t = {tr.time_s[k]:.1f} s   CQI = {tr.cqi[k]:.2f}")
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


def mission_figures(tr: Trajectory, scenario: Scenario, out_dir: str | Path, *, plot: bool = True,
                    animate: bool = False) -> list[Path]:
    """The figures of one recorded mission into ``out_dir``: ``snapshots.png``, ``cqi.png`` and
    ``mu_tracks.png`` (``plot``), ``mission.gif`` (``animate``)."""
    out = Path(out_dir)
    paths = []
    if plot:
        paths.append(snapshots(tr, scenario, out / "snapshots.png"))
        paths.append(cqi_history(tr, out / "cqi.png", scenario.capture_quality.max_settled_cqi))
        paths.append(mu_tracks(tr, scenario, out / "mu_tracks.png"))
    if animate:
        paths.append(animate_mission(tr, scenario, out / "mission.gif", every=max(1, int(round(0.5 / tr.interval_s)))))
    return paths


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
