"""Aiming a proven plan at a moved target with the reduced model (ocnet.solvers.aim)."""

from __future__ import annotations

import numpy as np
import pytest

from ocnet import simulate
from ocnet.errors import OcnetInputError
from ocnet.problems import known_good_actions, robust_case1_actions
from ocnet.problems.cases import case_study
from ocnet.solvers.aim import Aimer, AimOptions


@pytest.fixture(scope="module")
def aimer():
    return Aimer(case_study(1))


def _unit(aimer, actions):
    return aimer.case.normalise(aimer.case.from_actions(actions))


def test_at_the_nominal_target_the_plan_is_left_as_it_is(aimer):
    plan = robust_case1_actions()
    shot = aimer.aim(plan, aimer.nominal_m)
    assert shot.iterations == 0 and shot.residual_m == 0.0
    assert np.allclose(_unit(aimer, shot.actions), _unit(aimer, plan), atol=1e-12)


def test_small_moves_aim_linearly_and_the_full_model_follows(aimer):
    """Least-norm aiming of a smooth map: the change for 0.5 m across is half the change for 1 m (the
    map is near linear at this scale: measured 0.8 %, 10 % allows for its curvature; at 2 m the
    Gauss–Newton path already bends), and on the full model the aimed
    net's centre of mass arrives where the plan's arrives at the nominal target, relative to the
    moved target, while the un-aimed plan's arrives metres off. The plan is the known-good anchor: on
    the paper's tether the robust plan sits where the map bends within a metre (34 % at 1 m)."""
    plan = known_good_actions()

    u0 = _unit(aimer, plan)
    shots = {dx: aimer.aim(plan, aimer.nominal_m + np.array([dx, 0.0, 0.0])) for dx in (0.5, 1.0, 2.0)}
    for shot in shots.values():
        assert shot.residual_m <= aimer.options.tolerance_m
    d1, d2 = (_unit(aimer, shots[dx].actions) - u0 for dx in (0.5, 1.0))
    assert np.linalg.norm(d2 - 2.0 * d1) <= 0.1 * np.linalg.norm(d2)

    base = aimer.case.scenario
    moved = base.with_changes(target={"position_m": tuple(np.add(base.target.position_m, (2.0, 0.0, 0.0)))})
    nominal = np.array(simulate(base, plan).com_offset_at_closing_m)[:2]
    aimed = np.array(simulate(moved, shots[2.0].actions).com_offset_at_closing_m)[:2]
    unaimed = np.array(simulate(moved, plan).com_offset_at_closing_m)[:2]
    # the reduced model predicts the centre of mass at closing to ~1 cm (RESULTS.md, the IPOPT table:
    # 0.009-0.013 m), the aim stops within 2 cm of the plan's miss: 5 cm holds both (measured: 3 mm)
    assert np.linalg.norm(aimed - nominal) <= 0.05
    assert np.linalg.norm(unaimed - nominal) >= 1.0  # measured 1.43 m: the closing sphere is met elsewhere


@pytest.mark.parametrize("options,field", [(AimOptions(iterations=0), "iterations"),
                                           (AimOptions(tolerance_m=float("nan")), "tolerance_m"),
                                           (AimOptions(max_step=2.0), "max_step")])
def test_bad_options_are_refused_naming_the_field(options, field):
    with pytest.raises(OcnetInputError, match=field):
        options.check()


def test_a_non_finite_target_is_refused(aimer):
    with pytest.raises(OcnetInputError, match="target_m"):
        aimer.aim(robust_case1_actions(), (np.nan, 0.0, -50.0))
