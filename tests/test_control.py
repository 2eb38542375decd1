"""The control hook: open loop reproduces the missions recorded before it existed, thrust plans,
per-MU fuel and dry mass, controllers that end the burn, and refused commands."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import flight, small_scenario
from ocnet import Actions, Command, OcnetInputError, OpenLoop, PerfectSensor, Scenario, ThrustPlan, simulate
from ocnet.errors import ControllerError
from ocnet.problems import known_good_actions
from ocnet.sim.cache import DeploymentCache
from ocnet.solvers.portable import trajectory_digest

GOLDEN = {integrator: json.loads((Path(__file__).parent / "data" / name).read_text())
          for integrator, name in (("reference", "golden_missions.json"), ("fast", "golden_missions_fast.json"))}
KG = known_good_actions()


@pytest.mark.parametrize("integrator, name", [(i, n) for i in GOLDEN for n in GOLDEN[i]["missions"]])
def test_open_loop_reproduces_the_recorded_golden_missions(integrator, name):
    """Bit for bit: every outcome field and the recorded trajectory of five missions (a capture, a
    miss, Case 3's m₀ and F, an MU ending below its dry mass on the default, discretised tether; the
    massless tether's capture) on each integrator, as recorded by tests/data/record_golden_missions.py
    — the reference's before the control hook, and again whenever the physics changed on purpose (the
    fidelity changes of issue 15, the paper's tether as the default); the fast integrator's once its
    kernels were portable (the same bits on every x86-64 CPU)."""
    g = GOLDEN[integrator]["missions"][name]
    if name in ("capture", "miss"):
        out = flight(name, integrator)  # the suite's own fixtures, flown once
    else:
        sc = Scenario().with_changes(target=g["target"], tether=g.get("tether", {}), mission={"integrator": integrator})
        out = simulate(sc, Actions.from_dict(g["actions"]), record=True, record_interval_s=g["record_interval_s"])
    now = out.to_dict()
    assert {k: now[k] for k in g["outcome"]} == g["outcome"]
    assert trajectory_digest(out.trajectory) == g["trajectory_sha256"]


class Every:
    """OpenLoop called at a fixed period instead of once: the same command every time."""

    def __init__(self, period_s: float):
        self.inner = OpenLoop()
        self.period = period_s

    def reset(self, scenario, plan):
        self.inner.reset(scenario, plan)
        self.control_period_s = self.period

    def __call__(self, obs):
        return self.inner(obs)


@pytest.fixture(scope="module")
def cache():
    return DeploymentCache()


def test_one_interval_plan_and_a_10_hz_constant_controller_fly_the_actions_bit_for_bit(cache):
    sc = Scenario().with_changes(target={"z_offset_m": 1.5})
    simulate(sc, KG, deployment_cache=cache)  # every recording below starts at ignition
    base = simulate(sc, KG, record=True, deployment_cache=cache)
    plan = simulate(sc, KG.to_plan(), record=True, deployment_cache=cache)
    at_10hz = simulate(sc, KG, controller=Every(0.1), record=True, deployment_cache=cache)
    odd = simulate(sc, KG, controller=Every(0.037), deployment_cache=cache)  # chunks off the record grid
    assert base.success and base.controller_calls == 1
    for other in (plan, at_10hz, odd):
        assert {k: v for k, v in other.mission_dict().items() if k not in ("controller", "controller_calls")} == \
            {k: v for k, v in base.mission_dict().items() if k not in ("controller", "controller_calls")}
    for other in (plan, at_10hz):
        assert trajectory_digest(other.trajectory) == trajectory_digest(base.trajectory)
    # called at ignition and then every 0.1 s of the burn
    assert at_10hz.controller_calls == int(base.burn_time_s / 0.1) + 1


class Recording:
    """A sensor that keeps every observation it passes on."""

    def __init__(self):
        self.seen = []

    def reset(self, scenario):
        self.seen.clear()

    def __call__(self, truth):
        self.seen.append(truth)
        return truth


def test_a_plan_that_switches_mid_burn_conserves_momentum_against_its_impulse():
    """Far from the target, with the winch spooling freely and propellant flow negligible, the net's
    momentum changes between two control calls by exactly the held thrust times the interval; the
    plan switches direction and throttle twice, on the calls (gcd of its intervals)."""
    sc = small_scenario(target={"position_m": (0.0, 0.0, -500.0)}, thrusters={
        "reference_propellant_rate_kg_s": 1e-12, "ignition_time_s": 0.5, "closing_cap_s": 1.5},
        mission={"capture_duration_s": 0.1})
    plan = ThrustPlan(durations_s=(0.4, 0.6, 0.5), psi_deg=((45, 135, -135, -45), (0, 90, 180, 270), (10, 20, 30, 40)),
                      theta_deg=((30,) * 4, (80, 60, 40, 20), (170,) * 4),
                      throttle=((1, 1, 1, 1), (0.5, 1, 0, 0.25), (1, 0.2, 0.2, 1)))
    sensor = Recording()
    out = simulate(sc, plan, sensor=sensor)
    assert out.burn_end == "closing_cap" and out.burn_time_s == pytest.approx(1.5)
    times = [o.time_s for o in sensor.seen]
    assert times == pytest.approx([0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4])  # gcd(0.4, 0.6) = 0.2 s
    momentum = [o.net_mass_kg * o.net_com_velocity_m_s for o in sensor.seen]
    for k in range(len(times) - 1):
        j = plan.interval_at(times[k] + 1e-9)
        impulse = (plan.magnitudes_n(j)[:, None] * plan.directions(j)).sum(axis=0) * (times[k + 1] - times[k])
        assert np.linalg.norm(impulse) > 0.5
        np.testing.assert_allclose(momentum[k + 1] - momentum[k], impulse, rtol=1e-8, atol=1e-9)
    # fuel: each MU's thrust magnitude integrated (here the flow is 1e-12 kg/s at 8.9 N)
    throttle_time = np.array(plan.throttle) * np.array([0.4, 0.6, 0.5])[:, None]
    np.testing.assert_allclose(out.fuel_by_mu_kg, 1e-12 * throttle_time.sum(axis=0), rtol=1e-9)


def test_fuel_is_per_mu_and_the_dry_mass_rule_holds_for_every_mu(cache):
    """MU 1 at full thrust burns past its dry mass while the mean would not: not a capture."""
    plan = ThrustPlan(durations_s=(1.0,), psi_deg=(KG.psi_deg,), theta_deg=((KG.theta_deg,) * 4,),
                      throttle=((1.0, 0.5, 0.0, 0.25),), m0_kg=2.03)
    out = simulate(Scenario().with_changes(thrusters={"closing_cap_s": 3.0}), plan, deployment_cache=cache)
    assert out.burn_time_s == pytest.approx(3.0)
    f = out.fuel_by_mu_kg
    rate = Scenario().thrusters.propellant_rate_kg_s(8.9)
    assert f[0] == pytest.approx(rate * out.burn_time_s, rel=1e-12)
    assert f[1] == pytest.approx(0.5 * f[0], rel=1e-12) and f[2] == 0.0 and f[3] == pytest.approx(0.25 * f[0], rel=1e-12)
    assert out.fuel_per_mu_kg == pytest.approx(np.mean(f), rel=1e-12) and out.fuel_per_mu_max_kg == f[0]
    assert out.final_mu_mass_kg == pytest.approx(2.03 - f[0], rel=1e-12)
    assert 2.03 - out.fuel_per_mu_kg > 2.0 > out.final_mu_mass_kg  # the mean would have passed
    assert not out.success and "final MU mass" in out.failure


class CutAt:
    """Full thrust along the plan, then end the burn at ``t_end``."""

    def __init__(self, t_end: float):
        self.t_end = t_end
        self.control_period_s = 0.1
        self.resets = []

    def reset(self, scenario, plan):
        self.resets.append((scenario, plan))
        self.cmd = Command(plan.directions(0), plan.magnitudes_n(0))

    def __call__(self, obs):
        return Command(self.cmd.direction, self.cmd.magnitude_n, end_burn=obs.time_s >= self.t_end - 1e-9)


def test_a_controller_may_end_the_burn(cache):
    sc = Scenario()
    ctl = CutAt(2.0)
    out = simulate(sc, KG, controller=ctl, record=True, deployment_cache=cache)
    assert len(ctl.resets) == 1 and ctl.resets[0][0] is sc and ctl.resets[0][1] == KG.to_plan()
    assert out.burn_end == "controller" and not out.closing_triggered
    assert out.burn_time_s == pytest.approx(2.0, abs=1e-9) and out.closing_time_s == pytest.approx(17.0, abs=1e-9)
    assert out.fuel_per_mu_kg == pytest.approx(sc.thrusters.propellant_rate_kg_s(8.9) * 2.0, rel=1e-9)
    kinds = [e.kind for e in out.trajectory.events]
    assert "burn_ended" in kinds and "closing_distance" not in kinds
    assert out.controller == "CutAt" and out.controller_calls == 21
    # the thrust recorded during the burn is the plan's, zero after it
    tr = out.trajectory
    during = tr.mu_thrust_n[(tr.time_s > 15.05) & (tr.time_s < 16.95)]
    np.testing.assert_allclose(during[0], 8.9 * KG.thrust_directions(), rtol=1e-12)
    assert np.all(tr.mu_thrust_n[tr.time_s > 17.05] == 0.0)


def test_the_observation_is_the_truth_at_ignition(cache):
    from ocnet.sim.mission import ignition_state

    sensor = Recording()
    sc = Scenario().with_changes(target={"z_offset_m": -2.0})
    simulate(sc, KG, sensor=sensor, deployment_cache=cache)
    first = sensor.seen[0]
    assert first.time_s == 0.0 and len(sensor.seen) == 1  # OpenLoop: one call at ignition
    np.testing.assert_array_equal(first.target_position_m, (9.0, 0.0, -52.0))
    half_corner_thread = 1390 * np.pi * 0.0007**2 * 1.4142 / 2
    np.testing.assert_allclose(first.mu_mass_kg, 2.5 + half_corner_thread, rtol=1e-12)
    model, state = ignition_state(sc, KG.m0_kg, cache)  # the deployed state, independently
    n = model.n_net + 4
    m = state.mass[:n]
    np.testing.assert_allclose(first.net_com_m, (m[:, None] * state.pos[:n]).sum(0) / m.sum(), rtol=1e-12)
    np.testing.assert_allclose(first.net_mass_kg * first.net_com_velocity_m_s, (m[:, None] * state.vel[:n]).sum(0),
                               rtol=1e-12)
    np.testing.assert_array_equal(first.mu_position_m, state.pos[model.mu_index])
    assert first.net_com_velocity_m_s[2] < -1.0  # deploying along -Z
    assert isinstance(PerfectSensor()(first), type(first))


class Bad:
    def __init__(self, reply, period=None):
        self.reply = reply
        self.control_period_s = period

    def reset(self, scenario, plan):
        pass

    def __call__(self, obs):
        return self.reply


@pytest.mark.parametrize("reply, match", [
    (Command(np.tile([0.0, 0.0, -1.0], (4, 1)), np.full(4, 9.5)), "outside"),
    (Command(np.tile([0.0, 0.0, -2.0], (4, 1)), np.full(4, 1.0)), "unit vectors"),
    (Command(np.full((4, 3), np.nan), np.full(4, 1.0)), "non-finite"),
    (np.zeros((4, 3)), "not a Command"),
])
def test_commands_the_mus_cannot_fly_are_refused(cache, reply, match):
    with pytest.raises(ControllerError, match=match):
        simulate(Scenario(), KG, controller=Bad(reply), deployment_cache=cache)


def test_a_control_rate_above_the_integrators_is_refused(cache):
    with pytest.raises(OcnetInputError, match="controller.control_period_s") as exc:
        simulate(Scenario(), KG, controller=Bad(Command.coast(), period=1e-4), deployment_cache=cache)
    assert "1000 Hz" in str(exc.value)


def test_saturated_commands_and_bad_plans():
    c = Command.saturated(np.array([[30.0, 40.0, 0.0], [0, 0, 0], [0, 0, 1.0], [0, 0, -20.0]]), 8.9)
    assert c.magnitude_n.tolist() == [8.9, 0.0, 1.0, 8.9] and c.direction[0].tolist() == [0.6, 0.8, 0.0]
    np.testing.assert_allclose(c.vectors()[3], [0, 0, -8.9])
    for kwargs, field in (({"durations_s": ()}, "plan.durations_s"), ({"durations_s": (0.0,)}, "plan.durations_s[0]"),
                          ({"throttle": ((1, 1, 1, 1.5),)}, "plan.throttle[0][3]"),
                          ({"theta_deg": ((45, 45, 45, float("nan")),)}, "plan.theta_deg[0][3]"),
                          ({"psi_deg": ((1, 2, 3),)}, "plan.psi_deg[0]")):
        args = {"durations_s": (1.0,), "psi_deg": ((0, 0, 0, 0),), "theta_deg": ((45,) * 4,)} | kwargs
        with pytest.raises(OcnetInputError) as exc:
            ThrustPlan(**args)
        assert exc.value.field == field
    p = ThrustPlan.from_dict(KG.to_plan().to_dict())
    assert p == KG.to_plan() and np.array_equal(p.directions(0), KG.thrust_directions())
