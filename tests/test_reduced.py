"""The reduced-order CasADi model: what its coarse-graining keeps, its physics, and its gap to the full model.

Its net is checked on the massless tether, where nothing outside the net and the thrust acts on it; the
pull of the paper's (default, discretised) tether and of the inertial one is checked on its own,
against the full model's burn (the last test of the tether group).
"""

from __future__ import annotations

import numpy as np
import pytest

from ocnet import Actions, simulate
from ocnet.errors import OcnetInputError
from ocnet.problems import default_scenario
from ocnet.solvers.reduced import ReducedModel, ReducedOptions, full_ignition_state


@pytest.fixture(scope="module")
def scenario():
    return default_scenario().with_changes(tether={"mass_model": "massless"})


@pytest.fixture(scope="module")
def model(scenario):
    return ReducedModel(scenario, (2.5, 2.5))


OLD_KNOWN_GOOD = Actions(psi_deg=(60, 80, -80, -60), theta_deg=45)
"""The known-good action of the massless tether, whose burn reaches the closing distance on it (the
figures below were measured with it)."""


def _momentum(rm: ReducedModel, x: np.ndarray, m_mu: float) -> np.ndarray:
    B = rm.n_bodies
    vel = x[3 * B:].reshape(B, 3)
    w = np.concatenate([rm.coarse_mass_kg, np.full(4, m_mu)])
    return (w[:, None] * vel).sum(axis=0)


def test_coarse_graining_keeps_mass_centre_of_mass_and_momentum_exactly(scenario, model):
    full, state = full_ignition_state(scenario, 2.5)
    n = full.n_net + 4
    m = state.mass[:n]
    com_full = (m[:, None] * state.pos[:n]).sum(0) / m.sum()
    p_full = (m[:, None] * state.vel[:n]).sum(0)
    x = model.state_vector(2.5)
    assert model.coarse_mass_kg.sum() == pytest.approx(m[: full.n_net].sum(), rel=1e-13)
    np.testing.assert_allclose(model.com(x, 0.0, 2.5, 8.9), com_full, atol=1e-10)
    np.testing.assert_allclose(_momentum(model, x, state.mass[full.mu_index[0]]), p_full, atol=1e-10)


def test_without_thrust_momentum_is_conserved_and_the_centre_of_mass_coasts(model):
    f = model.rhs()
    x = model.state_vector(2.5)
    u = model.control_vector(Actions(psi_deg=(0, 0, 0, 0), theta_deg=0, thrust_n=1e-300))
    m_mu = 2.5 + model.mu_extra_mass_kg
    p0, c0 = _momentum(model, x, m_mu), model.com(x, 0.0, 2.5, 0.0)
    h, n = 0.005, 400
    for k in range(n):  # RK4 with the internal forces only
        t = k * h
        k1 = np.asarray(f(x, t, u)).ravel()
        k2 = np.asarray(f(x + 0.5 * h * k1, t, u)).ravel()
        k3 = np.asarray(f(x + 0.5 * h * k2, t, u)).ravel()
        k4 = np.asarray(f(x + h * k3, t, u)).ravel()
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(_momentum(model, x, m_mu), p0, atol=1e-9 * max(1.0, np.abs(p0).max()))
    total = model.coarse_mass_kg.sum() + 4 * m_mu
    np.testing.assert_allclose(model.com(x, n * h, 2.5, 0.0), c0 + p0 / total * n * h, atol=1e-8)


def test_slack_threads_carry_no_force_and_thrust_points_where_the_actions_say(model):
    """All lumps pulled halfway to the centre: every thread slack, so only the MUs accelerate, by F d / m."""
    pos, vel = model.initial_state(2.5)
    centre = pos.mean(axis=0)
    x = np.concatenate([(centre + 0.5 * (pos - centre)).ravel(), np.zeros(vel.size)])
    a = Actions(psi_deg=(10, 100, 190, 280), theta_deg=30)
    acc = np.asarray(model.rhs()(x, 0.0, model.control_vector(a))).ravel()[x.size // 2:].reshape(-1, 3)
    assert np.abs(acc[: model.C]).max() < 1e-6
    m_mu = 2.5 + model.mu_extra_mass_kg
    np.testing.assert_allclose(acc[model.C:], 8.9 * a.thrust_directions() / m_mu, rtol=1e-9)


def _tension_of_first_thread(rm: ReducedModel, stretch_m: float) -> float:
    """Tension of coarse thread 0 stretched by ``stretch_m`` beyond its rest length (no damping)."""
    i, j = rm.pairs[0]
    l0 = rm.rest_lengths()[0]
    pos = np.zeros((rm.n_bodies, 3))  # all lumps at one point: every thread slack ...
    pos[j] = [l0 + stretch_m, 0.0, 0.0]  # ... but those from j; lump i feels only the thread (i, j)
    x = np.concatenate([pos.ravel(), np.zeros(pos.size)])
    u = rm.control_vector(Actions(psi_deg=(0, 0, 0, 0), theta_deg=0, thrust_n=1e-300))
    acc = np.asarray(rm.rhs()(x, 0.0, u)).ravel()[pos.size:].reshape(-1, 3)
    return float(acc[i, 0] * rm.coarse_mass_kg[i])


def test_a_taut_thread_pulls_with_its_stiffness_and_a_slack_one_not_at_all():
    """Stretched 0.5 m beyond rest: T = k (0.5 − ε/2) exactly (linear beyond the onset); at zero stretch
    and below, no pull at all (a softplus left k ε log 2 there). (rel 1e-6: the length is regularised by
    √(d² + 10⁻⁶ m²), 1.5e-7 m at these lengths.)"""
    rm = ReducedModel(default_scenario(), (2.5, 2.5), ReducedOptions(thread_damping_ratio=0.0))
    eps = rm.options.smoothing_m
    assert _tension_of_first_thread(rm, 0.5) == pytest.approx(rm.thread_stiffness_n_m * (0.5 - eps / 2), rel=1e-6)
    assert _tension_of_first_thread(rm, 0.5 * eps) == pytest.approx(rm.thread_stiffness_n_m * eps / 8, rel=1e-4)
    assert abs(_tension_of_first_thread(rm, 0.0)) < 1e-4  # the regularisation's 1.5e-7 m of stretch
    assert abs(_tension_of_first_thread(rm, -0.3)) < 1e-9


def test_coarse_thread_stiffness_scales_with_the_coarse_net_size():
    """A coarse thread of a 5 × 5 coarse net stands for half the full threads of a 3 × 3 one's: twice as
    stiff (and the same when the scaling is switched off)."""
    k3 = ReducedModel(default_scenario(), (2.5, 2.5)).thread_stiffness_n_m
    five = ReducedModel(default_scenario(), (2.5, 2.5), ReducedOptions(coarse_nodes_per_side=5, thread_damping_ratio=0.0))
    assert k3 == 50.0 and five.thread_stiffness_n_m == 100.0
    assert _tension_of_first_thread(five, 0.5) == pytest.approx(100.0 * (0.5 - five.options.smoothing_m / 2), rel=1e-6)
    flat = ReducedModel(default_scenario(), (2.5, 2.5), ReducedOptions(coarse_nodes_per_side=5, scale_stiffness=False))
    assert flat.thread_stiffness_n_m == 50.0


def test_reduced_flight_matches_the_full_model_on_the_approach(scenario, model):
    """The centre of mass is driven by the thrust sum alone in both models: burn time and the centre of mass
    at closing agree closely; the MUs (the coarse net's job) within a couple of metres."""
    a = OLD_KNOWN_GOOD
    full = simulate(scenario, a)
    red = model.simulate(a)
    assert red.closing_reached
    assert red.burn_time_s == pytest.approx(full.burn_time_s, abs=2e-3)
    com_full = np.asarray(full.com_offset_at_closing_m)
    np.testing.assert_allclose(red.com_at_closing_m - scenario.target.centre_m, com_full, atol=0.02)
    mu_err = np.linalg.norm(red.mu_at_closing_m - scenario.target.centre_m - np.asarray(full.mu_offset_at_closing_m), axis=1)
    assert mu_err.max() < 4.0


@pytest.mark.parametrize("mass_model", ["inertial", "discretised"])
def test_the_tethers_pull_keeps_the_burn_within_a_thousandth_of_the_full_models(mass_model):
    """With mass in the paid-out tether the full model's burn is 1.3–1.5 % longer (the line is pulled up
    to speed); the reduced model's pull on its centre cell keeps its burn time and fuel within 0.1 % of
    the full model's (measured 0.003 % inertial, 0.07 % discretised, the known-good action), where
    without the pull it would be 1.2–1.4 % short."""
    sc = default_scenario().with_changes(tether={"mass_model": mass_model})
    a = OLD_KNOWN_GOOD
    full = simulate(sc, a)
    red = ReducedModel(sc, (2.5, 2.5)).simulate(a)
    massless = simulate(default_scenario().with_changes(tether={"mass_model": "massless"}), a)
    assert full.burn_time_s > 1.01 * massless.burn_time_s  # the line's mass does lengthen the burn
    assert red.burn_time_s == pytest.approx(full.burn_time_s, rel=1e-3)
    assert red.fuel_per_mu_kg == pytest.approx(full.fuel_per_mu_kg, rel=1e-3)
    np.testing.assert_allclose(red.com_at_closing_m - sc.target.centre_m, full.com_offset_at_closing_m, atol=0.06)


def test_a_thrust_plan_flies_alike_in_both_models(scenario, model):

    """A schedule that switches direction and throttle twice (per MU): the reduced model flies it interval
    by interval, and burn time, per-MU fuel and the centre of mass at closing agree with the full model's
    flight of the same plan; the constant plan's own path gives the Actions' answer."""
    from ocnet import ThrustPlan

    plan = ThrustPlan(durations_s=(1.5, 1.5, 5.0),
                      psi_deg=((60, 80, -80, -60), (50, 70, -70, -50), (65, 85, -85, -65)),
                      theta_deg=((45, 45, 45, 45), (40, 50, 50, 40), (45, 45, 45, 45)),
                      throttle=((1, 1, 1, 1), (0.6, 1, 1, 0.6), (1, 0.8, 0.8, 1)))
    full = simulate(scenario, plan)
    red = model.simulate(plan)
    assert red.closing_reached and full.closing_triggered and red.burn_time_s > 3.5  # all three intervals flown
    assert red.burn_time_s == pytest.approx(full.burn_time_s, abs=2e-3)
    np.testing.assert_allclose(red.fuel_by_mu_kg, full.fuel_by_mu_kg, rtol=1e-3)
    assert red.fuel_by_mu_kg[0] < red.fuel_by_mu_kg[1]  # MU 1 throttled in interval 2, MU 2 in interval 3
    np.testing.assert_allclose(red.com_at_closing_m - scenario.target.centre_m, full.com_offset_at_closing_m, atol=0.02)
    a = OLD_KNOWN_GOOD
    as_plan, as_actions = model.simulate(a.to_plan()), model.simulate(a)
    assert as_plan.burn_time_s == pytest.approx(as_actions.burn_time_s, abs=1e-9)
    np.testing.assert_allclose(as_plan.closing_state, as_actions.closing_state, atol=1e-9)


def test_m0_interpolation_between_two_deployments_is_close_to_a_real_one(scenario):
    rm = ReducedModel(scenario, (2.0, 2.5))
    full, state = full_ignition_state(scenario, 2.25)
    truth = rm.reduce(full, state, 2.25)
    pos, vel = rm.initial_state(2.25)
    assert np.abs(pos - truth.pos).max() < 0.15  # m (the two end states differ by 3 m)
    assert np.abs(vel - truth.vel).max() < 0.1  # m/s


@pytest.mark.parametrize("bad", [{"coarse_nodes_per_side": 4}, {"thread_stiffness_n_m": float("nan")},
                                 {"smoothing_m": 0.0}])
def test_bad_options_are_refused_by_name(bad):
    with pytest.raises(OcnetInputError, match=next(iter(bad))):
        ReducedOptions(**bad).check()


def test_a_coarse_thread_is_the_damped_oscillator_its_options_say():
    """Linearise the reduced model's RHS about a taut coarse thread (CasADi's Jacobian) and read the
    relative motion's natural frequency and damping ratio with python-control: √(k/m_red) and ζ."""
    import casadi as ca
    import control

    zeta = 0.3
    rm = ReducedModel(default_scenario(), (2.5, 2.5), ReducedOptions(thread_damping_ratio=zeta))
    i, j = rm.pairs[0]
    l0 = rm.rest_lengths()[0]
    pos = np.zeros((rm.n_bodies, 3))
    pos[j] = [l0 + 0.5, 0.0, 0.0]  # taut along x; lump i's other threads are slack (j's are not)
    x0 = np.concatenate([pos.ravel(), np.zeros(pos.size)])
    u = rm.control_vector(Actions(psi_deg=(0, 0, 0, 0), theta_deg=0, thrust_n=1e-300))
    x = ca.SX.sym("x", rm.n_states)
    J = np.asarray(ca.Function("J", [x], [ca.jacobian(rm.rhs()(x, 0.0, u), x)])(x0))
    nb = rm.n_bodies
    acc = lambda b: 3 * nb + 3 * b  # noqa: E731  row of body b's x-acceleration
    posx = lambda b: 3 * b  # noqa: E731
    velx = lambda b: 3 * nb + 3 * b  # noqa: E731
    # relative coordinate r = x_j - x_i: move i alone (only the thread (i, j) feels it), r changes by -δ
    d_r = -(J[acc(j), posx(i)] - J[acc(i), posx(i)])
    d_v = -(J[acc(j), velx(i)] - J[acc(i), velx(i)])
    wn, z, _ = control.damp(control.ss([[0.0, 1.0], [d_r, d_v]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]]), doprint=False)
    mi, mj = rm.coarse_mass_kg[i], rm.coarse_mass_kg[j]
    assert z[0] == pytest.approx(zeta, rel=1e-4)
    assert wn[0] == pytest.approx(np.sqrt(rm.thread_stiffness_n_m * (mi + mj) / (mi * mj)), rel=1e-4)
