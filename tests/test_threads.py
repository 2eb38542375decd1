"""A single thread against the analytic spring-damper, and its tension-only law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet import Scenario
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


def _snap(integrator: str, dt: float, speed: float = 2.0):
    """A net-like assembly snapping on the locked tether: the light centre node (10.6 g) tied to the
    tether, four 3.7 kg 'MUs' behind it on stiff threads, all flying away from a 1600 kg chaser at
    ``speed`` with the tether just at its rest length (38 m). Returns (speed back, ω of the mode)."""
    from ocnet.model import layout as L
    from ocnet.sim.integrators import INTEGRATORS

    s_rest, winch_z, l_ct = 38.0, -0.75, 1.0
    n = 6  # centre node, 4 MUs, chaser
    mass = np.array([0.0106, 3.7, 3.7, 3.7, 3.7, 1600.0])
    pos = np.zeros((n, 3))
    pos[0, 2] = winch_z - s_rest
    pos[1:5, 2] = pos[0, 2] - l_ct
    vel = np.zeros((n, 3))
    vel[:5, 2] = -speed
    ti, tj = np.zeros(4, np.int64), np.arange(1, 5, dtype=np.int64)
    k_ct = 2.0e5
    l0, kk = np.full(4, l_ct), np.full(4, k_ct)
    cc = 2 * ZETA * np.sqrt(kk * mass[0] * mass[1] / (mass[0] + mass[1]))
    p = np.zeros(L.P_SIZE)
    p[L.P_DT], p[L.P_N_NET], p[L.P_CENTRE], p[L.P_CHASER] = dt, 1, 0, 5
    p[L.P_TETHER_EA] = 70e9 * math.pi * 0.002**2
    p[L.P_TETHER_ZETA] = ZETA
    p[L.P_WINCH_OFFSET_Z] = winch_z
    p[L.P_TARGET_MASS], p[L.P_TARGET_RADIUS], p[L.P_TARGET_HALF_LENGTH] = 1.0, 0.1, 0.1
    p[L.P_MAX_SPEED], p[L.P_THRUST], p[L.P_M0], p[L.P_M_DRY] = 1e3, 1.0, 3.7, 1.0
    p[L.P_CONTACT_OMEGA], p[L.P_SLIP_SPEED] = 2000.0, 0.01
    st = np.zeros(L.S_SIZE)
    st[L.S_PAYOUT] = s_rest
    ring = np.zeros(12, np.int64)
    locks = [np.zeros(12, np.int8), np.zeros(12), np.zeros(12), np.zeros(12), np.full(12, -1.0)]
    target = [np.array([1e3, 0.0, 0.0]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.ones(3)]
    m_fly = mass[:5].sum()
    omega = math.sqrt(p[L.P_TETHER_EA] / s_rest * (1 / m_fly + 1 / mass[5]))
    steps = int(round(2.0 * math.pi / omega / dt))  # one period: the snap and the way back
    INTEGRATORS[integrator](pos, vel, mass, np.zeros(n), np.zeros((n, 3)), ti, tj, l0, kk, cc, ring, *locks,
                            *target, np.zeros((4, 3)), np.zeros(4), st, p, steps, False, False, True, False)
    v_com = (mass[:5, None] * vel[:5]).sum(0) / m_fly
    return float(v_com[2] - vel[5, 2]), omega


def test_tether_damps_the_net_snap_at_its_own_ratio():
    """The locked tether's damping is sized for the mass it moves: the assembly comes back from the
    snap at the restitution of a tension-only spring-damper of ratio ζ = 0.106 on that mass (0.72;
    damping sized for the centre node alone gave ζ ≈ 0.003 and a restitution of 0.99). The fast
    integrator is checked at 0.1 ms: at its default 1 ms one Gauss–Seidel pass over a 10 g node between
    the tether and 15 kg of MUs (ω·h ≈ 9 for the node) does not converge and this snap gains energy
    (restitution 1.37; recorded in BENCHMARKS.md with the fidelity study)."""
    from test_contact import clipped_kelvin_voigt_impact

    speed = 2.0
    for integrator, dt in (("reference", 1e-4), ("fast", 1e-4)):
        v_back, omega = _snap(integrator, dt, speed)
        _, v_out = clipped_kelvin_voigt_impact(speed, omega, ZETA)
        restitution = v_back / speed
        assert restitution == pytest.approx(v_out / speed, abs=0.03), integrator
        # the damping ratio this restitution means (the same law inverted), the issue's ≥ 0.05
        zetas = np.linspace(0.001, 0.5, 500)
        e = np.array([clipped_kelvin_voigt_impact(speed, omega, z)[1] / speed for z in zetas])
        assert zetas[np.argmin(np.abs(e - restitution))] >= 0.05
