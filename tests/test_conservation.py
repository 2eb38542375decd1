"""Conservation laws of the integrator with no external force (thrusters off)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import angular_momentum, linear_momentum, small_scenario, stepper
from ocnet.model.frames import quat_matrix

# every test runs on both integrators: the explicit reference and the fast XPBD one
pytestmark = pytest.mark.parametrize("integrator", ["reference", "fast"])

# Relative angular-momentum error allowed: the explicit step keeps it to round-off for central
# forces; XPBD's central position corrections keep it only to a discretisation error (the velocity is
# taken from the positions before and after, whose connecting lines differ slightly). Measured through
# contact: 5.1e-3, 1.2e-3, 2.2e-4 kg m^2/s at h = 1, 0.5, 0.25 ms (about h^2), i.e. 3e-4 of the scale.
L_TOL = {"reference": 1e-9, "fast": 1e-3}


def angular_scale(st) -> float:
    """Sum of |x| |m v| over the bodies: the size of the angular momentum terms that must cancel."""
    s = st.s
    return float((np.linalg.norm(s.pos, axis=1) * np.linalg.norm(s.mass[:, None] * s.vel, axis=1)).sum())


def _run(st, seconds, **flags):
    status, _ = st.advance(int(round(seconds / st.model.dt)), **flags)
    assert status == 0, "the run diverged or stopped early"


def test_momentum_conserved_without_contact(integrator):
    # target far away: only threads, the (locked) tether and the closing mechanism act
    st = stepper(small_scenario(target={"position_m": (0.0, 0.0, -500.0)}, mission={"integrator": integrator}))
    p0, L0 = linear_momentum(st), angular_momentum(st)
    _run(st, 3.0, burning=False, closing=True, tether_locked=False, stop=False)
    assert st.s.locked.sum() > 0
    scale = np.abs(st.s.mass[:, None] * st.s.vel).sum()
    assert scale > 1.0  # things really moved
    assert np.linalg.norm(linear_momentum(st) - p0) < 1e-10 * scale
    assert np.linalg.norm(angular_momentum(st) - L0) < L_TOL[integrator] * angular_scale(st)
    # the locked tether pulls the chaser's winch point, off its centre; the chaser's attitude is not
    # modelled, so from here on only linear momentum is a conserved quantity
    _run(st, 2.0, burning=False, closing=True, tether_locked=True, stop=False)
    assert np.linalg.norm(st.s.vel[st.model.chaser_index]) > 1e-6, "the tether should pull the chaser"
    assert np.linalg.norm(linear_momentum(st) - p0) < 1e-10 * scale


def test_momentum_conserved_through_contact(integrator):
    st = stepper(small_scenario(mission={"integrator": integrator}))
    p0, L0 = linear_momentum(st), angular_momentum(st)
    _run(st, 2.5, burning=False, closing=True, tether_locked=False, stop=False)
    assert st.s.scalars[3] > 1e-4, "the MUs should have hit the target"
    assert np.linalg.norm(st.s.target_vel) > 1e-5, "the target should have been pushed"
    scale = np.abs(st.s.mass[:, None] * st.s.vel).sum() + np.abs(linear_momentum(st)).sum()
    assert np.linalg.norm(linear_momentum(st) - p0) < 1e-9 * scale
    # the target's rotation is integrated explicitly in its body frame: conserved to O(dt)
    assert np.linalg.norm(angular_momentum(st) - L0) < max(L_TOL[integrator], 1e-4) * angular_scale(st)


def test_thrust_impulse_matches_momentum_change(integrator):
    """With thrust on and nothing else external, dp = 4 F (sum of directions) t_burn.

    The propellant flow is made negligible here, because the exhaust carries away the momentum
    ``dm * v`` of the mass it takes from the MUs; the mass loss is checked in the next test.
    """
    sc = small_scenario(target={"position_m": (0.0, 0.0, -500.0)},
                        thrusters={"reference_propellant_rate_kg_s": 1e-12}, mission={"integrator": integrator})
    st = stepper(sc)
    p0 = linear_momentum(st)
    _run(st, 0.8, burning=True, closing=False, tether_locked=False, stop=False)
    expected = (st.thrust_mag[:, None] * st.thrust_dir).sum(axis=0) * 0.8
    assert np.linalg.norm(expected) > 10.0
    assert np.allclose(linear_momentum(st) - p0, expected, rtol=1e-9, atol=1e-9)


def test_mu_mass_falls_with_propellant_rate(integrator):
    st = stepper(small_scenario(target={"position_m": (0.0, 0.0, -500.0)}, mission={"integrator": integrator}))
    _run(st, 0.8, burning=True, closing=False, tether_locked=False, stop=False)
    rate = 0.0121  # kg/s at the default 8.9 N
    m_ct_half = st.model.initial.mass[st.model.mu_index[0]] - 2.5
    assert np.allclose(st.s.mass[st.model.mu_index], 2.5 - rate * 0.8 + m_ct_half, rtol=1e-9)
    assert abs(st.s.scalars[2] - 0.8) < 1e-9  # burn time accumulated


def test_free_target_rotation_keeps_angular_momentum_and_energy(integrator):
    sc = small_scenario(target={"position_m": (0.0, 0.0, -500.0), "angular_velocity_rad_s": (0.05, 0.2, 0.03)},
                        mission={"integrator": integrator})
    st = stepper(sc)
    I = st.model.target_inertia

    def spin(st):
        w = st.s.target_omega
        return quat_matrix(st.s.target_quat) @ (I * w), 0.5 * np.dot(w, I * w)

    L0, E0 = spin(st)
    _run(st, 5.0, burning=False, closing=False, tether_locked=False, stop=False)
    L1, E1 = spin(st)
    assert np.linalg.norm(L1 - L0) < 1e-3 * np.linalg.norm(L0)
    assert abs(E1 - E0) < 1e-3 * E0
    # the axis really turned: about 1 rad about body y in 5 s
    assert abs(np.linalg.norm(st.s.target_quat) - 1.0) < 1e-12
    assert st.s.target_quat[0] < np.cos(0.4)

