"""Closed-loop guidance: the sensor, the Kalman filter and the LQR against linear cases with known
answers, the design following the model, the guidance on the full model, campaigns and the CLI."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys

import control
import numpy as np
import pytest

from conftest import finish, kill_when, nominal_design, start
from ocnet import Scenario, simulate
from ocnet.errors import OcnetInputError
from ocnet.problems import guidance_nominal_plan
from ocnet.problems.targets import nominal_params, scenario_for
from ocnet.scenario import load_sensing
from ocnet.sensing import NoisySensor, Observation, PerfectSensor
from ocnet.solvers.control import design_controller
from ocnet.solvers.control.estimator import double_integrator, relative_navigation_filter
from ocnet.solvers.control.lqr import REGULATED, LQRGuidance, LQROptions
from ocnet.solvers.control.nominal import design_flight

OCNET = [sys.executable, "-m", "ocnet.cli"]


@functools.lru_cache(maxsize=None)
def _lqr() -> LQRGuidance:
    return LQRGuidance(nominal_design())


def _truth(t: float, k: float = 0.0) -> Observation:
    z3 = np.zeros(3)
    return Observation(time_s=t, target_position_m=np.array([9.0, 0.0, -50.0 + k]), target_velocity_m_s=z3,
                       target_attitude=np.array([1.0, 0.0, 0.0, 0.0]), target_rate_rad_s=z3,
                       mu_position_m=np.full((4, 3), k), mu_velocity_m_s=np.zeros((4, 3)), mu_mass_kg=np.full(4, 2.5),
                       net_com_m=np.full(3, k), net_com_velocity_m_s=z3, net_mass_kg=15.0)


# ---------------------------------------------------------------- sensing
def test_noisy_sensor_is_seeded_delayed_held_and_has_its_noise():
    sc = Scenario()
    s = sc.sensing
    a, b, c = NoisySensor(seed=[0, 1]), NoisySensor(seed=[0, 1]), NoisySensor(seed=[0, 2])
    for sensor in (a, b, c):
        sensor.reset(sc)
    ya = [a(_truth(0.1 * k, k)) for k in range(2000)]
    yb = [b(_truth(0.1 * k, k)) for k in range(2000)]
    yc = c(_truth(0.0))
    assert all(np.array_equal(p.mu_position_m, q.mu_position_m) for p, q in zip(ya, yb))  # same seed, same noise
    assert not np.array_equal(ya[0].mu_position_m, yc.mu_position_m)
    # latency 0.1 s = one call: the measurement at call k sees the truth of call k - 1, and says so
    assert ya[5].latency_s == pytest.approx(0.1)
    err = np.array([y.mu_position_m[0, 0] - (k - 1) for k, y in enumerate(ya) if k > 0])
    # 2000 draws: the sample std is within 5 % of sigma with probability > 0.999 (its std is sigma/sqrt(2n))
    assert np.std(err) == pytest.approx(s.mu_position_sigma_m, rel=0.05)
    assert abs(np.mean(err)) < 4 * s.mu_position_sigma_m / np.sqrt(len(err))
    assert np.all(np.isnan(ya[3].net_com_m))  # the net's centre of mass is not measured
    # a 5 Hz sensor called at 10 Hz repeats every other measurement, marked stale
    slow = NoisySensor(s.__class__(rate_hz=5.0), seed=0)
    slow.reset(sc)
    out = [slow(_truth(0.1 * k, k)) for k in range(4)]
    assert [o.fresh for o in out] == [True, False, True, False]
    assert np.array_equal(out[0].target_position_m, out[1].target_position_m)


def test_sensing_input_is_refused_by_field(tmp_path):
    with pytest.raises(OcnetInputError, match="sensing.mu_position_sigma_m"):
        Scenario().with_changes(sensing={"mu_position_sigma_m": -0.1})
    f = tmp_path / "s.toml"
    f.write_text("[sensing]\nlatency_s = 0.2\n")
    assert load_sensing(f).latency_s == 0.2 and load_sensing(f).rate_hz == 10.0
    f.write_text("[sensing]\nlatency = 0.2\n")
    with pytest.raises(OcnetInputError, match="sensing.latency"):
        load_sensing(f)
    # a scenario file without [sensing] still loads (the section is optional, with its defaults)
    text = Scenario().to_toml()
    g = tmp_path / "old.toml"
    g.write_text(text[: text.index("[sensing]")])
    assert Scenario.load(g).sensing == Scenario().sensing


# ---------------------------------------------------------------- estimator and design
def test_kalman_filter_converges_to_the_truth_on_a_noise_free_linear_case():
    h, M = 0.1, 15.0
    A_c = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 6))]])
    B_c = np.vstack([np.zeros((3, 3)), 4.0 / M * np.eye(3)])
    kf = relative_navigation_filter(h, A_c, B_c, accel_sigma_m_s2=0.05, position_sigma_m=0.2, velocity_sigma_m_s=0.2)
    L, _, _ = control.dlqe(kf.A, np.vstack([0.5 * h * h * np.eye(3), h * np.eye(3)]), np.eye(6),
                           np.eye(3) * 0.05 ** 2, np.diag([0.04] * 6))
    assert np.allclose(kf.predictor_gain, L) and np.allclose(kf.A @ kf.gain, L)
    x = np.array([3.0, -2.0, 30.0, 0.5, 0.0, -2.0])
    kf.reset(np.zeros(6))
    rng = np.random.default_rng(0)
    errors = []
    rho = max(abs(np.linalg.eigvals(kf.A - kf.predictor_gain)))  # the slowest estimator pole
    assert rho < 1.0
    for _ in range(3000):
        errors.append(np.max(np.abs(kf.update(x) - x)))  # a noise-free measurement of the state
        u = rng.normal(0.0, 2.0, 3)
        x = kf.A @ x + kf.B @ u
        kf.predict(u)
    assert errors[0] > 1.0 and errors[-1] < 1e-9
    assert errors[300] < errors[0] * 10 * rho ** 300  # it decays at the designed rate


def test_lqr_gains_come_from_python_control_on_the_linearised_model():
    design = nominal_design(tether="massless")
    lqr = LQRGuidance(design)
    A, B = lqr.continuous[0]
    M = design.path.mass_kg[0]
    # on the massless tether the reduced model's centre of mass is a double integrator with input gain
    # 4/M per newton per MU
    assert np.allclose(A, np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 6))]]), atol=1e-9)
    assert np.allclose(B[3:], 4.0 / M * np.eye(3), rtol=1e-6) and np.allclose(B[:3], 0.0, atol=1e-12)
    Ad, Bd = double_integrator(lqr.control_period_s, A, B)
    o = lqr.options
    Q = np.diag([o.position_scale_m ** -2] * 2 + [o.velocity_scale_m_s ** -2] * 3)
    K, _, _ = control.dlqr(Ad[np.ix_(REGULATED, REGULATED)], Bd[np.ix_(REGULATED, [0, 1, 2])], Q,
                           np.eye(3) * o.force_scale_n ** -2)
    assert np.allclose(lqr.gains[0], K)
    # a heavier net is another model: a smaller B and a larger velocity gain for the same weights (the
    # position gain of a double integrator's LQR hardly depends on B: sqrt(q/r) in continuous time)
    heavy = LQRGuidance(nominal_design(density=2 * 1390.0, tether="massless"))
    assert heavy.continuous[0][1][3, 0] < B[3, 0] * 0.8
    assert heavy.gains[0][0, 2] > lqr.gains[0][0, 2] * 1.1
    # the paper's tether (the default) pulls on the net's centre: the same plan linearises to another
    # model (the pull's dependence on the state in A), so the LQR's gains differ too
    paper = _lqr()
    assert np.abs(paper.continuous[0][0] - A).max() > 1e-3
    assert not np.allclose(paper.gains[0], lqr.gains[0], rtol=1e-3)


def test_bad_controller_options_are_refused_by_name():
    with pytest.raises(OcnetInputError, match="force_scale_n"):
        LQRGuidance(nominal_design(), LQROptions(force_scale_n=-1.0))
    fast = LQRGuidance(nominal_design(), LQROptions(control_rate_hz=2000.0))  # above the 1 kHz integrator
    with pytest.raises(OcnetInputError, match="control_period_s"):
        simulate(Scenario(), guidance_nominal_plan(), controller=fast)
    with pytest.raises(OcnetInputError, match="--control-rate"):
        design_controller("lqr", Scenario(), guidance_nominal_plan(), LQROptions(control_rate_hz=2000.0))
    with pytest.raises(OcnetInputError, match="--controller"):
        design_controller("nmpc", Scenario(), guidance_nominal_plan())


# ---------------------------------------------------------------- on the full model
def test_lqr_reproduces_the_nominal_plan_without_offsets_and_noise():
    """On the massless tether the reduced model's path is the full model's to centimetres, so the LQR
    tracking it spends what the open-loop plan spends. On the paper's tether (the default) the reduced
    model's coast runs 0.7 % long (its line's pull overestimated over the 4.8 s coast) and the LQR
    spends 9 % more correcting towards it (RESULTS.md); the nominal target is still captured. The burn
    is compared: the closing's own thrust (the wrap manoeuvre, default) is switched off here."""
    plan = guidance_nominal_plan()
    massless = Scenario().with_changes(tether={"mass_model": "massless"})
    open_loop = simulate(massless, plan)
    closed = simulate(massless, plan, controller=LQRGuidance(nominal_design(tether="massless"),
                                                             LQROptions(closing_assist_s=0.0)), sensor=PerfectSensor())
    assert open_loop.success and closed.success
    assert closed.fuel_per_mu_kg == pytest.approx(open_loop.fuel_per_mu_kg, rel=0.02)
    assert closed.controller == "LQRGuidance" and closed.controller_calls > 30
    paper = simulate(Scenario(), plan, controller=_lqr(), sensor=PerfectSensor())
    assert paper.success and paper.controller_calls > 30


def test_lqr_captures_an_offset_target_that_open_loop_misses():
    base = Scenario()
    p = nominal_params(base)
    # (+4, +3) m, the offset this test used before issue 15, now captures open loop too: the net closes
    # at its closest approach instead of burning on past the target; (−4, +4) m still misses
    p.update(x_offset_m=-4.0, y_offset_m=4.0)
    sc = scenario_for(base, p)
    plan = guidance_nominal_plan()
    miss = simulate(sc, plan)
    hit = simulate(sc, plan, controller=_lqr(), sensor=NoisySensor(seed=[0, 0, 0]))
    assert not miss.success and hit.success
    assert hit.final_mu_mass_kg > base.mu.dry_mass_kg and hit.fuel_per_mu_max_kg <= 0.070
    # the same noise seed flies the same mission
    again = simulate(sc, plan, controller=_lqr(), sensor=NoisySensor(seed=[0, 0, 0]))
    assert again.fuel_by_mu_kg == hit.fuel_by_mu_kg and again.cqi_settled == hit.cqi_settled


def test_a_plan_chosen_per_target_is_designed_against_the_target_measured_at_launch():
    """What a planner (a policy) sees at launch is the truth with the sensing's target noise, seeded;
    the controller's path is its plan flown against that target (shifted with it, and re-centred where
    the plan passes beside it), and the LQR so designed steers the net onto the real target."""
    from ocnet.problems.targets import NAMES
    from ocnet.solvers.closed_loop import measured_at_launch

    base = Scenario()
    p = nominal_params(base)
    assert measured_at_launch(p, None, [0, 0, 0, 1]) == p
    s = base.sensing
    draws = np.array([[measured_at_launch(p, s, [0, 0, i, 1])[n] - p[n] for n in NAMES] for i in range(2000)])
    sigma = np.array([s.target_position_sigma_m] * 3 + [np.radians(s.target_rate_sigma_deg_s)] * 2)
    # 2000 draws: the sample standard deviation within 6 % (4 of its standard errors), the mean within 4 of its own
    assert np.allclose(draws.std(axis=0) / sigma, 1.0, atol=0.06)
    assert np.all(np.abs(draws.mean(axis=0)) < 4 * sigma / np.sqrt(2000))
    assert measured_at_launch(p, s, [3, 0, 5, 1]) == measured_at_launch(p, s, [3, 0, 5, 1]) \
        != measured_at_launch(p, s, [3, 0, 5])
    plan = guidance_nominal_plan()
    nominal = nominal_design().path
    # a target believed 1 m farther along X, still within the closing distance of the plan's path: the
    # same flight, so the path relative to it is the nominal one 1 m back in X (until the closing instant)
    shifted = design_flight(base, plan, target={**p, "x_offset_m": 1.0}).path
    k = min(len(nominal.time_s), len(shifted.time_s)) - 1
    assert np.allclose(shifted.com_m[:k], nominal.com_m[:k] - [1.0, 0.0, 0.0], atol=1e-9)
    # believed (−4, +4) m off: the plan passes beside it, so the path is re-centred on where its centre
    # of mass does pass — the nominal path again, within the reduced model's few cm on the massless
    # tether (on the paper's, the line's drag bends the path: its point nearest that target lies 0.33 m
    # along X from the nominal closing point)
    p.update(x_offset_m=-4.0, y_offset_m=4.0)
    massless = base.with_changes(tether={"mass_model": "massless"})
    nominal_massless = design_flight(massless, plan).path
    beside = design_flight(massless, plan, target=p)
    k = min(len(nominal_massless.time_s), len(beside.path.time_s)) - 1
    assert np.abs(beside.path.com_m[: k] - nominal_massless.com_m[: k]).max() < 0.1
    assert np.allclose(beside.scenario.target.position_m[:2], base.target.position_m[:2], atol=0.1)

    with pytest.raises(OcnetInputError, match="never reaches the closing distance"):  # no believed target: refused
        design_flight(scenario_for(base, p), plan)
    lqr = design_controller("lqr", base, plan, target=p)
    hit = simulate(scenario_for(base, p), plan, controller=lqr, sensor=NoisySensor(seed=[0, 0, 0]))
    assert hit.success and np.hypot(*hit.com_offset_at_closing_m[:2]) < 2.5


# ---------------------------------------------------------------- campaigns and CLI
def test_closed_loop_campaign_resumes_after_a_kill_to_the_uninterrupted_result(tmp_path):
    args = ["evaluate", "--controller", "open-loop", "lqr", "--vary", "z,x,y", "--samples", "3", "--seed", "4",
            "--workers", "1", "--no-plot", "--json"]
    uninterrupted = start(OCNET + args + ["--out", str(tmp_path / "a")])  # on the other core meanwhile
    log = tmp_path / "b" / "evaluations.jsonl"
    kill_when(OCNET + args + ["--out", str(tmp_path / "b")],
              lambda: log.exists() and len(log.read_text().splitlines()) >= 2)
    done = finish(uninterrupted)
    assert done.returncode == 0, done.stderr
    whole = json.loads(done.stdout)
    n_before = len(log.read_text().splitlines())
    assert 1 <= n_before < 6
    resumed = json.loads(subprocess.run(OCNET + args + ["--out", str(tmp_path / "b"), "--resume"], capture_output=True,
                                        text=True, check=True).stdout)
    lines = [json.loads(s) for s in log.read_text().splitlines()]
    assert len(lines) == 6 and len({(r["controller"], r["key"]) for r in lines}) == 6
    for name in ("open-loop", "lqr"):
        a, b = whole["controllers"][name], resumed["controllers"][name]
        for key in ("successes", "mean_fuel_per_mu_kg", "max_fuel_per_mu_kg", "min_final_mu_mass_kg"):
            assert a[key] == b[key]


def test_study_cli_writes_the_map_and_refuses_bad_input(tmp_path):
    from ocnet.cli import common, study
    from ocnet.solvers.closed_loop import AXES
    from ocnet.solvers.control import CONTROLLERS

    assert study.AXES == tuple(AXES) and common.CONTROLLER_NAMES == CONTROLLERS  # the CLI's import-free copies
    out = tmp_path / "t"
    r = subprocess.run(OCNET + ["study", "tumbling", "--axes", "x", "--rates", "0", "5", "--samples", "1",
                                "--controller", "open-loop", "lqr", "--workers", "1", "--out", str(out), "--json"],
                       capture_output=True, text=True, check=True,
                       env={**os.environ, "OCNET_CACHE_DIR": str(tmp_path / "cache")})
    assert not (tmp_path / "cache").exists(), "the LQR's design used the disk cache nobody asked for"
    res = json.loads(r.stdout)

    assert set(res["map"]) == {"open-loop", "lqr"} and len(res["map"]["lqr"]["x"]) == 2
    assert (out / "tumbling_map.png").stat().st_size > 1000
    r = subprocess.run(OCNET + ["study", "sensing", "--scales", "0", "4", "--samples", "1", "--controller", "lqr",
                                "--workers", "1", "--out", str(tmp_path / "s"), "--json"],
                       capture_output=True, text=True, check=True)
    assert len(json.loads(r.stdout)["curve"]["lqr"]) == 2 and (tmp_path / "s" / "sensing_curve.png").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text("[sensing]\nmu_position_sigma_m = -0.02\n")
    for argv, field in ((["study", "tumbling", "--rates", "600"], "--rates"),
                        (["simulate", "--controller", "lqr", "--sensing", str(bad)], "sensing.mu_position_sigma_m"),
                        (["evaluate", "--controller", "lqr", "--control-rate", "2000"], "--control-rate"),
                        (["simulate", "--controller", "lqr", "--sensing", str(tmp_path / "missing.toml")], "--sensing"),
                        (["simulate", "--sensing", "none"], "--sensing"),
                        (["evaluate", "--controller", "lqr", "--vary", "w"], "--vary"),
                        (["evaluate", "--controller", "lqr", "--policy", "p.zip", "--scenario", str(bad)], "--policy"),
                        (["evaluate", "--controller", "lqr", "--policy", "p.zip", "--psi", "60", "80", "-80", "-60"],
                         "--policy")):
        r = subprocess.run(OCNET + argv + ["--out", str(tmp_path / "x")], capture_output=True, text=True)
        assert r.returncode == 2 and field in r.stderr and len(r.stderr.strip().splitlines()) == 1, (argv, r.stderr)
    r = subprocess.run(OCNET + ["simulate", "--controller", "nmpc"], capture_output=True, text=True)
    assert r.returncode == 2


def test_closing_assist_thrusts_after_the_closing_and_counts_its_fuel():
    plan = guidance_nominal_plan()
    plain = simulate(Scenario(), plan, controller=LQRGuidance(nominal_design(), LQROptions(closing_assist_s=0.0)),
                     sensor=PerfectSensor())
    helped = simulate(Scenario(), plan, controller=LQRGuidance(nominal_design(), LQROptions(
                          closing="centroid", closing_assist_s=2.0, assist_throttle=0.5)),
                      sensor=PerfectSensor())
    rate = Scenario().thrusters.reference_propellant_rate_kg_s  # kg/s at F = 8.9 N
    extra = np.array(helped.fuel_by_mu_kg) - np.array(plain.fuel_by_mu_kg)
    # the burn is the same up to the closing; then 2 s at no more than half thrust (fading near the centroid)
    assert helped.closing_time_s == plain.closing_time_s
    assert np.all(extra > 0.1 * 0.5 * rate * 2.0) and np.all(extra <= 0.5 * rate * 2.0 + 1e-12)
    assert helped.controller_calls == plain.controller_calls + 20
    with pytest.raises(OcnetInputError, match="closing_assist_s"):
        simulate(Scenario(), plan, controller=LQRGuidance(nominal_design(), LQROptions(closing_assist_s=30.0)))
