"""The reference integrator: semi-implicit (symplectic) Euler on explicit forces (numba).

``v += dt·F/m`` then ``x += dt·v``, with every thread, the tether, the closing links and the contact
as an explicit Kelvin–Voigt force. With pairwise internal forces it conserves linear momentum to
round-off, which the tests check; it is the ground truth the fast integrator (:mod:`ocnet.sim.xpbd`)
is measured against. Explicit threads are unstable above ≈ 1.5e-4 s, hence its 0.1 ms step.

Kernels see only flat arrays and scalars (layout: :mod:`ocnet.model.layout`); the physics both
integrators share lives in :mod:`ocnet.sim.physics`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..model.layout import (
    P_BRAKE_TENSION,
    P_CENTRE,
    P_CHASER,
    P_CLOSE_FORCE,
    P_CONTACT_OMEGA,
    P_CONTACT_ZETA,
    P_DT,
    P_MAX_RADIUS,
    P_MAX_SPEED,
    P_MU_FRICTION,
    P_N_NET,
    P_SEG_C,
    P_SEG_C0,
    P_SEG_K,
    P_SEG_LEN,
    P_SLIP_SPEED,
    P_TARGET_BOUND,
    P_TARGET_HALF_LENGTH,
    P_TARGET_MASS,
    P_TARGET_RADIUS,
    P_WINCH_OFFSET_Z,
    RUNNING,
    S_MAX_PEN,
    S_PAYOUT,
    S_SPOOL,
    S_STEP,
    S_TETHER_N,
)
from .physics import (
    advance_attitude,
    brake_release,
    brake_slips,
    burn_propellant,
    contact_candidate,
    euler_update,
    last_paid_out,
    lock_if_close,
    locked_tether_law,
    pair_gap,
    pay_out,
    payout_is_massless,
    quat_to_matrix,
    release_segment,
    shift_pair,
    spool_freely,
    spool_law,
    step_status,
    taut_thread,
    tether_gap,
    tether_is_discretised,
    world_rate,
)


@njit(cache=True)
def thread_forces(pos, vel, force, ti, tj, l0, kk, cc) -> None:
    """Tension-only Kelvin–Voigt threads: T = k(l - l0) + c·v_r when l > l0 (and T >= 0)."""
    for e in range(ti.shape[0]):
        a = ti[e]
        b = tj[e]
        taut, l, ex, ey, ez = taut_thread(pos, a, b, l0[e])
        if not taut:
            continue
        vr = (vel[b, 0] - vel[a, 0]) * ex + (vel[b, 1] - vel[a, 1]) * ey + (vel[b, 2] - vel[a, 2]) * ez
        t = kk[e] * (l - l0[e]) + cc[e] * vr
        if t <= 0.0:
            continue
        shift_pair(force, b, a, t, t, ex, ey, ez)



@njit(cache=True)
def pair_tension(pos, vel, force, a, b, rest, k, c) -> float:
    """One tension-only spring–damper between bodies a and b; returns the current distance."""
    dx = pos[b, 0] - pos[a, 0]
    dy = pos[b, 1] - pos[a, 1]
    dz = pos[b, 2] - pos[a, 2]
    l = math.sqrt(dx * dx + dy * dy + dz * dz)
    if l > rest and l > 0.0:
        ex = dx / l
        ey = dy / l
        ez = dz / l
        vr = (vel[b, 0] - vel[a, 0]) * ex + (vel[b, 1] - vel[a, 1]) * ey + (vel[b, 2] - vel[a, 2]) * ez
        t = k * (l - rest) + c * vr
        if t > 0.0:
            shift_pair(force, b, a, t, t, ex, ey, ez)
    return l


@njit(cache=True)
def chain_forces(pos, vel, force, st, p, centre, chaser) -> None:
    """The discretised tether's paid-out segments: tension-only spring–dampers from the net's centre
    node through the lumped masses towards the winch."""
    seg = p[P_SEG_LEN]
    k = p[P_SEG_K]
    c = p[P_SEG_C0]
    a = centre
    for q in range(int(st[S_TETHER_N])):
        b = chaser + 1 + q
        pair_tension(pos, vel, force, a, b, seg, k, c)
        a = b
        c = p[P_SEG_C]


@njit(cache=True)
def contact_forces(pos, vel, mass, radius, force, tx, tv, R, w_world, p, t_force, t_torque) -> float:
    """Penalty contact of every body with a contact radius against the capped cylinder.

    Adds the force on each body to ``force`` and the reaction (applied at the body's position, so
    angular momentum balances exactly) to ``t_force`` / ``t_torque``. Returns the deepest
    penetration (m, 0 when nothing touches).
    """
    Rc = p[P_TARGET_RADIUS]
    H = p[P_TARGET_HALF_LENGTH]
    om = p[P_CONTACT_OMEGA]
    zeta = p[P_CONTACT_ZETA]
    mu = p[P_MU_FRICTION]
    vslip = p[P_SLIP_SPEED]
    dt = p[P_DT]
    bound = p[P_TARGET_BOUND] + p[P_MAX_RADIUS]
    bound2 = bound * bound
    deepest = 0.0
    for i in range(pos.shape[0]):
        pen, wx, wy, wz, rx, ry, rz = contact_candidate(pos, i, radius, tx, bound2, R, Rc, H)
        if pen <= 0.0:
            continue
        if pen > deepest:
            deepest = pen
        # velocity of the body relative to the target's material point at the body's position
        vpx = tv[0] + w_world[1] * rz - w_world[2] * ry
        vpy = tv[1] + w_world[2] * rx - w_world[0] * rz
        vpz = tv[2] + w_world[0] * ry - w_world[1] * rx
        vx = vel[i, 0] - vpx
        vy = vel[i, 1] - vpy
        vz = vel[i, 2] - vpz
        vn = vx * wx + vy * wy + vz * wz
        m = mass[i]
        fn = m * (om * om * pen - 2.0 * zeta * om * vn)
        if fn < 0.0:
            fn = 0.0
        fx = fn * wx
        fy = fn * wy
        fz = fn * wz
        tvx = vx - vn * wx
        tvy = vy - vn * wy
        tvz = vz - vn * wz
        s = math.sqrt(tvx * tvx + tvy * tvy + tvz * tvz)
        if s > 1e-12 and mu > 0.0:
            # Coulomb, scaled down linearly below the slip speed, and never more than stops the slip in
            # this step (m·s/dt): without that cap the viscous branch turns bang-bang once the normal
            # acceleration exceeds 2·v_slip/(μ·dt) (≈ 670 m/s² at 0.1 ms; impacts reach ~4 000 m/s²)
            ft = min(mu * fn * min(1.0, s / vslip), m * s / dt)
            fx -= ft * tvx / s
            fy -= ft * tvy / s
            fz -= ft * tvz / s
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        t_force[0] -= fx
        t_force[1] -= fy
        t_force[2] -= fz
        t_torque[0] -= ry * fz - rz * fy
        t_torque[1] -= rz * fx - rx * fz
        t_torque[2] -= rx * fy - ry * fx
    return deepest



@njit(cache=True)
def advance_reference(
    pos, vel, mass, radius, force,
    ti, tj, l0, kk, cc,
    ring, locked, lock_len, lock_k, lock_c, lock_step,
    tx, tv, tq, tw, t_inertia,
    thrust_dir, thrust_mag, st, p,
    n_steps, burning, closing, tether_locked, stop_at_closing_distance,
):
    """Advance the whole system by up to ``n_steps`` steps of ``p[P_DT]``.

    Flags select the phase: ``burning`` (MU ``k`` pushes with ``thrust_mag[k]`` N along the unit
    vector ``thrust_dir[k]``, its mass falling with it), ``closing`` (closing mechanism active),
    ``tether_locked`` (winch locked; otherwise it pays out freely). Stops early, after the step in
    which it happens, when the closing distance is reached during a burn (if
    ``stop_at_closing_distance``) or the state diverges (non-finite or faster than
    ``p[P_MAX_SPEED]``; checked every 50 steps from t = 0). Returns ``(status, steps_done)``.
    """
    dt = p[P_DT]
    n_net = int(p[P_N_NET])
    centre = int(p[P_CENTRE])
    chaser = int(p[P_CHASER])
    n_bodies = pos.shape[0]
    n_mu_end = n_net + 4
    R = np.empty((3, 3))
    w_world = np.empty(3)
    t_force = np.empty(3)
    t_torque = np.empty(3)
    vmax2 = p[P_MAX_SPEED] * p[P_MAX_SPEED]
    wz_off = p[P_WINCH_OFFSET_Z]
    massless_payout = payout_is_massless(p)
    chain = tether_is_discretised(p)
    for step in range(n_steps):
        for i in range(n_bodies):
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
        t_force[:] = 0.0
        t_torque[:] = 0.0

        thread_forces(pos, vel, force, ti, tj, l0, kk, cc)

        # main tether between the winch on the chaser's -Z face and the centre node (the discretised
        # tether: its chain, then the locked winch's segment to the last paid-out mass)
        tie = centre
        if chain:
            chain_forces(pos, vel, force, st, p, centre, chaser)
            tie = last_paid_out(st, centre, chaser)
        dx, dy, dz, l_t = tether_gap(pos, tie, chaser, wz_off)
        if tether_locked:
            s = st[S_SPOOL] if chain else st[S_PAYOUT]
            if l_t > s:
                if chain:
                    k, c = spool_law(s, mass, tie, chaser, p)
                else:
                    k, c = locked_tether_law(s, mass, n_mu_end, chaser, p)
                ex = dx / l_t
                ey = dy / l_t
                ez = dz / l_t
                vr = (vel[tie, 0] - vel[chaser, 0]) * ex + (vel[tie, 1] - vel[chaser, 1]) * ey \
                    + (vel[tie, 2] - vel[chaser, 2]) * ez
                t = k * (l_t - s) + c * vr
                if t > p[P_BRAKE_TENSION]:  # the brake slips: the line pulls with its tension
                    brake_slips(st, p, (t - p[P_BRAKE_TENSION]) / k, chain)
                    t = p[P_BRAKE_TENSION]
                if t > 0.0:
                    shift_pair(force, tie, chaser, t, t, ex, ey, ez)
        elif chain:
            pass  # the free winch: no tension; it pays out after the step (release_segment)
        elif massless_payout:
            spool_freely(st, l_t)

        # contact with the target
        quat_to_matrix(tq, R)
        world_rate(R, tw, w_world)
        pen = contact_forces(pos, vel, mass, radius, force, tx, tv, R, w_world, p, t_force, t_torque)
        if pen > st[S_MAX_PEN]:
            st[S_MAX_PEN] = pen

        # closing mechanism
        if closing:
            n_ring = ring.shape[0]
            for q in range(n_ring):
                a = ring[q]
                b = ring[(q + 1) % n_ring]
                if locked[q]:
                    pair_tension(pos, vel, force, a, b, lock_len[q], lock_k[q], lock_c[q])
                    continue
                dx, dy, dz, l = pair_gap(pos, a, b)
                if lock_if_close(q, a, b, l, mass, locked, lock_len, lock_k, lock_c, lock_step, p, st[S_STEP] + step):
                    continue
                f = p[P_CLOSE_FORCE] / l
                shift_pair(force, b, a, f, f, dx, dy, dz)

        # thrusters
        if burning:
            for k_mu in range(4):
                i = n_net + k_mu
                F = thrust_mag[k_mu]
                force[i, 0] += F * thrust_dir[k_mu, 0]
                force[i, 1] += F * thrust_dir[k_mu, 1]
                force[i, 2] += F * thrust_dir[k_mu, 2]

        # integrate point bodies (semi-implicit Euler)
        for i in range(n_bodies):
            inv = dt / mass[i]
            vel[i, 0] += force[i, 0] * inv
            vel[i, 1] += force[i, 1] * inv
            vel[i, 2] += force[i, 2] * inv
            pos[i, 0] += vel[i, 0] * dt
            pos[i, 1] += vel[i, 1] * dt
            pos[i, 2] += vel[i, 2] * dt
        if tether_locked:
            if chain and st[S_SPOOL] >= p[P_SEG_LEN]:  # a braked winch paid out a segment's length
                brake_release(pos, vel, mass, st, p, chaser)
        elif chain:
            release_segment(pos, vel, mass, st, p, centre, chaser)
        elif not massless_payout:
            pay_out(pos, vel, mass, st, p, centre, chaser, dt, True)

        # integrate the target (translation; rotation in the body frame)
        mt = p[P_TARGET_MASS]
        for a in range(3):
            tv[a] += t_force[a] * dt / mt
            tx[a] += tv[a] * dt
        euler_update(tw, R, t_torque, t_inertia, dt, 1.0)
        advance_attitude(tq, tw, dt)

        if burning:
            burn_propellant(mass, st, thrust_mag, p, dt, n_net)

        status = step_status(st, step, vel, vmax2, burning, stop_at_closing_distance, pos, mass, n_mu_end, tx, p)
        if status != RUNNING:
            st[S_STEP] += step + 1
            return status, step + 1
    st[S_STEP] += n_steps
    return RUNNING, n_steps
