"""An independent engine: the same scenario flown by MuJoCo, as a check on ocnet's own physics.

Optional (``pip install -e ".[mujoco]"``); only :func:`ocnet.sim.mission.simulate` reaches it, and
only for ``mission.integrator = "mujoco"``. The twin is built from ocnet's :class:`SystemModel` (the
same bodies, masses, threads, ring, target and stowed state) as an MJCF model, and flown by
:class:`MujocoStepper`, which stands where :class:`~ocnet.sim.stepper.Stepper` stands: the mission's
phases, the control hook, the sensor, the events and the :class:`~ocnet.Outcome` are ocnet's own,
computed from MuJoCo's states. What MuJoCo owns is the dynamics:

* **Bodies.** Every net node, MU, the chaser and the tether's lumped masses are point masses: a body
  with three slide joints (x, y, z), so ``qpos`` is the world position and nothing rolls; nodes and MUs
  carry a sphere of their contact radius that collides with the target only.
* **Threads, corner threads, the tether's segments, the locked winch and the locked closing links** are
  spatial tendons whose *upper length limit* is the rest length: a one-sided (tension-only) soft
  constraint. Its reference is given directly (MuJoCo's negative ``solref``) from the thread's k and c
  on the tendon's two end masses, ``ω = √(k/m_red)``, ``ζ = c / (2√(k·m_red))``: stiffness ``ω²`` and
  damping ``2ζω`` (per unit effective mass, which for a tendon between two point masses is exactly
  ``m_red``), with ``ω`` capped at :attr:`MujocoSettings.frequency_cap` / dt — a constraint stiffer
  than its step resolves is unstable in MuJoCo as in any explicit reference. The impedance is the
  constant :attr:`MujocoSettings.impedance` (``solimp``), and the reference is divided by it so the
  constraint's own acceleration follows it. At the default 1 ms step the net's threads (ω ≈ 7 100 rad/s)
  are capped to 500 rad/s: stiff enough for the loads they carry (an MU's 8.9 N stretches its corner
  thread by about 5 mm, 0.3 %), but a different thread wave — MuJoCo's constraint relaxes each thread
  on its own time scale, where ocnet's spring network couples them.
* **Drawstring**: each open closing pair is a tendon driven by a motor actuator with the closing force;
  a pair closer than the lock distance switches its motor off and its tendon's limit on at that length
  (the lock law of :func:`ocnet.sim.physics.lock_pair`).
* **Winch** (the discretised tether): free, the tendon between the winch and the last paid-out mass is
  off and the next mass leaves the drum once that distance reaches a segment (ocnet's
  :func:`~ocnet.sim.physics.release_segment` rule, placed at the chaser's velocity, its mass taken
  from the chaser's); locked, that tendon's limit holds the length it had, and a braked winch
  (``winch.mode = "brake"``) pays it out where the force of that limit in MuJoCo's solve exceeds the
  brake's tension (:meth:`MujocoStepper._brake`). The massless tether is one tendon from the centre node, free then
  locked (``locked_tether_law``). The inertial model has no twin and is refused.
* **Target**: a free body (mass, principal inertia about its axis, spin) with a cylinder geom; contact
  is MuJoCo's soft contact with the scenario's friction coefficient on an elliptic cone, its normal
  reference from the scenario's contact frequency and damping (``solref = (-ω_c², -2ζ_c·ω_c)``, ω_c
  capped like the threads). ocnet's slip-speed regularisation has no counterpart: MuJoCo's friction is
  its own soft constraint.
* **Thrust** is an applied force on each MU (``xfrc_applied``) from the controller's
  :class:`~ocnet.controller.Command`, held like ocnet's; the MU's mass falls with the burn as in
  :func:`~ocnet.sim.physics.burn_propellant`.

Divergence is what ocnet calls divergence (a body faster than ``mission.max_speed_m_s`` or non-finite,
checked every 50 steps), plus MuJoCo's own: a step that raised its bad-acceleration warning (MuJoCo
then resets its state) is a diverged mission, never a capture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import OcnetInputError
from ..model import layout as L
from ..model.system import SystemModel, SystemState
from ..scenario import Scenario
from .stepper import Stepper

try:  # the optional extra
    import mujoco as _mj
except ImportError:  # pragma: no cover - exercised only without the extra
    _mj = None


def available() -> bool:
    """Whether the optional MuJoCo extra is installed."""
    return _mj is not None


def version() -> str | None:
    """MuJoCo's version, or ``None`` without the extra."""
    return None if _mj is None else _mj.__version__


def digest() -> str:
    """SHA-256 of this module's source, MuJoCo's version and the twin's settings: a deployment flown
    before any of them changed is another deployment (the deployment cache's key)."""
    import hashlib
    import json
    from pathlib import Path

    text = Path(__file__).read_bytes() + str(version()).encode() + json.dumps(current_settings().to_dict()).encode()
    return hashlib.sha256(text).hexdigest()[:16]


def require() -> None:
    """Raise a one-line input error when the extra is missing."""
    if _mj is None:
        raise OcnetInputError("mission.integrator", "'mujoco' needs the optional extra: pip install -e \".[mujoco]\"")


@dataclass(frozen=True)
class MujocoSettings:
    """How the twin is solved (recorded with every comparison).

    frequency_cap
        ω·dt of the stiffest constraint reference (threads, tether, locks, contact); 0.5 by default. At
        1.0 (half the undamped limit of an explicit step) contacts went 13–20 cm deep — deeper than a
        node's 5 cm radius — and the net slid off the target's end on held-out targets that 0.5 and
        0.25 both capture (RESULTS.md, "An independent engine").
    impedance
        MuJoCo's constant constraint impedance d (``solimp = (d, d, …)``), in (0, 1); 0.99.
    solver, iterations, tolerance
        MuJoCo's constraint solver (``"CG"``, ``"Newton"`` or ``"PGS"``), its iteration cap and tolerance.
    integrator
        MuJoCo's time integrator (``"implicitfast"``, ``"Euler"``, ``"implicit"``, ``"RK4"``).
    cone
        The friction cone, ``"elliptic"`` (Coulomb's) or ``"pyramidal"``.
    impratio
        MuJoCo's ratio of frictional to normal constraint impedance (1: the same).
    """

    frequency_cap: float = 0.5
    impedance: float = 0.99
    solver: str = "CG"
    iterations: int = 50
    tolerance: float = 1e-8
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 < self.impedance < 1.0:
            raise OcnetInputError("mujoco.impedance", f"{self.impedance!r} must lie in (0, 1)")
        if not 0.0 < self.frequency_cap <= 2.0:
            raise OcnetInputError("mujoco.frequency_cap", f"{self.frequency_cap!r} must lie in (0, 2]")
        for name, allowed in (("solver", ("CG", "Newton", "PGS")), ("cone", ("elliptic", "pyramidal")),
                              ("integrator", ("implicitfast", "Euler", "implicit", "RK4"))):
            if getattr(self, name) not in allowed:
                raise OcnetInputError(f"mujoco.{name}", f"{getattr(self, name)!r} is not allowed; allowed: {', '.join(allowed)}")
        if not (isinstance(self.iterations, int) and 1 <= self.iterations <= 10_000):
            raise OcnetInputError("mujoco.iterations", f"{self.iterations!r} must be an integer in [1, 10000]")
        if not 0.0 < self.tolerance < 1.0:
            raise OcnetInputError("mujoco.tolerance", f"{self.tolerance!r} must lie in (0, 1)")
        if not 0.0 < self.impratio <= 1e3:
            raise OcnetInputError("mujoco.impratio", f"{self.impratio!r} must lie in (0, 1000]")

    def to_dict(self) -> dict:
        return dict(self.__dict__)


DEFAULT_SETTINGS = MujocoSettings()
SETTINGS_ENV = "OCNET_MUJOCO_SETTINGS"


def current_settings() -> MujocoSettings:
    """The twin's settings: the defaults, changed by the JSON object in ``$OCNET_MUJOCO_SETTINGS``
    (read in every process, so a campaign's workers fly what its parent asked for)."""
    import json
    import os

    text = os.environ.get(SETTINGS_ENV)
    if not text:
        return DEFAULT_SETTINGS
    try:
        changes = json.loads(text)
    except ValueError:
        changes = None
    if not isinstance(changes, dict):
        raise OcnetInputError(SETTINGS_ENV, f"{text!r} is not a JSON object of MuJoCo settings")
    unknown = sorted(set(changes) - set(DEFAULT_SETTINGS.__dict__))
    if unknown:
        raise OcnetInputError(SETTINGS_ENV, f"unknown setting(s) {unknown}; allowed: {', '.join(DEFAULT_SETTINGS.__dict__)}")
    return MujocoSettings(**{**DEFAULT_SETTINGS.__dict__, **changes})


def _reference(k: float, m_red: float, zeta: float, cap: float, d: float) -> tuple[float, float]:
    """MuJoCo's direct ``solref`` (−stiffness, −damping) of a spring–damper k on end masses m_red with
    damping ratio ζ: ω = min(√(k/m_red), cap), divided by the impedance d so the constraint's own
    acceleration follows ω² and 2ζω."""
    w = min(math.sqrt(k / m_red), cap)
    return float(-w * w / d), float(-2.0 * zeta * w / d)


def _zeta(k: float, c: float, m_red: float) -> float:
    return float(c / (2.0 * math.sqrt(k * m_red)))


class _Layout:
    """Indices of the twin's tendons and actuators, in the order the MJCF declares them."""

    def __init__(self, model: SystemModel):
        self.n_threads = model.thread_i.shape[0]
        self.chain = model.n_bodies - (model.chaser_index + 1)  # lumped tether masses
        self.chain0 = self.n_threads  # chain tendon q: (centre or mass q-1) -> mass q
        self.winch0 = self.chain0 + self.chain  # winch tendon j: winch -> (centre, mass 0, mass 1, …)
        self.pair0 = self.winch0 + self.chain + 1  # the 12 closing pairs
        self.n_tendons = self.pair0 + 12


def build_mjcf(model: SystemModel, scenario: Scenario, settings: MujocoSettings = DEFAULT_SETTINGS) -> str:
    """The scenario's system as an MJCF document (every limit off; :class:`MujocoStepper` switches
    them as the mission goes)."""
    dt = model.dt
    p = model.params
    cap = settings.frequency_cap / dt
    d = settings.impedance
    lay = _Layout(model)
    m = model.initial.mass
    tgt = scenario.target
    c_w = scenario.contact.frequency_rad_s
    kc, bc = _reference(c_w * c_w, 1.0, scenario.contact.damping_ratio, cap, d)
    imp = f"{d:.6g} {d:.6g} 0.001 0.5 2"
    out = [
        '<mujoco model="ocnet">',
        '  <compiler inertiafromgeom="false" autolimits="true"/>',
        f'  <option timestep="{float(dt)!r}" gravity="0 0 0" integrator="{settings.integrator}" solver="{settings.solver}"'
        f' iterations="{settings.iterations}" tolerance="{float(settings.tolerance)!r}" cone="{settings.cone}" impratio="{settings.impratio!r}" jacobian="sparse"/>',
        '  <size memory="128M"/>',
        "  <default>",
        f'    <geom condim="3" friction="{float(scenario.contact.friction_coefficient)!r} 0 0" solref="{float(kc)!r} {float(bc)!r}" solimp="{imp}"/>',
        "  </default>",
        "  <worldbody>",
    ]
    inert = "1e-9 1e-9 1e-9"
    for i in range(model.n_bodies):
        geom = ""
        if model.radius[i] > 0.0:
            geom = f'<geom type="sphere" size="{float(model.radius[i])!r}" contype="1" conaffinity="0"/>'
        site = f'<site name="s{i}"/>'
        if i == model.chaser_index:
            site += f'<site name="winch" pos="0 0 {float(p[L.P_WINCH_OFFSET_Z])!r}"/>'
        out.append(
            f'    <body name="b{i}"><joint name="x{i}" type="slide" axis="1 0 0"/>'
            f'<joint type="slide" axis="0 1 0"/><joint type="slide" axis="0 0 1"/>'
            f'<inertial pos="0 0 0" mass="{float(m[i])!r}" diaginertia="{inert}"/>{site}{geom}</body>')
    inertia = model.target_inertia
    out.append(
        f'    <body name="target"><freejoint/><inertial pos="0 0 0" mass="{float(tgt.mass_kg)!r}"'
        f' diaginertia="{float(inertia[0])!r} {float(inertia[1])!r} {float(inertia[2])!r}"/>'
        f'<geom type="cylinder" size="{float(p[L.P_TARGET_RADIUS])!r} {float(p[L.P_TARGET_HALF_LENGTH])!r}" zaxis="0 1 0"'
        f' contype="0" conaffinity="1"/></body>')
    out += ["  </worldbody>", "  <tendon>"]

    def spatial(a: str, b: str, k: float, zeta: float, m_red: float, name: str = "") -> str:
        sk, sb = _reference(k, m_red, zeta, cap, d)
        named = f' name="{name}"' if name else ""
        return (f'    <spatial{named} limited="false" range="0 1" solreflimit="{float(sk)!r} {float(sb)!r}" solimplimit="{imp}">'
                f'<site site="{a}"/><site site="{b}"/></spatial>')

    for e in range(lay.n_threads):
        a, b = int(model.thread_i[e]), int(model.thread_j[e])
        m_red = m[a] * m[b] / (m[a] + m[b])
        out.append(spatial(f"s{a}", f"s{b}", model.thread_k[e], _zeta(model.thread_k[e], model.thread_c[e], m_red), m_red))
    centre, chaser = int(p[L.P_CENTRE]), model.chaser_index
    if lay.chain:
        seg_k = p[L.P_SEG_K]
        for q in range(lay.chain):
            a, b = (centre if q == 0 else chaser + q), chaser + 1 + q
            out.append(spatial(f"s{a}", f"s{b}", seg_k, scenario.tether.damping_ratio, m[a] * m[b] / (m[a] + m[b])))
    for j in range(lay.chain + 1):  # winch tendons: their law is set when the winch locks
        out.append(spatial("winch", f"s{centre if j == 0 else chaser + j}", 1.0, 0.0, 1.0))
    ring = model.ring
    for q in range(12):  # closing pairs: their law is set when the pair locks
        out.append(spatial(f"s{int(ring[q])}", f"s{int(ring[(q + 1) % 12])}", 1.0, 0.0, 1.0, name=f"pair{q}"))
    out += ["  </tendon>", "  <actuator>"]
    out += [f'    <motor tendon="pair{q}" gear="-1"/>' for q in range(12)]
    out += ["  </actuator>", "</mujoco>"]
    return "\n".join(out)


class MujocoStepper(Stepper):
    """One mission's state on MuJoCo, advanced ``n`` steps at a time with ocnet's phase flags: a
    :class:`~ocnet.sim.stepper.Stepper` whose ``advance`` is MuJoCo's (``s`` mirrors MuJoCo's state
    after every call, in ocnet's layout; the read-outs are Stepper's)."""

    def __init__(self, model: SystemModel, scenario: Scenario, state: SystemState | None = None,
                 settings: MujocoSettings | None = None):
        require()
        if scenario.tether.mass_model == "inertial":
            raise OcnetInputError("tether.mass_model",
                                  "'inertial' has no MuJoCo twin; allowed with integrator mujoco: discretised, massless")
        super().__init__(model, scenario, state)
        settings = settings or current_settings()
        self.settings = settings
        self.lay = _Layout(model)
        self.mjm = _mj.MjModel.from_xml_string(build_mjcf(model, scenario, settings))
        self.mjd = _mj.MjData(self.mjm)
        n = model.n_bodies
        self.n = n
        self.body0 = 1  # world is body 0
        self.target_body = n + 1
        self._cap = settings.frequency_cap / model.dt
        self._bad = int(_mj.mjtWarning.mjWARN_BADQACC)
        self._tendon_limit = int(_mj.mjtConstraint.mjCNSTR_LIMIT_TENDON)
        self._load(self.s)

    # -------------------------------------------------------------- state in and out
    def _load(self, s: SystemState) -> None:
        """Put ocnet's state into MuJoCo (positions, velocities, masses, the target, the tendons that
        the state's payout and locks switch on)."""
        mjm, mjd, n, lay = self.mjm, self.mjd, self.n, self.lay
        mjd.qpos[: 3 * n] = s.pos.ravel()
        mjd.qvel[: 3 * n] = s.vel.ravel()
        mjd.qpos[3 * n: 3 * n + 3] = s.target_pos
        mjd.qpos[3 * n + 3: 3 * n + 7] = s.target_quat
        mjd.qvel[3 * n: 3 * n + 3] = s.target_vel
        mjd.qvel[3 * n + 3: 3 * n + 6] = s.target_omega
        mjm.body_mass[self.body0: self.body0 + n] = s.mass
        mjm.tendon_limited[:] = 0
        mjm.tendon_limited[: lay.n_threads] = 1
        mjm.tendon_range[: lay.n_threads, 1] = self.model.thread_l0
        mjm.tendon_range[: lay.n_threads, 0] = -1.0
        self._set_chain(int(s.scalars[L.S_TETHER_N]))
        for q in np.flatnonzero(s.locked):
            self._lock_tendon(int(q), float(s.lock_len[q]))
        self._tether_locked = False
        self._deploying = True
        mjd.ctrl[:] = 0.0
        mjd.xfrc_applied[:] = 0.0
        _mj.mj_forward(mjm, mjd)

    def _store(self) -> None:
        """MuJoCo's state into ``s`` (ocnet's layout)."""
        mjd, n, s = self.mjd, self.n, self.s
        s.pos[:] = mjd.qpos[: 3 * n].reshape(n, 3)
        s.vel[:] = mjd.qvel[: 3 * n].reshape(n, 3)
        s.target_pos[:] = mjd.qpos[3 * n: 3 * n + 3]
        s.target_quat[:] = mjd.qpos[3 * n + 3: 3 * n + 7]
        s.target_vel[:] = mjd.qvel[3 * n: 3 * n + 3]
        s.target_omega[:] = mjd.qvel[3 * n + 3: 3 * n + 6]

    def _set_chain(self, paid: int) -> None:
        """Switch on the chain tendons of the ``paid`` lumped masses paid out so far."""
        lay, mjm = self.lay, self.mjm
        if not lay.chain:
            return
        seg = self.model.params[L.P_SEG_LEN]
        sl = slice(lay.chain0, lay.chain0 + lay.chain)
        mjm.tendon_limited[sl] = 0
        mjm.tendon_limited[lay.chain0: lay.chain0 + paid] = 1
        mjm.tendon_range[sl, 0] = -1.0
        mjm.tendon_range[sl, 1] = seg

    def _limit(self, t: int, rest: float, k: float, zeta: float, m_red: float) -> None:
        """Tendon ``t`` becomes a tension-only link of rest length ``rest``, stiffness k and damping
        ratio ζ on its two end masses."""
        mjm = self.mjm
        mjm.tendon_solref_lim[t] = _reference(k, m_red, zeta, self._cap, self.settings.impedance)
        mjm.tendon_range[t] = (-1.0, rest)
        mjm.tendon_limited[t] = 1

    def _lock_tendon(self, q: int, length: float) -> None:
        s, ring = self.s, self.model.ring
        a, b = int(ring[q]), int(ring[(q + 1) % 12])
        self._limit(self.lay.pair0 + q, length, float(s.lock_k[q]), float(self.model.params[L.P_LOCK_ZETA]),
                    s.mass[a] * s.mass[b] / (s.mass[a] + s.mass[b]))

    def _lock_winch(self) -> None:
        """The winch locks: its tendon to the last paid-out body keeps the rest length (ocnet's laws)."""
        from .physics import last_paid_out, locked_tether_law, spool_law

        m, s, p = self.model, self.s, self.model.params
        centre, chaser = int(p[L.P_CENTRE]), m.chaser_index
        if self.lay.chain:
            j = last_paid_out(s.scalars, centre, chaser)
            rest = float(s.scalars[L.S_SPOOL])
            k, _ = spool_law(rest, s.mass, j, chaser, p)
            t = self.lay.winch0 + (0 if j == centre else j - chaser)
        else:
            j = centre
            rest = float(s.scalars[L.S_PAYOUT])
            k, _ = locked_tether_law(rest, s.mass, m.n_net + 4, chaser, p)
            t = self.lay.winch0
        # ocnet sizes c for ζ on the mass the link moves; the twin's constraint takes ζ on its own ends
        m_red = s.mass[j] * s.mass[chaser] / (s.mass[j] + s.mass[chaser])
        self._limit(t, rest, k, float(p[L.P_TETHER_ZETA]), m_red)
        self._winch = (t, m_red * min(k / m_red, self._cap ** 2))  # the tendon and its stiffness in the twin
        self._tether_locked = True

    def _brake(self, pos: np.ndarray, vel: np.ndarray) -> None:
        """The braked winch after a step (ocnet's rule): where the line's tension — the force of the
        winch tendon's limit in MuJoCo's last solve — exceeds the brake's, the tendon's rest length pays
        out the excess over the tendon's stiffness (:func:`~ocnet.sim.physics.brake_slips`); the
        discretised tether's next mass leaves the drum as in :func:`~ocnet.sim.physics.brake_release`,
        and the winch's tendon moves to it."""
        from .physics import brake_release, brake_slips

        mjm, mjd, s, p = self.mjm, self.mjd, self.s, self.model.params
        st, chain = s.scalars, bool(self.lay.chain)
        t, k_twin = self._winch
        nefc = mjd.nefc
        row = np.flatnonzero((mjd.efc_type[:nefc] == self._tendon_limit) & (mjd.efc_id[:nefc] == t))
        tension = float(mjd.efc_force[row[0]]) if row.size else 0.0
        if tension > p[L.P_BRAKE_TENSION]:
            brake_slips(st, p, (tension - p[L.P_BRAKE_TENSION]) / k_twin, chain)
            mjm.tendon_range[t, 1] = float(st[L.S_SPOOL] if chain else st[L.S_PAYOUT])
        if chain and brake_release(pos, vel, s.mass, st, p, self.model.chaser_index) >= 0:
            chaser = self.model.chaser_index
            mjm.body_mass[self.body0 + chaser] = s.mass[chaser]
            mjm.tendon_limited[t] = 0
            self._set_chain(int(st[L.S_TETHER_N]))
            self._lock_winch()

    # -------------------------------------------------------------- the kernel's interface
    def advance(self, n_steps: int, *, burning: bool, closing: bool, tether_locked: bool, stop: bool) -> tuple[int, int]:
        """Advance up to ``n_steps`` MuJoCo steps in the phase the flags say; ``(status, steps_done)``
        with ocnet's status codes and stopping rules."""
        from .physics import burn_propellant, lock_pair, step_status

        mjm, mjd, model, s = self.mjm, self.mjd, self.model, self.s
        p, st, n = model.params, s.scalars, self.n
        dt = model.dt
        n_fly = model.n_net + 4
        mu0 = self.body0 + model.n_net
        ring = model.ring
        ring_next = np.roll(ring, -1)
        centre, chaser = int(p[L.P_CENTRE]), model.chaser_index
        wz = p[L.P_WINCH_OFFSET_Z]
        seg = p[L.P_SEG_LEN]
        vmax2 = p[L.P_MAX_SPEED] ** 2
        braked = math.isfinite(p[L.P_BRAKE_TENSION])
        if tether_locked and not self._tether_locked:
            self._lock_winch()
        deploying = not (burning or closing or tether_locked)
        if self._deploying and not deploying:
            # leaving the deployment: the constraint solver starts cold, as it does on a state loaded at
            # ignition (a cached deployment), so a mission flown whole and one flown from the cache agree
            mjd.qacc_warmstart[:] = 0.0
        self._deploying = deploying
        mjd.xfrc_applied[mu0: mu0 + 4, :3] = (self.thrust_dir * self.thrust_mag[:, None]) if burning else 0.0
        pair_act = np.where(s.locked == 0, p[L.P_CLOSE_FORCE], 0.0) if closing else np.zeros(12)
        mjd.ctrl[:] = pair_act
        qpos = mjd.qpos
        for step in range(n_steps):
            bad_before = mjd.warning[self._bad].number
            _mj.mj_step(mjm, mjd)
            if mjd.warning[self._bad].number != bad_before:
                self._store()
                st[L.S_STEP] += step + 1
                return L.DIVERGED, step + 1
            pos = qpos[: 3 * n].reshape(n, 3)
            vel = mjd.qvel[: 3 * n].reshape(n, 3)
            if mjd.ncon:
                pen = -float(mjd.contact.dist[: mjd.ncon].min())
                if pen > st[L.S_MAX_PEN]:
                    st[L.S_MAX_PEN] = pen
            if closing:
                gaps = np.linalg.norm(pos[ring_next] - pos[ring], axis=1)
                for q in np.flatnonzero((s.locked == 0) & (gaps < p[L.P_LOCK_DIST])):
                    a, b = int(ring[q]), int(ring_next[q])
                    lock_pair(int(q), a, b, float(gaps[q]), s.mass, s.locked, s.lock_len, s.lock_k, s.lock_c,
                              s.lock_step, p, st[L.S_STEP] + step)
                    self._lock_tendon(int(q), float(gaps[q]))
                    mjd.ctrl[q] = 0.0
            if not tether_locked:
                self._pay_out(pos, centre, chaser, wz, seg)
            elif braked:
                self._brake(pos, vel)
            if burning:  # ocnet's own propellant rule, then the MUs' masses into MuJoCo
                burn_propellant(s.mass, st, self.thrust_mag, p, dt, model.n_net)
                mjm.body_mass[mu0: mu0 + 4] = s.mass[model.n_net: n_fly]
            # ocnet's own stopping rules: divergence, the closing distance, the closest approach
            status = step_status(st, step, vel, vmax2, burning, stop, pos, s.mass, n_fly, qpos[3 * n: 3 * n + 3], p)
            if status != L.RUNNING:
                self._store()
                st[L.S_STEP] += step + 1
                return status, step + 1
        self._store()
        st[L.S_STEP] += n_steps
        return L.RUNNING, n_steps

    def _pay_out(self, pos: np.ndarray, centre: int, chaser: int, wz: float, seg: float) -> None:
        """The free winch after a step (ocnet's rules: massless spool or the drum's next mass)."""
        st, s = self.s.scalars, self.s
        if not self.lay.chain:
            l_t = float(np.linalg.norm(pos[centre] - pos[chaser] - (0.0, 0.0, wz)))
            if l_t > st[L.S_PAYOUT]:
                st[L.S_PAYOUT] = l_t
            return
        paid = int(st[L.S_TETHER_N])
        j = centre if paid == 0 else chaser + paid
        l = float(np.linalg.norm(pos[j] - pos[chaser] - (0.0, 0.0, wz)))
        i = chaser + 1 + paid
        if l >= seg and i < self.n:
            mjd = self.mjd
            mjd.qpos[3 * i: 3 * i + 3] = pos[chaser] + (0.0, 0.0, wz)
            mjd.qvel[3 * i: 3 * i + 3] = mjd.qvel[3 * chaser: 3 * chaser + 3]
            s.mass[chaser] -= s.mass[i]
            self.mjm.body_mass[self.body0 + chaser] = s.mass[chaser]
            st[L.S_TETHER_N] = paid + 1
            st[L.S_SPOOL] = 0.0
            st[L.S_PAYOUT] = (paid + 1) * seg
            self._set_chain(paid + 1)
        elif l > st[L.S_SPOOL]:
            st[L.S_SPOOL] = l
            st[L.S_PAYOUT] = paid * seg + l


