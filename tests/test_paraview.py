"""The ParaView series of a recorded mission (ocnet.viz.paraview): it reads back to the trajectory."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import flight, run_cli
from ocnet.model.frames import quat_from_y_to, quat_matrix
from ocnet.model.system import build_model
from ocnet.problems import default_scenario, known_good_actions
from ocnet.problems.agreement import MISS_ACTIONS
from ocnet.sim.mission import simulate
from ocnet.viz.paraview import PARTS, read_paraview, write_paraview


@pytest.fixture(scope="module")
def series(tmp_path_factory):
    tr = flight("miss", "fast").trajectory  # recorded every 0.5 s
    return tr, read_paraview(write_paraview(tr, default_scenario(), tmp_path_factory.mktemp("vtk")))


def test_every_instant_reads_back_to_the_trajectorys_positions_exactly(series):
    tr, frames = series
    assert [t for t, _ in frames] == [float(t) for t in tr.time_s]
    n = tr.net_pos.shape[1]
    for s, (_, mesh) in enumerate(frames):
        p = mesh.points
        for got, want in ((p[:n], tr.net_pos[s]), (p[n:n + 4], tr.mu_pos[s]), (p[n + 4], tr.chaser_pos[s])):
            assert np.array_equal(got.astype(want.dtype), want)  # the recording's own precision, to the bit



@pytest.fixture(scope="module")
def tumbling(tmp_path_factory):
    """A flight past a tilted target whose spin is off its axis (it tumbles), recorded every second."""
    sc = default_scenario().with_changes(target={"axis": (0.3, 1.0, 0.4), "angular_velocity_rad_s": (0.06, 0.05, -0.08)})
    tr = simulate(sc, MISS_ACTIONS, record=True, record_interval_s=1.0).trajectory
    return sc, tr, read_paraview(write_paraview(tr, sc, tmp_path_factory.mktemp("vtk-tumbling")))


def test_the_target_is_its_cylinder_in_its_pose(tumbling):
    """Taken into the body frame of each instant's recorded quaternion and position, the drawn surface is
    one and the same body-fixed cylinder of the scenario's size about body y — so a drawing that ignored,
    transposed or lagged the rotation (or kept only the axis, not the spin about it) fails."""
    sc, tr, frames = tumbling
    axes = np.array([quat_matrix(q)[:, 1] for q in tr.target_quat])
    assert np.degrees(np.arccos(np.clip(axes @ axes[0], -1, 1))).max() > 90  # the axis tumbles
    twist = [np.arccos(np.clip((np.trace(quat_matrix(quat_from_y_to(a)).T @ quat_matrix(q)) - 1) / 2, -1, 1))
             for a, q in zip(axes, tr.target_quat)]
    assert np.degrees(max(twist)) > 30  # and turns about itself: the axis alone does not give the pose
    assert len(frames) == len(tr.time_s) > 20
    first = None
    for s, (_, mesh) in enumerate(frames):
        R = quat_matrix(tr.target_quat[s])
        body = (mesh.points[mesh.point_data["body"] == -1] - tr.target_pos[s]) @ R  # Rᵀ (p − c), point by point
        if first is None:
            first = body
            radial = np.hypot(body[:, 0], body[:, 2])
            rim = radial > 1e-6  # the two cap centres lie on the axis
            np.testing.assert_allclose(radial[rim], 0.5 * sc.target.diameter_m, rtol=1e-12)
            np.testing.assert_allclose(np.abs(body[:, 1]), 0.5 * sc.target.length_m, rtol=1e-12)
            assert (body[rim, 1] > 0).sum() == (body[rim, 1] < 0).sum() >= 8 and (~rim).sum() == 2
        np.testing.assert_allclose(body, first, rtol=0, atol=1e-9, err_msg=f"instant {s} (t = {tr.time_s[s]} s)")


def test_thread_cells_carry_the_tension_of_their_law(series):
    """Each thread cell is a pair of the model's bodies, and its tension is k·max(0, L − L0) from the
    positions — zero where slack — while the tether's is unknown (NaN); the tether is one chain from the
    chaser through its paid-out masses to the net's centre."""
    tr, frames = series
    model = build_model(default_scenario(), m0_kg=2.5, thrust_n=8.9)
    s = len(frames) // 2
    mesh = frames[s][1]
    lines = mesh.cells_dict["line"]
    part = mesh.cell_data["part"][0]
    threads = lines[part != PARTS["tether"]]
    assert np.array_equal(threads[:, 0], model.thread_i) and np.array_equal(threads[:, 1], model.thread_j)
    tether = lines[part == PARTS["tether"]]
    assert tether[0, 0] == model.chaser_index and tether[-1, 1] == model.topology.centre
    assert len(tether) == int(tr.tether_paid_out[s]) + 1 and np.array_equal(tether[1:, 0], tether[:-1, 1])

    pos = np.concatenate([tr.net_pos[s], tr.mu_pos[s], tr.chaser_pos[s][None]]).astype(float)
    length = np.linalg.norm(pos[model.thread_i] - pos[model.thread_j], axis=1)
    tension = mesh.cell_data["tension_n"][0]
    expected = model.thread_k * np.maximum(0.0, length - model.thread_l0)
    np.testing.assert_allclose(tension[part != PARTS["tether"]], expected, rtol=1e-12, atol=0)
    assert (expected == 0).any() and (expected > 0).any()  # both slack and taut threads at this instant
    assert np.isnan(tension[part == PARTS["tether"]]).all()
    assert set(np.unique(part)) == {PARTS["thread"], PARTS["corner_thread"], PARTS["tether"]}


def test_simulate_vtk_writes_the_series_and_refuses_a_folder_that_holds_files(tmp_path):
    code, out, err = run_cli(["simulate", "--json", "--vtk", str(tmp_path / "vtk"), "--record-interval", "5"])
    assert code == 0, err
    frames = read_paraview(json.loads(out)["vtk"])
    assert len(frames) >= 8 and frames[0][0] == 0.0
    before = sorted(p.name for p in (tmp_path / "vtk").iterdir())
    code, _, err = run_cli(["simulate", "--vtk", str(tmp_path / "vtk")])
    assert code == 2 and "--vtk" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in (tmp_path / "vtk").iterdir()) == before


def test_the_discretised_tether_is_drawn_through_its_paid_out_masses(tmp_path):
    sc = default_scenario().with_changes(tether={"mass_model": "discretised"})

    tr = simulate(sc, known_good_actions(), record=True, record_interval_s=2.0).trajectory
    assert tr.tether_paid_out[-1] > 10
    model = build_model(sc, m0_kg=2.5, thrust_n=8.9)
    for s, (_, mesh) in enumerate(read_paraview(write_paraview(tr, sc, tmp_path))):
        lines = mesh.cells[0].data
        tether = lines[mesh.cell_data["part"][0] == PARTS["tether"]]
        n = int(tr.tether_paid_out[s])
        first = model.chaser_index + 1
        # one chain: the chaser, the masses paid out (the last first), the net's centre node
        chain = [model.chaser_index, *range(first + n - 1, first - 1, -1), model.topology.centre]

        assert tether.tolist() == [list(e) for e in zip(chain[:-1], chain[1:])]
        assert np.array_equal(mesh.points[first:first + tr.tether_pos.shape[1]].astype(np.float32), tr.tether_pos[s])
