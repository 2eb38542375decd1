"""Physics both integrators share, as compiled helpers inlined into each kernel (numba).

Only the time integration differs between :mod:`ocnet.sim.reference` and :mod:`ocnet.sim.xpbd`; the
geometry and the rules of the model are written once, here: the target's attitude and Euler's
equations, the capped-cylinder contact geometry, the tether's geometry, its payout and its locked law, the closing
pairs and their locks, the thrusters and their propellant, and the divergence and closing-distance
checks. Each helper keeps the exact arithmetic of the kernel it came from, so moving it here changed
no result by a single bit (a test compares missions with ones recorded before the move).

numba's on-disk cache does not notice a change to an inlined helper in another module: after
editing this file, delete ``ocnet/sim/__pycache__`` (a fresh checkout has none).
"""

from __future__ import annotations

import math

from numba import njit

from ..model.layout import (
    CLOSEST_APPROACH_PASSED,
    CLOSING_DISTANCE_REACHED,
    DIVERGED,
    DIVERGENCE_CHECK_EVERY,
    P_BRAKE_TENSION,
    P_CLOSEST_MARGIN,
    P_CLOSING_DIST,
    P_LINE_DENSITY,
    P_LOCK_DIST,
    P_LOCK_EA,
    P_LOCK_ZETA,
    P_M0,
    P_M_DRY,
    P_PROP_RATE,
    P_SEG_LEN,
    P_TETHER_EA,
    P_TETHER_ZETA,
    P_THRUST,
    P_WINCH_INERTIA,
    P_WINCH_OFFSET_Z,
    RUNNING,
    S_BRAKE_WORK,
    S_BURN,
    S_MIN_DIST,
    S_MU_BURN,
    S_PAYOUT,
    S_PAYOUT_RATE,
    S_SPOOL,
    S_STEP,
    S_TETHER_N,
)


# ---------------------------------------------------------------- the target's rigid-body motion
@njit(cache=True, inline="always")
def quat_to_matrix(q, R) -> None:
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


@njit(cache=True, inline="always")
def world_rate(R, w_body, w_world) -> None:
    """The body-frame angular velocity ``w_body`` expressed in the world frame."""
    for a in range(3):
        w_world[a] = R[a, 0] * w_body[0] + R[a, 1] * w_body[1] + R[a, 2] * w_body[2]


@njit(cache=True, inline="always")
def advance_attitude(tq, tw, dt) -> None:
    """One explicit step of q̇ = ½ q ⊗ (0, ω_body), then renormalise."""
    qw, qx, qy, qz = tq[0], tq[1], tq[2], tq[3]
    h = 0.5 * dt
    tq[0] = qw + h * (-qx * tw[0] - qy * tw[1] - qz * tw[2])
    tq[1] = qx + h * (qw * tw[0] + qy * tw[2] - qz * tw[1])
    tq[2] = qy + h * (qw * tw[1] + qz * tw[0] - qx * tw[2])
    tq[3] = qz + h * (qw * tw[2] + qx * tw[1] - qy * tw[0])
    qn = math.sqrt(tq[0] * tq[0] + tq[1] * tq[1] + tq[2] * tq[2] + tq[3] * tq[3])
    for a in range(4):
        tq[a] /= qn


@njit(cache=True, inline="always")
def euler_update(tw, R, ang, inertia, a, b) -> None:
    """Euler's equations about the principal axes: ``ω += a·(τ_body − b·(I_k − I_j) ω_j ω_k) / I_i``.

    ``ang`` is a world-frame torque (then ``a = dt``, ``b = 1``) or angular impulse (``a = 1``,
    ``b = dt``), turned into the body frame by ``R``; the gyroscopic term uses ω before the update."""
    tb0 = R[0, 0] * ang[0] + R[1, 0] * ang[1] + R[2, 0] * ang[2]
    tb1 = R[0, 1] * ang[0] + R[1, 1] * ang[1] + R[2, 1] * ang[2]
    tb2 = R[0, 2] * ang[0] + R[1, 2] * ang[1] + R[2, 2] * ang[2]
    I0, I1, I2 = inertia[0], inertia[1], inertia[2]
    w0, w1, w2 = tw[0], tw[1], tw[2]
    tw[0] += a * (tb0 - b * (I2 - I1) * w1 * w2) / I0
    tw[1] += a * (tb1 - b * (I0 - I2) * w2 * w0) / I1
    tw[2] += a * (tb2 - b * (I1 - I0) * w0 * w1) / I2


# ---------------------------------------------------------------- threads
@njit(cache=True, inline="always")
def taut_thread(pos, a, b, rest):
    """``(taut, l, ex, ey, ez)`` of a thread from ``a`` to ``b``: whether it is longer than ``rest``,
    and then its length and unit direction (a slack thread carries nothing)."""
    dx = pos[b, 0] - pos[a, 0]
    dy = pos[b, 1] - pos[a, 1]
    dz = pos[b, 2] - pos[a, 2]
    l2 = dx * dx + dy * dy + dz * dz
    if l2 <= rest * rest:
        return False, 0.0, 0.0, 0.0, 0.0
    l = math.sqrt(l2)
    il = 1.0 / l
    return True, l, dx * il, dy * il, dz * il


# ---------------------------------------------------------------- contact geometry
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


# A sphere whose centre lies further than this beyond the cylinder's slab (|y| > H + r) or outside
# its (Rc + r) shell cannot touch it; the margin is far above the rounding of the exact test (a few
# 1e-14 m at these distances), so rejecting on it first changes no result, only skips square roots.
CONTACT_REJECT_MARGIN = 1e-9


@njit(cache=True, inline="always")
def sphere_penetration(R, rx, ry, rz, r, Rc, H):
    """Penetration of a sphere of radius ``r`` at offset ``(rx, ry, rz)`` from the target's centre
    (world frame) into the capped cylinder of rotation ``R``, and the world-frame outward normal:
    ``(pen, wx, wy, wz)``; ``pen <= 0`` means no contact.

    Most spheres near the target touch nothing, so the body-frame coordinates are tested against the
    shell and the slab first, with squares only (:data:`CONTACT_REJECT_MARGIN`): the exact distance,
    its square roots and divisions are computed only for the few that may touch. The shell goes first:
    a net wrapped around the rocket body lies mostly within its length but off its surface, so the
    shell rejects most of what the slab lets through (the order of the two tests changes no result)."""
    lx = R[0, 0] * rx + R[1, 0] * ry + R[2, 0] * rz  # body frame (cylinder axis = body y)
    lz = R[0, 2] * rx + R[1, 2] * ry + R[2, 2] * rz
    shell = Rc + r + CONTACT_REJECT_MARGIN
    if lx * lx + lz * lz > shell * shell:
        return 0.0, 0.0, 0.0, 0.0
    ly = R[0, 1] * rx + R[1, 1] * ry + R[2, 1] * rz
    if abs(ly) - H > r + CONTACT_REJECT_MARGIN:
        return 0.0, 0.0, 0.0, 0.0
    dist, nx, ny, nz = cylinder_distance(lx, ly, lz, Rc, H)
    wx = R[0, 0] * nx + R[0, 1] * ny + R[0, 2] * nz
    wy = R[1, 0] * nx + R[1, 1] * ny + R[1, 2] * nz
    wz = R[2, 0] * nx + R[2, 1] * ny + R[2, 2] * nz
    return r - dist, wx, wy, wz


@njit(cache=True, inline="always")
def contact_candidate(pos, i, radius, tx, bound2, R, Rc, H):
    """Body ``i`` against the target (broad phase, then the exact test): ``(pen, wx, wy, wz, rx, ry,
    rz)``, its penetration (≤ 0: no contact), the world-frame outward normal and its offset from the
    target's centre."""
    r = radius[i]
    if r <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    rx = pos[i, 0] - tx[0]
    ry = pos[i, 1] - tx[1]
    rz = pos[i, 2] - tx[2]
    if rx * rx + ry * ry + rz * rz > bound2:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    pen, wx, wy, wz = sphere_penetration(R, rx, ry, rz, r, Rc, H)
    return pen, wx, wy, wz, rx, ry, rz


@njit(cache=True, inline="always")
def any_near_target(pos, radius, tx, bound2) -> bool:
    """Whether any body with a contact radius passes :func:`contact_candidate`'s broad phase (a NaN
    position does): when none does, a contact pass would change nothing and can be skipped. One
    branch-free sweep (an OR of the per-body tests), cheaper than the pass it saves while the net is
    far from the target (the deployment and most of the burn: ≈ 10 % of a deployment step, measured)."""
    near = 0
    for i in range(pos.shape[0]):
        rx = pos[i, 0] - tx[0]
        ry = pos[i, 1] - tx[1]
        rz = pos[i, 2] - tx[2]
        near |= (radius[i] > 0.0) & ~(rx * rx + ry * ry + rz * rz > bound2)
    return near != 0


# ---------------------------------------------------------------- tether, closing pairs
@njit(cache=True, inline="always")
def pair_gap(pos, a, b):
    """``(dx, dy, dz, l)``: the vector from body ``a`` to body ``b`` and its length."""
    dx = pos[b, 0] - pos[a, 0]
    dy = pos[b, 1] - pos[a, 1]
    dz = pos[b, 2] - pos[a, 2]
    return dx, dy, dz, math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def tether_gap(pos, centre, chaser, winch_z):
    """``(dx, dy, dz, l)``: from the winch on the chaser's −Z face to the net's centre node."""
    dx = pos[centre, 0] - pos[chaser, 0]
    dy = pos[centre, 1] - pos[chaser, 1]
    dz = pos[centre, 2] - (pos[chaser, 2] + winch_z)
    return dx, dy, dz, math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, inline="always")
def locked_tether_law(s, mass, n_flying, chaser, p):
    """``(k, c)`` of the locked tether of rest length ``s``: ``k = EA/max(s, 1 m)`` (below 1 m the real
    stiffness would outrun the explicit step; a real mission locks at ~38 m) and ``c = 2ζ√(k·m_red)``.

    ``m_red`` pairs the chaser with the mass the tether actually moves — the whole flying net, its
    nodes and MUs (the first ``n_flying`` bodies) — not with the centre node it is tied to: the mode
    that matters is the ~15 kg net snapping on the tether when the winch locks, and a damping sized for
    the 10 g centre node gave that mode a damping ratio of ≈ 0.003 instead of the tether's ζ."""
    k = p[P_TETHER_EA] / max(s, 1.0)
    m_fly = 0.0
    for i in range(n_flying):
        m_fly += mass[i]
    mred = m_fly * mass[chaser] / (m_fly + mass[chaser])
    return k, 2.0 * p[P_TETHER_ZETA] * math.sqrt(k * mred)


@njit(cache=True, inline="always")
def shift_pair(x, a, b, ca, cb, ex, ey, ez) -> None:
    """Equal and opposite along an axis ``e``: body ``a``'s row of ``x`` (positions, velocities or
    forces) changes by −ca·e, body ``b``'s by +cb·e — a constraint's correction or a pair's force."""
    x[a, 0] -= ca * ex
    x[a, 1] -= ca * ey
    x[a, 2] -= ca * ez
    x[b, 0] += cb * ex
    x[b, 1] += cb * ey
    x[b, 2] += cb * ez


@njit(cache=True, inline="always")
def payout_is_massless(p) -> bool:
    """``tether.mass_model = "massless"``: no line density and no drum inertia."""
    return p[P_LINE_DENSITY] == 0.0 and p[P_WINCH_INERTIA] == 0.0


@njit(cache=True, inline="always")
def spool_freely(st, l_t) -> None:
    """The unlocked, massless winch pays out whatever is pulled, with no tension."""
    if l_t > st[S_PAYOUT]:
        st[S_PAYOUT] = l_t


@njit(cache=True, inline="always")
def pay_out(pos, vel, mass, st, p, centre, chaser, h, with_velocity) -> None:
    """The unlocked winch over one step ``h``, on positions already advanced by the step.

    The line and the drum are one body of inertia ``m_line = ρ·s + I_w/r_w²`` moving at the payout
    rate ``u`` (``st[S_PAYOUT_RATE]``); first the stored line taken up to ``u`` slows it
    (``m_line·u' = −ρ·u²``, integrated implicitly), then it pays out ``u·h``, and if the centre node
    is further from the winch than the paid-out length the inextensible line is projected back to it,
    the correction shared by the centre node, the chaser and the line in proportion to their inverse
    masses (an inelastic, tension-only constraint). ``with_velocity``: an integrator that carries
    velocities (the explicit reference) gets the same correction divided by ``h`` on them; XPBD takes
    its velocities from the positions. Only for an inertial payout (:func:`payout_is_massless` false)."""
    dx, dy, dz, l_t = tether_gap(pos, centre, chaser, p[P_WINCH_OFFSET_Z])
    rho = p[P_LINE_DENSITY]
    s = st[S_PAYOUT]
    m_line = rho * s + p[P_WINCH_INERTIA]
    u = st[S_PAYOUT_RATE]
    if u > 0.0:
        u = u / (1.0 + rho * u * h / m_line)
    s_new = s + u * h
    gap = l_t - s_new
    if gap > 0.0:
        w_c = 1.0 / mass[centre]
        w_ch = 1.0 / mass[chaser]
        w_l = 1.0 / m_line
        dlam = gap / (w_c + w_ch + w_l)
        ex = dx / l_t
        ey = dy / l_t
        ez = dz / l_t
        shift_pair(pos, centre, chaser, w_c * dlam, w_ch * dlam, ex, ey, ez)
        if with_velocity:
            shift_pair(vel, centre, chaser, w_c * dlam / h, w_ch * dlam / h, ex, ey, ez)
        s_new += w_l * dlam
        u = (s_new - s) / h
    st[S_PAYOUT] = s_new
    st[S_PAYOUT_RATE] = u


@njit(cache=True, inline="always")
def tether_is_discretised(p) -> bool:
    """``tether.mass_model = "discretised"``: the paid-out line is a chain of lumped masses."""
    return p[P_SEG_LEN] > 0.0


@njit(cache=True, inline="always")
def last_paid_out(st, centre, chaser) -> int:
    """The body the discretised tether's winch end is tied to: the last lumped mass paid out (the
    masses are bodies ``chaser + 1 …`` in payout order), or the net's centre node before the first."""
    n = int(st[S_TETHER_N])
    return centre if n == 0 else chaser + n


@njit(cache=True, inline="always")
def leave_drum(pos, vel, mass, st, p, chaser, i) -> None:
    """Lumped mass ``i``, the next on the drum, leaves it: placed on the winch at the chaser's velocity
    (the stored line is at rest on the drum), its mass taken from the chaser's, so the momentum is
    unchanged; the count of paid-out masses grows by one."""
    pos[i, 0] = pos[chaser, 0]
    pos[i, 1] = pos[chaser, 1]
    pos[i, 2] = pos[chaser, 2] + p[P_WINCH_OFFSET_Z]
    vel[i, 0] = vel[chaser, 0]
    vel[i, 1] = vel[chaser, 1]
    vel[i, 2] = vel[chaser, 2]
    mass[chaser] -= mass[i]
    st[S_TETHER_N] += 1.0


@njit(cache=True)
def release_segment(pos, vel, mass, st, p, centre, chaser) -> int:
    """The free winch of the discretised tether over one step, on positions already advanced by it.

    The winch spools freely: between it and the last paid-out body there is no tension, and the rest
    length there follows the distance (``st[S_SPOOL]``, never reeled back). Once that distance reaches a
    segment length, the next lumped mass leaves the drum: placed on the winch at the chaser's velocity
    (the stored line is at rest on the drum) with its mass taken from the chaser's, so the momentum is
    unchanged; the taut segment then pulls it out — the stored line taken up from rest, which on a
    continuous line is the pull ρ·u². Returns the released body's index, or −1 (also once the drum is
    empty: from then on the spool pays out massless line). ``st[S_PAYOUT]``: the paid-out length."""
    wz = p[P_WINCH_OFFSET_Z]
    seg = p[P_SEG_LEN]
    n = int(st[S_TETHER_N])
    j = last_paid_out(st, centre, chaser)
    dx, dy, dz, l = tether_gap(pos, j, chaser, wz)
    i = chaser + 1 + n
    if l >= seg and i < pos.shape[0]:
        leave_drum(pos, vel, mass, st, p, chaser, i)
        st[S_SPOOL] = 0.0
        st[S_PAYOUT] = (n + 1) * seg
        return i
    if l > st[S_SPOOL]:
        st[S_SPOOL] = l
        st[S_PAYOUT] = n * seg + l
    return -1


@njit(cache=True, inline="always")
def brake_slips(st, p, slip, chain) -> None:
    """The locked winch's brake paid out ``slip`` (m) at its tension: the line's rest length at the
    winch grows by it, and so do the paid-out length and the brake's dissipated energy, tension × slip."""
    if chain:
        st[S_SPOOL] += slip
    st[S_PAYOUT] += slip
    st[S_BRAKE_WORK] += p[P_BRAKE_TENSION] * slip


@njit(cache=True)
def brake_release(pos, vel, mass, st, p, chaser) -> int:
    """The braked winch of the discretised tether after a step: once the line paid out at the winch
    reaches a segment's length, the next lumped mass leaves the drum as from the free winch
    (:func:`leave_drum`), and the winch's rest length keeps what is beyond the segment. Returns the released
    body's index, or −1 (also with the drum empty: the spool then pays out massless line)."""
    seg = p[P_SEG_LEN]
    i = chaser + 1 + int(st[S_TETHER_N])
    if st[S_SPOOL] < seg or i >= pos.shape[0]:
        return -1
    leave_drum(pos, vel, mass, st, p, chaser, i)
    st[S_SPOOL] -= seg
    return i


@njit(cache=True, inline="always")
def spool_law(rest, mass, j, chaser, p):
    """``(k, c)`` of the locked winch's segment of rest length ``rest`` (the discretised tether):
    ``k = EA/max(rest, segment length)`` (a segment paid out a few mm before the lock would outrun
    the explicit step) and ``c = 2ζ√(k·m_red)`` on its two ends, like every other segment."""
    k = p[P_TETHER_EA] / max(rest, p[P_SEG_LEN])
    mred = mass[j] * mass[chaser] / (mass[j] + mass[chaser])
    return k, 2.0 * p[P_TETHER_ZETA] * math.sqrt(k * mred)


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


@njit(cache=True, inline="always")
def lock_if_close(q, a, b, l, mass, locked, lock_len, lock_k, lock_c, lock_step, p, step_index) -> bool:
    """The closing rule: an open pair closer than the lock distance locks (returns True)."""
    if l < p[P_LOCK_DIST]:
        lock_pair(q, a, b, l, mass, locked, lock_len, lock_k, lock_c, lock_step, p, step_index)
        return True
    return False


# ---------------------------------------------------------------- thrusters and propellant
@njit(cache=True, inline="always")
def burn_propellant(mass, st, thrust_mag, p, dt, n_net) -> None:
    """One step of burn: each MU's full-thrust-equivalent burn time grows by ``dt·|f_k|/F`` and its
    dynamic mass falls with it, floored at the dry mass (the reported fuel is not floored)."""
    st[S_BURN] += dt
    for k in range(4):
        st[S_MU_BURN + k] += dt * (thrust_mag[k] / p[P_THRUST])
        m_now = p[P_M0] - p[P_PROP_RATE] * st[S_MU_BURN + k]
        if m_now < p[P_M_DRY]:
            m_now = p[P_M_DRY]
        mass[n_net + k] = m_now


# ---------------------------------------------------------------- checks that end a kernel call
@njit(cache=True, inline="always")
def divergence_due(st, step) -> bool:
    """Whether step ``step`` of this call is a divergence-check step (every 50th since t = 0)."""
    return (int(st[S_STEP]) + step) % DIVERGENCE_CHECK_EVERY == DIVERGENCE_CHECK_EVERY - 1


@njit(cache=True, inline="always")
def too_fast(vel, vmax2) -> bool:
    """Any body faster than the divergence speed, or a non-finite velocity."""
    for i in range(vel.shape[0]):
        v2 = vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
        if not (v2 <= vmax2):  # also catches NaN
            return True
    return False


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


@njit(cache=True, inline="always")
def step_status(st, step, vel, vmax2, burning, stop_at_closing_distance, pos, mass, n_mu_end, tx, p) -> int:
    """What ends a kernel call after step ``step``: divergence (checked every 50 steps from t = 0), the
    closing distance reached during a burn (when asked to stop there), the closest approach passed
    (the distance risen ``P_CLOSEST_MARGIN`` above the burn's minimum ``st[S_MIN_DIST]``, when that
    margin is positive), or nothing (``RUNNING``)."""
    if divergence_due(st, step) and too_fast(vel, vmax2):
        return DIVERGED
    if burning and stop_at_closing_distance:
        d = net_com_distance(pos, mass, n_mu_end, tx)
        if d <= p[P_CLOSING_DIST]:
            return CLOSING_DISTANCE_REACHED
        if d < st[S_MIN_DIST]:
            st[S_MIN_DIST] = d
        elif p[P_CLOSEST_MARGIN] > 0.0 and d > st[S_MIN_DIST] + p[P_CLOSEST_MARGIN]:
            return CLOSEST_APPROACH_PASSED
    return RUNNING
