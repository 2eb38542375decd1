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


def _draw_net(ax, tr: Trajectory, k: int) -> None:
    n = tr.nodes_per_side
    g = tr.net_pos[k].reshape(n, n, 3)
    for j in range(n):
        ax.plot(g[j, :, 0], g[j, :, 1], g[j, :, 2], color="tab:blue", lw=0.4)
    for i in range(n):
        ax.plot(g[:, i, 0], g[:, i, 1], g[:, i, 2], color="tab:blue", lw=0.4)
    mu = tr.mu_pos[k]
    ax.scatter(mu[:, 0], mu[:, 1], mu[:, 2], color="tab:red", s=12)


def _set_equal(ax, pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = (lo + hi) / 2, max((hi - lo).max() / 2, 1.0)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")


def snapshots(tr: Trajectory, scenario: Scenario, path: str | Path,
              times_s: Sequence[float] = SNAPSHOT_TIMES_S) -> Path:
    """3-D views of net, MUs and target at the given times (the paper's t = 15, 17, 20, 28 s)."""
    plt = _plt()
    fig = plt.figure(figsize=(4.2 * len(times_s), 4.4))
    for c, t in enumerate(times_s):
        k = tr.sample_at(t)
        ax = fig.add_subplot(1, len(times_s), c + 1, projection="3d")
        _draw_net(ax, tr, k)
        _draw_target(ax, scenario, tr.target_pos[k], tr.target_quat[k])
        pts = np.concatenate([tr.net_pos[k], tr.mu_pos[k], tr.target_pos[k][None]])
        _set_equal(ax, pts)
        ax.view_init(elev=15, azim=-60)
        ax.set_title(f"t = {tr.time_s[k]:.1f} s")
    fig.tight_layout()
    return _save(fig, path)


def cqi_history(tr: Trajectory, path: str | Path, limit: float) -> Path:
    """CQI and net–target COM distance over time, with phase events marked."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(tr.time_s, tr.cqi, label="CQI")
    ax.axhline(limit, color="k", ls="--", lw=0.8, label=f"success limit {limit:g}")
    for e in tr.events:
        if e.kind in ("ignition", "closing_distance", "closing_cap", "closest_approach"):
            ax.axvline(e.time_s, color="tab:gray", ls=":", lw=0.8)
            ax.text(e.time_s, ax.get_ylim()[1] * 0.95, e.kind.replace("_", " "), rotation=90, va="top", fontsize=7)
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("CQI")
    ax2 = ax.twinx()
    ax2.plot(tr.time_s, tr.com_distance_m, color="tab:orange", lw=0.8, label="COM distance")
    ax2.set_ylabel("net–target COM distance (m)", color="tab:orange")
    ax.legend(loc="upper right")
    fig.tight_layout()
    return _save(fig, path)


def mu_tracks(tr: Trajectory, scenario: Scenario, path: str | Path) -> Path:
    """Tracks of the four MUs in 3-D, with the target at its final pose."""
    plt = _plt()
    fig = plt.figure(figsize=(6, 5.5))
    ax = fig.add_subplot(projection="3d")
    for i in range(4):
        ax.plot(tr.mu_pos[:, i, 0], tr.mu_pos[:, i, 1], tr.mu_pos[:, i, 2], label=f"MU {i + 1}")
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
