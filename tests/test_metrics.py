"""Convex hull, CQI formula, success rule and the paper's reward."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet.metrics import capture_quality, hull_volume_area, is_success, paper_reward, violations
from ocnet.scenario import Scenario

CQ = Scenario().cqi_references  # the paper's (125.3 m³, 159.9 m², 1.95 m) for its target


def test_hull_of_box():
    box = np.array([[x, y, z] for x in (0, 2) for y in (0, 3) for z in (0, 4)], float)
    inner = np.random.default_rng(0).uniform([0, 0, 0], [2, 3, 4], size=(200, 3))
    v, s = hull_volume_area(np.concatenate([box, inner]))
    assert v == pytest.approx(24.0)
    assert s == pytest.approx(2 * (6 + 8 + 12))


def test_hull_of_cylinder_converges_to_analytic():
    r, h = 1.95, 11.0
    u = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    ring = np.stack([r * np.cos(u), r * np.sin(u)], axis=1)
    pts = np.concatenate([np.c_[ring, np.full(len(u), z)] for z in (0.0, h)])
    v, s = hull_volume_area(pts)
    assert v == pytest.approx(math.pi * r * r * h, rel=1e-3)
    assert s == pytest.approx(2 * math.pi * r * h + 2 * math.pi * r * r, rel=1e-3)


def test_flat_cloud_has_zero_volume_and_double_area():
    g = np.array([[x, y, 5.0] for x in range(4) for y in range(3)], float)
    v, s = hull_volume_area(g)
    assert v == 0.0
    assert s == pytest.approx(2 * 3 * 2)


def test_cqi_formula():
    box = np.array([[x, y, z] for x in (0, 2) for y in (0, 3) for z in (0, 4)], float)
    q = capture_quality(box, np.array([1.0, 1.5, 2.0]), np.array([1.0, 1.5, 5.0]), CQ)
    expected = 0.1 * abs(24 - 125.3) / 125.3 + 0.1 * abs(52 - 159.9) / 159.9 + 0.8 * 3.0 / 1.95
    assert q.value == pytest.approx(expected)
    assert q.com_distance_m == pytest.approx(3.0)


@pytest.mark.parametrize(
    "cqi, nl, mf, diverged, ok",
    [
        (2.5, 8, 2.0, False, True),
        (2.51, 12, 2.4, False, False),
        (1.0, 7, 2.4, False, False),
        (1.0, 12, 1.999, False, False),
        (1.0, 12, 2.4, True, False),
        (float("nan"), 12, 2.4, False, False),
    ],
)
def test_success_rule(cqi, nl, mf, diverged, ok):
    assert is_success(cqi, nl, mf, Scenario(), diverged) is ok


def test_success_limits_are_the_scenarios():
    """Change a limit in the scenario and every reader of it follows: the verdict, the reasons, the
    case study's constraints and the reward's thresholds."""
    from ocnet.problems.cases import case_study

    strict = Scenario().with_changes(capture_quality={"max_settled_cqi": 1.0, "min_locked_pairs": 10},
                                     mu={"dry_mass_kg": 2.2})
    assert is_success(1.5, 12, 2.4, Scenario()) and not is_success(1.5, 12, 2.4, strict)
    assert violations(1.5, 9, 2.1, strict) == ["settled CQI 1.50 > 1", "N_L 9 < 10",
                                               "final MU mass 2.100 kg < dry mass 2.2 kg"]
    limits = {c.name: (c.sense, c.limit) for c in case_study(1, scenario=strict).constraints}
    assert limits == {"cqi": ("<=", 1.0), "locked_pairs": (">=", 10.0), "dry_mass": (">=", 2.2)}
    assert paper_reward(2.5, 0.0121, 5.0, 1.5, 12, 2.4, False, strict) == pytest.approx(
        2.5 - 1.2 * 0.0121 * 5.0 - math.log(0.5**2 + 1.0))
    assert paper_reward(2.5, 0.0121, 5.0, 1.5, 12, 2.4, False, Scenario()) == pytest.approx(2.5 - 1.2 * 0.0121 * 5.0)


def test_paper_reward_terms():
    # success: r_fuel + 10 only
    r = paper_reward(2.5, 0.0121, 6.0, 1.0, 12, 2.43, True, Scenario())
    assert r == pytest.approx(2.5 - 1.2 * 0.0121 * 6.0 + 10.0)
    # every penalty active
    r = paper_reward(2.05, 0.0121, 10.0, 4.5, 5, 1.9, False, Scenario())
    expected = 2.05 - 1.2 * 0.0121 * 10 - math.log(4 + 1) - math.log(9 + 1) - math.log(0.01 + 1)
    assert r == pytest.approx(expected)
