"""The MUs through the closing (ocnet.solvers.control.closing): the wrap manoeuvre's geometry, its flight
on the full model with its fuel counted, and its options refused out of range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet import Scenario, simulate
from ocnet.errors import OcnetInputError
from ocnet.model.frames import quat_from_y_to
from ocnet.problems import guidance_nominal_plan
from ocnet.sensing import Observation
from ocnet.solvers.control import design_controller
from ocnet.solvers.control.closing import WrapManoeuvre, WrapOptions, support
from ocnet.solvers.control.lqr import LQROptions

R, LENGTH = 1.95, 11.0
Y = np.array([0.0, 1.0, 0.0])


def test_support_of_the_cylinder_along_its_axis_across_it_and_between():
    assert support(Y, Y, R, LENGTH) == pytest.approx(LENGTH / 2)
    assert support(Y, np.array([1.0, 0.0, 0.0]), R, LENGTH) == pytest.approx(R)
    u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    assert support(Y, u, R, LENGTH) == pytest.approx((LENGTH / 2 + R) / math.sqrt(2.0))


def observation(mu_pos, mu_vel=None, com_vel=(0.0, 0.0, -2.0)) -> Observation:
    mu_pos = np.asarray(mu_pos, float)
    return Observation(
        time_s=0.0, target_position_m=np.zeros(3), target_velocity_m_s=np.zeros(3),
        target_attitude=quat_from_y_to(Y), target_rate_rad_s=np.zeros(3), mu_position_m=mu_pos,
        mu_velocity_m_s=np.zeros((4, 3)) if mu_vel is None else np.asarray(mu_vel, float),
        mu_mass_kg=np.full(4, 2.0), net_com_m=mu_pos.mean(axis=0), net_com_velocity_m_s=np.asarray(com_vel, float),
        net_mass_kg=15.0)


def test_wrap_goes_round_the_silhouette_then_closes_behind_the_target():
    """Approach along −Z onto a target lying along Y: an MU in front of the target and inside its
    silhouette is sent outwards (away from the axis) and onwards; one past the far side is sent to the
    closing point on the approach axis behind it."""
    wrap = WrapManoeuvre(WrapOptions(margin_m=1.0))
    wrap.reset(Scenario(), thrust_n=8.9, period_s=0.1)
    mus = [[1.0, 0.0, 3.0],  # in front, 1 m off the axis: inside the 1.95 m silhouette (+1 m margin)
           [-6.0, 0.0, 3.0],  # in front, outside the silhouette
           [4.0, 0.0, -5.0],  # past the far side (beyond 1.95 + 1 m)
           [0.0, 8.0, -5.0]]
    cmd = wrap(observation(mus), throttle=1.0).vectors()
    assert cmd[0, 0] > 0.0 and cmd[0, 2] < 0.0  # outwards (+X) and onwards (−Z)
    assert cmd[1, 0] == pytest.approx(0.0, abs=1e-9) and cmd[1, 2] < 0.0  # already clear: straight on
    assert cmd[2, 0] < 0.0 and cmd[2, 2] > 0.0  # towards the closing point (0, 0, −2.95)
    assert cmd[3, 1] < 0.0
    assert np.all(np.linalg.norm(cmd, axis=1) <= 8.9 * (1 + 1e-12))
    slow = wrap(observation(mus), throttle=0.1).vectors()
    assert np.all(np.linalg.norm(slow, axis=1) <= 0.89 * (1 + 1e-12))


WRAP = LQROptions()  # the controllers' default: the wrap manoeuvre, 3 s at up to 0.1 F
assert (WRAP.closing, WRAP.closing_assist_s, WRAP.assist_throttle) == ("wrap", 3.0, 0.1)
BRAKED = Scenario().with_changes(winch={"mode": "brake", "brake_tension_n": 5.0})


def test_the_wrap_manoeuvre_captures_the_nominal_target_and_its_fuel_counts():
    """Perfect sensing, the nominal target, the braked winch: a capture, with the MUs thrusting after the
    trigger — more fuel than the same mission without them, at most 3 s × 0.1 F of propellant more, and
    no MU below its dry mass."""
    plan = guidance_nominal_plan()
    base = simulate(BRAKED, plan, controller=design_controller("lqr", BRAKED, plan, LQROptions(closing_assist_s=0.0)))
    wrapped = simulate(BRAKED, plan, controller=design_controller("lqr", BRAKED, plan, WRAP))
    assert wrapped.success
    extra = wrapped.fuel_per_mu_max_kg - base.fuel_per_mu_max_kg
    rate = BRAKED.thrusters.propellant_rate_kg_s(plan.thrust_n)
    assert 0.0 < extra <= 3.0 * 0.1 * rate * (1 + 1e-9)
    # the thrusters' time counts the closing's 3 s (burn_time_s: the thrusters on, whatever the throttle)
    assert wrapped.burn_time_s == pytest.approx(base.burn_time_s + 3.0, abs=1e-9)
    assert wrapped.final_mu_mass_kg >= BRAKED.mu.dry_mass_kg
    assert wrapped.controller_calls > base.controller_calls


def test_closing_options_are_checked():
    with pytest.raises(OcnetInputError, match="closing"):
        LQROptions(closing="spin").check()
    with pytest.raises(OcnetInputError, match="margin_m"):
        LQROptions(wrap=WrapOptions(margin_m=-1.0)).check()
    with pytest.raises(OcnetInputError, match="speed_m_s"):
        WrapOptions(speed_m_s=0.0).check()


def test_time_to_go_of_a_straight_approach():
    from ocnet.solvers.control.guidance import time_to_go_s

    r, v = np.array([0.0, 0.0, 12.5]), np.array([0.0, 0.0, -2.0])
    assert time_to_go_s(r, v, 2.5) == pytest.approx(5.0)
    assert time_to_go_s(r, -v, 2.5) == math.inf  # moving away
    assert time_to_go_s(np.array([1.0, 1.0, 0.0]), v, 2.5) == 0.0  # already inside


def test_the_time_to_go_trigger_starts_the_closing_early_on_the_filter_and_the_mus_then_fly_it():
    """With ``trigger = time_to_go`` the controller ends the burn itself, ``trigger_lead_s`` before the
    distance rule would (the approach is ~4 m/s: about 0.8 m short of 2.5 m at 0.2 s), and the closing's
    own thrust (the wrap) follows as after the distance rule."""
    plan = guidance_nominal_plan()
    sc = Scenario()
    at_distance = simulate(sc, plan, controller=design_controller("lqr", sc, plan, LQROptions(closing_assist_s=0.0)))
    early = simulate(sc, plan, controller=design_controller("lqr", sc, plan, LQROptions(
        trigger="time_to_go", trigger_lead_s=0.2, closing_assist_s=0.0)))
    wrapped = simulate(sc, plan, controller=design_controller("lqr", sc, plan, LQROptions(
        trigger="time_to_go", trigger_lead_s=0.2)))
    assert at_distance.burn_end == "closing_distance" and early.burn_end == "controller"
    assert 0.05 <= at_distance.closing_time_s - early.closing_time_s <= 0.35
    gap = np.linalg.norm(early.com_offset_at_closing_m)
    assert 2.5 < gap < 4.0
    assert wrapped.closing_time_s == early.closing_time_s and wrapped.fuel_per_mu_kg > early.fuel_per_mu_kg
    with pytest.raises(OcnetInputError, match="trigger"):
        LQROptions(trigger="range").check()
    with pytest.raises(OcnetInputError, match="trigger_lead_s"):
        LQROptions(trigger_lead_s=11.0).check()
    from ocnet.solvers.control.pid import PIDOptions

    with pytest.raises(OcnetInputError, match="trigger"):  # the PID has no filtered relative state
        design_controller("pid", sc, plan, PIDOptions(trigger="time_to_go"))


@pytest.mark.parametrize("argv, field", [
    (["simulate", "--trigger", "time_to_go"], "--trigger"),  # open loop measures nothing
    (["simulate", "--closing", "wrap"], "--closing"),
    (["evaluate", "--closing-time", "2", "--samples", "2"], "--closing-time"),
    (["simulate", "--controller", "lqr", "--closing-throttle", "1.5"], "assist_throttle"),
    (["simulate", "--controller", "lqr", "--closing-time", "-1"], "closing_assist_s"),
    (["simulate", "--controller", "lqr", "--trigger-lead", "20"], "trigger_lead_s"),
    (["simulate", "--winch", "brake", "--brake-tension", "-3"], "winch.brake_tension_n"),
    (["simulate", "--brake-tension", "3"], "--brake-tension"),  # the paper's lock has no brake
])
def test_closing_flags_out_of_place_or_range_are_refused_in_one_line(argv, field, tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "ocnet.cli", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2 and field in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_the_studies_fly_the_closing_flags_and_record_them(tmp_path):
    """``ocnet study tumbling --closing off`` flies the paper's closing and records the options in its
    run folder; a bad value is refused before anything is written."""
    import json
    import subprocess
    import sys

    out = tmp_path / "t"
    argv = [sys.executable, "-m", "ocnet.cli", "study", "tumbling", "--axes", "x", "--rates", "5", "--samples", "1",
            "--controller", "lqr", "--no-plot", "--no-progress", "--out", str(out)]
    r = subprocess.run([*argv, "--closing", "off"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    settings = json.loads((out / "manifest.json").read_text())["settings"]
    assert settings["options"]["lqr"]["closing_assist_s"] == 0.0
    bad = tmp_path / "bad"
    r = subprocess.run([*argv[:-1], str(bad), "--closing-throttle", "2"], capture_output=True, text=True)
    assert r.returncode == 2 and "assist_throttle" in r.stderr and not bad.exists()
