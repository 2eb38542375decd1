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


def test_impact_penetration_and_rebound():
    speed = 10.0
    p = _params(friction=0.0)
    hist, deepest = _ball((0.0, 0.0, -(R_CYL + 0.06)), (0.0, 0.0, speed), p, 0.01)
    w, z = 2000.0, 0.5
    # linear spring-dashpot: peak compression below v/w, rebound with restitution near exp(-z pi / sqrt(1-z^2))
    assert 0.3 * speed / w < deepest < speed / w
    assert deepest < 0.5 * 0.05, "penetration must stay well under the node radius"
    v_out = -hist[-1][1][2]
    e_linear = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    assert 0.5 * e_linear < v_out / speed < 2.0 * e_linear
    # the reaction on the target is equal and opposite at every step
    for _, _, tf, fb in hist[::50]:
        assert np.allclose(tf, -fb)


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


def test_fast_contact_impact_and_reaction():
    speed = 10.0
    hist, deepest = _ball_xpbd((0.0, 0.0, -(R_CYL + 0.06)), (0.0, 0.0, speed), _params(friction=0.0), 0.05)
    assert deepest < 0.5 * 0.05
    v_out = -hist[-1][1][2]
    assert 0.0 < v_out < 0.5 * speed  # a damped bounce, not a reflection
    for _, _, imp, dp in hist:  # the target gets exactly the opposite impulse
        assert np.allclose(imp, -dp, atol=1e-12)


def test_fast_contact_friction_decelerates_sliding_at_mu_g():
    g, mu, m = 10.0, 0.3, 0.01
    start = (0.0, 0.0, -(R_CYL + 0.05))
    hist, _ = _ball_xpbd(start, (0.0, 2.0, 0.0), _params(friction=mu), 0.4, push=(0.0, 0.0, m * g), mass=m)
    vy = np.array([h[1][1] for h in hist])
    t = (np.arange(len(vy)) + 1) * 1e-3
    slope = np.polyfit(t[50:], vy[50:], 1)[0]
    assert slope == pytest.approx(-mu * g, rel=0.03)
