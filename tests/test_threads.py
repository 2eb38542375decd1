"""A single thread against the analytic spring-damper, and its tension-only law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet import Actions, Scenario
from ocnet.model.system import build_model
from ocnet.sim.reference import thread_forces

K = 2.0e5  # N/m
M = 0.01  # kg each end
ZETA = 0.106
MRED = M / 2
C = 2 * ZETA * math.sqrt(K * MRED)
L0 = 1.0


def _integrate(x0: float, v0: float, t_end: float, dt: float = 1e-7):
    """Two bodies on a line joined by one thread; returns (t, extension, force history)."""
    pos = np.array([[0.0, 0, 0], [L0 + x0, 0, 0]])
    vel = np.array([[0.0, 0, 0], [v0, 0, 0]])
    f = np.zeros((2, 3))
    ti, tj = np.array([0]), np.array([1])
    l0, kk, cc = np.array([L0]), np.array([K]), np.array([C])
    n = int(round(t_end / dt))
    ts, xs, fs = [], [], []
    for step in range(n):
        f[:] = 0.0
        thread_forces(pos, vel, f, ti, tj, l0, kk, cc)
        vel += dt * f / M
        pos += dt * vel
        if step % 20 == 0:
            ts.append((step + 1) * dt)
            xs.append(pos[1, 0] - pos[0, 0] - L0)
            fs.append(f[1, 0])
    return np.array(ts), np.array(xs), np.array(fs)


def test_thread_matches_damped_oscillator_while_taut():
    x0 = 1e-3
    w = math.sqrt(K / MRED)
    wd = w * math.sqrt(1 - ZETA**2)
    t, x, _ = _integrate(x0, 0.0, 0.9 * math.pi / wd)
    exact = x0 * np.exp(-ZETA * w * t) * (np.cos(wd * t) + ZETA / math.sqrt(1 - ZETA**2) * np.sin(wd * t))
    taut = exact > 0
    assert taut.sum() > 10
    assert np.max(np.abs(x[taut] - exact[taut])) < 2e-3 * x0


def test_thread_carries_no_compression():
    # start slack and closing: no force at all, so the bodies coast
    t, x, f = _integrate(-0.2, -1.0, 0.05)
    assert np.all(f == 0.0)
    assert np.allclose(np.diff(x) / np.diff(t), -1.0)
    # taut and released: once it goes slack the bodies separate at constant speed, no push back
    t, x, f = _integrate(1e-3, 0.0, 2.0 * math.pi / math.sqrt(K / MRED) * 2)
    slack = x < 0
    assert slack.any()
    assert np.all(f[slack] == 0.0)
    assert np.all(f <= 0.0)  # on body 1 the thread only ever pulls (towards body 0)
    v_rel = np.diff(x[slack]) / np.diff(t[slack])
    assert np.allclose(v_rel, v_rel[0])


def test_damping_from_ratio_and_reduced_mass():
    model = build_model(Scenario(), m0_kg=2.5, thrust_n=8.9)
    m = model.initial.mass
    mred = m[model.thread_i] * m[model.thread_j] / (m[model.thread_i] + m[model.thread_j])
    assert np.allclose(model.thread_c, 2 * 0.106 * np.sqrt(model.thread_k * mred))
    EA = 70e9 * math.pi * 0.0011**2
    assert np.allclose(model.thread_k[:1012], EA / 1.0)
    assert len(model.thread_k) == 1012 + 4


def test_tether_damps_the_net_snap_at_its_own_ratio():
    """The locked tether's damping is sized for the mass it moves: the assembly comes back from the
    snap at the restitution of a tension-only spring-damper of ratio ζ = 0.106 on that mass (0.72;
    damping sized for the centre node alone gave ζ ≈ 0.003 and a restitution of 0.99). The fast
    integrator is checked at 0.1 ms: at its default 1 ms one Gauss–Seidel pass over a 10 g node between
    the tether and 15 kg of MUs (ω·h ≈ 9 for the node) does not converge and this snap gains energy
    (restitution 1.37; recorded in BENCHMARKS.md with the fidelity study). The whole net's snap, with
    its mass spread over light nodes, does not: next test."""
    from test_contact import clipped_kelvin_voigt_impact

    from ocnet.sim.probes import tether_snap

    speed = 2.0
    for integrator, dt in (("reference", 1e-4), ("fast", 1e-4)):
        v_back, omega = tether_snap(integrator, dt, speed=speed, zeta=ZETA)
        _, v_out = clipped_kelvin_voigt_impact(speed, omega, ZETA)
        restitution = v_back / speed
        assert restitution == pytest.approx(v_out / speed, abs=0.03), integrator
        # the damping ratio this restitution means (the same law inverted), the issue's ≥ 0.05
        zetas = np.linspace(0.001, 0.5, 500)
        e = np.array([clipped_kelvin_voigt_impact(speed, omega, z)[1] / speed for z in zetas])
        assert zetas[np.argmin(np.abs(e - restitution))] >= 0.05


def test_the_whole_net_snaps_on_the_locked_tether_alike_on_both_integrators():
    """The snap that happens in a mission: the (massless tether's) known-good net locked on the
    massless tether at its closing
    (10 m/s away from the chaser, nothing to hit) comes back with less energy than it brought, and the
    fast integrator at its default 1 ms agrees with the reference from the same state (measured
    restitutions 0.775 and 0.767, 1 % apart; 2 ms gives 0.807, 0.04 off) and converges to it as its step
    shrinks (0.767 at 0.25 ms). Unlike the one-node probe above, the whole net does not gain energy at
    1 ms: its mass is spread over light nodes, not lumped behind one (BENCHMARKS.md)."""
    from ocnet.sim.probes import closing_snap, closing_state

    plan = Actions(psi_deg=(60, 80, -80, -60), theta_deg=45)
    sc = Scenario().with_changes(tether={"mass_model": "massless"})

    state = closing_state(sc, plan)
    ref = closing_snap(sc, plan, state, "reference", 1e-4)
    fast = closing_snap(sc, plan, state, "fast", 1e-3)
    fine = closing_snap(sc, plan, state, "fast", 2.5e-4)
    assert ref.speed_in == fast.speed_in == pytest.approx(10.0, abs=0.5)
    assert 0.5 < ref.restitution < 0.9 and 0.5 < fast.restitution < 0.9
    assert fast.restitution == pytest.approx(ref.restitution, abs=0.02)
    assert abs(fine.restitution - ref.restitution) < abs(fast.restitution - ref.restitution) / 2


@pytest.mark.parametrize("integrator", ["reference", "fast"])
def test_the_unlocked_winch_pays_out_against_the_lines_and_drums_inertia(integrator):
    """A body leaving on the unlocked winch drags the paid-out line (17.5 g/m) and the drum (0.1 kg) up
    to its own speed and takes the stored line up from rest: (M + ρ·s + m_w/2)·v = M·v₀, whose path
    (M + m_w/2)(s − s₀) + ρ(s² − s₀²)/2 = M·v₀·t it follows to first order in the step (measured: 6e-6
    at 1 ms, 6e-7 at 0.1 ms; 10 s, 19 m of payout, the speed 2.7 % below the massless line's v₀). On
    a light centre node tied by stiff threads to the rest of the assembly the pull stays internal: the
    assembly's and the payout's momenta add up to M·v₀ to the same order."""
    from ocnet.sim.probes import tether_payout

    M, v0, s0, T = 0.0106 + 4 * 3.7, 2.0, 1.0, 10.0
    rho, m_w = 1390 * math.pi * 0.002**2, 0.05
    b = M + m_w
    s_exact = (-b + math.sqrt(b * b + 2 * rho * (b * s0 + rho * s0**2 / 2 + M * v0 * T))) / rho
    v_exact = M * v0 / (M + m_w + rho * s_exact)
    errors = []
    for dt in (1e-3, 1e-4):
        p_fly, p_line, v, s = tether_payout(integrator, dt, rigid=True, duration=T)
        errors.append(abs(v / v_exact - 1))
        assert errors[-1] < 2e-5 and abs(s / s_exact - 1) < 2e-5, dt
        assert p_line == pytest.approx(p_fly * (rho * s + m_w) / M, rel=1e-9)  # they move together
    assert errors[1] < 0.2 * errors[0], "first order in the step"
    assert 1 - v_exact / v0 > 0.02
    p_fly, p_line, v, s = tether_payout(integrator, 1e-4, rigid=False, duration=T)
    assert p_fly + p_line == pytest.approx(M * v0, rel=1e-5) and p_line > 0.02 * M * v0
    p_fly, p_line, v, s = tether_payout(integrator, 1e-4, rigid=False, duration=T, massless=True)
    # (the explicit reference reads the massless payout at the start of its step: one step behind)
    assert p_line == 0.0 and v == pytest.approx(v0, rel=1e-9) and s == pytest.approx(s0 + v0 * T, abs=v0 * 1e-4 + 1e-9)
