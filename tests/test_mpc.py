"""Model-predictive guidance (``--controller mpc``): its QP against an independent forward simulation
and a known minimum-energy answer, its decisions changing with the model, its flight on the full model
and its refusals."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import nominal_design
from ocnet import Scenario, simulate
from ocnet.errors import OcnetInputError
from ocnet.problems import guidance_nominal_plan
from ocnet.problems.targets import nominal_params, scenario_for
from ocnet.sensing import NoisySensor, PerfectSensor
from ocnet.solvers.control import design_controller
from ocnet.solvers.control.lqr import LQRGuidance
from ocnet.solvers.control.mpc import MPCGuidance, MPCOptions, prediction_qp

OCNET = [sys.executable, "-m", "ocnet.cli"]
W = {"period_s": 0.1, "force": 2.0, "position": 2.0, "velocity": 1.0, "terminal_position": 0.25,
     "terminal_velocity": 0.25, "terminal_speed": 0.5}


def _cost(u: np.ndarray, d0: np.ndarray, tau: np.ndarray, b: np.ndarray, w: dict) -> float:
    """The program's cost by flying the double integrator block by block (independent of the QP)."""
    p, v, J = d0[:3].copy(), d0[3:].copy(), 0.0
    for j, (t, bj) in enumerate(zip(tau, b)):
        a = bj * u[j]
        p, v = p + v * t + 0.5 * a * t * t, v + a * t
        n = t / w["period_s"]
        J += n * np.sum(u[j] ** 2) / w["force"] ** 2
        if j < len(tau) - 1:
            J += n * (np.sum(p[:2] ** 2) / w["position"] ** 2 + np.sum(v ** 2) / w["velocity"] ** 2)
    return J + (np.sum(p[:2] ** 2) / w["terminal_position"] ** 2 + np.sum(v[:2] ** 2) / w["terminal_velocity"] ** 2
                + v[2] ** 2 / w["terminal_speed"] ** 2)


def test_the_qp_is_the_cost_of_flying_the_double_integrator():
    rng = np.random.default_rng(3)
    N = 5
    qp = prediction_qp(N, W)
    for _ in range(5):
        d0, tau, b = rng.normal(size=6), np.r_[0.1, rng.uniform(0.2, 2.0, N - 1)], rng.uniform(0.1, 0.3, N)
        H, g = (np.asarray(a, float) for a in qp(d0, tau, b))
        c0 = _cost(np.zeros((N, 3)), d0, tau, b, W)
        for _ in range(3):
            u = rng.normal(size=(N, 3))
            quad = 0.5 * u.ravel() @ H @ u.ravel() + g.ravel() @ u.ravel()
            assert c0 + quad == pytest.approx(_cost(u, d0, tau, b, W), rel=1e-10, abs=1e-10)


def test_with_terminal_weights_only_the_qp_finds_the_minimum_energy_transfer():
    """One axis, terminal weights dominant, two equal blocks: the known answer that brings position and
    velocity to zero at T is u₁ = −(3p + 4vτ)/(2bτ²)... solved here from the two linear conditions."""
    w = {**W, "position": 1e6, "velocity": 1e6, "force": 1e3, "terminal_position": 1e-4,
         "terminal_velocity": 1e-4, "terminal_speed": 1e-4}
    N, tau, b = 2, np.array([1.5, 1.5]), np.array([0.2, 0.2])
    d0 = np.array([1.0, -0.5, 0.0, 0.3, 0.2, -0.4])
    H, g = (np.asarray(a, float) for a in prediction_qp(N, w)(d0, tau, b))
    u = np.linalg.solve(H, -g.ravel()).reshape(N, 3)
    # the two-impulse answer per lateral axis: p0 + v0 T + b(u0 (τ²/2 + τ²) + u1 τ²/2) = 0, v0 + bτ(u0 + u1) = 0
    t = tau[0]
    M = b[0] * np.array([[1.5 * t * t, 0.5 * t * t], [t, t]])
    for axis in (0, 1):
        known = np.linalg.solve(M, -np.array([d0[axis] + d0[3 + axis] * 2 * t, d0[3 + axis]]))
        np.testing.assert_allclose(u[:, axis], known, rtol=1e-5)
    assert u[:, 2].sum() * b[0] * t == pytest.approx(-d0[5], rel=1e-5)  # Z: only its speed is regulated


def _fly_blocks(u: np.ndarray, tau: np.ndarray, b: np.ndarray, d0: np.ndarray) -> np.ndarray:
    p, v = d0[:3].copy(), d0[3:].copy()
    for uj, t, bj in zip(u, tau, b):
        p, v = p + v * t + 0.5 * bj * uj * t * t, v + bj * uj * t
    return np.concatenate([p[:2], v])


def test_its_decision_is_right_for_its_own_model_and_wrong_for_another():
    """Heavier MUs (m0 4 kg, not 2.5): with the terminal weights dominant each design's plan brings the
    centre of mass onto the path at arrival in its *own* model's double integrator (input gain 4/M(t)
    from its nominal burn), and misses in the other's — the decisions follow the model."""
    strict = MPCOptions(terminal_position_scale_m=1e-3, terminal_velocity_scale_m_s=1e-3,
                        terminal_speed_scale_m_s=1e-3, position_scale_m=100.0, velocity_scale_m_s=100.0,
                        force_scale_n=100.0, max_correction_fraction=2.0)
    dev = np.array([0.6, -0.4, 0.0, 0.05, 0.0, 0.1])
    plans = {}
    for key, design in (("light", nominal_design()), ("heavy", nominal_design(m0=4.0))):
        c = MPCGuidance(design, strict)
        c.reset(Scenario(), c.plan)
        c.plan_correction(dev, 1.0)
        tau = c.last_blocks_s
        b = 4.0 / np.interp(1.0 + np.cumsum(tau) - 0.5 * tau, c.path.time_s, c.path.mass_kg)
        plans[key] = (c.last_plan, tau, b)
    for own, other in (("light", "heavy"), ("heavy", "light")):
        u, tau, b = plans[own]
        assert np.max(np.abs(_fly_blocks(u, tau, b, dev))) < 2e-3
        assert np.max(np.abs(_fly_blocks(u, tau, plans[other][2], dev))) > 2e-2


def test_mpc_reproduces_the_nominal_plan_without_offsets_and_noise():
    """On the massless tether (where the reduced model's path is the full model's to centimetres) the
    MPC spends what the plan spends in the burn, within 2 % (the closing's own thrust switched off)."""
    plan = guidance_nominal_plan()
    massless = Scenario().with_changes(tether={"mass_model": "massless"})
    open_loop = simulate(massless, plan)
    mpc = MPCGuidance(nominal_design(tether="massless"), MPCOptions(closing_assist_s=0.0))
    closed = simulate(massless, plan, controller=mpc, sensor=PerfectSensor())
    assert open_loop.success and closed.success
    assert closed.fuel_per_mu_kg == pytest.approx(open_loop.fuel_per_mu_kg, rel=0.02)
    assert closed.controller == "MPCGuidance" and mpc.solve_status == {"success": closed.controller_calls}


def test_mpc_captures_an_offset_target_that_open_loop_misses_and_is_seeded():
    base = Scenario()
    sc = scenario_for(base, {**nominal_params(base), "x_offset_m": -4.0, "y_offset_m": 4.0})
    plan = guidance_nominal_plan()
    mpc = design_controller("mpc", base, plan)
    hit = simulate(sc, plan, controller=mpc, sensor=NoisySensor(seed=[0, 0, 0]))
    assert not simulate(sc, plan).success and hit.success
    assert hit.final_mu_mass_kg > base.mu.dry_mass_kg
    again = simulate(sc, plan, controller=mpc, sensor=NoisySensor(seed=[0, 0, 0]))
    assert again.fuel_by_mu_kg == hit.fuel_by_mu_kg and again.cqi_settled == hit.cqi_settled
    # not the LQR's mission: another controller, other commands
    lqr = simulate(sc, plan, controller=LQRGuidance(nominal_design()), sensor=NoisySensor(seed=[0, 0, 0]))
    assert lqr.fuel_by_mu_kg != hit.fuel_by_mu_kg


@pytest.mark.parametrize("solver, status", [("osqp", "solved"), ("qpoases", "Successful return.")])
def test_every_qp_solver_gives_the_same_correction(solver, status):
    """Each plugin solves (its own return status and CasADi class, not the default qrqp's) to the
    default's plan, and that plan is the QP's minimiser under a limit that binds on some decisions and
    not on others (its optimality conditions, from H and g), a correction well away from zero."""
    dev = np.array([0.8, 0.3, 0.0, -0.2, 0.1, 0.3])
    options = MPCOptions(max_correction_fraction=0.03)
    ref = MPCGuidance(nominal_design(), options)
    other = MPCGuidance(nominal_design(), dataclasses.replace(options, solver=solver))
    for c in (ref, other):
        c.reset(Scenario(), c.plan)
    u, u_ref = other.plan_correction(dev, 2.5), ref.plan_correction(dev, 2.5)
    assert other.solve_status == {status: 1} and ref.solve_status == {"success": 1}
    assert other._solver.class_name().lower().startswith(solver) and ref._solver.class_name() == "Qrqp"
    np.testing.assert_allclose(other.last_plan, ref.last_plan, atol=1e-5)
    np.testing.assert_allclose(u, u_ref, atol=1e-5)
    # the minimiser of ½uᵀHu + gᵀu on |u| ≤ bound: zero gradient inside, pushing outwards on the bound
    tau, bound = other.last_blocks_s, 0.03 * other.thrust_n
    b = 4.0 / np.interp(2.5 + np.cumsum(tau) - 0.5 * tau, other.path.time_s, other.path.mass_kg)
    H, g = (np.asarray(a, float) for a in other._qp(dev, tau, b))
    x = other.last_plan.ravel()
    grad = H @ x + g.ravel()
    on = np.isclose(np.abs(x), bound, rtol=1e-6)
    assert 3 <= on.sum() <= len(x) - 3 and np.linalg.norm(u) > 0.3
    assert np.max(np.abs(grad[~on])) < 1e-5 * np.max(np.abs(g)) and np.all(grad[on] * np.sign(x[on]) < 0)


def test_bad_mpc_settings_are_refused_by_name():
    for field, value in (("horizon_blocks", 0), ("terminal_position_scale_m", 0.0), ("max_correction_fraction", 3.0),
                         ("solver", "ipopt")):
        with pytest.raises(OcnetInputError, match=f"^{field}: ") as refused:
            MPCOptions(**{field: value}).check()
        assert refused.value.field == field
    r = subprocess.run([*OCNET, "simulate", "--controller", "nmpc"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    # refused by argparse's type or by the name check after it: either way naming --controller
    assert re.match(r"ocnet simulate: error: (argument )?--controller: 'nmpc' is not a controller; "
                    r"allowed open-loop, pid, lqr, mpc or policy:PATH", r.stderr), r.stderr


def test_simulate_flies_mpc_from_the_command_line():
    r = subprocess.run([*OCNET, "simulate", "--controller", "mpc", "--z-offset", "3", "--json"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode in (0, 1), r.stderr
    out = json.loads(r.stdout)
    assert out["controller"] == "MPCGuidance" and out["controller_calls"] > 30
