"""Contact of spheres with the capped cylinder: geometry, normal law, friction, penetration bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet.model import layout as K
from ocnet.sim import physics, reference

R_CYL, H = 1.95, 5.5


@pytest.mark.parametrize(
    "point, dist, normal",
    [
        ((3.0, 0.0, 0.0), 3.0 - R_CYL, (1, 0, 0)),  # beside the curved surface
        ((0.0, 0.0, -2.5), 2.5 - R_CYL, (0, 0, -1)),
        ((0.0, 6.5, 0.0), 1.0, (0, 1, 0)),  # beyond the +Y end cap
        ((0.0, -6.0, 1.0), 0.5, (0, -1, 0)),  # beyond the -Y end cap, inside the radius
        ((R_CYL + 0.3, H + 0.4, 0.0), 0.5, (0.6, 0.8, 0)),  # near a rim
        ((1.8, 0.0, 0.0), 1.8 - R_CYL, (1, 0, 0)),  # inside, nearest the curved face
        ((0.0, 5.4, 0.0), -0.1, (0, 1, 0)),  # inside, nearest the cap
    ],
)
def test_cylinder_distance(point, dist, normal):
    d, nx, ny, nz = physics.cylinder_distance(*point, R_CYL, H)
    assert d == pytest.approx(dist)
    assert np.allclose([nx, ny, nz], normal)


def _params(friction=0.3, omega=2000.0, zeta=0.5):
    p = np.zeros(K.P_SIZE)
    p[K.P_TARGET_RADIUS] = R_CYL
    p[K.P_TARGET_HALF_LENGTH] = H
    p[K.P_CONTACT_OMEGA] = omega
    p[K.P_CONTACT_ZETA] = zeta
    p[K.P_MU_FRICTION] = friction
    p[K.P_SLIP_SPEED] = 0.01
    p[K.P_TARGET_BOUND] = math.hypot(R_CYL, H)
    p[K.P_MAX_RADIUS] = 0.05
    return p


def _ball(pos, vel, p, t_end, push=(0.0, 0.0, 0.0), dt=1e-5, mass=0.01):
    """One sphere (r = 5 cm) against a fixed, unrotated cylinder; returns the history."""
    p = p.copy()
    p[K.P_DT] = dt  # the friction cap m·|v_t|/dt reads the step
    x = np.array([pos], float)
    v = np.array([vel], float)
    m = np.array([mass])
    r = np.array([0.05])
    f = np.zeros((1, 3))
    R = np.eye(3)
    zero = np.zeros(3)
    tf, tt = np.zeros(3), np.zeros(3)
    hist, deepest = [], 0.0
    for _ in range(int(round(t_end / dt))):
        f[:] = push
        tf[:] = 0.0
        tt[:] = 0.0
        deepest = max(deepest, reference.contact_forces(x, v, m, r, f, zero, zero, R, zero, p, tf, tt))
        v += dt * f / m
        x += dt * v
        hist.append((x[0].copy(), v[0].copy(), tf.copy(), f[0] - push))
    return hist, deepest


def clipped_kelvin_voigt_impact(speed: float, omega: float, zeta: float) -> tuple[float, float]:
    """(deepest penetration, rebound speed) of a body hitting f = m(ω² x + 2ζω ẋ), f ≥ 0, at ``speed``:
    x(t) = (v/ω_d) e^{−ζωt} sin(ω_d t) until the force reaches zero (the contact never pulls), at
    tan(ω_d t) = −2ζω ω_d / (ω² − 2ζ²ω²); the deepest point at ω_d t = arccos ζ."""
    a, b = zeta * omega, omega * math.sqrt(1.0 - zeta * zeta)
    amp = speed / b
    t_max = math.acos(zeta) / b
    t_sep = (math.pi - math.atan(2.0 * a * b / (omega * omega - 2.0 * a * a))) / b
    x_max = amp * math.exp(-a * t_max) * math.sin(b * t_max)
    v_out = amp * math.exp(-a * t_sep) * abs(b * math.cos(b * t_sep) - a * math.sin(b * t_sep))
    return x_max, v_out


SPEED, OMEGA, ZETA = 10.0, 2000.0, 0.5
X_MAX, V_OUT = clipped_kelvin_voigt_impact(SPEED, OMEGA, ZETA)  # 2.73 mm and 2.98 m/s (restitution 0.30)


def test_impact_penetration_and_rebound():
    """The reference's contact law against its analytic solution. The contact begins inside a step, so
    the error is of order v·dt over the compression: 4 % at dt = 1e-5 s, 1 % at 2.5e-6 s."""
    p = _params(friction=0.0)
    errors = []
    for dt in (1e-5, 2.5e-6):
        hist, deepest = _ball((0.0, 0.0, -(R_CYL + 0.06)), (0.0, 0.0, SPEED), p, 0.01, dt=dt)
        v_out = -hist[-1][1][2]
        errors.append(max(abs(deepest / X_MAX - 1.0), abs(v_out / V_OUT - 1.0)))
        assert errors[-1] < SPEED * dt / X_MAX
        # the reaction on the target is equal and opposite at every step
        for _, _, tf, fb in hist[::50]:
            assert np.allclose(tf, -fb)
    assert errors[1] < errors[0]
    assert X_MAX < 0.5 * 0.05, "penetration must stay well under the node radius"


def test_coulomb_friction_decelerates_sliding_at_mu_g():
    g, mu, m = 10.0, 0.3, 0.01
    p = _params(friction=mu)
    # resting on the curved top (z = -R is the face towards -Z), pressed on with m*g, sliding along the axis
    start = (0.0, 0.0, -(R_CYL + 0.05 - m * g / (m * 2000.0**2)))
    hist, _ = _ball(start, (0.0, 2.0, 0.0), p, 0.2, push=(0.0, 0.0, m * g), mass=m)
    vy = np.array([h[1][1] for h in hist])
    t = (np.arange(len(vy)) + 1) * 1e-5
    slope = np.polyfit(t[2000:], vy[2000:], 1)[0]
    assert slope == pytest.approx(-mu * g, rel=0.02)


def test_capture_penetration_is_bounded(capture):
    # deepest penetration of any node or MU over the whole mission, against the 5 cm node radius
    assert 0.0 < capture.max_penetration_m < 0.5 * 0.05


def _ball_xpbd(pos, vel, p, t_end, push=(0.0, 0.0, 0.0), h=1e-3, mass=0.01):
    """The same sphere on the fast integrator's contact projection (XPBD step of length h)."""
    from ocnet.sim.xpbd import project_contacts

    x = np.array([pos], float)
    v = np.array([vel], float)
    m = np.array([mass])
    w = 1.0 / m
    r = np.array([0.05])
    R = np.eye(3)
    zero = np.zeros(3)
    ti, ta = np.zeros(3), np.zeros(3)
    hist, deepest = [], 0.0
    for _ in range(int(round(t_end / h))):
        prev = x.copy()
        v += h * np.asarray(push) / mass
        x += h * v
        ti[:] = 0.0
        ta[:] = 0.0
        deepest = max(deepest, project_contacts(x, prev, m, w, r, zero, zero, R, zero, p, h, ti, ta))
        dv = (x - prev) / h - v
        v = (x - prev) / h
        hist.append((x[0].copy(), v[0].copy(), ti.copy(), m[0] * dv[0]))
    return hist, deepest


def test_fast_contact_converges_to_the_analytic_impact():
    """XPBD's compliant contact approaches the same analytic impact as its step shrinks (within 1 % at
    1 µs). At the default 1 ms (ω·h = 2) it is far from it: 0.3 mm deep and a restitution of 0.013
    against 2.7 mm and 0.30, a nearly inelastic contact (measured here, reported in BENCHMARKS.md)."""
    p = _params(friction=0.0)
    errors = []
    for h in (1e-4, 1e-5, 1e-6):
        hist, deepest = _ball_xpbd((0.0, 0.0, -(R_CYL + 0.06)), (0.0, 0.0, SPEED), p, 0.01, h=h)
        v_out = -hist[-1][1][2]
        errors.append(max(abs(deepest / X_MAX - 1.0), abs(v_out / V_OUT - 1.0)))
        for _, _, imp, dp in hist:  # the target gets the opposite impulse (to the round-off of dp = m·Δx/h)
            assert np.allclose(imp, -dp, rtol=0.0, atol=0.01 * 1e-15 * 2.0 / h)
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.01
    hist, deepest = _ball_xpbd((0.0, 0.0, -(R_CYL + 0.06)), (0.0, 0.0, SPEED), p, 0.05, h=1e-3)
    assert deepest < 0.5 * 0.05 and 0.0 < -hist[-1][1][2] < 0.05 * SPEED


def test_fast_contact_friction_decelerates_sliding_at_mu_g():
    g, mu, m = 10.0, 0.3, 0.01
    start = (0.0, 0.0, -(R_CYL + 0.05))
    hist, _ = _ball_xpbd(start, (0.0, 2.0, 0.0), _params(friction=mu), 0.4, push=(0.0, 0.0, m * g), mass=m)
    vy = np.array([h[1][1] for h in hist])
    t = (np.arange(len(vy)) + 1) * 1e-3
    slope = np.polyfit(t[50:], vy[50:], 1)[0]
    assert slope == pytest.approx(-mu * g, rel=0.03)


@pytest.mark.parametrize("g", [10.0, 4000.0])
def test_reference_friction_reaches_coulomb_without_chatter(g):
    """At the reference's own step (0.1 ms) and an impact-sized normal load (4 000 m/s², six times the
    2·v_slip/(μ·dt) ≈ 670 m/s² above which the uncapped viscous branch turns bang-bang), a sliding
    block decelerates at μ·g within 2 % and comes to rest without its velocity ever reversing."""
    mu, m, dt = 0.3, 0.01, 1e-4
    p = _params(friction=mu)
    start = (0.0, 0.0, -(R_CYL + 0.05 - g / 2000.0**2))
    v0 = 1.0 if g > 100 else 0.5
    t_stop = v0 / (mu * g)
    hist, _ = _ball(start, (0.0, v0, 0.0), p, 2.0 * t_stop + 0.02, push=(0.0, 0.0, m * g), dt=dt, mass=m)
    vy = np.array([h[1][1] for h in hist])
    assert vy.min() >= 0.0, "the tangential velocity reversed (friction chatter)"
    t = (np.arange(len(vy)) + 1) * dt
    sliding = (vy > 0.2 * v0) & (vy < 0.8 * v0)
    slope = np.polyfit(t[sliding], vy[sliding], 1)[0]
    assert slope == pytest.approx(-mu * g, rel=0.02)
    assert np.all(np.abs(vy[t > 1.5 * t_stop + 0.01]) < 1e-9), "the block must stay at rest once stopped"
