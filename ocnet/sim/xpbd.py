"""The fast integrator: extended position-based dynamics (XPBD, "small steps" variant), numba.

Same model, same state arrays and same phase flags as :mod:`ocnet.sim.reference`; only the time
integration differs. Every stiff element of the reference model becomes a *compliant constraint* with
the reference's own stiffness ``k`` (compliance ``α = 1/k``) and damping ``c`` (XPBD damping
``γ = c/(k·h)``), solved by one Gauss–Seidel pass per step of length ``h``:

* net and corner threads, the locked closing links and the locked main tether: unilateral distance
  constraints (they only pull, as the tension-only threads);
* contact: a unilateral non-penetration constraint per sphere with ``k = m·ω²``, ``c = 2ζ·m·ω`` (the
  reference's penalty law), plus positional Coulomb friction (static below μ times the normal
  correction); the target is moved as a rigid body by the opposite impulses.

The soft forces (thrust, the closing pull) are applied explicitly. Constraint corrections are
equal-and-opposite impulses, so linear momentum is conserved as in the reference. Because the
constraint solve is implicit in the stiffness, the step is no longer bound by ``2/ω`` of the threads
(≈ 1.6e-4 s); its size is set by accuracy (see the convergence study in BENCHMARKS.md).

Reference: M. Macklin, K. Storey, M. Lu, P. Terdiman, N. Chentanez, S. Jeschke, M. Müller,
"Small Steps in Physics Simulation", SCA 2019; M. Macklin, M. Müller, N. Chentanez, "XPBD:
Position-Based Simulation of Compliant Constrained Dynamics", MIG 2016.

**Portable arithmetic**: like the reference, these kernels are compiled without fast-math flags, so a
mission is bit-identical on every x86-64 CPU (numba compiles for the machine it runs on: FMA
contraction and reassociated reductions differ between CPU targets, and the capture phase is chaotic,
so they re-rolled every mission on another machine). The speed those flags gave is recovered by
structure instead: divisions by per-call constants become multiplications by reciprocals computed once,
and the contact pass is skipped outright while no body is within reach of the target
(:func:`~ocnet.sim.physics.any_near_target`), which changes no bit. A test compiles the kernels for
the generic x86-64 target in a subprocess and compares its missions with this CPU's, bit for bit.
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
    any_near_target,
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
def _pull(pos, prev, inv_mass, a, b, rest, k, c, h, ox, oy, oz, max_tension):
    """One Gauss–Seidel pass of a tension-only compliant distance constraint between ``a`` and
    ``b + (ox, oy, oz)`` that carries at most ``max_tension`` (N; ``inf``: any). Returns the slip:
    how much longer the rest length must be for the capped pull to be the constraint's own (0 when
    the cap does not bite), which a braked winch pays out."""
    dx = pos[b, 0] + ox - pos[a, 0]
    dy = pos[b, 1] + oy - pos[a, 1]
    dz = pos[b, 2] + oz - pos[a, 2]
    l2 = dx * dx + dy * dy + dz * dz
    if l2 <= rest * rest:
        return 0.0
    l = math.sqrt(l2)
    il = 1.0 / l
    ex = dx * il
    ey = dy * il
    ez = dz * il
    wa = inv_mass[a]
    wb = inv_mass[b]
    ikh = 1.0 / (k * h)
    alpha = ikh / h
    gamma = c * ikh
    rel = ((pos[b, 0] - prev[b, 0]) - (pos[a, 0] - prev[a, 0])) * ex \
        + ((pos[b, 1] - prev[b, 1]) - (pos[a, 1] - prev[a, 1])) * ey \
        + ((pos[b, 2] - prev[b, 2]) - (pos[a, 2] - prev[a, 2])) * ez
    den = (1.0 + gamma) * (wa + wb) + alpha
    dl = (-(l - rest) - gamma * rel) / den
    if dl >= 0.0:
        return 0.0  # a thread never pushes
    slip = 0.0
    cap = -max_tension * h * h  # the impulse-length of the largest tension over a step
    if dl < cap:
        slip = (cap - dl) * den
        dl = cap
    shift_pair(pos, a, b, wa * dl, wb * dl, ex, ey, ez)
    return slip


@njit(cache=True, inline="always")
def taut_correction(pos, prev, a, b, rest, l, ex, ey, ez, gamma, inv_den) -> float:
    """The XPBD projection of a taut tension-only link from ``a`` to ``b`` (length ``l`` > ``rest`` along
    ``e``, per-link constants γ and 1/denominator of :func:`thread_coefficients`): the impulse-length
    Δλ, for the net's threads and the discretised tether's segments alike. The caller moves the ends by
    ``w·Δλ`` along ``e`` (:func:`~ocnet.sim.physics.shift_pair`) only when Δλ < 0: a link never pushes.

    It decides nothing and moves nothing on purpose. numba's IR inlining of a helper that branches and
    hands its arrays on to another helper inside the branch leaves an atomic reference-count increment
    and decrement around each call; inside the thread loop that made every mission 1.35x slower with
    every bit unchanged (``tests/test_kernel_code.py`` reads the compiled loops for it)."""
    rel = ((pos[b, 0] - prev[b, 0]) - (pos[a, 0] - prev[a, 0])) * ex \
        + ((pos[b, 1] - prev[b, 1]) - (pos[a, 1] - prev[a, 1])) * ey \
        + ((pos[b, 2] - prev[b, 2]) - (pos[a, 2] - prev[a, 2])) * ez
    return (rest - l - gamma * rel) * inv_den


@njit(cache=True, error_model="numpy")
def solve_chain(pos, prev, inv_mass, st, p, centre, chaser, gamma0, inv_den0, gamma, inv_den) -> None:
    """One Gauss–Seidel pass along the discretised tether's paid-out segments, from the net's centre
    node towards the winch (so the net's pull reaches the whole line within the pass). The segments'
    XPBD constants (:func:`thread_coefficients`' γ and 1/denominator) are per call: the one on the
    centre node, and the one shared by all others (their masses never change)."""
    seg = p[P_SEG_LEN]
    a = centre
    g = gamma0
    d = inv_den0
    for q in range(int(st[S_TETHER_N])):
        b = chaser + 1 + q
        taut, l, ex, ey, ez = taut_thread(pos, a, b, seg)
        if taut:
            dl = taut_correction(pos, prev, a, b, seg, l, ex, ey, ez, g, d)
            if dl < 0.0:
                shift_pair(pos, a, b, inv_mass[a] * dl, inv_mass[b] * dl, ex, ey, ez)
        a = b
        g = gamma
        d = inv_den


@njit(cache=True)
def thread_coefficients(inv_mass, ti, tj, kk, cc, h, gamma, inv_den, first, last) -> None:
    """Per-thread XPBD constants for threads ``first..last-1``: damping γ = c/(k·h) and the inverse of
    the constraint's denominator (1 + γ)(w_a + w_b) + α/h², recomputed when a mass changes."""
    for e in range(first, last):
        k = kk[e]
        gamma[e] = cc[e] / (k * h)
        inv_den[e] = 1.0 / ((1.0 + gamma[e]) * (inv_mass[ti[e]] + inv_mass[tj[e]]) + 1.0 / (k * h * h))


@njit(cache=True, error_model="numpy")
def solve_threads(pos, prev, inv_mass, ti, tj, l0, gamma, inv_den) -> None:
    """One Gauss–Seidel pass over all threads (the loop lives here so the arrays cross one call).

    ``ti``/``tj`` are unsigned (:func:`advance_fast` converts them once per call), so indexing skips
    numba's wrap-around of negative indices; NumPy's error model drops the division-by-zero check of
    ``1/l`` (a taut link has ``l`` > ``rest`` > 0). Neither changes a bit; together they save about 5 %
    of a mission (BENCHMARKS.md, "The speed guard")."""
    for e in range(ti.shape[0]):
        a = ti[e]
        b = tj[e]
        rest = l0[e]
        taut, l, ex, ey, ez = taut_thread(pos, a, b, rest)
        if taut:
            dl = taut_correction(pos, prev, a, b, rest, l, ex, ey, ez, gamma[e], inv_den[e])
            if dl < 0.0:
                shift_pair(pos, a, b, inv_mass[a] * dl, inv_mass[b] * dl, ex, ey, ez)


@njit(cache=True, error_model="numpy")
def project_contacts(pos, prev, mass, inv_mass, radius, tx, tv, Rn, w_world, p, h, t_imp, t_ang) -> float:
    """Project every sphere out of the target (compliant, damped) with Coulomb friction.

    ``pos`` are the predicted positions, ``prev`` those at the start of the step, ``Rn`` the target's
    rotation at its new pose. The opposite impulses are added to ``t_imp`` / ``t_ang`` (about the
    target's centre, at each body's position). Returns the deepest penetration left after projection.
    """
    Rc = p[P_TARGET_RADIUS]
    H = p[P_TARGET_HALF_LENGTH]
    om = p[P_CONTACT_OMEGA]
    gamma_c = 2.0 * p[P_CONTACT_ZETA] / (om * h)
    mu = p[P_MU_FRICTION]
    inv_slip_step = 1.0 / (h * p[P_SLIP_SPEED])
    inv_h = 1.0 / h
    # the constraint's denominator (1 + γ)·w + α/h² with the compliance α = w/ω²: w·(1 + γ + 1/(ωh)²)
    inv_den = 1.0 / (1.0 + gamma_c + 1.0 / (om * om * h * h))
    bound = p[P_TARGET_BOUND] + p[P_MAX_RADIUS]
    bound2 = bound * bound
    deepest = 0.0
    for i in range(pos.shape[0]):
        pen, wx, wy, wz, rx, ry, rz = contact_candidate(pos, i, radius, tx, bound2, Rn, Rc, H)
        if pen <= 0.0:
            continue
        # this step's motion of the body relative to the target's material point
        mpx = h * (tv[0] + w_world[1] * rz - w_world[2] * ry)
        mpy = h * (tv[1] + w_world[2] * rx - w_world[0] * rz)
        mpz = h * (tv[2] + w_world[0] * ry - w_world[1] * rx)
        ux = (pos[i, 0] - prev[i, 0]) - mpx
        uy = (pos[i, 1] - prev[i, 1]) - mpy
        uz = (pos[i, 2] - prev[i, 2]) - mpz
        un = ux * wx + uy * wy + uz * wz
        w_i = inv_mass[i]
        dl = (pen - gamma_c * un) * (mass[i] * inv_den)
        if dl <= 0.0:  # separating fast enough: no push (contact never pulls)
            deepest = max(deepest, pen)
            continue
        dn = w_i * dl  # normal correction (m)
        deepest = max(deepest, pen - dn)
        cx = dn * wx
        cy = dn * wy
        cz = dn * wz
        tx_ = ux - un * wx
        ty_ = uy - un * wy
        tz_ = uz - un * wz
        slip = math.sqrt(tx_ * tx_ + ty_ * ty_ + tz_ * tz_)
        if slip > 1e-15 and mu > 0.0:
            # the reference's law: Coulomb, scaled down linearly below the slip speed
            limit = mu * dn * min(1.0, slip * inv_slip_step)
            scale = 1.0 if slip <= limit else limit / slip
            cx -= scale * tx_
            cy -= scale * ty_
            cz -= scale * tz_
        pos[i, 0] += cx
        pos[i, 1] += cy
        pos[i, 2] += cz
        m_h = -mass[i] * inv_h
        jx = m_h * cx
        jy = m_h * cy
        jz = m_h * cz
        t_imp[0] += jx
        t_imp[1] += jy
        t_imp[2] += jz
        t_ang[0] += ry * jz - rz * jy
        t_ang[1] += rz * jx - rx * jz
        t_ang[2] += rx * jy - ry * jx
    return deepest


@njit(cache=True)
def advance_fast(
    pos, vel, mass, radius, force,
    ti, tj, l0, kk, cc,
    ring, locked, lock_len, lock_k, lock_c, lock_step,
    tx, tv, tq, tw, t_inertia,
    thrust_dir, thrust_mag, st, p,
    n_steps, burning, closing, tether_locked, stop_at_closing_distance,
):
    """XPBD counterpart of :func:`ocnet.sim.reference.advance_reference` (same arguments, flags and
    returns; ``force`` is unused: the soft forces go straight into the velocities)."""
    h = p[P_DT]
    n_net = int(p[P_N_NET])
    centre = int(p[P_CENTRE])
    chaser = int(p[P_CHASER])
    n_bodies = pos.shape[0]
    n_mu_end = n_net + 4
    prev = np.empty_like(pos)
    inv_mass = np.empty(n_bodies)
    R = np.empty((3, 3))
    Rn = np.empty((3, 3))
    w_world = np.empty(3)
    t_imp = np.empty(3)
    t_ang = np.empty(3)
    mt = p[P_TARGET_MASS]
    vmax2 = p[P_MAX_SPEED] * p[P_MAX_SPEED]
    wz_off = p[P_WINCH_OFFSET_Z]
    chain = tether_is_discretised(p)
    bound = p[P_TARGET_BOUND] + p[P_MAX_RADIUS]
    bound2 = bound * bound
    pos_f = pos.reshape(-1)
    vel_f = vel.reshape(-1)
    prev_f = prev.reshape(-1)
    n_flat = pos_f.shape[0]
    n_thr = ti.shape[0]
    gamma_t = np.empty(n_thr)
    inv_den = np.empty(n_thr)
    for i in range(n_bodies):
        inv_mass[i] = 1.0 / mass[i]
    thread_coefficients(inv_mass, ti, tj, kk, cc, h, gamma_t, inv_den, 0, n_thr)
    ti_u = ti.astype(np.uint64)  # unsigned: no wrap-around of negative indices in the thread pass
    tj_u = tj.astype(np.uint64)
    seg_gamma0 = seg_den0 = seg_gamma = seg_den = 0.0
    if chain:  # the tether's segments: the masses of their ends never change
        ikh = 1.0 / (p[P_SEG_K] * h)
        seg_gamma0 = p[P_SEG_C0] * ikh
        seg_gamma = p[P_SEG_C] * ikh
        w_seg = inv_mass[chaser + 1]
        seg_den0 = 1.0 / ((1.0 + seg_gamma0) * (inv_mass[centre] + w_seg) + ikh / h)
        seg_den = 1.0 / ((1.0 + seg_gamma) * (2.0 * w_seg) + ikh / h)
    for step in range(n_steps):
        if burning:  # the MUs' masses fall: refresh them and their corner threads (the last four)
            for i in range(n_net, n_mu_end):
                inv_mass[i] = 1.0 / mass[i]
            thread_coefficients(inv_mass, ti, tj, kk, cc, h, gamma_t, inv_den, n_thr - 4, n_thr)

        # ---- explicit soft forces, straight into the velocities: thrust and the closing pull
        if burning:
            for k_mu in range(4):
                i = n_net + k_mu
                g = h * thrust_mag[k_mu] * inv_mass[i]
                vel[i, 0] += g * thrust_dir[k_mu, 0]
                vel[i, 1] += g * thrust_dir[k_mu, 1]
                vel[i, 2] += g * thrust_dir[k_mu, 2]
        if closing:
            n_ring = ring.shape[0]
            for q in range(n_ring):
                if locked[q]:
                    continue
                a = ring[q]
                b = ring[(q + 1) % n_ring]
                dx, dy, dz, l = pair_gap(pos, a, b)
                if l > 0.0:
                    f = h * p[P_CLOSE_FORCE] / l
                    vel[a, 0] += f * dx * inv_mass[a]
                    vel[a, 1] += f * dy * inv_mass[a]
                    vel[a, 2] += f * dz * inv_mass[a]
                    vel[b, 0] -= f * dx * inv_mass[b]
                    vel[b, 1] -= f * dy * inv_mass[b]
                    vel[b, 2] -= f * dz * inv_mass[b]

        # ---- predict (flat loop: vectorised)
        for k in range(n_flat):
            prev_f[k] = pos_f[k]
            pos_f[k] += h * vel_f[k]
        # the target moves first (its velocity from the previous step's impulses), then the
        # spheres are projected out of it at its new pose
        quat_to_matrix(tq, R)
        world_rate(R, tw, w_world)
        for a in range(3):
            tx[a] += h * tv[a]
        advance_attitude(tq, tw, h)
        quat_to_matrix(tq, Rn)

        # ---- constraints, one Gauss–Seidel pass: threads, locked links, tether
        solve_threads(pos, prev, inv_mass, ti_u, tj_u, l0, gamma_t, inv_den)
        if closing:
            n_ring = ring.shape[0]
            for q in range(n_ring):
                if locked[q]:
                    _pull(pos, prev, inv_mass, ring[q], ring[(q + 1) % n_ring], lock_len[q], lock_k[q],
                          lock_c[q], h, 0.0, 0.0, 0.0, math.inf)
        if chain:
            solve_chain(pos, prev, inv_mass, st, p, centre, chaser, seg_gamma0, seg_den0, seg_gamma, seg_den)

            if tether_locked:
                j = last_paid_out(st, centre, chaser)
                k, c = spool_law(st[S_SPOOL], mass, j, chaser, p)
                slip = _pull(pos, prev, inv_mass, chaser, j, st[S_SPOOL], k, c, h, 0.0, 0.0, -wz_off,
                             p[P_BRAKE_TENSION])
                if slip > 0.0:
                    brake_slips(st, p, slip, True)
        elif tether_locked:
            s = st[S_PAYOUT]
            k, c = locked_tether_law(s, mass, n_mu_end, chaser, p)
            slip = _pull(pos, prev, inv_mass, chaser, centre, s, k, c, h, 0.0, 0.0, -wz_off, p[P_BRAKE_TENSION])
            if slip > 0.0:
                brake_slips(st, p, slip, False)
        elif payout_is_massless(p):
            dx, dy, dz, l_t = tether_gap(pos, centre, chaser, wz_off)
            spool_freely(st, l_t)
        else:
            pay_out(pos, vel, mass, st, p, centre, chaser, h, False)

        # ---- contact: compliant non-penetration + positional Coulomb friction
        t_imp[:] = 0.0
        t_ang[:] = 0.0
        if closing or any_near_target(pos, radius, tx, bound2):
            deepest = project_contacts(pos, prev, mass, inv_mass, radius, tx, tv, Rn, w_world, p, h, t_imp, t_ang)
            if deepest > st[S_MAX_PEN]:
                st[S_MAX_PEN] = deepest

        # ---- the free winch pays out the next lumped mass (at the chaser's velocity)
        if chain:
            i = -1
            if not tether_locked:
                i = release_segment(pos, vel, mass, st, p, centre, chaser)
            elif st[S_SPOOL] >= p[P_SEG_LEN]:  # a braked winch paid out a segment's length
                i = brake_release(pos, vel, mass, st, p, chaser)
            if i >= 0:
                for a in range(3):
                    prev[i, a] = pos[i, a] - (pos[chaser, a] - prev[chaser, a])
                inv_mass[chaser] = 1.0 / mass[chaser]

        # ---- velocities from positions; the target takes the contact impulses
        inv_h = 1.0 / h

        for k in range(n_flat):
            vel_f[k] = (pos_f[k] - prev_f[k]) * inv_h
        for a in range(3):
            tv[a] += t_imp[a] / mt
        euler_update(tw, Rn, t_ang, t_inertia, 1.0, h)

        # ---- closing locks (after the solve, on the new positions)
        if closing:
            n_ring = ring.shape[0]
            for q in range(n_ring):
                if locked[q]:
                    continue
                a = ring[q]
                b = ring[(q + 1) % n_ring]
                dx, dy, dz, l = pair_gap(pos, a, b)
                lock_if_close(q, a, b, l, mass, locked, lock_len, lock_k, lock_c, lock_step, p, st[S_STEP] + step)

        if burning:
            burn_propellant(mass, st, thrust_mag, p, h, n_net)

        status = step_status(st, step, vel, vmax2, burning, stop_at_closing_distance, pos, mass, n_mu_end, tx, p)
        if status != RUNNING:
            st[S_STEP] += step + 1
            return status, step + 1
    st[S_STEP] += n_steps
    return RUNNING, n_steps
