"""Compiled hot loops of the lumped-mass model (numba).

Kernels see only flat numpy arrays and scalars. Scalars travel in one float64 vector ``p`` whose
layout is given by the ``P_*`` constants below; mutable scalars of the state (time step count, tether
payout, burn time) travel in ``st`` (``S_*``). Point bodies are laid out as
``[net nodes | 4 MUs | chaser]``.

Integration is semi-implicit (symplectic) Euler: ``v += dt·F/m`` then ``x += dt·v``. With pairwise
internal forces it conserves linear momentum to round-off, which the tests check.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------- parameter vector layout
P_DT = 0
P_N_NET = 1  # number of net nodes; MUs follow, then the chaser
P_CENTRE = 2  # centre node index (tether end)
P_CHASER = 3  # chaser body index
P_TETHER_EA = 4  # N
P_TETHER_ZETA = 5
P_WINCH_OFFSET_Z = 6  # winch attachment, chaser-relative Z (m)
P_TARGET_MASS = 7
P_TARGET_RADIUS = 8
P_TARGET_HALF_LENGTH = 9
P_CONTACT_OMEGA = 10
P_CONTACT_ZETA = 11
P_MU_FRICTION = 12
P_SLIP_SPEED = 13
P_THRUST = 14  # N per MU
P_PROP_RATE = 15  # kg/s per MU
P_M0 = 16
P_M_DRY = 17
P_CLOSE_FORCE = 18
P_LOCK_DIST = 19
P_LOCK_EA = 20  # axial stiffness x area of a locked closing link
P_LOCK_ZETA = 21
P_CLOSING_DIST = 22
P_MAX_SPEED = 23
P_TARGET_BOUND = 24  # bounding-sphere radius of the target for the broad phase (m)
P_MAX_RADIUS = 25  # largest contact radius of any body
P_SIZE = 26

# ---------------------------------------------------------------- mutable scalar state layout
S_STEP = 0  # integer step count (stored as float)
S_PAYOUT = 1  # paid-out tether rest length (m)
S_BURN = 2  # accumulated burn time (s)
S_MAX_PEN = 3  # deepest contact penetration so far (m)
S_SIZE = 4

# ---------------------------------------------------------------- kernel return codes
RUNNING = 0
CLOSING_DISTANCE_REACHED = 1
DIVERGED = 2


@njit(cache=True, inline="always")
def quat_to_matrix(q: np.ndarray, R: np.ndarray) -> None:
    """Rotation matrix of unit quaternion ``q = (w, x, y, z)`` into ``R`` (body -> world)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def thread_forces(pos, vel, force, ti, tj, l0, kk, cc) -> None:
    """Tension-only Kelvin–Voigt threads: T = k(l - l0) + c·v_r when l > l0 (and T >= 0)."""
    for e in range(ti.shape[0]):
        a = ti[e]
        b = tj[e]
        dx = pos[b, 0] - pos[a, 0]
        dy = pos[b, 1] - pos[a, 1]
        dz = pos[b, 2] - pos[a, 2]
        l2 = dx * dx + dy * dy + dz * dz
        if l2 <= l0[e] * l0[e]:
            continue
        l = math.sqrt(l2)
        il = 1.0 / l
        ex = dx * il
        ey = dy * il
        ez = dz * il
        vr = (vel[b, 0] - vel[a, 0]) * ex + (vel[b, 1] - vel[a, 1]) * ey + (vel[b, 2] - vel[a, 2]) * ez
        t = kk[e] * (l - l0[e]) + cc[e] * vr
        if t <= 0.0:
            continue
        force[a, 0] += t * ex
        force[a, 1] += t * ey
        force[a, 2] += t * ez
        force[b, 0] -= t * ex
        force[b, 1] -= t * ey
        force[b, 2] -= t * ez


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
            force[a, 0] += t * ex
            force[a, 1] += t * ey
            force[a, 2] += t * ez
            force[b, 0] -= t * ex
            force[b, 1] -= t * ey
            force[b, 2] -= t * ez
    return l


@njit(cache=True, inline="always")
def cylinder_distance(lx: float, ly: float, lz: float, Rc: float, H: float):
    """Signed distance from a body-frame point to a capped cylinder (axis y, radius Rc, half-length H)
    and the outward unit normal of the nearest surface point: ``(dist, nx, ny, nz)``."""
    rho = math.sqrt(lx * lx + lz * lz)
    d_r = rho - Rc
    d_a = abs(ly) - H
    sa = 1.0 if ly >= 0.0 else -1.0
    if rho > 1e-12:
        ux = lx / rho
        uz = lz / rho
    else:
        ux = 1.0
        uz = 0.0
    if d_r <= 0.0 and d_a <= 0.0:  # inside the solid: out through the nearer face
        if d_r > d_a:
            return d_r, ux, 0.0, uz
        return d_a, 0.0, sa, 0.0
    if d_a <= 0.0:  # beside the curved surface
        return d_r, ux, 0.0, uz
    if d_r <= 0.0:  # beyond an end cap
        return d_a, 0.0, sa, 0.0
    dist = math.sqrt(d_r * d_r + d_a * d_a)  # near a rim
    return dist, d_r * ux / dist, d_a * sa / dist, d_r * uz / dist


@njit(cache=True, inline="always")
def sphere_penetration(R, rx, ry, rz, r, Rc, H):
    """Penetration of a sphere of radius ``r`` at offset ``(rx, ry, rz)`` from the target's centre
    (world frame) into the capped cylinder of rotation ``R``, and the world-frame outward normal:
    ``(pen, wx, wy, wz)``; ``pen <= 0`` means no contact."""
    lx = R[0, 0] * rx + R[1, 0] * ry + R[2, 0] * rz  # body frame (cylinder axis = body y)
    ly = R[0, 1] * rx + R[1, 1] * ry + R[2, 1] * rz
    lz = R[0, 2] * rx + R[1, 2] * ry + R[2, 2] * rz
    dist, nx, ny, nz = cylinder_distance(lx, ly, lz, Rc, H)
    wx = R[0, 0] * nx + R[0, 1] * ny + R[0, 2] * nz
    wy = R[1, 0] * nx + R[1, 1] * ny + R[1, 2] * nz
    wz = R[2, 0] * nx + R[2, 1] * ny + R[2, 2] * nz
    return r - dist, wx, wy, wz


@njit(cache=True)
def contact_forces(pos, vel, mass, radius, force, tx, tv, R, w_world, p, t_force, t_torque) -> int:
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
    bound = p[P_TARGET_BOUND] + p[P_MAX_RADIUS]
    bound2 = bound * bound
    deepest = 0.0
    for i in range(pos.shape[0]):
        r = radius[i]
        if r <= 0.0:
            continue
        rx = pos[i, 0] - tx[0]
        ry = pos[i, 1] - tx[1]
        rz = pos[i, 2] - tx[2]
        if rx * rx + ry * ry + rz * rz > bound2:
            continue
        pen, wx, wy, wz = sphere_penetration(R, rx, ry, rz, r, Rc, H)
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
            ft = mu * fn * min(1.0, s / vslip)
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
def lock_pair(q, a, b, l, mass, locked, lock_len, lock_k, lock_c, lock_step, p, step_index) -> None:
    """Lock closing pair ``q`` (bodies ``a``, ``b`` at distance ``l``): from now on a tension-only link
    of rest length ``l``, with the stiffness of a closing thread as long as the lock distance whatever
    the gap (a link locked at a few mm would otherwise be too stiff for the step)."""
    locked[q] = 1
    lock_len[q] = l
    lock_k[q] = p[P_LOCK_EA] / p[P_LOCK_DIST]
    mred = mass[a] * mass[b] / (mass[a] + mass[b])
    lock_c[q] = 2.0 * p[P_LOCK_ZETA] * math.sqrt(lock_k[q] * mred)
    lock_step[q] = step_index


@njit(cache=True)
def net_com_distance(pos, mass, n_bodies, tx) -> float:
    """Distance between the net's centre of mass (nodes and MUs) and the target's centre."""
    cx = 0.0
    cy = 0.0
    cz = 0.0
    mt = 0.0
    for i in range(n_bodies):
        m = mass[i]
        cx += m * pos[i, 0]
        cy += m * pos[i, 1]
        cz += m * pos[i, 2]
        mt += m
    dx = cx / mt - tx[0]
    dy = cy / mt - tx[1]
    dz = cz / mt - tx[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True)
def advance(
    pos, vel, mass, radius, force,
    ti, tj, l0, kk, cc,
    ring, locked, lock_len, lock_k, lock_c, lock_step,
    tx, tv, tq, tw, t_inertia,
    thrust_dir, st, p,
    n_steps, burning, closing, tether_locked, stop_at_closing_distance,
):
    """Advance the whole system by up to ``n_steps`` steps of ``p[P_DT]``.

    Flags select the phase: ``burning`` (thrusters on, MU mass falling), ``closing`` (closing
    mechanism active), ``tether_locked`` (winch locked; otherwise it pays out freely). Stops early,
    after the step in which it happens, when the closing distance is reached during a burn (if
    ``stop_at_closing_distance``) or the state diverges (non-finite or faster than
    ``p[P_MAX_SPEED]``; checked every 50 steps). Returns ``(status, steps_done)``.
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
    ea_t = p[P_TETHER_EA]
    for step in range(n_steps):
        for i in range(n_bodies):
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
        t_force[:] = 0.0
        t_torque[:] = 0.0

        thread_forces(pos, vel, force, ti, tj, l0, kk, cc)

        # main tether between the winch on the chaser's -Z face and the centre node
        wz_off = p[P_WINCH_OFFSET_Z]
        dx = pos[centre, 0] - pos[chaser, 0]
        dy = pos[centre, 1] - pos[chaser, 1]
        dz = pos[centre, 2] - (pos[chaser, 2] + wz_off)
        l_t = math.sqrt(dx * dx + dy * dy + dz * dz)
        if tether_locked:
            s = st[S_PAYOUT]
            if l_t > s:
                # below 1 m of tether the real stiffness EA/s outruns the explicit step; a shorter
                # locked tether gets the stiffness of 1 m (never reached in a real mission: ~38 m)
                k = ea_t / max(s, 1.0)
                mred = mass[centre] * mass[chaser] / (mass[centre] + mass[chaser])
                c = 2.0 * p[P_TETHER_ZETA] * math.sqrt(k * mred)
                ex = dx / l_t
                ey = dy / l_t
                ez = dz / l_t
                vr = (vel[centre, 0] - vel[chaser, 0]) * ex + (vel[centre, 1] - vel[chaser, 1]) * ey \
                    + (vel[centre, 2] - vel[chaser, 2]) * ez
                t = k * (l_t - s) + c * vr
                if t > 0.0:
                    force[centre, 0] -= t * ex
                    force[centre, 1] -= t * ey
                    force[centre, 2] -= t * ez
                    force[chaser, 0] += t * ex
                    force[chaser, 1] += t * ey
                    force[chaser, 2] += t * ez
        elif l_t > st[S_PAYOUT]:
            st[S_PAYOUT] = l_t  # free spooling: the winch pays out whatever is pulled, no tension

        # contact with the target
        quat_to_matrix(tq, R)
        for a in range(3):
            w_world[a] = R[a, 0] * tw[0] + R[a, 1] * tw[1] + R[a, 2] * tw[2]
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
                dx = pos[b, 0] - pos[a, 0]
                dy = pos[b, 1] - pos[a, 1]
                dz = pos[b, 2] - pos[a, 2]
                l = math.sqrt(dx * dx + dy * dy + dz * dz)
                if l < p[P_LOCK_DIST]:
                    lock_pair(q, a, b, l, mass, locked, lock_len, lock_k, lock_c, lock_step, p, st[S_STEP] + step)
                    continue
                f = p[P_CLOSE_FORCE] / l
                force[a, 0] += f * dx
                force[a, 1] += f * dy
                force[a, 2] += f * dz
                force[b, 0] -= f * dx
                force[b, 1] -= f * dy
                force[b, 2] -= f * dz

        # thrusters
        if burning:
            F = p[P_THRUST]
            for k_mu in range(4):
                i = n_net + k_mu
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

        # integrate the target (translation; rotation in the body frame)
        mt = p[P_TARGET_MASS]
        for a in range(3):
            tv[a] += t_force[a] * dt / mt
            tx[a] += tv[a] * dt
        tb0 = R[0, 0] * t_torque[0] + R[1, 0] * t_torque[1] + R[2, 0] * t_torque[2]
        tb1 = R[0, 1] * t_torque[0] + R[1, 1] * t_torque[1] + R[2, 1] * t_torque[2]
        tb2 = R[0, 2] * t_torque[0] + R[1, 2] * t_torque[1] + R[2, 2] * t_torque[2]
        I0, I1, I2 = t_inertia[0], t_inertia[1], t_inertia[2]
        w0, w1, w2 = tw[0], tw[1], tw[2]
        tw[0] += dt * (tb0 - (I2 - I1) * w1 * w2) / I0
        tw[1] += dt * (tb1 - (I0 - I2) * w2 * w0) / I1
        tw[2] += dt * (tb2 - (I1 - I0) * w0 * w1) / I2
        qw, qx, qy, qz = tq[0], tq[1], tq[2], tq[3]
        h = 0.5 * dt
        tq[0] = qw + h * (-qx * tw[0] - qy * tw[1] - qz * tw[2])
        tq[1] = qx + h * (qw * tw[0] + qy * tw[2] - qz * tw[1])
        tq[2] = qy + h * (qw * tw[1] + qz * tw[0] - qx * tw[2])
        tq[3] = qz + h * (qw * tw[2] + qx * tw[1] - qy * tw[0])
        qn = math.sqrt(tq[0] * tq[0] + tq[1] * tq[1] + tq[2] * tq[2] + tq[3] * tq[3])
        for a in range(4):
            tq[a] /= qn

        # propellant
        if burning:
            st[S_BURN] += dt
            m_now = p[P_M0] - p[P_PROP_RATE] * st[S_BURN]
            if m_now < p[P_M_DRY]:
                m_now = p[P_M_DRY]
            for k_mu in range(4):
                mass[n_net + k_mu] = m_now

        # divergence check
        if step % 50 == 49:
            for i in range(n_bodies):
                v2 = vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
                if not (v2 <= vmax2):  # also catches NaN
                    st[S_STEP] += step + 1
                    return DIVERGED, step + 1

        if burning and stop_at_closing_distance:
            if net_com_distance(pos, mass, n_mu_end, tx) <= p[P_CLOSING_DIST]:
                st[S_STEP] += step + 1
                return CLOSING_DISTANCE_REACHED, step + 1
    st[S_STEP] += n_steps
    return RUNNING, n_steps
