"""A recorded mission as a ParaView time series: ``mission.pvd`` and one ``.vtu`` per recorded instant.

Each instant holds one unstructured grid (written by **meshio**) whose points are every body of the
model — the net's nodes, then the four MUs, then the chaser, then the discretised tether's lumped
masses (the model's own body order; those still on the drum sit at the winch) — followed by the
target's cylinder surface in its pose, and whose cells are

* ``line`` cells: the net's threads, the MUs' corner threads and the main tether (the net's centre
  node → the chaser, straight, or through the discretised tether's masses paid out so far);

* ``vertex`` cells: the MUs and the chaser;
* ``quad`` cells: the target's side wall, ``triangle`` cells its two end caps.

Cell data ``part`` says which is which (:data:`PARTS`); ``strain`` and ``tension_n`` are each thread's
elastic state from the recorded positions (the spring force ``k·max(0, L − L₀)`` of its tension-only
law; the damper's share needs velocities, which a recording does not hold, and the tether's needs its
paid-out length: both are NaN there). Point data ``speed_m_s`` is each body's speed by central
differences of the recording (one-sided at the ends; NaN on the target surface), ``body`` its body
index (−1 on the target surface). The instant's time (s from the start of the mission, as the
trajectory's ``time_s``) is the ``.pvd``'s ``timestep``, which ParaView plays as its time.

Open ``mission.pvd`` in ParaView, press *Apply*, colour by ``tension_n`` or ``speed_m_s`` and play.

Examples
--------
>>> from ocnet import Scenario, simulate
>>> from ocnet.problems import known_good_actions
>>> from ocnet.viz.paraview import write_paraview
>>> out = simulate(Scenario(), known_good_actions(), record=True, record_interval_s=0.5)  # doctest: +SKIP
>>> write_paraview(out.trajectory, Scenario(), "runs/vtk")  # doctest: +SKIP
PosixPath('runs/vtk/mission.pvd')
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..model.frames import quat_matrix
from ..outcome import Trajectory
from ..scenario import Scenario

PARTS = {"thread": 0, "corner_thread": 1, "tether": 2, "mu": 3, "chaser": 4, "target": 5}
"""The values of the cell data ``part``."""
CYLINDER_SEGMENTS = 48
"""Facets around the target's cylinder."""


def _cylinder(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The target's surface in its body frame (axis along body y, centred): points, side quads, cap
    triangles (each cap a fan around its centre point)."""
    r, half = 0.5 * scenario.target.diameter_m, 0.5 * scenario.target.length_m
    a = np.linspace(0.0, 2 * np.pi, CYLINDER_SEGMENTS, endpoint=False)
    ring = np.stack([r * np.cos(a), np.zeros_like(a), r * np.sin(a)], axis=1)
    bottom, top = ring + [0.0, -half, 0.0], ring + [0.0, half, 0.0]
    points = np.concatenate([bottom, top, [[0.0, -half, 0.0], [0.0, half, 0.0]]])
    k = np.arange(CYLINDER_SEGMENTS)
    nxt = (k + 1) % CYLINDER_SEGMENTS
    n = CYLINDER_SEGMENTS
    quads = np.stack([k, nxt, n + nxt, n + k], axis=1)
    caps = np.concatenate([np.stack([np.full(n, 2 * n), nxt, k], axis=1),
                           np.stack([np.full(n, 2 * n + 1), n + k, n + nxt], axis=1)])
    return points, quads, caps


def _speeds(positions: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """(T, N) speed of every body by central differences (one-sided at the ends)."""
    if len(time_s) < 2:
        return np.full(positions.shape[:2], np.nan)
    v = np.gradient(positions.astype(np.float64), time_s, axis=0)
    return np.linalg.norm(v, axis=2)


def write_paraview(trajectory: Trajectory, scenario: Scenario, directory: str | Path, *,
                   m0_kg: float | None = None) -> Path:
    """Write ``trajectory`` (flown in ``scenario``) as a ParaView time series under ``directory``
    (created if needed): ``mission.pvd`` and ``mission_0000.vtu`` … (module docstring). Returns the
    ``.pvd``'s path. ``m0_kg`` only sizes the model whose threads are drawn (default the scenario's
    reference MU mass); the threads' lengths and stiffness do not depend on it."""
    import meshio

    from ..model.system import build_model

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    m0 = float(m0_kg) if m0_kg is not None else max(2.5, scenario.mu.dry_mass_kg + 0.1)
    model = build_model(scenario, m0_kg=m0, thrust_n=scenario.thrusters.reference_thrust_n)
    n_net = model.n_net
    if trajectory.net_pos.shape[1] != n_net:
        raise ValueError(f"the trajectory has {trajectory.net_pos.shape[1]} net nodes, the scenario's net {n_net}")
    parts = [trajectory.net_pos, trajectory.mu_pos, trajectory.chaser_pos[:, None, :]]
    if trajectory.tether_pos is not None:  # the discretised tether's masses follow the chaser
        parts.append(trajectory.tether_pos)
    bodies = np.concatenate(parts, axis=1)
    n_bodies = bodies.shape[1]
    ti, tj = np.asarray(model.thread_i), np.asarray(model.thread_j)
    corner = (ti >= n_net) | (tj >= n_net)

    def tether(s: int) -> np.ndarray:
        """The tether's segments at sample ``s``: the chaser, the masses paid out (last first), the
        net's centre node."""
        n = 0 if trajectory.tether_paid_out is None else int(trajectory.tether_paid_out[s])
        chain = [model.chaser_index, *range(model.chaser_index + n, model.chaser_index, -1), model.topology.centre]

        return np.stack([chain[:-1], chain[1:]], axis=1)

    mus = np.asarray(model.mu_index)[:, None]
    chaser = np.array([[model.chaser_index]])
    cyl_points, quads, caps = _cylinder(scenario)
    quads, caps = quads + n_bodies, caps + n_bodies
    thread_part = np.where(corner, PARTS["corner_thread"], PARTS["thread"])
    vertices = np.concatenate([mus, chaser])
    vertex_part = np.array([PARTS["mu"]] * 4 + [PARTS["chaser"]])
    speeds = _speeds(bodies, trajectory.time_s)
    l0, k = np.asarray(model.thread_l0, float), np.asarray(model.thread_k, float)

    entries = []
    for s, t in enumerate(trajectory.time_s):
        p = bodies[s].astype(np.float64)
        R = quat_matrix(trajectory.target_quat[s])
        surface = cyl_points @ R.T + np.asarray(trajectory.target_pos[s], float)
        length = np.linalg.norm(p[ti] - p[tj], axis=1)
        strain = length / l0 - 1.0
        tension = k * np.maximum(0.0, length - l0)
        teth = tether(s)
        lines = np.concatenate([np.stack([ti, tj], axis=1), teth])
        line_part = np.concatenate([thread_part, np.full(len(teth), PARTS["tether"])])
        nan = np.full(len(teth), np.nan)

        mesh = meshio.Mesh(
            np.concatenate([p, surface]),
            [("line", lines), ("vertex", vertices), ("quad", quads), ("triangle", caps)],
            point_data={"speed_m_s": np.concatenate([speeds[s], np.full(len(surface), np.nan)]),
                        "body": np.concatenate([np.arange(n_bodies), np.full(len(surface), -1)]).astype(np.int32)},
            cell_data={"part": [line_part.astype(np.int32), vertex_part.astype(np.int32),
                                np.full(len(quads), PARTS["target"], np.int32),
                                np.full(len(caps), PARTS["target"], np.int32)],
                       "strain": [np.concatenate([strain, nan]), np.full(len(vertices), np.nan),
                                  np.full(len(quads), np.nan), np.full(len(caps), np.nan)],
                       "tension_n": [np.concatenate([tension, nan]), np.full(len(vertices), np.nan),
                                     np.full(len(quads), np.nan), np.full(len(caps), np.nan)]},
        )
        name = f"mission_{s:04d}.vtu"
        meshio.write(directory / name, mesh, file_format="vtu", binary=True)
        entries.append((float(t), name))
    pvd = directory / "mission.pvd"
    body = "".join(f'    <DataSet timestep="{t!r}" part="0" file={quoteattr(name)}/>\n' for t, name in entries)
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                   f"{body}  </Collection>\n</VTKFile>\n", encoding="utf-8")
    return pvd


def read_paraview(pvd: str | Path) -> list[tuple[float, "object"]]:
    """The (time, :class:`meshio.Mesh`) of every instant of a series written by :func:`write_paraview`."""
    import xml.etree.ElementTree as ET

    import meshio

    pvd = Path(pvd)
    root = ET.parse(pvd).getroot()
    return [(float(d.get("timestep")), meshio.read(pvd.parent / d.get("file")))
            for d in root.iter("DataSet")]
