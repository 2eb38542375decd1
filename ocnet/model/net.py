"""Net topology: node grid, threads, corners, centre node and the closing ring.

Node ``(i, j)`` of the ``n × n`` grid has flat index ``j * n + i``; ``i`` runs along +X and ``j``
along +Y. Threads join grid neighbours. The four corners, in MU order (MU 1 at (+X, +Y), then
counter-clockwise seen from +Z), are ``(n-1, n-1)``, ``(0, n-1)``, ``(0, 0)``, ``(n-1, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NetTopology:
    """Index arrays describing the net; no physics."""

    n: int
    """Nodes per side."""
    threads: np.ndarray
    """(n_threads, 2) int: node indices joined by a thread."""
    corners: np.ndarray
    """(4,) int: the corner node of each MU, in MU order."""
    centre: int
    """Index of the centre node (where the main tether is tied)."""
    closing_ring: np.ndarray
    """(12,) int: attachment points in ring order, as *net-node* indices, with ``-1 - k`` standing for
    MU ``k`` (0-based); adjacent entries (cyclically) form the 12 closing pairs."""

    @property
    def n_nodes(self) -> int:
        return self.n * self.n

    @property
    def ring_bodies(self) -> np.ndarray:
        """(12,) int: :attr:`closing_ring` as body indices of the full model, where the four MUs follow
        the net's nodes (MU ``k`` is body ``n_nodes + k``)."""
        ring = self.closing_ring.copy()
        ring[ring < 0] = self.n_nodes + (-ring[ring < 0] - 1)
        return ring

    def grid(self, flat: np.ndarray) -> np.ndarray:
        """Reshape a per-node array (n*n, ...) to (n, n, ...) indexed ``[j, i]``."""
        return flat.reshape(self.n, self.n, *flat.shape[1:])


def build_topology(n: int) -> NetTopology:
    """Topology of an ``n × n`` node net (``n`` odd, so a centre node exists)."""
    if n < 3 or n % 2 == 0:
        raise ValueError("nodes per side must be odd and >= 3")
    idx = np.arange(n * n).reshape(n, n)  # [j, i]
    # Threads in four colours (horizontal from even i, from odd i, vertical from even j, from odd j):
    # within a colour no two threads share a node, so consecutive updates are independent and the
    # CPU overlaps them (this ordering made the thread loops about twice as fast).
    colours = [
        np.stack([idx[:, s:-1:2].ravel(), idx[:, s + 1::2].ravel()], axis=1) for s in (0, 1)
    ] + [
        np.stack([idx[s:-1:2, :].ravel(), idx[s + 1::2, :].ravel()], axis=1) for s in (0, 1)
    ]
    threads = np.concatenate(colours).astype(np.int64)
    last = n - 1
    corners = np.array([idx[last, last], idx[last, 0], idx[0, 0], idx[0, last]], dtype=np.int64)
    a, b = round(last / 3), round(2 * last / 3)
    # Walk the perimeter counter-clockwise from MU 1: top edge (+Y) towards -X, left edge towards -Y,
    # bottom edge towards +X, right edge towards +Y. Each side contributes its MU, then the nodes at
    # one-third and two-thirds of its length.
    ring = [
        -1, idx[last, b], idx[last, a],
        -2, idx[b, 0], idx[a, 0],
        -3, idx[0, a], idx[0, b],
        -4, idx[a, last], idx[b, last],
    ]
    return NetTopology(
        n=n,
        threads=threads,
        corners=corners,
        centre=int(idx[n // 2, n // 2]),
        closing_ring=np.array(ring, dtype=np.int64),
    )


def grid_positions(n: int, spacing_m: float) -> np.ndarray:
    """(n*n, 2) X–Y coordinates of a flat square grid centred on the origin."""
    c = (np.arange(n) - (n - 1) / 2.0) * spacing_m
    x, y = np.meshgrid(c, c)  # [j, i]
    return np.stack([x.ravel(), y.ravel()], axis=1)
