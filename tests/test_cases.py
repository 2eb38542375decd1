"""The case studies: variables, bounds presets, maps, objective and constraints."""

from __future__ import annotations

import numpy as np
import pytest

from ocnet import OcnetInputError
from ocnet.problems import known_good_actions
from ocnet.problems.cases import BOUNDS, PAPER_OPTIMA, case_study, paper_to_ocnet_psi


def test_variables_and_fixed_parts():
    c1, c2, c3 = (case_study(n) for n in (1, 2, 3))
    assert c1.names == ["psi1_deg", "psi2_deg", "psi3_deg", "psi4_deg", "theta_deg"]
    assert c2.names == c1.names + ["m0_kg"] and c3.names == c2.names + ["thrust_n"]
    a = c1.to_actions([60, 80, -80, -60, 45])
    assert (a.m0_kg, a.thrust_n) == (2.5, 8.9)
    a3 = c3.to_actions([60, 80, -80, -60, 45, 2.1, 5.5])
    assert (a3.m0_kg, a3.thrust_n) == (2.1, 5.5)
    assert np.allclose(c3.from_actions(a3), [60, 80, -80, -60, 45, 2.1, 5.5])


def test_unit_box_maps_round_trip_and_clip():
    c = case_study(3)
    x = np.array([50, 60, -70, -40, 40, 2.3, 7.0])
    assert np.allclose(c.denormalise(c.normalise(x)), x)
    assert np.allclose(c.denormalise(np.zeros(7)), c.lower) and np.allclose(c.denormalise(np.ones(7)), c.upper)
    assert np.allclose(c.denormalise(np.full(7, 2.0)), c.upper)  # outside the box: clipped


def test_bounds_presets():
    """``paper`` is the paper's box under the mirrored reading, (ψ₂, ψ₁, −ψ₃, −ψ₄) of its numbers; it holds
    the paper's own three optima and sits inside ``default``; ``paper-literal`` is the numbers as printed."""
    paper = case_study(3, "paper")
    assert paper.lower.tolist() == [35, 70, -90, -55, 35, 2.0, 5.0]
    assert paper.upper.tolist() == [55, 90, -70, -35, 55, 2.5, 12.0]
    literal = case_study(3, "paper-literal")
    assert literal.lower.tolist() == [70, 35, 70, 35, 35, 2.0, 5.0]
    assert literal.upper.tolist() == [90, 55, 90, 55, 55, 2.5, 12.0]
    for n, a in PAPER_OPTIMA.items():
        assert case_study(n, "paper").contains(case_study(n, "paper").from_actions(a))
        assert not case_study(n, "paper-literal").contains(case_study(n, "paper-literal").from_actions(a))
    assert PAPER_OPTIMA[1].psi_deg == (40.8, 84.7, -86.0, -43.2)
    assert paper_to_ocnet_psi((1, 2, 3, 4)) == (2, 1, -3, -4)
    default = case_study(3)
    assert np.all(default.lower <= paper.lower) and np.all(default.upper >= paper.upper)
    assert default.contains(case_study(1).from_actions(known_good_actions()).tolist() + [2.5, 8.9])
    assert set(BOUNDS) == {"paper", "paper-literal", "default"}
    with pytest.raises(OcnetInputError, match="--case"):
        case_study(4)
    with pytest.raises(OcnetInputError, match="--bounds"):
        case_study(1, "wide")


def test_constraints_and_margin_agree_with_the_success_rule(capture, miss):
    c = case_study(1)
    for out in (capture, miss):
        g = c.violations(out)
        assert c.is_feasible(out) == out.success
        assert (c.margin(out) <= 0) == out.success
        assert g["dry_mass"] == pytest.approx(2.0 - out.final_mu_mass_kg)
        assert g["locked_pairs"] == 8 - out.locked_pairs
        assert c.objective_value(c.quantities(out)) == out.fuel_per_mu_kg
    assert c.margin(miss) > 1.0  # a miss is far from feasible
