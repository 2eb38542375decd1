"""The reduced-order model of the approach phase (model §5), in CasADi.

It covers the burn: from ignition, when the full model's net is open, until the net's centre of mass
comes within the closing distance of the target's. What it keeps, and why:

* **Coarse net.** The full net's nodes are lumped into ``M × M`` coarse nodes (``M`` odd, default 3):
  each full node goes to its nearest coarse grid line in each direction, and a coarse node gets the
  summed mass, the mass-weighted position and the momentum of its cell. Mass, centre of mass and
  linear momentum of the full state at ignition are therefore kept *exactly*.
* **Four MUs** with their mass falling at the propellant rate, pushed by the thrust along
  ``(sin θ cos ψᵢ, sin θ sin ψᵢ, −cos θ)``; each is tied to its corner coarse node. A constant
  decision (:class:`~ocnet.Actions`, what the case studies' NLPs optimise) has its own right-hand
  side, :meth:`ReducedModel.rhs`; a :class:`~ocnet.ThrustPlan` flies interval by interval through
  :meth:`ReducedModel.plan_rhs` (each MU's thrust vector, and its mass falling with its own
  magnitude), so a time-varying decision can be posed on the reduced model as on the full one.
* **Smooth tension-only threads** between coarse neighbours and from each MU to its corner cell: zero
  tension while slack, a quadratic onset over the first ``ε`` of stretch and then linear,
  ``T = k·(s₊² − (s − ε)₊²)/(2ε)`` with ``s = l − l₀`` (C¹, and exactly zero at zero stretch — a
  softplus left ``k·ε·log 2`` ≈ 1.7 N of pull in a slack thread against 8.9 N of thrust), plus
  damping gated by the same onset, with ``l₀`` the distance the two lumps have in the flat, fully
  open net (the most they can separate). The stiffness is softened (50 N/m at M = 3: the full thrust
  stretches a coarse thread by ~18 cm, 2 % of its length) and critically damped: the coarse net's own
  oscillations are not physical, the slow motion is what matters, and a soft thread keeps the ODE
  non-stiff, so a fixed-step RK4 over the whole burn is stable. A coarse thread stands for a chain of
  ``(n − 1)/(M − 1)`` full threads in series, so its stiffness is scaled by ``(M − 1)/2`` (the value at
  M = 3 times that): without the scaling a finer coarse net is a softer net, and its MUs drift further
  from the full model's as M grows (``python benchmarks/bench_coarse.py`` measures both).
* **The tether's pull** on the centre cell, where the tether has mass in flight (``tether.mass_model``
  ``inertial`` or ``discretised``; none for ``massless``, whose free winch pulls with nothing). The
  paid-out line is taken as a taut line from the winch to the centre cell moving along itself with
  the cell's speed ``u`` along it: its momentum is ``m_l·u`` with ``m_l = ρ·s`` (``s`` the cell's
  distance from the winch; plus the drum's ``I/r²`` for ``inertial``), and the stored line is taken
  up from rest, so the pull is ``T = ρu² + m_l·u̇``. With the cell's own equation along the line this
  gives ``T = (m_c·ρu² + m_l·F_c·e)/(m_c + m_l)`` (``F_c`` the threads' force on the cell), kept
  ≥ 0 by a smooth maximum (a line pushes nothing). The full model's line sags and its masses spread
  in speed; ``python benchmarks/bench_tether.py`` and the tests measure the gap.
* **No contact** (the burn ends before the net wraps the target; stand-in constraints keep the geometry
  sensible, see :mod:`ocnet.solvers.ipopt`).

Because the only other external forces are the four thrusts, the centre of mass is driven by the thrust
sum (less the tether's pull) as in the full model; the coarse net only decides where the MUs — hence
the mouth — are.

The state at ignition depends on m₀ (the MUs' mass shapes the deployment) but not on the thrust. For
a case that varies m₀ the reduced initial state is interpolated linearly between the full model's
ignition states at the ends of the m₀ range (two cached deployments; the error at the midpoint is
measured by a test).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocnet.actions import Actions, Plan, ThrustPlan
from ocnet.errors import OcnetInputError
from ocnet.metrics import mean_over_mus
from ocnet.model import layout as K
from ocnet.model.system import line_in_flight
from ocnet.scenario import Scenario


TENSION_SMOOTHING_N = 1e-3
"""Width of the smooth maximum that keeps the tether's pull ≥ 0, N (1 mN against a pull of ~0.1–1 N)."""


@dataclass
class ReducedOptions:

    """Settings of the reduced-order model (acados style: documented properties with defaults)."""

    coarse_nodes_per_side: int = 3
    """M: coarse nodes per side of the net (odd, 3 … 11)."""
    thread_stiffness_n_m: float = 50.0
    """k of a coarse thread at M = 3, N/m (softened; scaled by (M − 1)/2 for other M, see the module
    docstring)."""
    scale_stiffness: bool = True
    """Scale the coarse threads' stiffness with the coarse-net size M (False: the same k for every M,
    kept to measure what the scaling buys)."""
    thread_damping_ratio: float = 1.0
    """ζ of a coarse thread with its two end lumps (1: critically damped)."""
    smoothing_m: float = 0.05
    """ε of the tension law's quadratic onset, m."""

    def check(self) -> None:
        M = self.coarse_nodes_per_side
        if not isinstance(M, int) or M < 3 or M > 11 or M % 2 == 0:
            raise OcnetInputError("coarse_nodes_per_side", f"{M!r} is not allowed; allowed odd integers 3 … 11")
        for name, lo, hi in (("thread_stiffness_n_m", 1.0, 1e6), ("thread_damping_ratio", 0.0, 10.0),
                             ("smoothing_m", 1e-4, 1.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise OcnetInputError(name, f"{v!r} is out of range; allowed [{lo:g}, {hi:g}]")


@dataclass
class IgnitionState:
    """The full model's state at ignition, reduced: positions (B, 3) m and velocities (B, 3) m/s of the
    coarse nodes (first M²) and the MUs (last 4)."""

    m0_kg: float
    pos: np.ndarray
    vel: np.ndarray


def full_ignition_state(scenario: Scenario, m0_kg: float, cache=None):
    """(model, state) of the full model at ignition for MUs of mass ``m0_kg`` (see
    :func:`ocnet.sim.mission.ignition_state`)."""
    from ocnet.sim.mission import ignition_state

    return ignition_state(scenario, m0_kg, cache)


class ReducedModel:
    """The coarse net + 4 MUs of a scenario, with a CasADi right-hand side.

    Parameters
    ----------
    scenario
        The physical scenario (its target is a parameter of the dynamics' constraints, not of the
        dynamics: moving the target needs no rebuild).
    m0_range_kg
        (lo, hi) of m₀ that the model must serve: the ignition state is interpolated between the full
        model's states at the two ends (lo == hi: one deployment).
    options
        :class:`ReducedOptions`.

    Examples
    --------
    >>> from ocnet import Scenario
    >>> from ocnet.solvers.reduced import ReducedModel
    >>> rm = ReducedModel(Scenario(), (2.5, 2.5))  # doctest: +SKIP
    >>> rm.simulate(known_good_actions()).burn_time_s  # doctest: +SKIP
    5.1
    """

    def __init__(self, scenario: Scenario, m0_range_kg: tuple[float, float] = (2.5, 2.5),
                 options: ReducedOptions | None = None, cache=None):
        self.scenario = scenario
        self.options = options or ReducedOptions()
        self.options.check()
        lo, hi = float(m0_range_kg[0]), float(m0_range_kg[1])
        if not (math.isfinite(lo) and math.isfinite(hi) and scenario.mu.dry_mass_kg < hi and lo <= hi):
            raise OcnetInputError("m0_range_kg", f"({lo}, {hi}) must satisfy dry mass < hi and lo <= hi")
        self.m0_range_kg = (lo, hi)
        lo = max(lo, scenario.mu.dry_mass_kg + 0.005)  # a deployment needs m0 > dry mass; extrapolate below
        model, state = full_ignition_state(scenario, lo, cache)
        self._lumping(model)
        self.ignition = [self.reduce(model, state, lo)]
        if hi > lo + 1e-9:
            model_hi, state_hi = full_ignition_state(scenario, hi, cache)
            self.ignition.append(self.reduce(model_hi, state_hi, hi))
        self.mu_extra_mass_kg = float(state.mass[model.mu_index[0]] - lo)  # half the corner thread
        self.line_density_kg_m, self.drum_inertia_kg = line_in_flight(scenario.tether)
        self.winch_m = state.pos[model.chaser_index] + (0.0, 0.0, model.params[K.P_WINCH_OFFSET_Z])
        self.centre_cell = (self.M // 2) * self.M + self.M // 2
        th = scenario.thrusters
        self.rate_per_n = th.reference_propellant_rate_kg_s / th.reference_thrust_n
        self.closing_distance_m = th.closing_distance_m
        self.cap_s = th.closing_cap_s
        self._rhs = None
        self._plan_rhs = None
        self._flights: dict[tuple[str, float, int], Any] = {}

    # ---------------------------------------------------------------- coarse-graining
    def _lumping(self, model) -> None:
        """Which coarse node each full net node belongs to, the coarse masses and the thread list."""
        M = self.options.coarse_nodes_per_side
        n = model.topology.n
        lines = np.linspace(0, n - 1, M)
        nearest = np.abs(np.arange(n)[:, None] - lines[None, :]).argmin(axis=1)  # full index -> coarse index
        j, i = np.divmod(np.arange(n * n), n)
        self.cell = nearest[j] * M + nearest[i]
        self.M, self.C = M, M * M
        mass = model.initial.mass[: model.n_net]
        self.coarse_mass_kg = np.bincount(self.cell, weights=mass, minlength=self.C)
        # flat open net: rest separations of the lumps
        from ocnet.model.net import grid_positions

        flat = np.zeros((n * n, 3))
        flat[:, :2] = grid_positions(n, self.scenario.net.mesh_length_m)
        flat_c = self._lump(mass, flat)
        corner_cells = np.array([(M - 1) * M + (M - 1), (M - 1) * M, 0, M - 1])  # MU order (+,+), (-,+), (-,-), (+,-)
        outward = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], float) / math.sqrt(2.0)
        corners = model.topology.corners
        flat_mu = flat[corners].copy()
        flat_mu[:, :2] += outward * self.scenario.mu.corner_thread_length_m
        pairs = []
        for r in range(M):
            for c in range(M):
                k = r * M + c
                if c + 1 < M:
                    pairs.append((k, k + 1))
                if r + 1 < M:
                    pairs.append((k, k + M))
        pairs += [(int(corner_cells[q]), self.C + q) for q in range(4)]
        self.pairs = np.array(pairs, dtype=int)
        allflat = np.vstack([flat_c, flat_mu])
        self.rest_m = np.linalg.norm(allflat[self.pairs[:, 0]] - allflat[self.pairs[:, 1]], axis=1)
        self._full_mass = mass
        self._mu_index = model.mu_index

    def _lump(self, mass: np.ndarray, x: np.ndarray) -> np.ndarray:
        out = np.zeros((self.C, 3))
        for d in range(3):
            out[:, d] = np.bincount(self.cell, weights=mass * x[:, d], minlength=self.C)
        return out / self.coarse_mass_kg[:, None]

    def reduce(self, model, state, m0_kg: float) -> IgnitionState:
        """The coarse-grained copy of a full state (mass, centre of mass and momentum kept exactly)."""
        n = model.n_net
        mass = state.mass[:n]
        pos = np.vstack([self._lump(mass, state.pos[:n]), state.pos[model.mu_index]])
        vel = np.vstack([self._lump(mass, state.vel[:n]), state.vel[model.mu_index]])
        return IgnitionState(m0_kg, pos, vel)

    def initial_state(self, m0_kg: float) -> tuple[np.ndarray, np.ndarray]:
        """Reduced (pos, vel) at ignition for m₀ (linear interpolation between the two deployments)."""
        a = self.ignition[0]
        if len(self.ignition) == 1:
            return a.pos.copy(), a.vel.copy()
        b = self.ignition[1]
        s = (m0_kg - a.m0_kg) / (b.m0_kg - a.m0_kg)
        return a.pos + s * (b.pos - a.pos), a.vel + s * (b.vel - a.vel)

    @property
    def thread_stiffness_n_m(self) -> float:
        """The coarse threads' stiffness at this M, N/m (see :attr:`ReducedOptions.scale_stiffness`)."""
        o = self.options
        return o.thread_stiffness_n_m * ((self.M - 1) / 2.0 if o.scale_stiffness else 1.0)

    @property
    def n_bodies(self) -> int:
        return self.C + 4

    @property
    def n_states(self) -> int:
        return 6 * self.n_bodies

    # ---------------------------------------------------------------- dynamics
    def rest_lengths(self) -> np.ndarray:
        """Rest lengths, raised to the ignition separation where that is larger (no thread starts stretched)."""
        l0 = self.rest_m.copy()
        for ig in self.ignition:
            d = np.linalg.norm(ig.pos[self.pairs[:, 0]] - ig.pos[self.pairs[:, 1]], axis=1)
            l0 = np.maximum(l0, d)
        return l0

    def rhs(self):
        """CasADi function ``f(x, t, u) -> dx/dt`` with ``x = [pos (B×3), vel (B×3)]`` flattened, ``t`` the
        time since ignition (s) and ``u = [ψ₁..ψ₄ (rad), θ (rad), m₀ (kg), F (N)]``: a constant decision."""
        if self._rhs is not None:
            return self._rhs
        import casadi as ca

        B, C = self.n_bodies, self.C
        x = ca.SX.sym("x", 6 * B)
        t = ca.SX.sym("t")
        u = ca.SX.sym("u", 7)
        psi, theta, m0, thrust = u[0:4], u[4], u[5], u[6]
        m_mu = m0 + self.mu_extra_mass_kg - self.rate_per_n * thrust * t
        force = [ca.SX.zeros(3, 1) for _ in range(B)]
        for q in range(4):
            d = ca.vertcat(ca.sin(theta) * ca.cos(psi[q]), ca.sin(theta) * ca.sin(psi[q]), -ca.cos(theta))
            force[C + q] = force[C + q] + thrust * d
        xdot = self._with_threads(x, force, [m_mu] * 4)
        self._rhs = ca.Function("reduced_rhs", [x, t, u], [xdot], ["x", "t", "u"], ["xdot"])
        return self._rhs

    def plan_rhs(self):
        """CasADi function ``g(x, t, v) -> dx/dt`` for one interval of a plan: ``t`` the time since the
        interval began and ``v = [f (4×3, N), m_start (4, kg), ṁ (4, kg/s)]``, each MU pushed by its
        thrust vector ``f_q`` and weighing ``m_start_q − ṁ_q·t``."""
        if self._plan_rhs is not None:
            return self._plan_rhs
        import casadi as ca

        B, C = self.n_bodies, self.C
        x = ca.SX.sym("x", 6 * B)
        t = ca.SX.sym("t")
        v = ca.SX.sym("v", 20)
        force = [ca.SX.zeros(3, 1) for _ in range(C)] + [v[3 * q: 3 * q + 3] for q in range(4)]
        xdot = self._with_threads(x, force, [v[12 + q] - v[16 + q] * t for q in range(4)])
        self._plan_rhs = ca.Function("reduced_plan_rhs", [x, t, v], [xdot], ["x", "t", "v"], ["xdot"])
        return self._plan_rhs

    def _with_threads(self, x, force: list, mu_masses: list):
        """dx/dt of state ``x`` given the external ``force`` on each body (SX, added to in place) and the
        MUs' masses: the coarse threads' smooth tension-only law, then a = F/m."""
        import casadi as ca

        B, C = self.n_bodies, self.C
        o = self.options
        pos = ca.reshape(x[: 3 * B], 3, B)
        vel = ca.reshape(x[3 * B:], 3, B)
        masses = [float(m) for m in self.coarse_mass_kg] + list(mu_masses)
        eps = o.smoothing_m
        k = self.thread_stiffness_n_m
        l0s = self.rest_lengths()
        for (i, j), l0 in zip(self.pairs, l0s):
            dx = pos[:, j] - pos[:, i]
            dv = vel[:, j] - vel[:, i]
            length = ca.sqrt(ca.sumsqr(dx) + 1e-6)
            e = dx / length
            stretch = length - float(l0)
            onset = (ca.fmax(stretch, 0.0) - ca.fmax(stretch - eps, 0.0)) / eps  # 0 slack -> 1 taut, continuous
            elastic = (ca.fmax(stretch, 0.0) ** 2 - ca.fmax(stretch - eps, 0.0) ** 2) / (2.0 * eps)
            mi = self.coarse_mass_kg[i]
            mj = self.coarse_mass_kg[j] if j < C else 2.0  # an MU's mass: a fixed nominal for the damping
            c = 2.0 * o.thread_damping_ratio * math.sqrt(k * mi * mj / (mi + mj))
            tension = k * elastic + c * onset * ca.dot(dv, e)
            force[i] = force[i] + tension * e
            force[j] = force[j] - tension * e
        if self.line_density_kg_m > 0.0:  # the paid-out line's pull on the centre cell (module docstring)
            c = self.centre_cell
            d = pos[:, c] - ca.DM(self.winch_m)
            s = ca.sqrt(ca.sumsqr(d) + 1e-6)
            e = d / s
            u = ca.dot(vel[:, c], e)
            rho, m_c = self.line_density_kg_m, masses[c]
            m_l = rho * s + self.drum_inertia_kg
            pull = (m_c * rho * u * u + m_l * ca.dot(force[c], e)) / (m_c + m_l)
            pull = 0.5 * (pull + ca.sqrt(pull * pull + TENSION_SMOOTHING_N ** 2))
            force[c] = force[c] - pull * e
        acc = ca.horzcat(*[force[b] / masses[b] for b in range(B)])
        return ca.vertcat(ca.reshape(vel, 3 * B, 1), ca.reshape(acc, 3 * B, 1))

    def control_vector(self, actions: Actions) -> np.ndarray:
        return np.array([math.radians(p) for p in actions.psi_deg] + [math.radians(actions.theta_deg),
                                                                        actions.m0_kg, actions.thrust_n])

    def state_vector(self, m0_kg: float) -> np.ndarray:
        pos, vel = self.initial_state(m0_kg)
        return np.concatenate([pos.ravel(), vel.ravel()])

    def com(self, x: np.ndarray, t: float, m0_kg: float, thrust_n: float) -> np.ndarray:
        """Centre of mass (net and MUs) of a reduced state ``x`` at time ``t`` after ignition of a
        constant decision."""
        return self._com(x, np.full(4, m0_kg + self.mu_extra_mass_kg - self.rate_per_n * thrust_n * t))

    def _com(self, x: np.ndarray, mu_masses: np.ndarray) -> np.ndarray:
        B = self.n_bodies
        pos = np.asarray(x[: 3 * B]).reshape(B, 3)
        w = np.concatenate([self.coarse_mass_kg, mu_masses])
        return (w[:, None] * pos).sum(axis=0) / w.sum()

    def _flight_function(self, kind: str, h: float, n: int):
        """``n`` RK4 steps of ``h`` of :meth:`rhs` (``kind="actions"``) or :meth:`plan_rhs` (``"plan"``)
        as one CasADi function (built once per step size and count)."""
        if (kind, h, n) not in self._flights:
            import casadi as ca

            f, nu = (self.rhs(), 7) if kind == "actions" else (self.plan_rhs(), 20)
            x = ca.SX.sym("x", self.n_states)
            t = ca.SX.sym("t")
            u = ca.SX.sym("u", nu)
            k1 = f(x, t, u)
            k2 = f(x + 0.5 * h * k1, t + 0.5 * h, u)
            k3 = f(x + 0.5 * h * k2, t + 0.5 * h, u)
            k4 = f(x + h * k3, t + h, u)
            step = ca.Function("rk4", [x, t, u], [x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])
            self._flights[(kind, h, n)] = step.mapaccum(n)
        return self._flights[(kind, h, n)]

    def simulate(self, plan: Plan, target_m: np.ndarray | None = None, dt_s: float = 0.01) -> "ReducedFlight":
        """Fly the burn forward (RK4, ``dt_s``) until the closing distance or the cap: the reduced
        model's own prediction of a decision (and the NLPs' initial guess). :class:`~ocnet.Actions` fly
        on :meth:`rhs`; a :class:`~ocnet.ThrustPlan` interval by interval on :meth:`plan_rhs`, its
        switches on whole steps of ``dt_s``."""
        h = dt_s
        n = int(math.ceil(self.cap_s / h))
        x0 = self.state_vector(plan.m0_kg)
        if isinstance(plan, Actions):
            times = np.arange(n) * h
            traj = np.asarray(self._flight_function("actions", h, n)(x0, times[None, :], self.control_vector(plan)))
            times = np.arange(n + 1) * h
            mu_mass = np.array([np.full(4, plan.m0_kg + self.mu_extra_mass_kg - self.rate_per_n * plan.thrust_n * t)
                                for t in times])
            fuel_by_mu = lambda T: np.full(4, self.rate_per_n * plan.thrust_n * T)  # noqa: E731
        else:
            traj, mu_mass, fuel_by_mu = self._fly_plan(plan, x0, h, n)
        traj = np.hstack([x0[:, None], traj])  # (nx, n+1)
        times = np.arange(n + 1) * h
        target = np.asarray(self.scenario.target.centre_m if target_m is None else target_m, float)
        coms = np.array([self._com(traj[:, k], mu_mass[k]) for k in range(n + 1)])
        dist = np.linalg.norm(coms - target, axis=1)
        hit = np.flatnonzero(dist <= self.closing_distance_m)
        if len(hit) and hit[0] > 0:
            k = int(hit[0])
            w = (dist[k - 1] - self.closing_distance_m) / (dist[k - 1] - dist[k])  # linear in between
            t_close = times[k - 1] + w * h
            x_close = traj[:, k - 1] + w * (traj[:, k] - traj[:, k - 1])
            reached = True
        else:
            k = n
            w = 1.0
            t_close, x_close, reached = times[-1], traj[:, -1], False
        m_close = mu_mass[k - 1] + w * (mu_mass[k] - mu_mass[k - 1])
        return ReducedFlight(self, plan, times[: k + 1], traj[:, : k + 1], float(t_close), x_close, reached, target,
                             fuel_by_mu(float(t_close)), m_close, coms[int(np.argmin(dist[: k + 1]))])

    def _fly_plan(self, plan: ThrustPlan, x0: np.ndarray, h: float, n: int):
        """The states after each of ``n`` steps of a plan, the MUs' masses at every sample (n + 1) and the
        per-MU fuel burnt by a time T."""
        starts = [min(n, int(round(s / h))) for s in plan.start_times_s()] + [n]
        rate_per_n = self.rate_per_n
        m = np.full(4, plan.m0_kg + self.mu_extra_mass_kg)
        x, parts, masses = x0, [], [m.copy()]
        segments = []  # (t0, t1, per-MU mass flow) of each flown interval
        for j in range(plan.n_intervals):
            k0, k1 = starts[j], starts[j + 1]
            if k1 <= k0:
                continue
            f = plan.magnitudes_n(j)[:, None] * plan.directions(j)
            mdot = rate_per_n * plan.magnitudes_n(j)
            v = np.concatenate([f.ravel(), m, mdot])
            local = np.arange(k1 - k0) * h
            seg = np.asarray(self._flight_function("plan", h, k1 - k0)(x, local[None, :], v))
            parts.append(seg)
            x = seg[:, -1]
            masses += [m - mdot * (i + 1) * h for i in range(k1 - k0)]
            segments.append((k0 * h, k1 * h, mdot))
            m = m - mdot * (k1 - k0) * h

        def fuel_by_mu(T: float) -> np.ndarray:
            return sum((mdot * max(0.0, min(T, t1) - t0) for t0, t1, mdot in segments), np.zeros(4))

        return np.hstack(parts), np.array(masses), fuel_by_mu


@dataclass
class ReducedFlight:
    """A burn flown in the reduced model: the trajectory and the state at the closing instant."""

    model: ReducedModel
    plan: Plan
    time_s: np.ndarray
    states: np.ndarray
    burn_time_s: float
    closing_state: np.ndarray
    closing_reached: bool
    target_m: np.ndarray
    fuel_by_mu_kg: np.ndarray
    mu_mass_at_closing_kg: np.ndarray
    closest_com_m: np.ndarray
    """The centre of mass where it comes closest to the target over the flown samples."""

    @property
    def fuel_per_mu_kg(self) -> float:
        return mean_over_mus(self.fuel_by_mu_kg)

    @property
    def com_at_closing_m(self) -> np.ndarray:
        return self.model._com(self.closing_state, self.mu_mass_at_closing_kg)

    @property
    def mu_at_closing_m(self) -> np.ndarray:
        B = self.model.n_bodies
        return np.asarray(self.closing_state[: 3 * B]).reshape(B, 3)[-4:]

    def to_dict(self) -> dict[str, Any]:
        return {"burn_time_s": self.burn_time_s, "fuel_per_mu_kg": self.fuel_per_mu_kg,
                "closing_reached": self.closing_reached, "com_at_closing_m": self.com_at_closing_m.tolist(),
                "mu_at_closing_m": self.mu_at_closing_m.tolist()}
