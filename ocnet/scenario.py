"""The physical scenario of a capture mission (model §1): frozen dataclasses, TOML in/out, validation.

Every parameter carries its unit in its name (SI; degrees only where a person types an angle) and an
allowed range in its field metadata. :func:`Scenario.validate` checks every field against that range
plus the cross-field rules (an even number of mesh cells so that a centre node exists, a stowed net
smaller than the open one, ...). Loading a TOML file is strict: an unknown, missing or malformed key is
refused with a message that names it, so a typo never silently falls back to a default.

Defaults are the paper's values; those the paper does not give are *ocnet defaults* and are marked so
in their docstrings (see also the README's "Model defaults" table).

Examples
--------
>>> from ocnet import Scenario
>>> s = Scenario()
>>> s.net.side_length_m
22.0
>>> s2 = s.with_changes(target={"z_offset_m": 3.0})
>>> s2.target.centre_m
(9.0, 0.0, -47.0)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import OcnetInputError, check_range


def _p(default: Any, lo: float | None, hi: float | None, unit: str = "", *, lo_open: bool = False,
       hi_open: bool = False, doc: str = "", optional: bool = False) -> Any:
    """A scalar parameter with its allowed range (kept in the field's metadata); ``optional``: it may
    be left out (``None``), and is then derived (its ``doc`` says how)."""
    meta = {"range": (lo, hi, lo_open, hi_open), "unit": unit, "doc": doc, "optional": optional}
    return field(default=default, metadata=meta)


def _choice(default: str, choices: tuple[str, ...], doc: str = "") -> Any:
    """A parameter that takes one of a few names."""
    return field(default=default, metadata={"choices": choices, "doc": doc})


INTEGRATORS = ("fast", "reference", "mujoco")
PAPER_TARGET_RADIUS_M = 1.95
PAPER_TARGET_LENGTH_M = 11.0
PAPER_CQI_REFERENCES = (125.3, 159.9, 1.95)
"""The paper's V_t (m³), S_t (m²) and L_c (m) for its Zenit-2 target (:class:`CaptureQualityParams`)."""



@dataclass(frozen=True)
class NetParams:
    """The square net (paper Table 1)."""

    side_length_m: float = _p(22.0, 0.0, 200.0, "m", lo_open=True, doc="edge of the square net when open")
    mesh_length_m: float = _p(1.0, 0.0, 10.0, "m", lo_open=True,
                              doc="thread length between neighbouring nodes (the mesh)")
    thread_radius_m: float = _p(0.0011, 0.0, 0.05, "m", lo_open=True, doc="radius of a net thread")
    density_kg_m3: float = _p(1390.0, 0.0, 20000.0, "kg/m^3", lo_open=True, doc="thread material density")
    youngs_modulus_pa: float = _p(70e9, 0.0, 1e12, "Pa", lo_open=True,
                                  doc="thread material Young's modulus E (k = EA/l0)")
    damping_ratio: float = _p(0.106, 0.0, 2.0, "", doc="threads' axial damping ratio ζ (c = 2ζ√(k·m_reduced))")
    knot_mass_kg: float = _p(0.0, 0.0, 1.0, "kg", doc="ocnet default: knots massless")
    node_radius_m: float = _p(0.05, 0.0, 0.5, "m", lo_open=True,
                              doc="ocnet default: contact radius of a net node")
    stowed_side_length_m: float = _p(1.1, 0.0, 50.0, "m", lo_open=True, doc="edge of the folded net before ejection")
    stowed_distance_m: float = _p(0.1, 0.0, 10.0, "m",
                                  doc="gap between the chaser's -Z face and the stowed net")


@dataclass(frozen=True)
class MUParams:
    """The four maneuverable units (MUs) and their corner threads."""

    radius_m: float = _p(0.0605, 0.0, 1.0, "m", lo_open=True, doc="contact radius of an MU (a sphere)")
    dry_mass_kg: float = _p(2.0, 0.0, 1000.0, "kg", lo_open=True,
                            doc="an MU's mass without propellant: no MU may end below it")
    corner_thread_length_m: float = _p(1.4142, 0.0, 20.0, "m", lo_open=True,
                                       doc="rest length of the thread from a corner node to its MU")
    corner_thread_radius_m: float = _p(0.0007, 0.0, 0.05, "m", lo_open=True,
                                       doc="radius of a corner thread (the net's material)")
    ejection_speed_m_s: float = _p(2.5, 0.0, 50.0, "m/s", doc="speed at which the MUs leave the chaser")
    shooting_angle_deg: float = _p(36.87, 0.0, 90.0, "deg", doc="MU ejection angle from the deployment axis −Z")


@dataclass(frozen=True)
class TetherParams:
    """The main tether and its winch on the chaser.

    The winch spools freely (no tension) during deployment and approach and locks when closing
    starts. Mass model: ``mass_model = "discretised"`` (the default, the paper's tether) is a chain of
    lumped masses, one per ``segment_length_m``, on tension-only spring–dampers with the line's E, ρ
    and ζ, paid out one by one from the free winch; ``"massless"`` pays out whatever is pulled with no
    tension; ``"inertial"`` pays out against the inertia of the paid-out line (its mass moves at the
    payout rate) and of the drum, and the pull that takes the stored line up to that rate (see
    :mod:`ocnet.model.system` for all three, and RESULTS.md for what the choice does).
    Locked, its damping ratio is that of the net snapping on it.
    """

    radius_m: float = _p(0.002, 0.0, 0.05, "m", lo_open=True, doc="radius of the main tether")
    density_kg_m3: float = _p(1390.0, 0.0, 20000.0, "kg/m^3", lo_open=True, doc="tether material density")
    youngs_modulus_pa: float = _p(70e9, 0.0, 1e12, "Pa", lo_open=True, doc="tether material Young's modulus")
    damping_ratio: float = _p(0.106, 0.0, 2.0, "", doc="tether axial damping ratio")
    winch_radius_m: float = _p(0.05, 0.0, 1.0, "m", lo_open=True, doc="radius of the winch drum on the chaser")
    winch_height_m: float = _p(0.02, 0.0, 1.0, "m", lo_open=True, doc="height of the winch drum")
    winch_mass_kg: float = _p(0.1, 0.0, 100.0, "kg", doc="mass of the winch drum")
    mass_model: str = _choice("discretised", ("massless", "inertial", "discretised"),
                              doc="the paper's tether (default): the line as lumped masses on "
                                  "spring-dampers, paid out one by one; 'massless': the winch pays out with "
                                  "no tension; 'inertial': the payout drags the paid-out line's and the "
                                  "drum's inertia")

    segment_length_m: float = _p(2.0, 0.1, 50.0, "m",
                                 doc="discretised tether: the line's length per lumped mass (the reference "
                                     "integrator at its default step needs ≥ 1 m)")



@dataclass(frozen=True)
class ChaserParams:
    """The free-floating, uncontrolled chaser (a cube; its centre is the frame origin at t = 0)."""

    side_length_m: float = _p(1.5, 0.0, 20.0, "m", lo_open=True, doc="edge of the cube-shaped chaser")
    mass_kg: float = _p(1600.0, 0.0, 1e6, "kg", lo_open=True, doc="chaser mass")


@dataclass(frozen=True)
class TargetParams:
    """The debris: a rigid cylinder (Zenit-2 second stage) with full rigid-body dynamics."""

    diameter_m: float = _p(3.9, 0.0, 50.0, "m", lo_open=True,
                           doc="target cylinder's diameter (the CQI references follow it)")
    length_m: float = _p(11.0, 0.0, 100.0, "m", lo_open=True, doc="target cylinder's length along its axis")
    mass_kg: float = _p(9000.0, 0.0, 1e7, "kg", lo_open=True, doc="target mass")
    position_m: tuple[float, float, float] = _p((9.0, 0.0, -50.0), -1e4, 1e4, "m",
                                                doc="nominal centre")
    z_offset_m: float = _p(0.0, -1e3, 1e3, "m", doc="deviation from the nominal Z (the noise of §4)")
    axis: tuple[float, float, float] = _p((0.0, 1.0, 0.0), -1.0, 1.0, "",
                                          doc="ocnet default: axis along +Y")
    angular_velocity_rad_s: tuple[float, float, float] = _p((0.0, 0.0, 0.0), -10.0, 10.0, "rad/s",
                                                            doc="initial spin, world axes (0: at rest)")
    inertia_model: str = _choice("shell", ("shell", "solid"),
                                 doc="ocnet default: a thin-walled shell (a rocket stage), I_axis = m r²; "
                                     "'solid' is the solid cylinder, I_axis = m r²/2")

    @property
    def centre_m(self) -> tuple[float, float, float]:
        """The target's initial centre: nominal position plus the Z offset."""
        x, y, z = self.position_m
        return (x, y, z + self.z_offset_m)


@dataclass(frozen=True)
class ContactParams:
    """Compliant contact of net nodes and MUs with the target (ocnet defaults).

    The normal law is a linear Kelvin–Voigt penalty whose stiffness scales with the body's mass,
    k = m·ω², c = 2·ζ·m·ω, so every body has the same contact frequency ω and an impact at speed v
    penetrates about v/ω (5 mm at 10 m/s with the default ω). Friction is Coulomb, regularised
    below ``friction_slip_speed_m_s`` so that sticking needs no event detection.
    """

    frequency_rad_s: float = _p(2000.0, 0.0, 1e5, "rad/s", lo_open=True,
                                doc="contact stiffness as ω = √(k/m) of a node on the target")
    damping_ratio: float = _p(0.5, 0.0, 5.0, "", doc="contact damping ratio")
    friction_coefficient: float = _p(0.3, 0.0, 5.0, "", doc="Coulomb friction μ between net and target")
    friction_slip_speed_m_s: float = _p(0.01, 0.0, 10.0, "m/s", lo_open=True,
                                        doc="slip speed below which friction is regularised")


@dataclass(frozen=True)
class ThrusterParams:
    """Thruster schedule and propellant model."""

    ignition_time_s: float = _p(15.0, 0.0, 1e3, "s", doc="time of ignition after ejection")
    closing_distance_m: float = _p(2.5, 0.0, 100.0, "m", lo_open=True,
                                   doc="net–target centre-of-mass distance that ends the burn and starts closing")
    reference_thrust_n: float = _p(8.9, 0.0, 1e3, "N", lo_open=True,
                                   doc="thrust at which the propellant rate below is given")
    reference_propellant_rate_kg_s: float = _p(0.0121, 0.0, 10.0, "kg/s", lo_open=True,
                                               doc="an MU's propellant rate at the reference thrust (it scales with F)")
    closing_cap_s: float = _p(30.0, 0.0, 1e3, "s", lo_open=True,
                              doc="ocnet default: closing starts this long after ignition on a miss")
    closest_approach_margin_m: float = _p(
        0.01, 0.0, 10.0, "m",
        doc="ocnet default: a burn that misses also ends once the net's centre of mass has passed its "
            "closest approach to the target's (risen this far above the minimum); 0 burns on to the cap")

    def propellant_rate_kg_s(self, thrust_n: float) -> float:
        """Propellant mass flow of one MU thrusting at ``thrust_n`` (proportional to the thrust)."""
        return self.reference_propellant_rate_kg_s * thrust_n / self.reference_thrust_n


@dataclass(frozen=True)
class ClosingParams:
    """The drawstring closing mechanism (12 attachment points around the perimeter)."""

    force_n: float = _p(5.0, 0.0, 1e3, "N", doc="ocnet default: constant pull between adjacent points")
    lock_distance_m: float = _p(2.0, 0.0, 100.0, "m", lo_open=True,
                                doc="a closing pair nearer than this locks for good")


WINCH_MODES = ("lock", "brake")


@dataclass(frozen=True)
class WinchParams:
    """The winch once the closing starts (optional section: left out, the paper's hard lock).

    ``mode = "lock"`` (the paper's): the winch holds the line's length at the trigger, and the net
    snaps back off it. ``"brake"``: a slipping brake — the line keeps its length while its tension
    stays below ``brake_tension_n``; above it the drum pays out, so the line pulls with exactly that
    tension while it slips, and the brake dissipates that tension times the length paid out (an
    Outcome's ``brake_work_j``). A brake at 0 N is a free spool.
    """

    mode: str = _choice("lock", WINCH_MODES,
                        doc="lock (the paper's): the line's length is held from the trigger on; brake: it pays "
                            "out above brake_tension_n")
    brake_tension_n: float = _p(5.0, 0.0, 1e4, "N", doc="brake: the line tension above which the drum pays out")


@dataclass(frozen=True)
class CaptureQualityParams:
    """CQI references and the success limits.

    The CQI compares the net's hull with references for the target: the paper gives V_t = 125.3 m³,
    S_t = 159.9 m² and L_c = 1.95 m for its Zenit-2 stage (3.9 m × 11 m) without deriving them; they
    sit close to that cylinder's own volume πr²L = 131.4 m³ (125.3 is 95.4 % of it) and area
    2πr(L + r) = 158.7 m² (159.9 is 100.8 %), and L_c is its radius. Left out (the default), each
    reference **follows the target**: the paper's value scaled by the target's cylinder against the
    paper's (V by volume, S by area, L_c by radius) — exactly the paper's numbers for the paper's
    target, a 2.5 m × 6 m target's own for that one. Given, a value is used as it is.

    This section is the one home of the limits: the outcome's verdict, every case study's constraints,
    the reward and the figures read ``max_settled_cqi`` and ``min_locked_pairs`` here (and the
    dry mass in ``mu.dry_mass_kg``)."""

    target_volume_m3: float | None = _p(None, 0.0, 1e6, "m^3", lo_open=True, optional=True,
                                        doc="V_t; left out: 125.3 m³ scaled by the target cylinder's volume")
    target_area_m2: float | None = _p(None, 0.0, 1e6, "m^2", lo_open=True, optional=True,
                                      doc="S_t; left out: 159.9 m² scaled by the target cylinder's area")
    characteristic_length_m: float | None = _p(None, 0.0, 1e3, "m", lo_open=True, optional=True,
                                               doc="L_c; left out: 1.95 m scaled by the target's radius")
    max_settled_cqi: float = _p(2.5, 0.0, 1e6, "", lo_open=True, doc="success limit: the settled CQI may not exceed it")
    min_locked_pairs: int = _p(8, 0, 12, "", doc="success limit: at least this many locked pairs N_L")


@dataclass(frozen=True)
class MissionParams:
    """Phase durations, the integration step and what is recorded."""

    capture_duration_s: float = _p(20.0, 0.0, 1e3, "s", doc="length of the capture phase after closing starts")
    integrator: str = _choice("fast", INTEGRATORS,
                              doc="fast: XPBD at fast_time_step_s; reference: explicit at reference_time_step_s; "
                                  "mujoco: the MuJoCo twin at mujoco_time_step_s (optional extra)")
    reference_time_step_s: float = _p(1e-4, 0.0, 1.5e-4, "s", lo_open=True,
                                      doc="explicit reference integrator; unstable above ~1.5e-4 s")
    fast_time_step_s: float = _p(1e-3, 0.0, 5e-3, "s", lo_open=True, doc="XPBD step of the fast integrator")
    mujoco_time_step_s: float = _p(1e-3, 0.0, 5e-3, "s", lo_open=True, doc="step of the MuJoCo twin")
    record_interval_s: float = _p(0.1, 0.0, 100.0, "s", lo_open=True,
                                  doc="default sampling interval of a recorded trajectory")
    max_speed_m_s: float = _p(2000.0, 0.0, 1e5, "m/s", lo_open=True,
                              doc="any body faster than this marks the run diverged (a real whip-crack "
                                  "of the net reaches ~200 m/s on a miss at full burn, a blow-up far more)")


@dataclass(frozen=True)
class SensingParams:
    """What a closed-loop controller measures and how well (ocnet defaults; model §6).

    Each measured quantity gets independent zero-mean Gaussian noise of the given standard deviation
    per axis, times ``noise_scale``; every measurement is ``latency_s`` old and refreshed at ``rate_hz``
    (held in between). The defaults follow published relative-navigation performance: vision/lidar
    pose estimation of an uncooperative target at tens of metres reaches centimetre-to-decimetre
    position and about 1° attitude accuracy (Opromolla et al. 2017, Prog. Aerosp. Sci. 93); carrier-
    phase differential GNSS between cooperating spacecraft reaches about 2 cm and 1 mm/s (PRISMA:
    D'Amico et al. 2013, J. Guid. Control Dyn. 36(6)), here taken at 2 cm and 5 mm/s for the MUs' own
    navigation. Open-loop missions ignore this section; ``--sensing none`` switches it off.
    """

    target_position_sigma_m: float = _p(0.10, 0.0, 10.0, "m", doc="target centre, per axis")
    target_velocity_sigma_m_s: float = _p(0.02, 0.0, 10.0, "m/s", doc="target velocity, per axis")
    target_attitude_sigma_deg: float = _p(1.0, 0.0, 180.0, "deg", doc="target attitude, per axis of a small rotation")
    target_rate_sigma_deg_s: float = _p(0.1, 0.0, 100.0, "deg/s", doc="target angular velocity, per axis")
    mu_position_sigma_m: float = _p(0.02, 0.0, 10.0, "m", doc="each MU's own position, per axis")
    mu_velocity_sigma_m_s: float = _p(0.005, 0.0, 10.0, "m/s", doc="each MU's own velocity, per axis")
    latency_s: float = _p(0.1, 0.0, 5.0, "s", doc="age of every measurement when the controller gets it")
    rate_hz: float = _p(10.0, 0.0, 1e4, "Hz", lo_open=True, doc="how often the measurements are refreshed")
    noise_scale: float = _p(1.0, 0.0, 100.0, "", doc="multiplies every standard deviation (0: noise-free)")


@dataclass(frozen=True)
class ActuatorParams:
    """How the MUs' thrusters fly a command (model §6; :mod:`ocnet.sim.actuators`).

    ``model = "ideal"`` (the default) flies every command at once, as the paper's model does.
    ``"cold_gas"`` puts on/off valves and a finite re-pointing rate between command and thrust:
    each MU turns its thrust axis towards the commanded direction at most ``slew_rate_deg_s``
    (pointed along the plan's first direction at ignition), and fires at full F for a share of each
    ``pwm_period_s`` equal to the commanded magnitude over F (pulse-width modulation), with no pulse
    or gap shorter than ``min_on_time_s`` (a shorter one is dropped or stretched to it, whichever is
    nearer): the minimum impulse bit is F · ``min_on_time_s``. Defaults: 10 ms minimum pulse, the
    VACCO MiPS cold-gas system's (Osiander et al. 2006, *MEMS and Microstructures in Aerospace
    Applications*, CRC, Table 11.8); 10 °/s, what a reaction wheel at the low end of small-spacecraft
    torques (0.001–0.3 N·m, NASA Small Spacecraft Technology State of the Art, §5 Table 5-1) gives an
    MU of 2.5 kg and 10 cm (I ≈ 4·10⁻³ kg m², 2 mN·m: a 10° re-point in 1.2 s); 0.1 s modulation
    period, the controllers' 10 Hz (ocnet defaults).
    """

    model: str = _choice("ideal", ("ideal", "cold_gas"),
                         doc="ideal (default): commands flown at once; cold_gas: on/off valves with a minimum "
                             "pulse and a finite slew rate")
    slew_rate_deg_s: float = _p(10.0, 0.0, 1e4, "deg/s", lo_open=True, doc="cold_gas: largest turn rate of an "
                                                                            "MU's thrust axis")
    min_on_time_s: float = _p(0.01, 0.0, 1.0, "s", doc="cold_gas: shortest pulse (and gap) of a valve")
    pwm_period_s: float = _p(0.1, 0.0, 10.0, "s", lo_open=True, doc="cold_gas: period of the pulse-width modulation")


_SECTIONS: dict[str, type] = {
    "net": NetParams,
    "mu": MUParams,
    "tether": TetherParams,
    "chaser": ChaserParams,
    "target": TargetParams,
    "contact": ContactParams,
    "thrusters": ThrusterParams,
    "closing": ClosingParams,
    "winch": WinchParams,
    "capture_quality": CaptureQualityParams,
    "mission": MissionParams,
    "sensing": SensingParams,
    "actuators": ActuatorParams,
}
MODEL_SECTIONS = ("net", "mu", "tether", "chaser", "contact", "thrusters", "closing")
"""The sections whose physics a shipped artefact (a policy, the capture model) was made on
(:meth:`Scenario.model_digest`)."""
_LATER_MODEL_SECTIONS = ("winch",)
"""Physics sections added after artefacts were shipped: they enter :meth:`Scenario.model_digest` only
where they differ from their defaults (the physics those artefacts were made on)."""
_OPTIONAL_SECTIONS = ("sensing", "actuators", "winch")
"""Sections a scenario file may leave out (their defaults apply); every other one must be present."""


@dataclass(frozen=True)
class Scenario:
    """Everything physical about one mission except the decisions (see :class:`ocnet.Actions`)."""

    net: NetParams = field(default_factory=NetParams)
    mu: MUParams = field(default_factory=MUParams)
    tether: TetherParams = field(default_factory=TetherParams)
    chaser: ChaserParams = field(default_factory=ChaserParams)
    target: TargetParams = field(default_factory=TargetParams)
    contact: ContactParams = field(default_factory=ContactParams)
    thrusters: ThrusterParams = field(default_factory=ThrusterParams)
    closing: ClosingParams = field(default_factory=ClosingParams)
    winch: WinchParams = field(default_factory=WinchParams)
    capture_quality: CaptureQualityParams = field(default_factory=CaptureQualityParams)
    mission: MissionParams = field(default_factory=MissionParams)
    sensing: SensingParams = field(default_factory=SensingParams)
    actuators: ActuatorParams = field(default_factory=ActuatorParams)

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------ derived quantities
    @property
    def time_step_s(self) -> float:
        """The step of the chosen integrator (``mission.integrator``)."""
        m = self.mission
        return {"fast": m.fast_time_step_s, "mujoco": m.mujoco_time_step_s}.get(m.integrator, m.reference_time_step_s)

    def flown_by(self, integrator: str, time_step_s: float) -> "Scenario":
        """A copy flown by ``integrator`` (``"fast"``, ``"reference"`` or ``"mujoco"``) at ``time_step_s``: the
        counterpart of :attr:`time_step_s`, for studies of the step."""
        return self.with_changes(mission={"integrator": integrator, f"{integrator}_time_step_s": time_step_s})

    @property
    def cqi_references(self) -> tuple[float, float, float]:
        """(V_t, S_t, L_c) of the CQI: ``[capture_quality]``'s where given, else the paper's scaled by
        this target's cylinder against the paper's (:class:`CaptureQualityParams`)."""
        cq, t = self.capture_quality, self.target
        r, length = 0.5 * t.diameter_m, t.length_m
        # ratios to the paper's cylinder, written so that the paper's target gives exactly 1
        radius = r / PAPER_TARGET_RADIUS_M
        volume = radius * radius * (length / PAPER_TARGET_LENGTH_M)  # πr²L / πR²L₀
        area = radius * ((length + r) / (PAPER_TARGET_LENGTH_M + PAPER_TARGET_RADIUS_M))  # 2πr(L + r) / 2πR(L₀ + R)

        return (cq.target_volume_m3 if cq.target_volume_m3 is not None else PAPER_CQI_REFERENCES[0] * volume,
                cq.target_area_m2 if cq.target_area_m2 is not None else PAPER_CQI_REFERENCES[1] * area,
                cq.characteristic_length_m if cq.characteristic_length_m is not None
                else PAPER_CQI_REFERENCES[2] * radius)


    @property
    def nodes_per_side(self) -> int:
        """Nodes along one edge of the net (23 for the paper's 22 m net with a 1 m mesh)."""
        return int(round(self.net.side_length_m / self.net.mesh_length_m)) + 1

    # ------------------------------------------------------------------ validation
    def validate(self) -> None:
        """Check every field's range and the cross-field rules; raise :class:`OcnetInputError`."""
        for name, cls in _SECTIONS.items():
            section = getattr(self, name)
            if not isinstance(section, cls):
                raise OcnetInputError(name, f"must be a {cls.__name__}")
            for f in dataclasses.fields(cls):
                _check_field(f"{name}.{f.name}", f, getattr(section, f.name))
        cells = self.net.side_length_m / self.net.mesh_length_m
        if abs(cells - round(cells)) > 1e-9 or int(round(cells)) % 2 != 0 or round(cells) < 2:
            raise OcnetInputError(
                "net.mesh_length_m",
                f"side_length_m / mesh_length_m must be an even integer >= 2 so the net has a centre "
                f"node; got {cells:g}",
            )
        if self.nodes_per_side > 201:
            raise OcnetInputError("net.mesh_length_m", "more than 201 nodes per side is not supported")
        if self.net.stowed_side_length_m >= self.net.side_length_m:
            raise OcnetInputError(
                "net.stowed_side_length_m",
                f"must be smaller than net.side_length_m ({self.net.side_length_m:g} m)",
            )
        ax = self.target.axis
        if math.hypot(*ax) < 1e-6:
            raise OcnetInputError("target.axis", "must be a non-zero vector")
        if self.capture_quality.min_locked_pairs != int(self.capture_quality.min_locked_pairs):
            raise OcnetInputError("capture_quality.min_locked_pairs", "must be an integer in [0, 12]")
        act = self.actuators
        if act.pwm_period_s < self.time_step_s:
            raise OcnetInputError("actuators.pwm_period_s",
                                  f"must be at least the integrator's time step ({self.time_step_s:g} s)")
        if act.min_on_time_s >= act.pwm_period_s:
            raise OcnetInputError("actuators.min_on_time_s",
                                  f"must be shorter than actuators.pwm_period_s ({act.pwm_period_s:g} s)")
        if self.mission.record_interval_s < self.time_step_s:
            raise OcnetInputError(
                "mission.record_interval_s",
                f"must be at least the integrator's time step ({self.time_step_s:g} s)",
            )

    # ------------------------------------------------------------------ changes and I/O
    def with_changes(self, **sections: dict[str, Any]) -> "Scenario":
        """A copy with some fields replaced, e.g. ``with_changes(target={"z_offset_m": 2.0})``."""
        kwargs = {}
        for name, changes in sections.items():
            if name not in _SECTIONS:
                raise OcnetInputError(name, f"unknown section; known: {', '.join(_SECTIONS)}")
            section = getattr(self, name)
            names = {f.name for f in dataclasses.fields(section)}
            for key in changes:
                if key not in names:
                    raise OcnetInputError(f"{name}.{key}", f"unknown field; {_unknown_field_help(name, names)}")
            fields = {f.name: f for f in dataclasses.fields(section)}
            kwargs[name] = dataclasses.replace(
                section, **{k: _coerce_value(f"{name}.{k}", fields[k], v) for k, v in changes.items()}
            )
        return dataclasses.replace(self, **kwargs)

    def model_digest(self) -> str:
        """SHA-256 (16 hex digits) of the physics a shipped artefact learns: every section of
        :data:`MODEL_SECTIONS`. The target (artefacts are flown across targets), the sensing, the
        actuators, the success limits and the integrator's settings are left out."""
        import hashlib
        import json

        d = self.to_dict()
        physics = {k: d[k] for k in MODEL_SECTIONS}
        physics.update({k: d[k] for k in _LATER_MODEL_SECTIONS if getattr(self, k) != _SECTIONS[k]()})
        text = json.dumps(physics, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (TOML/JSON-ready)."""
        out: dict[str, dict[str, Any]] = {}
        for name in _SECTIONS:
            section = getattr(self, name)
            out[name] = {f.name: _plain(getattr(section, f.name)) for f in dataclasses.fields(section)}
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "scenario") -> "Scenario":
        """Build from a nested dict; every section and field must be present and known."""
        if not isinstance(data, dict):
            raise OcnetInputError(source, "must be a table of sections")
        unknown = set(data) - set(_SECTIONS)
        if unknown:
            raise OcnetInputError(sorted(unknown)[0], f"unknown section in {source}; known: {', '.join(_SECTIONS)}")
        sections = {}
        for name, scls in _SECTIONS.items():
            if name not in data and name in _OPTIONAL_SECTIONS:
                sections[name] = scls()
                continue
            if name not in data:
                raise OcnetInputError(name, f"section missing from {source}")
            table = data[name]
            if not isinstance(table, dict):
                raise OcnetInputError(name, f"must be a table in {source}")
            fields = {f.name: f for f in dataclasses.fields(scls)}
            extra = set(table) - set(fields)
            if extra:
                raise OcnetInputError(f"{name}.{sorted(extra)[0]}",
                                      f"unknown field in {source}; {_unknown_field_help(name, set(fields))}")
            values = {}
            for fname, f in fields.items():
                if fname not in table:
                    if f.metadata.get("optional"):
                        continue  # left out: derived (the field's doc says how)
                    raise OcnetInputError(f"{name}.{fname}", f"field missing from {source}")
                values[fname] = _coerce_value(f"{name}.{fname}", f, table[fname])
            sections[name] = scls(**values)
        return cls(**sections)

    @classmethod
    def load(cls, path: str | Path) -> "Scenario":
        """Read a complete scenario from a TOML file (see ``problems/scenarios/default.toml``)."""
        from .files import parse_toml, read_input_text

        p = Path(path)
        data = parse_toml(read_input_text(p, "scenario"), "scenario", str(p))
        return cls.from_dict(data, source=str(p))

    def save(self, path: str | Path) -> None:
        """Write this scenario as TOML (atomically: a temporary file is renamed into place)."""
        from .files import write_text_atomic

        write_text_atomic(Path(path), self.to_toml())

    def to_toml(self) -> str:
        """The scenario as TOML text."""
        import tomli_w

        plain = {name: {k: v for k, v in table.items() if v is not None} for name, table in self.to_dict().items()}
        return "# ocnet scenario (SI units; angles in degrees where the name says _deg)\n" + tomli_w.dumps(plain)


def load_sensing(path: str | Path) -> SensingParams:
    """A ``[sensing]`` table from a TOML file (a sensing file or a whole scenario); fields it leaves out
    keep their defaults, unknown ones are refused by name."""
    from .files import parse_toml, read_input_text

    p = Path(path)
    data = parse_toml(read_input_text(p, "--sensing"), "--sensing", str(p))
    table = data.get("sensing")
    if not isinstance(table, dict):
        raise OcnetInputError("--sensing", f"{p} holds no [sensing] table")
    fields = {f.name: f for f in dataclasses.fields(SensingParams)}
    for key in table:
        if key not in fields:
            raise OcnetInputError(f"sensing.{key}", f"unknown field in {p}; known: {', '.join(fields)}")
    values = {k: _coerce_value(f"sensing.{k}", fields[k], v) for k, v in table.items()}
    params = SensingParams(**values)
    for f in dataclasses.fields(SensingParams):
        _check_field(f"sensing.{f.name}", f, getattr(params, f.name))
    return params


def _plain(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def _unknown_field_help(section: str, names: set[str]) -> str:
    """What a refusal of an unknown field says: the known ones, and where a target offset goes."""
    text = f"known: {', '.join(sorted(names))}"
    if section == "target":
        text += (" (an X or Y offset is a change of position_m, Z's is z_offset_m; "
                 "ocnet.problems.targets.scenario_for applies a target of the paper's table)")
    return text


def _check_field(name: str, f: dataclasses.Field, value: Any) -> None:

    if value is None and f.metadata.get("optional"):
        return
    if "choices" in f.metadata:
        if value not in f.metadata["choices"]:
            raise OcnetInputError(name, f"{value!r} is not allowed; allowed: {', '.join(f.metadata['choices'])}")
        return
    lo, hi, lo_open, hi_open = f.metadata["range"]
    unit = f.metadata["unit"]
    if isinstance(f.default, tuple):
        if not isinstance(value, tuple) or len(value) != len(f.default):
            raise OcnetInputError(name, f"must be a list of {len(f.default)} numbers")
        for i, v in enumerate(value):
            check_range(f"{name}[{i}]", v, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)
    else:
        check_range(name, value, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)


def _coerce_value(name: str, f: dataclasses.Field, value: Any) -> Any:
    """Turn a TOML value into the field's type, refusing the wrong shape with the field's name."""
    if value is None and f.metadata.get("optional"):
        return None
    if "choices" in f.metadata:
        if not isinstance(value, str):
            raise OcnetInputError(name, f"must be one of {', '.join(f.metadata['choices'])}, got {value!r}")
        return value
    if isinstance(f.default, tuple):
        if not isinstance(value, (list, tuple)) or len(value) != len(f.default):
            raise OcnetInputError(name, f"must be a list of {len(f.default)} numbers, got {value!r}")
        return tuple(_number(f"{name}[{i}]", v) for i, v in enumerate(value))
    if isinstance(f.default, int) and not isinstance(f.default, bool):
        v = _number(name, value)
        if not math.isfinite(v) or v != int(v):
            raise OcnetInputError(name, f"must be an integer, got {value!r}")
        return int(v)
    return _number(name, value)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise OcnetInputError(name, f"must be a number, got {value!r}")
    return float(value)
