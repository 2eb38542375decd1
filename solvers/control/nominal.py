"""The nominal flight a closed-loop controller follows, and the model its gains are designed on.

Both come from ocnet's reduced-order model (:mod:`ocnet.solvers.reduced`) flying the nominal plan
against the *believed* target — by default the nominal one (the base scenario's, no offsets, no spin),
what the mission designer knows before launch; for a plan chosen per target at launch (a policy),
the target as measured then — never the target a mission actually meets:

* :class:`NominalPath` — the net's centre of mass and each MU *relative to the target*, tabulated
  against the remaining Z distance to the target (the range ``dz``, which falls monotonically in a
  burn). A controller compares the measured relative state with the path at the measured range, so a
  nearer or farther target is met on the same geometric path, only earlier or later.
* :func:`linearise` — the centre of mass's dynamics, linearised with CasADi's Jacobian of the reduced
  model's right-hand side at states along the nominal burn and projected onto the centre of mass
  (mass-weighted). The thread forces are internal, so the projection is a double integrator whose
  input gain is 1/M per newton of each MU's thrust, M the mass of net and MUs at that instant: a
  heavier net or heavier MUs give other gains (tested).

Examples
--------
>>> from ocnet import Scenario, Actions
>>> from ocnet.solvers.control.nominal import design_flight
>>> flight = design_flight(Scenario(), Actions((24, 12, -12, -24), 22))  # doctest: +SKIP
>>> flight.path.range_m[0] > flight.path.range_m[-1]  # doctest: +SKIP
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocnet.actions import Plan, ThrustPlan
from ocnet.errors import OcnetInputError
from ocnet.problems.targets import nominal_params, scenario_for
from ocnet.scenario import Scenario

DESIGN_STEP_S = 0.01
"""RK4 step of the reduced model's nominal flight."""


@dataclass(frozen=True)
class NominalPath:
    """The nominal burn relative to the target, sampled every :data:`DESIGN_STEP_S` (see the module
    docstring). All positions are relative to the target's centre, in the world frame."""

    time_s: np.ndarray
    """(K,) seconds since ignition."""
    range_m: np.ndarray
    """(K,) Z of the net's centre of mass above the target's (falls through the burn)."""
    com_m: np.ndarray
    """(K, 3) the net's centre of mass."""
    com_velocity_m_s: np.ndarray
    """(K, 3)"""
    mu_m: np.ndarray
    """(K, 4, 3) each MU."""
    mu_velocity_m_s: np.ndarray
    """(K, 4, 3)"""
    mass_kg: np.ndarray
    """(K,) mass of net and MUs."""
    thrust_n: np.ndarray
    """(K, 4, 3) each MU's nominal thrust vector."""
    burn_time_s: float
    """When the nominal burn reaches the closing distance."""

    def index(self, range_m: float) -> tuple[int, int, float]:
        """(k, k + 1, w): the two samples around ``range_m`` and the weight of the second (clamped to
        the path's ends)."""
        r = self.range_m
        if range_m >= r[0]:
            return 0, 0, 0.0
        if range_m <= r[-1]:
            k = len(r) - 1
            return k, k, 0.0
        k = int(np.searchsorted(-r, -range_m, side="right")) - 1
        w = (r[k] - range_m) / (r[k] - r[k + 1])
        return k, k + 1, float(w)

    def at(self, field: str, range_m: float) -> np.ndarray:
        """``field`` (an array attribute) interpolated at ``range_m``."""
        a = getattr(self, field)
        k0, k1, w = self.index(range_m)
        return (1.0 - w) * a[k0] + w * a[k1]

    def started(self, range_m: float) -> bool:
        """Whether ``range_m`` lies within the nominal burn (a farther target is met before it)."""
        return range_m < self.range_m[0]


@dataclass(frozen=True)
class DesignFlight:
    """The nominal flight in the reduced model: the path and what produced it."""

    path: NominalPath
    model: object
    """The :class:`~ocnet.solvers.reduced.ReducedModel`."""
    states: np.ndarray
    """(nx, K) reduced states along the path."""
    mu_mass_kg: np.ndarray
    """(K, 4)"""
    plan: ThrustPlan
    scenario: Scenario


def nominal_scenario(scenario: Scenario, target: dict[str, float] | None = None) -> Scenario:
    """``scenario``'s target where it is believed to be (``target``: parameters keyed by
    :data:`~ocnet.problems.targets.NAMES`; default its nominal place), at rest: the reduced model has
    no contact, so the target's spin does not enter the path."""
    believed = nominal_params(scenario) if target is None else {**target, "spin_x_rad_s": 0.0, "spin_z_rad_s": 0.0}
    return scenario_for(scenario, believed)


def _mu_masses(plan: ThrustPlan, extra_kg: float, rate_per_n: float, times: np.ndarray) -> np.ndarray:
    starts = plan.start_times_s()
    out = np.empty((len(times), 4))
    for k, t in enumerate(times):
        burnt = np.zeros(4)
        for j, (t0, d) in enumerate(zip(starts, plan.durations_s)):
            burnt += plan.magnitudes_n(j) * max(0.0, min(t, t0 + d) - t0)
        out[k] = plan.m0_kg + extra_kg - rate_per_n * burnt
    return out


def design_flight(scenario: Scenario, plan: Plan, cache=None, target: dict[str, float] | None = None) -> DesignFlight:
    """Fly ``plan`` in the reduced model against the believed target (:func:`nominal_scenario`) and
    tabulate the path.

    With a believed ``target``, a plan whose reduced flight passes beside it (never within the closing
    distance) gets the path it flies relative to a target where its centre of mass does pass — the
    believed one moved across the approach by the miss at the closest approach — so the controller
    keeps the plan's shape and steers the net onto the real target. Without one (the nominal plan of a
    campaign) such a plan is refused."""
    from ocnet.solvers.reduced import ReducedModel

    base = nominal_scenario(scenario, target)
    p = plan.to_plan()
    rm = ReducedModel(base, (p.m0_kg, p.m0_kg), cache=cache)
    flight = rm.simulate(p, dt_s=DESIGN_STEP_S)
    if not flight.closing_reached and target is not None:
        miss = flight.closest_com_m - np.asarray(base.target.centre_m, float)
        base = nominal_scenario(scenario, {**target, "x_offset_m": target["x_offset_m"] + float(miss[0]),
                                           "y_offset_m": target["y_offset_m"] + float(miss[1])})
        flight = rm.simulate(p, np.asarray(base.target.centre_m, float), dt_s=DESIGN_STEP_S)
    if not flight.closing_reached:
        raise OcnetInputError("nominal plan", "its reduced-model flight never reaches the closing distance of the "
                                              "nominal target; a controller needs a nominal burn that arrives")
    times = flight.time_s
    masses = _mu_masses(p, rm.mu_extra_mass_kg, rm.rate_per_n, times)
    B = rm.n_bodies
    target = np.asarray(base.target.centre_m, float)
    pos = flight.states[: 3 * B].T.reshape(-1, B, 3)
    vel = flight.states[3 * B:].T.reshape(-1, B, 3)
    w = np.hstack([np.tile(rm.coarse_mass_kg, (len(times), 1)), masses])  # (K, B)
    W = w.sum(axis=1)
    com = (w[:, :, None] * pos).sum(axis=1) / W[:, None] - target
    com_v = (w[:, :, None] * vel).sum(axis=1) / W[:, None]
    thrust = np.stack([p.magnitudes_n(p.interval_at(t))[:, None] * p.directions(p.interval_at(t)) for t in times])
    path = NominalPath(time_s=times, range_m=com[:, 2].copy(), com_m=com, com_velocity_m_s=com_v,
                       mu_m=pos[:, -4:] - target, mu_velocity_m_s=vel[:, -4:], mass_kg=W, thrust_n=thrust,
                       burn_time_s=flight.burn_time_s)
    if np.any(np.diff(path.range_m) >= 0.0):
        raise OcnetInputError("nominal plan", "its centre of mass must approach the target along -Z all through "
                                              "the burn")
    return DesignFlight(path, rm, flight.states, masses, p, base)


def linearise(design: DesignFlight, times_s: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(A, B) of the centre of mass's state ``[c (3), ċ (3)]`` driven by a common thrust change of every
    MU ``δf (3)``, N each, at each of ``times_s`` along the nominal burn: CasADi's Jacobian of the
    reduced right-hand side, projected onto the (mass-weighted) centre of mass."""
    import casadi as ca

    rm, p = design.model, design.plan
    g = rm.plan_rhs()
    x = ca.SX.sym("x", rm.n_states)
    v = ca.SX.sym("v", 20)
    xdot = g(x, 0.0, v)
    jac = ca.Function("com_jacobians", [x, v], [ca.jacobian(xdot, x), ca.jacobian(xdot, v[:12])])
    B_ = rm.n_bodies
    out = []
    for t in times_s:
        k = int(min(len(design.path.time_s) - 1, max(0, round(t / DESIGN_STEP_S))))
        m = design.mu_mass_kg[k]
        j = p.interval_at(float(design.path.time_s[k]))
        f = p.magnitudes_n(j)[:, None] * p.directions(j)
        vv = np.concatenate([f.ravel(), m, rm.rate_per_n * p.magnitudes_n(j)])
        Jx, Jf = (np.asarray(a) for a in jac(design.states[:, k], vv))
        w = np.concatenate([rm.coarse_mass_kg, m]) / (rm.coarse_mass_kg.sum() + m.sum())
        T = np.zeros((6, rm.n_states))  # state -> [centre of mass, its velocity]
        for b in range(B_):
            for d in range(3):
                T[d, 3 * b + d] = w[b]
                T[3 + d, 3 * B_ + 3 * b + d] = w[b]
        A = T @ Jx @ np.linalg.pinv(T)
        common = np.tile(np.eye(3), (4, 1))  # the same δf on every MU
        B = T @ Jf @ common
        out.append((A, B))
    return out
