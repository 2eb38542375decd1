"""Scenario and Actions validation, TOML round trip, and refusals that name the field."""

from __future__ import annotations

import math

import pytest

from ocnet import Actions, OcnetInputError, Scenario
from ocnet.problems import DEFAULT_SCENARIO_PATH, default_scenario, known_good_actions


def test_default_file_matches_builtin_defaults():
    assert default_scenario() == Scenario()


def test_toml_round_trip(tmp_path):
    s = Scenario().with_changes(target={"z_offset_m": 2.5, "angular_velocity_rad_s": (0.0, 0.01, 0.0)},
                                closing={"force_n": 7.0})
    path = tmp_path / "s.toml"
    s.save(path)
    assert Scenario.load(path) == s


@pytest.mark.parametrize(
    "psi, theta, m0, thrust, field",
    [
        ((0, 0, 0, float("nan")), 40, 2.5, 8.9, "actions.psi_deg[3]"),
        ((0, 0, 0, 0), float("inf"), 2.5, 8.9, "actions.theta_deg"),
        ((0, 0, 0, 0), 190, 2.5, 8.9, "actions.theta_deg"),
        ((0, 0, 400, 0), 40, 2.5, 8.9, "actions.psi_deg[2]"),
        ((0, 0, 0, 0), 40, -1.0, 8.9, "actions.m0_kg"),
        ((0, 0, 0, 0), 40, 2.5, 0.0, "actions.thrust_n"),
        ((0, 0, 0), 40, 2.5, 8.9, "actions.psi_deg"),
    ],
)
def test_bad_actions_are_refused_by_field(psi, theta, m0, thrust, field):
    with pytest.raises(OcnetInputError) as exc:
        Actions(psi_deg=psi, theta_deg=theta, m0_kg=m0, thrust_n=thrust)
    assert exc.value.field == field
    assert "allowed" in str(exc.value) or "must be" in str(exc.value)


def test_m0_may_not_be_below_the_dry_mass():
    a = Actions(psi_deg=(0, 0, 0, 0), theta_deg=40, m0_kg=1.9)
    with pytest.raises(OcnetInputError, match=r"actions.m0_kg.*allowed \[2, 1000\] kg"):
        a.check_for(2.0)
    Actions(psi_deg=(0, 0, 0, 0), theta_deg=40, m0_kg=2.0).check_for(2.0)  # empty tanks: the box's edge


def test_out_of_range_and_impossible_scenarios():
    with pytest.raises(OcnetInputError, match=r"net.thread_radius_m: -0.001 is out of range; allowed \(0, 0.05\] m"):
        Scenario().with_changes(net={"thread_radius_m": -0.001})
    with pytest.raises(OcnetInputError, match="net.mesh_length_m: .*even integer"):
        Scenario().with_changes(net={"mesh_length_m": 0.7})
    with pytest.raises(OcnetInputError, match="net.stowed_side_length_m"):
        Scenario().with_changes(net={"stowed_side_length_m": 30.0})
    with pytest.raises(OcnetInputError, match=r"target.position_m\[2\]: must be finite"):
        Scenario().with_changes(target={"position_m": (0.0, 0.0, math.nan)})
    with pytest.raises(OcnetInputError, match="mission.reference_time_step_s"):
        Scenario().with_changes(mission={"reference_time_step_s": 1e-3})
    with pytest.raises(OcnetInputError, match="mission.integrator: 'rk4' is not allowed; allowed: fast, reference"):
        Scenario().with_changes(mission={"integrator": "rk4"})
    with pytest.raises(OcnetInputError, match="target.axis"):
        Scenario().with_changes(target={"axis": (0.0, 0.0, 0.0)})


def _broken(tmp_path, old: str, new: str):
    text = DEFAULT_SCENARIO_PATH.read_text().replace(old, new, 1)
    assert text != DEFAULT_SCENARIO_PATH.read_text()
    p = tmp_path / "broken.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("mass_kg = 9000.0", "", r"target.mass_kg: field missing"),
        ("mass_kg = 9000.0", "mass_kg = \"heavy\"", r"target.mass_kg: must be a number"),
        ("mass_kg = 9000.0", "mass_kg = 9000.0\nmas_kg = 1.0", r"target.mas_kg: unknown field"),
        ("[closing]", "[closing\n", r"scenario: .* is not valid TOML"),
        ("position_m = [", "position_m = [1.0, ", r"target.position_m: must be a list of 3 numbers"),
        ("mass_kg = 9000.0", "mass_kg = -5.0", r"target.mass_kg: -5 is out of range; allowed \(0, 1e\+07\] kg"),
    ],
)
def test_broken_scenario_files_are_refused_by_field(tmp_path, old, new, pattern):
    with pytest.raises(OcnetInputError, match=pattern):
        Scenario.load(_broken(tmp_path, old, new))


def test_missing_section_and_file(tmp_path):
    text = DEFAULT_SCENARIO_PATH.read_text()
    cut = text.index("[closing]")
    end = text.index("[capture_quality]")
    p = tmp_path / "s.toml"
    p.write_text(text[:cut] + text[end:])
    with pytest.raises(OcnetInputError, match="closing: section missing"):
        Scenario.load(p)
    with pytest.raises(OcnetInputError, match="scenario: cannot read"):
        Scenario.load(tmp_path / "nope.toml")


def test_known_good_actions_are_valid():
    a = known_good_actions()
    a.check_for(Scenario().mu.dry_mass_kg)
    assert len(a.psi_deg) == 4
