"""The discretised main tether (``tether.mass_model = "discretised"``): lumped masses on tension-only
spring–dampers, paid out one by one from the free winch and locked with it — verified on momentum,
the axial wave's speed, convergence to the continuous line as the segments shrink, and the payout's
reaction on the chaser and the net."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ocnet.model import layout as L
from ocnet.model.system import build_model
from ocnet.problems import known_good_actions
from ocnet.scenario import Scenario
from ocnet.sim.mission import Stepper
from ocnet.sim.probes import discretised_payout, tether_wave

KG = known_good_actions().to_plan()


def _deployment(integrator: str, segment_m: float) -> Stepper:
    sc = Scenario().with_changes(tether={"mass_model": "discretised", "segment_length_m": segment_m},
                                 mission={"integrator": integrator})
    return Stepper(build_model(sc, m0_kg=KG.m0_kg, thrust_n=KG.thrust_n), sc)


def _paid_out(r: Stepper) -> int:
    """Bodies in flight: the net, the MUs, the chaser and the lumped masses paid out so far."""
    return r.model.chaser_index + 1 + int(r.s.scalars[L.S_TETHER_N])


def _momentum(r: Stepper) -> tuple[np.ndarray, float, float]:
    """(linear momentum of everything in flight, its mass, Σ|m·v| — the scale the sum must cancel)."""
    s, k = r.s, _paid_out(r)
    mv = s.mass[:k, None] * s.vel[:k]
    return mv.sum(0), float(s.mass[:k].sum()), float(np.abs(mv).sum())


@pytest.mark.parametrize("integrator", ["fast", "reference"])
def test_momentum_is_conserved_through_the_payout_and_the_lock(integrator):
    r = _deployment(integrator, 2.0)
    p0, m0, _ = _momentum(r)
    ignition = int(round(r.scenario.thrusters.ignition_time_s / r.model.dt))
    r.advance(ignition, burning=False, closing=False, tether_locked=False, stop=False)
    n = int(r.s.scalars[L.S_TETHER_N])
    assert n >= 5, "the deployment should have paid out several lumped masses"
    p1, m1, scale = _momentum(r)
    assert scale > 10.0  # the MUs and the net really move
    # the free winch transmits nothing: the chaser has not moved (exactly), and the mass it lost is
    # the paid-out masses' (the stored line is weighed in the chaser until it leaves the drum)
    assert np.all(r.s.vel[r.model.chaser_index] == 0.0)
    assert m1 == pytest.approx(m0, rel=1e-14)
    # pairwise forces and projections only: the total is round-off (XPBD: positions, then velocities
    # from them, ~1e-12 of the scale; the explicit step ~1e-14)
    assert np.linalg.norm(p1 - p0) < 1e-10 * scale
    # locked, the winch's segment pulls the chaser: momentum moves to it, the total stays
    r.advance(int(round(3.0 / r.model.dt)), burning=False, closing=False, tether_locked=True, stop=False)
    p2, _, scale2 = _momentum(r)
    assert np.linalg.norm(r.s.vel[r.model.chaser_index]) > 1e-4
    assert int(r.s.scalars[L.S_TETHER_N]) == n, "a locked winch pays out nothing"
    assert np.linalg.norm(p2 - p0) < 1e-10 * scale2


def test_the_axial_wave_travels_at_the_speed_of_sound_of_the_line():
    """A held, stretched line let go at its free end: the unloading front reaches the winch after
    L/√(E/ρ) (7.05 ms over 50 m), on the reference integrator. Without damping the lumped line keeps
    the continuum's speed for its long waves: 0.2 % late at 1 m segments and a 10 µs step (the front's
    spread over the segments), 0.8 % at the defaults (2 m, 0.1 ms: a step is 1.4 % of the travel).
    The paper's damping (ζ = 0.106 on each segment) lets the front's fast part lead it: 2 % early (2.2 %
    at 1 m and 10 µs, to the same 0.5 % as the undamped front; 2.1 % at the defaults, whose front is seen
    at the first step past it, so within a step, 1.4 % of the travel)."""
    t, travel = tether_wave(1e-5, 1.0, zeta=0.0)
    assert abs(t / travel - 1.0) < 0.005
    t_fine, _ = tether_wave(1e-5, 1.0)
    assert abs(1.0 - t_fine / travel - 0.02) < 0.005
    t, travel = tether_wave(1e-4, 2.0, zeta=0.0)
    assert abs(t / travel - 1.0) < 0.02
    t_damped, _ = tether_wave(1e-4, 2.0)
    assert t_damped < t
    assert 0.02 - 1e-4 / travel < 1.0 - t_damped / travel < 0.02 + 1e-4 / travel


def test_the_payout_converges_to_the_continuous_line_as_the_segments_shrink():
    """A 14.8 kg body leaving a fixed chaser at 2 m/s on the free winch for 10 s: a continuous line taken
    up from rest gives M·s + ρ·s²/2 = M·v₀·t (19.769 m). The lumped line's pending segment weighs
    nothing yet, so the body runs ahead by O(ρ·l): on the fast integrator 59, 43, 23, 12 and 7 mm at
    segments of 8, 4, 2, 1 and 0.5 m — first order, each halving at least a quarter closer; the
    reference integrator (its pickups ring longer, undamped by XPBD's implicit step) within 0.1 % at
    the 2 m default and at 1 m."""
    err = []
    for seg in (8.0, 4.0, 2.0, 1.0, 0.5):
        got, continuum = discretised_payout("fast", 1e-3, seg)
        err.append(got - continuum)
    err = np.abs(err)
    assert np.all(err[1:] < 0.75 * err[:-1]), err
    assert err[-1] < 5e-4 * continuum
    for seg in (2.0, 1.0):
        got, continuum = discretised_payout("reference", 1e-4, seg)
        assert got == pytest.approx(continuum, rel=1e-3)


def test_the_payout_takes_the_stored_line_up_from_rest():
    """Each lumped mass leaves the drum at the chaser's velocity and is pulled up to the line's speed
    by the segment ahead of it: the momentum the net loses is the paid-out line's, as on a continuous
    line taken up against the pull ρ·u² — so the line's momentum is about ρ·s·u, s the paid-out length
    and u the net centre's speed along it (measured within 2.5 % at segments of 0.5, 1 and 2 m; the
    masses spread in speed along the line by a few per cent). The line's mass per metre is the paper's
    4 mm line's, worked out here from its diameter: 1390 kg/m³ · π · (4 mm)²/4 = 17.4673 g/m."""
    r = _deployment("fast", 1.0)
    assert (r.scenario.tether.radius_m, r.scenario.tether.density_kg_m3) == (0.002, 1390.0)
    rho = 0.01746725515  # kg/m
    r.advance(int(round(r.scenario.thrusters.ignition_time_s / r.model.dt)),
              burning=False, closing=False, tether_locked=False, stop=False)
    s, m = r.s, r.model
    n = int(s.scalars[L.S_TETHER_N])
    line = slice(m.chaser_index + 1, m.chaser_index + 1 + n)
    p_line = (s.mass[line, None] * s.vel[line]).sum(0)
    k = m.n_net + 4
    p_net = (s.mass[:k, None] * s.vel[:k]).sum(0)
    p_net0 = (m.initial.mass[:k, None] * m.initial.vel[:k]).sum(0)
    np.testing.assert_allclose(p_net0 - p_net, p_line, atol=1e-9)
    winch = s.pos[m.chaser_index] + (0.0, 0.0, m.params[L.P_WINCH_OFFSET_Z])
    e = s.pos[m.topology.centre] - winch
    e /= np.linalg.norm(e)
    u = float(s.vel[m.topology.centre] @ e)
    assert float(p_line @ e) == pytest.approx(rho * n * m.params[L.P_SEG_LEN] * u, rel=0.05)

    assert n * m.params[L.P_SEG_LEN] <= s.scalars[L.S_PAYOUT] < (n + 1) * m.params[L.P_SEG_LEN]
    assert math.isclose(s.mass[line].sum(), rho * n * m.params[L.P_SEG_LEN], rel_tol=1e-9)
