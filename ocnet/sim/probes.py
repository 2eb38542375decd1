"""Small set-ups with known answers that the kernels are verified on (tests) and measured on
(benchmarks): the same arrays the full model uses, built by hand around one mechanism."""

from __future__ import annotations

import math

import numpy as np

from ..model import layout as L
from .integrators import INTEGRATORS


def tether_snap(integrator: str, dt: float, *, speed: float = 2.0, zeta: float = 0.106) -> tuple[float, float]:
    """A net-like assembly snapping on the locked tether (38 m, the paper's 2 mm, 70 GPa line): the
    light centre node (10.6 g) tied to the tether and four 3.7 kg "MUs" behind it on stiff threads,
    all flying away from a 1600 kg chaser at ``speed`` with the tether just at its rest length, flown
    one period of the tether mode by ``integrator`` at step ``dt``. Returns (the assembly's speed back
    towards the chaser, relative to it, m/s; ω of the mode on the flying mass, rad/s)."""
    s_rest, winch_z, l_ct = 38.0, -0.75, 1.0
    n = 6  # centre node, 4 MUs, chaser
    mass = np.array([0.0106, 3.7, 3.7, 3.7, 3.7, 1600.0])
    pos = np.zeros((n, 3))
    pos[0, 2] = winch_z - s_rest
    pos[1:5, 2] = pos[0, 2] - l_ct
    vel = np.zeros((n, 3))
    vel[:5, 2] = -speed
    ti, tj = np.zeros(4, np.int64), np.arange(1, 5, dtype=np.int64)
    l0, kk = np.full(4, l_ct), np.full(4, 2.0e5)
    cc = 2 * zeta * np.sqrt(kk * mass[0] * mass[1] / (mass[0] + mass[1]))
    p = np.zeros(L.P_SIZE)
    p[L.P_DT], p[L.P_N_NET], p[L.P_CENTRE], p[L.P_CHASER] = dt, 1, 0, 5
    p[L.P_TETHER_EA] = 70e9 * math.pi * 0.002**2
    p[L.P_TETHER_ZETA] = zeta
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
