"""The closing phase in numbers (ocnet.diagnosis) and the enclosure beside the verdict (ocnet.metrics)."""

from __future__ import annotations

import numpy as np
import pytest

from ocnet import Scenario
from ocnet.diagnosis import CAUSES, cause, closing_diagnosis
from ocnet.metrics import enclosure
from ocnet.model.frames import quat_from_y_to

R, LENGTH = 1.95, 11.0
UPRIGHT = quat_from_y_to((0.0, 1.0, 0.0))


def box(lo, hi) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)


def test_enclosure_of_a_target_inside_outside_and_half_inside_a_hull():
    big = box((-3, -7, -3), (3, 7, 3))
    assert enclosure(big, np.zeros(3), UPRIGHT, R, LENGTH) == 1.0
    assert enclosure(big + 40.0, np.zeros(3), UPRIGHT, R, LENGTH) == 0.0
    # a hull holding the half y <= 0: the 10 cross-sections below the centre and the one on it (of 21)
    half = box((-3, -7, -3), (3, 0, 3))
    assert enclosure(half, np.zeros(3), UPRIGHT, R, LENGTH) == pytest.approx(11 / 21)
    # the same hull with the target's axis turned onto x: now the half x <= 0 is needed, and y <= 0 cuts
    # every cross-section through its middle (the centre and the rings' points at y <= 0)
    across = quat_from_y_to((1.0, 0.0, 0.0))
    turned = box((-7, -3, -3), (0, 3, 3))
    assert enclosure(turned, np.zeros(3), across, R, LENGTH) == pytest.approx(11 / 21)
    assert enclosure(np.zeros((5, 3)), np.zeros(3), UPRIGHT, R, LENGTH) == 0.0  # degenerate: nothing enclosed


def test_the_brake_turns_a_hard_lock_snap_back_into_a_capture(lqr_mission):
    """A held-out target the LQR loses with the paper's hard lock (seed 1, target 4 of the whole
    table): the net goes past the target's centre, snaps back off the locked line and leaves the
    target outside the closed net; with the brake at 5 N the same mission captures."""
    lock, lock_sc = lqr_mission(Scenario(), seed=1, index=4)
    d = closing_diagnosis(lock.trajectory, lock, lock_sc)
    assert not lock.success and cause(lock, d, lock_sc) == "snapped_back"
    assert d.max_depth_m > 0.0 > d.final_depth_m  # past the centre, then back out through the mouth
    assert d.snap_ratio > 0.2 and d.enclosed_fraction == 0.0 and d.final_com_offset_m > 10.0
    assert len(d.lock_depth_m) == lock.locked_pairs
    brake, brake_sc = lqr_mission(Scenario().with_changes(winch={"mode": "brake", "brake_tension_n": 5.0}),
                                  seed=1, index=4)
    b = closing_diagnosis(brake.trajectory, brake, brake_sc)
    assert brake.success and cause(brake, b, brake_sc) == "captured"
    assert b.snap_back_m_s < d.snap_back_m_s and b.final_com_offset_m < 5.0
    assert set(CAUSES) >= {cause(lock, d, lock_sc), cause(brake, b, brake_sc)}


@pytest.fixture(scope="module")
def lqr_mission():
    """Fly target ``index`` of the held-out whole-table draw ``seed`` under the LQR with default
    sensing, recorded, as ``ocnet evaluate --controller lqr --vary z,x,y,spin_x,spin_z --seed S`` does."""
    from ocnet.problems import guidance_nominal_plan
    from ocnet.problems.targets import HELD_OUT, TargetDistribution, parse_vary, scenario_for
    from ocnet.sensing import NoisySensor
    from ocnet.sim.mission import simulate
    from ocnet.solvers.control import design_controller

    def fly(base: Scenario, seed: int, index: int):
        targets = TargetDistribution(vary=parse_vary("z,x,y,spin_x,spin_z")).sample(50, seed, HELD_OUT, base)
        plan = guidance_nominal_plan()
        sc = scenario_for(base, targets[index])
        out = simulate(sc, plan, controller=design_controller("lqr", base, plan),
                       sensor=NoisySensor(base.sensing, [seed, 0, index]), record=True)
        return out, sc

    return fly
