"""The winch once the closing starts: the paper's hard lock, or a brake that pays out above a set tension
(ocnet.scenario.WinchParams; the kernels' brake_slips/brake_release, the MuJoCo twin's _brake)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet import Scenario
from ocnet.errors import OcnetInputError
from ocnet.model import layout as L
from ocnet.model.system import build_model
from ocnet.problems import guidance_nominal_plan
from ocnet.controller import Command
from ocnet.sim import probes
from ocnet.sim.mission import simulate
from ocnet.sim.stepper import Stepper

BRAKE_N = 5.0


def braked(integrator: str = "fast", tension: float = BRAKE_N, **changes) -> Scenario:
    return Scenario().with_changes(winch={"mode": "brake", "brake_tension_n": tension},
                                   mission={"integrator": integrator}, **changes)


def closing_state(scenario: Scenario) -> Stepper:
    """A stepper at the closing trigger of the guidance nominal plan flown open loop on ``scenario``, its
    thrusters off (:func:`ocnet.sim.probes.closing_state`: the target moved aside, so the line alone
    stops the net)."""
    plan = guidance_nominal_plan()
    runner = Stepper.holding(scenario, plan, probes.closing_state(scenario, plan))
    runner.command(Command.coast())
    return runner


def paid_out(st: np.ndarray, seg: float) -> float:
    """The line paid out, from the drum's count of released masses and the winch's own rest length
    (independent of the paid-out length the brake adds to)."""
    return int(st[L.S_TETHER_N]) * seg + float(st[L.S_SPOOL])


@pytest.mark.parametrize("integrator", ["fast", "reference"])
def test_the_brake_dissipates_its_tension_times_the_line_it_paid_out(integrator):
    """Energy dissipated by the brake = its tension × the paid-out length, to round-off, where the
    length is counted from the drum's released masses and the winch's rest length; and it did slip
    (metres of line, on a mission whose net would snap back off a hard lock)."""
    sc = braked(integrator)
    runner = closing_state(sc)
    seg = float(runner.model.params[L.P_SEG_LEN])
    before = paid_out(runner.s.scalars, seg)
    steps = int(round(6.0 / runner.model.dt))
    runner.advance(steps, burning=False, closing=True, tether_locked=True, stop=False)
    st = runner.s.scalars
    length = paid_out(st, seg) - before
    assert length > 1.0  # the brake slipped
    assert int(st[L.S_TETHER_N]) > 0
    assert st[L.S_BRAKE_WORK] == pytest.approx(BRAKE_N * length, rel=1e-11)


@pytest.mark.parametrize("integrator, rel", [("reference", 1e-9), ("fast", 1e-4)])
def test_a_slipping_brake_pulls_the_chaser_with_exactly_its_tension(integrator, rel):
    """The chaser is moved by the line alone: in every step in which the brake slips, its momentum
    grows by tension × step along the line. The explicit reference applies the force itself (round-off
    of the velocities); XPBD's impulse comes back through positions ~50 m from the origin whose last
    bits are ~1e-14 m against a shift of ~3e-9 m per step (1e-4 relative)."""
    sc = braked(integrator)
    runner = closing_state(sc)
    m, h = runner.model, runner.model.dt
    ch = m.chaser_index
    slipped = 0
    for _ in range(int(round(0.2 / h))):
        before = runner.s.scalars[L.S_BRAKE_WORK]
        n_before = int(runner.s.scalars[L.S_TETHER_N])
        v0 = runner.s.vel[ch].copy()
        runner.advance(1, burning=False, closing=True, tether_locked=True, stop=False)
        s = runner.s
        if s.scalars[L.S_BRAKE_WORK] > before and int(s.scalars[L.S_TETHER_N]) == n_before:
            impulse = s.mass[ch] * (s.vel[ch] - v0)
            j = m.chaser_index + n_before if n_before else int(m.params[L.P_CENTRE])  # the winch's end
            line = s.pos[j] - (s.pos[ch] + np.array([0.0, 0.0, m.params[L.P_WINCH_OFFSET_Z]]))
            assert np.linalg.norm(impulse) == pytest.approx(BRAKE_N * h, rel=rel)
            assert float(impulse @ line) / (np.linalg.norm(impulse) * np.linalg.norm(line)) > 1.0 - 1e-6
            slipped += 1
    assert slipped > 10


def test_the_brake_on_the_massless_line_pays_out_its_rest_length():
    sc = braked("fast", tether={"mass_model": "massless"})
    runner = closing_state(sc)
    s0 = float(runner.s.scalars[L.S_PAYOUT])
    runner.advance(4000, burning=False, closing=True, tether_locked=True, stop=False)
    st = runner.s.scalars
    assert st[L.S_PAYOUT] - s0 > 1.0
    assert st[L.S_BRAKE_WORK] == pytest.approx(BRAKE_N * (st[L.S_PAYOUT] - s0), rel=1e-11)


def test_the_mission_reports_the_brake_and_a_hard_lock_pays_nothing_out():
    plan = guidance_nominal_plan()
    lock = simulate(Scenario(), plan)
    brake = simulate(braked(), plan)
    assert lock.brake_work_j == 0.0 and lock.brake_payout_m == 0.0
    assert brake.brake_payout_m > 1.0
    assert brake.brake_work_j == pytest.approx(BRAKE_N * brake.brake_payout_m, rel=1e-11)
    assert brake.tether_payout_m > lock.tether_payout_m + 1.0
    # the burn is the same mission: the winch acts only once the closing starts
    assert brake.burn_time_s == lock.burn_time_s and brake.fuel_per_mu_kg == lock.fuel_per_mu_kg


def test_a_brake_at_zero_tension_is_a_free_spool():
    """0 N: the line never pulls once the closing starts, so the chaser keeps the velocity it had."""
    sc = braked("fast", tension=0.0)
    runner = closing_state(sc)
    v0 = runner.s.vel[runner.model.chaser_index].copy()
    runner.advance(2000, burning=False, closing=True, tether_locked=True, stop=False)
    assert np.array_equal(runner.s.vel[runner.model.chaser_index], v0)
    assert runner.s.scalars[L.S_BRAKE_WORK] == 0.0  # no tension, no work, whatever was paid out


def test_mujoco_twin_brakes_by_the_same_rule():
    pytest.importorskip("mujoco")
    plan = guidance_nominal_plan()
    out = simulate(braked("mujoco"), plan)
    assert out.brake_payout_m > 1.0
    assert out.brake_work_j == pytest.approx(BRAKE_N * out.brake_payout_m, rel=1e-11)


def test_winch_options_are_checked_and_the_section_is_optional():
    with pytest.raises(OcnetInputError, match="winch.mode"):
        Scenario().with_changes(winch={"mode": "reel"})
    with pytest.raises(OcnetInputError, match="winch.brake_tension_n"):
        Scenario().with_changes(winch={"mode": "brake", "brake_tension_n": -1.0})
    d = Scenario().to_dict()
    d.pop("winch")
    assert Scenario.from_dict(d).winch.mode == "lock"  # a scenario file from before the section: the paper's lock
    # the shipped artefacts' recorded physics stays the default's; a brake is other physics
    assert Scenario().model_digest() == Scenario.from_dict(d).model_digest()
    assert braked().model_digest() != Scenario().model_digest()
    assert math.isinf(build_model(Scenario(), m0_kg=2.5, thrust_n=8.9).params[L.P_BRAKE_TENSION])


def test_the_shipped_capture_scenario_is_the_default_with_its_closing():
    """problems/scenarios/capture.toml differs from the default (the paper's) only in the closing that won:
    the braked winch and the drawstring's force."""
    from ocnet.problems import capture_scenario, default_scenario

    cap, default = capture_scenario().to_dict(), default_scenario().to_dict()
    differ = {(name, key) for name in cap for key in cap[name] if cap[name][key] != default[name][key]}
    assert differ == {("winch", "mode"), ("closing", "force_n")}
    assert cap["winch"] == {"mode": "brake", "brake_tension_n": 5.0} and cap["closing"]["force_n"] == 10.0
    assert default_scenario().winch.mode == "lock" and default_scenario() == Scenario()
