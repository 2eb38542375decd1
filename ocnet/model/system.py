"""Scenario (+ the MUs' initial mass and thrust) -> the flat arrays the kernels integrate.

This is where every modelling choice of model §1 (the documentation's model page) becomes a number:

* **Node masses**: half of each adjacent thread's mass plus the knot mass; a corner node also gets half
  of its corner thread; an MU gets the other half on top of its own (wet) mass.
* **Thread stiffness and damping**: ``k = E·A/l0`` and ``c = 2·ζ·sqrt(k·m_red)`` with ``m_red`` the
  reduced mass of the thread's two end bodies, so ζ is the damping ratio of that two-body oscillator.
* **Main tether**: a single tension-only Kelvin–Voigt element from the centre node to the winch on the
  chaser's −Z face. While the winch spools freely its rest length follows the distance (no tension);
  when it locks the rest length is frozen and ``k = E·A/max(L, 1 m)`` (the floor keeps a
  very short locked tether inside the explicit step's stability limit) and ``c = 2ζ·sqrt(k·m_red)`` with
  ``m_red`` pairing the chaser with the whole flying net (nodes and MUs), the mass the tether moves when
  the winch locks — not with the 10 g centre node it is tied to.
* **The tether's mass in flight.** ``tether.mass_model = "discretised"`` (the default, the paper's
  tether) is described last; ``"massless"``: the paid-out tether is massless and the free winch pays out
  whatever is pulled, with no tension; the tether's mass at its nominal length (0.87 kg at 49 m) stays
  with the chaser, on the drum. ``"inertial"``: a taut, inextensible line paid out from a chaser that
  barely moves travels along itself at the payout rate ``u`` over its whole paid-out length ``s`` (the
  paper's tether is a chain of rigid bodies), and the drum's rim turns at ``u`` too; so the payout is a
  one-dimensional body of inertia ``m_line = ρ·s + I_w/r_w²`` (ρ the line's mass per metre, 17.5 g/m;
  the winch a solid cylinder, ``I_w/r_w² = m_w/2``) tied to the centre node by an inextensible,
  tension-only constraint, and the stored line, at rest until it is paid out, is taken up to ``u`` by a
  pull of ``ρ·u²`` (``m_line·u' = T − ρ·u²``). A rigid body coasting on it keeps
  ``(M + m_line(s))·v = M·v₀`` (tested). The reaction goes to the chaser, so the bodies' linear
  momentum is conserved; the line's sideways swing is not modelled. It adds 1–2 % to the paper's optima's fuel and pulls the net's
  centre metres further back into a deeper bag, which flips captures (RESULTS.md).
  Lumping the paid-out mass on the centre node (tried first) turned that node into a 0.4 kg "tent
  pole" trailing metres behind the rest of the net, which no real, distributed tether does.
  ``"discretised"`` (the paper's tether, a chain of bodies): a lumped mass ``m = ρ·A·l`` every
  ``tether.segment_length_m`` = ``l``, bodies ``chaser + 1 …`` in payout order, on tension-only
  spring–dampers ``k = EA/l``, ``c = 2ζ√(k·m_red)`` (the net's thread law). The drum holds
  :data:`DRUM_CAPACITY` × the nominal length of them, parked at the winch and weighed in the chaser;
  the free winch releases the next one when the last paid-out body is ``l`` from it (at the chaser's
  velocity: the stored line is taken up from rest, so momentum is unchanged) and the segment ahead
  pulls it out. Locked, the winch's segment keeps its length, ``k = EA/max(length, l)``. It is the
  default, the paper's tether, the one the shipped artefacts are re-derived on (``python
  benchmarks/rebuild.py``; RESULTS.md says which still are the massless line's); the other two are
  options.
* **Chaser**: a translating point mass (its attitude is not modelled: it is uncontrolled, 1600 kg, and
  only pulled by the tether). The tether's torque about the chaser's centre is therefore dropped, so
  once the locked tether is taut the system's linear momentum is conserved but its angular momentum
  is not exactly (tests check both where they hold).
* **Target**: a rigid capped cylinder oriented so its body y axis lies along ``target.axis``, with the
  principal inertia of a thin-walled shell by default (``I_axis = m r²``, ``I_perp = m(r²/2 + L²/12)``:
  a rocket stage's mass is in its skin, tanks and engine aside) or of a solid cylinder
  (``target.inertia_model = "solid"``: ``m r²/2``, ``m(3r² + L²)/12``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import OcnetInputError
from ..linalg import matvec, norm
from ..scenario import Scenario
from . import layout as K
from .frames import quat_from_y_to, quat_matrix
from .net import NetTopology, build_topology, grid_positions


@dataclass
class SystemState:
    """The mutable state of a mission, as flat arrays (copied, never shared, between missions)."""

    pos: np.ndarray  # (N, 3) m
    vel: np.ndarray  # (N, 3) m/s
    mass: np.ndarray  # (N,) kg (MU entries fall during the burn)
    target_pos: np.ndarray  # (3,) m
    target_vel: np.ndarray  # (3,) m/s
    target_quat: np.ndarray  # (4,) (w, x, y, z) body -> world
    target_omega: np.ndarray  # (3,) rad/s, body frame
    scalars: np.ndarray  # (S_SIZE,) step count, tether payout, burn time, per-MU burn (ocnet.model.layout)
    locked: np.ndarray  # (12,) int8
    lock_len: np.ndarray  # (12,) m
    lock_k: np.ndarray  # (12,) N/m
    lock_c: np.ndarray  # (12,) N s/m
    lock_step: np.ndarray  # (12,) step index at which each pair locked (-1: not locked)

    def copy(self) -> "SystemState":
        return SystemState(**{k: v.copy() for k, v in self.__dict__.items()})


@dataclass
class SystemModel:
    """Constant arrays describing the system, plus the initial state."""

    topology: NetTopology
    n_net: int
    mu_index: np.ndarray  # (4,) body index of each MU
    chaser_index: int
    radius: np.ndarray  # (N,) contact radius (0: no contact)
    thread_i: np.ndarray
    thread_j: np.ndarray
    thread_l0: np.ndarray
    thread_k: np.ndarray
    thread_c: np.ndarray
    ring: np.ndarray  # (12,) body indices of the closing attachment points, ring order
    target_inertia: np.ndarray  # (3,) kg m^2 principal, body frame (axis = body y)
    params: np.ndarray  # (P_SIZE,)
    integrator: str  # "fast" or "reference"
    initial: SystemState
    net_mass_kg: float
    tether_mass_kg: float

    @property
    def dt(self) -> float:
        return float(self.params[K.P_DT])

    @property
    def n_bodies(self) -> int:
        return self.radius.shape[0]


DRUM_CAPACITY = 1.5
"""The discretised tether's drum holds this many times the nominal tether length as lumped masses
(beyond it a mission has long missed; the spool then pays out massless line)."""


def line_in_flight(tether) -> tuple[float, float]:
    """What the paid-out main tether moves in flight under its ``mass_model``: (its mass per metre,
    kg/m; the drum's inertia over its radius squared, I/r², kg) — (0, 0) massless, (ρ·A, m_w/2)
    inertial, (ρ·A, 0) discretised (its drum spools freely; the line's masses are bodies)."""
    if tether.mass_model == "massless":
        return 0.0, 0.0
    rho_a = tether.density_kg_m3 * math.pi * tether.radius_m**2
    return rho_a, (0.5 * tether.winch_mass_kg if tether.mass_model == "inertial" else 0.0)


def _thread_mass(radius_m: float, density: float, length_m: float) -> float:
    return density * math.pi * radius_m**2 * length_m


def target_inertia(mass_kg: float, radius_m: float, length_m: float, model: str) -> np.ndarray:
    """Principal moments (kg m², body x, y = axis, z) of a cylinder of mass ``mass_kg``: a thin-walled
    open shell (``"shell"``: I_axis = m r², I_⊥ = m (r²/2 + L²/12), the mass of a rocket stage sits in
    its skin) or a solid one (``"solid"``: m r²/2 and m (3r² + L²)/12)."""
    if model == "shell":
        axial, transverse = mass_kg * radius_m**2, mass_kg * (radius_m**2 / 2.0 + length_m**2 / 12.0)
    elif model == "solid":
        axial, transverse = 0.5 * mass_kg * radius_m**2, mass_kg * (3 * radius_m**2 + length_m**2) / 12.0
    else:
        raise OcnetInputError("target.inertia_model", f"{model!r} is not allowed; allowed: shell, solid")
    return np.array([transverse, axial, transverse])


def build_model(scenario: Scenario, *, m0_kg: float, thrust_n: float) -> SystemModel:
    """Build the lumped-mass system of ``scenario`` with MUs of initial mass ``m0_kg`` whose thrust
    magnitude is at most ``thrust_n`` (N); the thrust itself is a control input of the kernels."""
    if not m0_kg >= scenario.mu.dry_mass_kg:
        raise OcnetInputError("m0_kg", f"{m0_kg:g} kg is below the MU dry mass {scenario.mu.dry_mass_kg:g} kg")
    if not thrust_n > 0.0:
        raise OcnetInputError("thrust_n", f"{thrust_n:g} N must be positive")
    net, mu, teth, tgt = scenario.net, scenario.mu, scenario.tether, scenario.target
    n = scenario.nodes_per_side
    topo = build_topology(n)
    n_net = topo.n_nodes
    mu_index = np.arange(n_net, n_net + 4)
    chaser = n_net + 4
    winch_z = -0.5 * scenario.chaser.side_length_m
    nominal_length = abs(tgt.position_m[2] - winch_z)
    discretised = teth.mass_model == "discretised"
    seg = teth.segment_length_m
    n_stored = int(math.ceil(DRUM_CAPACITY * nominal_length / seg)) if discretised else 0
    N = n_net + 5 + n_stored

    # ---- masses
    l0 = net.mesh_length_m
    m_thread = _thread_mass(net.thread_radius_m, net.density_kg_m3, l0)
    mass = np.zeros(N)
    mass[:n_net] = net.knot_mass_kg
    np.add.at(mass, topo.threads[:, 0], 0.5 * m_thread)
    np.add.at(mass, topo.threads[:, 1], 0.5 * m_thread)
    m_ct = _thread_mass(mu.corner_thread_radius_m, net.density_kg_m3, mu.corner_thread_length_m)
    mass[topo.corners] += 0.5 * m_ct
    mass[mu_index] = m0_kg + 0.5 * m_ct
    m_tether = _thread_mass(teth.radius_m, teth.density_kg_m3, nominal_length)
    mass[chaser] = scenario.chaser.mass_kg + teth.winch_mass_kg + m_tether
    m_seg = _thread_mass(teth.radius_m, teth.density_kg_m3, seg)
    if discretised:  # the line on the drum: its lumped masses wait on the winch, weighed in the chaser
        mass[chaser + 1:] = m_seg
        mass[chaser] += n_stored * m_seg - m_tether
    net_mass = float(mass[:n_net].sum())

    # ---- threads: net threads then the four corner threads
    E_A_net = net.youngs_modulus_pa * math.pi * net.thread_radius_m**2
    E_A_ct = net.youngs_modulus_pa * math.pi * mu.corner_thread_radius_m**2
    ti = np.concatenate([topo.threads[:, 0], topo.corners])
    tj = np.concatenate([topo.threads[:, 1], mu_index])
    rest = np.concatenate([np.full(len(topo.threads), l0), np.full(4, mu.corner_thread_length_m)])
    k = np.concatenate([np.full(len(topo.threads), E_A_net / l0), np.full(4, E_A_ct / mu.corner_thread_length_m)])
    mred = mass[ti] * mass[tj] / (mass[ti] + mass[tj])
    c = 2.0 * net.damping_ratio * np.sqrt(k * mred)

    # ---- stowed state: a flat square of side stowed_side_length_m in front of the chaser's -Z face
    scale = net.stowed_side_length_m / net.side_length_m
    z0 = winch_z - net.stowed_distance_m
    pos = np.zeros((N, 3))
    pos[:n_net, :2] = grid_positions(n, net.mesh_length_m * scale)
    pos[:n_net, 2] = z0
    outward = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float) / math.sqrt(2.0)
    pos[mu_index, :2] = pos[topo.corners, :2] + outward * mu.corner_thread_length_m * scale
    pos[mu_index, 2] = z0
    pos[chaser + 1:, 2] = winch_z
    vel = np.zeros((N, 3))
    th_e = math.radians(mu.shooting_angle_deg)
    v_xy = mu.ejection_speed_m_s * math.sin(th_e) / math.sqrt(2.0)
    vel[mu_index, :2] = np.sign(outward) * v_xy
    vel[mu_index, 2] = -mu.ejection_speed_m_s * math.cos(th_e)

    radius = np.zeros(N)
    radius[:n_net] = net.node_radius_m
    radius[mu_index] = mu.radius_m

    ring = topo.ring_bodies

    r_t = 0.5 * tgt.diameter_m
    inertia = target_inertia(tgt.mass_kg, r_t, tgt.length_m, tgt.inertia_model)
    q0 = quat_from_y_to(tgt.axis)
    w_world = np.asarray(tgt.angular_velocity_rad_s, float)
    w_body = matvec(quat_matrix(q0).T, w_world)

    p = np.zeros(K.P_SIZE)
    p[K.P_DT] = scenario.time_step_s
    p[K.P_N_NET] = n_net
    p[K.P_CENTRE] = topo.centre
    p[K.P_CHASER] = chaser
    p[K.P_TETHER_EA] = teth.youngs_modulus_pa * math.pi * teth.radius_m**2
    p[K.P_TETHER_ZETA] = teth.damping_ratio
    p[K.P_WINCH_OFFSET_Z] = winch_z
    p[K.P_TARGET_MASS] = tgt.mass_kg
    p[K.P_TARGET_RADIUS] = r_t
    p[K.P_TARGET_HALF_LENGTH] = 0.5 * tgt.length_m
    p[K.P_CONTACT_OMEGA] = scenario.contact.frequency_rad_s
    p[K.P_CONTACT_ZETA] = scenario.contact.damping_ratio
    p[K.P_MU_FRICTION] = scenario.contact.friction_coefficient
    p[K.P_SLIP_SPEED] = scenario.contact.friction_slip_speed_m_s
    p[K.P_THRUST] = thrust_n
    p[K.P_PROP_RATE] = scenario.thrusters.propellant_rate_kg_s(thrust_n)
    p[K.P_M0] = m0_kg + 0.5 * m_ct
    p[K.P_M_DRY] = mu.dry_mass_kg + 0.5 * m_ct
    p[K.P_CLOSE_FORCE] = scenario.closing.force_n
    p[K.P_LOCK_DIST] = scenario.closing.lock_distance_m
    p[K.P_LOCK_EA] = E_A_net
    p[K.P_LOCK_ZETA] = net.damping_ratio
    p[K.P_CLOSING_DIST] = scenario.thrusters.closing_distance_m
    p[K.P_MAX_SPEED] = scenario.mission.max_speed_m_s
    p[K.P_TARGET_BOUND] = math.hypot(r_t, 0.5 * tgt.length_m)
    p[K.P_MAX_RADIUS] = float(radius.max())
    p[K.P_CLOSEST_MARGIN] = scenario.thrusters.closest_approach_margin_m
    p[K.P_BRAKE_TENSION] = scenario.winch.brake_tension_n if scenario.winch.mode == "brake" else math.inf
    if teth.mass_model == "inertial":
        p[K.P_LINE_DENSITY], p[K.P_WINCH_INERTIA] = line_in_flight(teth)
    elif discretised:
        p[K.P_SEG_LEN] = seg
        p[K.P_SEG_K] = p[K.P_TETHER_EA] / seg
        m_c = mass[topo.centre]
        p[K.P_SEG_C0] = 2.0 * teth.damping_ratio * math.sqrt(p[K.P_SEG_K] * m_c * m_seg / (m_c + m_seg))
        p[K.P_SEG_C] = 2.0 * teth.damping_ratio * math.sqrt(p[K.P_SEG_K] * 0.5 * m_seg)
    elif teth.mass_model != "massless":
        raise OcnetInputError("tether.mass_model",
                              f"{teth.mass_model!r} is not allowed; allowed: discretised, inertial, massless")

    scalars = np.zeros(K.S_SIZE)
    scalars[K.S_PAYOUT] = norm(pos[topo.centre] - np.array([0.0, 0.0, winch_z]))
    if discretised:
        scalars[K.S_SPOOL] = scalars[K.S_PAYOUT]
    scalars[K.S_MIN_DIST] = math.inf
    initial = SystemState(
        pos=pos,
        vel=vel,
        mass=mass,
        target_pos=np.asarray(tgt.centre_m, float).copy(),
        target_vel=np.zeros(3),
        target_quat=q0,
        target_omega=w_body,
        scalars=scalars,
        locked=np.zeros(12, np.int8),
        lock_len=np.zeros(12),
        lock_k=np.zeros(12),
        lock_c=np.zeros(12),
        lock_step=np.full(12, -1.0),
    )
    return SystemModel(
        topology=topo,
        n_net=n_net,
        mu_index=mu_index,
        chaser_index=chaser,
        radius=radius,
        thread_i=ti.astype(np.int64),
        thread_j=tj.astype(np.int64),
        thread_l0=rest,
        thread_k=k,
        thread_c=c,
        ring=ring.astype(np.int64),
        target_inertia=inertia,
        params=p,
        integrator=scenario.mission.integrator,
        initial=initial,
        net_mass_kg=net_mass,
        tether_mass_kg=m_tether,
    )
