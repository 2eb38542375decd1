"""Small set-ups with known answers that the kernels are verified on (tests) and measured on
(benchmarks): the same arrays the full model uses, built by hand around one mechanism."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..actions import Plan
from ..linalg import norm
from ..model import layout as L
from ..model.system import SystemState
from ..scenario import Scenario
from .integrators import INTEGRATORS
from .mission import Stepper, ignition_state


def _line_params(dt: float, winch_z: float, zeta: float) -> np.ndarray:
    """``p`` for a hand-built assembly on the paper's tether (2 mm, 70 GPa) far from any target."""
    p = np.zeros(L.P_SIZE)
    p[L.P_DT], p[L.P_N_NET], p[L.P_CENTRE], p[L.P_CHASER] = dt, 1, 0, 5
    p[L.P_TETHER_EA] = 70e9 * math.pi * 0.002**2
    p[L.P_TETHER_ZETA] = zeta
    p[L.P_WINCH_OFFSET_Z] = winch_z
    p[L.P_TARGET_MASS], p[L.P_TARGET_RADIUS], p[L.P_TARGET_HALF_LENGTH] = 1.0, 0.1, 0.1
    p[L.P_MAX_SPEED], p[L.P_THRUST], p[L.P_M0], p[L.P_M_DRY] = 1e3, 1.0, 3.7, 1.0
    p[L.P_CONTACT_OMEGA], p[L.P_SLIP_SPEED] = 2000.0, 0.01
    p[L.P_BRAKE_TENSION] = math.inf  # the paper's hard lock
    return p


def _fly(integrator, pos, vel, mass, ti, tj, l0, kk, cc, st, p, steps, tether_locked) -> None:
    """Run the kernel on a six-body assembly (centre node, four MUs, chaser), thrusters and closing off."""
    n = pos.shape[0]
    locks = [np.zeros(12, np.int8), np.zeros(12), np.zeros(12), np.zeros(12), np.full(12, -1.0)]
    target = [np.array([1e3, 0.0, 0.0]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.ones(3)]
    INTEGRATORS[integrator](pos, vel, mass, np.zeros(n), np.zeros((n, 3)), ti, tj, l0, kk, cc,
                            np.zeros(12, np.int64), *locks, *target, np.zeros((4, 3)), np.zeros(4), st, p, steps,
                            False, False, tether_locked, False)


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
    p = _line_params(dt, winch_z, zeta)
    st = np.zeros(L.S_SIZE)
    st[L.S_PAYOUT] = s_rest
    m_fly = mass[:5].sum()
    omega = math.sqrt(p[L.P_TETHER_EA] / s_rest * (1 / m_fly + 1 / mass[5]))
    steps = int(round(2.0 * math.pi / omega / dt))  # one period: the snap and the way back
    _fly(integrator, pos, vel, mass, ti, tj, l0, kk, cc, st, p, steps, True)
    v_com = (mass[:5, None] * vel[:5]).sum(0) / m_fly
    return float(v_com[2] - vel[5, 2]), omega


def tether_payout(integrator: str, dt: float, *, rigid: bool, duration: float = 10.0, speed: float = 2.0,
                  massless: bool = False, s0: float = 1.0) -> tuple[float, float, float, float]:
    """A flying assembly leaving a chaser that does not move at ``speed``, on the unlocked winch of the
    paper's tether (17.5 g/m) and drum (0.1 kg), the line paid out to ``s0`` and at rest; flown
    ``duration`` seconds by ``integrator`` at step ``dt``. ``rigid``: the assembly is one 14.8 kg body
    on the tether; otherwise the assembly of :func:`tether_snap` (a 10.6 g centre node on the tether,
    four 3.7 kg "MUs" behind it on stiff threads). Returns (the assembly's momentum away from the
    chaser, the payout's momentum ``m_line(s)·u``, both kg m/s; the assembly's centre-of-mass speed,
    m/s; the paid-out length, m). The line's pull is internal to the assembly and the payout, so their
    momenta add up to the assembly's initial ``M·v₀`` (the stored line joins the payout from rest);
    a rigid body and the payout move together, ``(M + ρ·s + m_w/2)·v = M·v₀``, so
    ``(M + m_w/2)·(s − s₀) + ρ·(s² − s₀²)/2 = M·v₀·t``."""
    winch_z, l_ct = -0.75, 1.0
    mass = np.array([0.0106, 3.7, 3.7, 3.7, 3.7, 1e12])  # a chaser that does not move: u is the rate
    pos = np.zeros((6, 3))
    pos[0, 2] = winch_z - s0
    pos[1:5, 2] = pos[0, 2] - l_ct
    vel = np.zeros((6, 3))
    vel[:5, 2] = -speed
    ti, tj = np.zeros(4, np.int64), np.arange(1, 5, dtype=np.int64)
    l0, kk = np.full(4, l_ct), np.full(4, 2.0e5)
    cc = 2 * 0.106 * np.sqrt(kk * mass[0] * mass[1] / (mass[0] + mass[1]))
    n_fly = 5
    if rigid:  # the whole mass on the tether's end; the "MUs" weigh nothing and fly free, off the line
        mass[0], mass[1:5] = mass[:5].sum(), 1e-9
        pos[1:5, 0] = 100.0 * np.arange(1, 5)
        ti, tj, l0, kk, cc = ti[:0], tj[:0], l0[:0], kk[:0], cc[:0]
        n_fly = 1
    p = _line_params(dt, winch_z, 0.106)
    if not massless:
        p[L.P_LINE_DENSITY], p[L.P_WINCH_INERTIA] = 1390.0 * math.pi * 0.002**2, 0.5 * 0.1
    st = np.zeros(L.S_SIZE)
    st[L.S_PAYOUT] = s0
    _fly(integrator, pos, vel, mass, ti, tj, l0, kk, cc, st, p, int(round(duration / dt)), False)
    p_fly = float(-(mass[:n_fly] * vel[:n_fly, 2]).sum())
    s = float(st[L.S_PAYOUT])
    m_line = p[L.P_LINE_DENSITY] * s + p[L.P_WINCH_INERTIA]
    return p_fly, m_line * float(st[L.S_PAYOUT_RATE]), p_fly / mass[:n_fly].sum(), s


def discretised_payout(integrator: str, dt: float, segment_m: float, *, duration: float = 10.0,
                       speed: float = 2.0, mass_kg: float = 14.8) -> tuple[float, float]:
    """A rigid body of ``mass_kg`` leaving a chaser that does not move at ``speed``, on the free winch
    of the discretised tether (the paper's line, 17.5 g/m, a lumped mass every ``segment_m``), the line
    not yet paid out; flown ``duration`` seconds by ``integrator`` at step ``dt``. Returns (the body's
    distance from the winch at the end, m; the continuous line's answer, m). A continuous, inextensible
    line taken up from rest moves with the body, so ``(M + ρ·s)·v = M·v₀`` and ``M·s + ρ·s²/2 =
    M·v₀·t``; the lumped line carries the masses paid out so far (the one being paid out weighs nothing
    yet) and snaps at each pickup, so its answer converges to the continuum's as the segments shrink."""
    winch_z = -0.75
    rho = 1390.0 * math.pi * 0.002**2
    m_seg = rho * segment_m
    n_stored = int(math.ceil(1.5 * speed * duration / segment_m))
    mass = np.concatenate([[mass_kg], np.full(4, 1e-9), [1e12], np.full(n_stored, m_seg)])
    pos = np.zeros((mass.size, 3))
    pos[1:5, 0] = 1e3 * np.arange(1, 5)  # the "MUs": weightless, far away, on no thread
    pos[0, 2] = winch_z - 1e-3
    pos[6:, 2] = winch_z
    vel = np.zeros_like(pos)
    vel[0, 2] = -speed
    p = _line_params(dt, winch_z, 0.106)
    k = p[L.P_TETHER_EA] / segment_m
    p[L.P_SEG_LEN], p[L.P_SEG_K] = segment_m, k
    p[L.P_SEG_C0] = 2.0 * 0.106 * math.sqrt(k * mass_kg * m_seg / (mass_kg + m_seg))
    p[L.P_SEG_C] = 2.0 * 0.106 * math.sqrt(k * 0.5 * m_seg)
    st = np.zeros(L.S_SIZE)
    st[L.S_SPOOL] = st[L.S_PAYOUT] = 1e-3
    empty_f, empty_i = np.zeros(0), np.zeros(0, np.int64)
    _fly(integrator, pos, vel, mass, empty_i, empty_i, empty_f, empty_f, empty_f, st, p,
         int(round(duration / dt)), False)
    # M s + ρ s²/2 = M v₀ t: the continuum's paid-out length
    s = (-mass_kg + math.sqrt(mass_kg**2 + 2.0 * rho * mass_kg * speed * duration)) / rho
    return float(winch_z - pos[0, 2]), s


def tether_wave(
dt: float, segment_m: float, *, length_m: float = 50.0, strain: float = 1e-4,
                zeta: float = 0.106, integrator: str = "reference") -> tuple[float, float]:
    """The axial wave along the discretised tether (the paper's 2 mm, 70 GPa, 1390 kg/m³ line) held
    by the locked winch of a chaser that does not move: the line, ``length_m`` of lumped masses every
    ``segment_m``, hangs straight and evenly stretched by ``strain`` from the winch to a free end of
    one segment's mass, all at rest; let go, the free end unloads and the unloading front runs to the
    winch. Returns (when the winch's tension has fallen to half its initial value, s; the
    continuum's travel time ``length_m / √(E/ρ)``, s)."""
    winch_z = -0.75
    n = int(round(length_m / segment_m)) - 1  # lumped masses between the free end and the winch
    rho_a = 1390.0 * math.pi * 0.002**2
    m_seg = rho_a * segment_m
    mass = np.concatenate([[m_seg], np.full(4, 1e-9), [1e12], np.full(n, m_seg)])
    pos = np.zeros((mass.size, 3))
    pos[1:5, 0] = 1e3 * np.arange(1, 5)  # the "MUs": weightless, far away, on no thread
    stretched = segment_m * (1.0 + strain)
    pos[0, 2] = winch_z - (n + 1) * stretched
    pos[6:, 2] = winch_z - (n - np.arange(n)) * stretched
    vel = np.zeros_like(pos)
    p = _line_params(dt, winch_z, zeta)
    k = p[L.P_TETHER_EA] / segment_m
    p[L.P_SEG_LEN], p[L.P_SEG_K] = segment_m, k
    p[L.P_SEG_C0] = p[L.P_SEG_C] = 2.0 * zeta * math.sqrt(k * 0.5 * m_seg)
    st = np.zeros(L.S_SIZE)
    st[L.S_TETHER_N], st[L.S_SPOOL], st[L.S_PAYOUT] = n, segment_m, length_m
    empty_f, empty_i = np.zeros(0), np.zeros(0, np.int64)
    travel = length_m / math.sqrt(70e9 / 1390.0)
    t0 = k * (segment_m * strain)
    for step in range(1, int(round(3.0 * travel / dt))):
        _fly(integrator, pos, vel, mass, empty_i, empty_i, empty_f, empty_f, empty_f, st, p, 1, True)
        gap = math.dist(pos[-1], (0.0, 0.0, winch_z))
        if k * (gap - segment_m) < 0.5 * t0:
            return step * dt, travel
    raise RuntimeError("the unloading front never reached the winch")


class Snap(NamedTuple):

    """The net's centre of mass on the locked tether: its speed away from the chaser when the winch
    locks, the fastest it then comes back (both relative to the chaser, m/s), and when (s after the lock)."""

    speed_in: float
    speed_back: float
    turnaround_s: float

    @property
    def restitution(self) -> float:
        return self.speed_back / self.speed_in


def closing_state(scenario: Scenario, plan: Plan) -> SystemState:
    """The full model's state at the closing instant of ``plan`` (flown by ``scenario``'s integrator,
    deployment from this process's cache), with the target moved 10 km aside so the net meets nothing."""
    model, state = ignition_state(scenario, plan.m0_kg)
    runner = Stepper.holding(scenario, plan, state)
    status, _ = runner.advance(int(round(scenario.thrusters.closing_cap_s / model.dt)), burning=True,
                               closing=False, tether_locked=False, stop=True)
    if status != L.CLOSING_DISTANCE_REACHED:
        raise ValueError(f"the plan does not reach the closing distance (kernel status {status})")
    state = runner.s.copy()
    state.target_pos[0] += 1e4
    return state


def closing_snap(scenario: Scenario, plan: Plan, state: SystemState, integrator: str, dt: float, *,
                 duration_s: float = 6.0, sample_s: float = 0.002) -> Snap:
    """The whole flying net snapping on the tether as the winch locks at closing — the mode
    :func:`tether_snap` isolates on one node, here with the net's own shape and mass — flown from
    ``state`` (:func:`closing_state`) by ``integrator`` at step ``dt``: thrusters off, winch locked,
    closing mechanism idle, nothing to hit, for ``duration_s``. The centre of mass's speed along the
    line from the chaser is sampled every ``sample_s``."""
    runner = Stepper.holding(scenario.flown_by(integrator, dt), plan, state)
    n, chaser = runner.model.n_net + 4, runner.model.chaser_index

    def speed_away() -> float:
        s = runner.s
        w = s.mass[:n, None]
        line = (w * s.pos[:n]).sum(0) / w.sum() - s.pos[chaser]
        rel = (w * s.vel[:n]).sum(0) / w.sum() - s.vel[chaser]
        return float((rel * line).sum()) / norm(line)

    every = max(1, int(round(sample_s / runner.model.dt)))
    speeds = [speed_away()]
    for _ in range(int(round(duration_s / (every * runner.model.dt)))):
        runner.advance(every, burning=False, closing=False, tether_locked=True, stop=False)
        speeds.append(speed_away())
    k = int(np.argmin(speeds))
    return Snap(speeds[0], -speeds[k], k * every * runner.model.dt)
