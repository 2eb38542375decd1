"""Case 4 on the reduced-order model, transcribed by direct multiple shooting and solved by IPOPT.

The decision (:class:`~ocnet.problems.cases.PlanCase`) is each MU's throttle and angles over N equal
intervals of a free burn time ``T``, plus m₀ and F. Multiple shooting keeps the reduced model's state
at every interval boundary as a decision of its own: each interval is integrated from *its* start
state by ``substeps`` RK4 steps of ``T/(N·substeps)`` (:meth:`~ocnet.solvers.reduced.ReducedModel.plan_rhs`,
the MUs' masses falling with their own throttles), and continuity constraints tie the end of one
interval to the start of the next. Against single shooting (what Cases 1–3 use, with 5–7 decisions)
the NLP is larger but its Jacobian is banded and a bad guess of one interval does not propagate
through the whole burn.

Rows of the NLP, in this order: continuity (scaled), the centre of mass outside the closing distance
at every integration step before the last, the closing distance reached at ``T``, the arrival-speed
window, the stand-ins for the capture geometry at closing (net centred and on the approach side;
every MU past the target's centre plane and ``spread_margin_m`` beyond its silhouette), and the
dry-mass rule per MU with the controller's reserve. The throttle bounds carry the headroom.

The objective is the fuel per MU (linear in the throttles) plus ``1e-4`` of F over its range: the
fuel does not depend on F once the throttle is free (the propellant flow is proportional to the
thrust flown), so without it F is not determined; the smallest F that leaves the headroom is taken.

The initial guess is a shipped plan (default: the guidance nominal) resampled onto the N intervals and
flown forward by the same integrator, so the guess is continuous; its burn time is refined twice to
the reduced model's own arrival. IPOPT's status discipline is :mod:`ocnet.solvers.ipopt`'s: an answer
is ``Solve_Succeeded`` with every row met to ``max_violation``; anything else is a failure.

Examples
--------
>>> from ocnet.problems.cases import plan_case
>>> from ocnet.solvers.shooting import PlanProblem
>>> result = PlanProblem(plan_case(intervals=4)).solve()  # doctest: +SKIP
>>> result.success, round(result.fuel_per_mu_kg, 4)  # doctest: +SKIP
(True, 0.0161)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ocnet.actions import ThrustPlan
from ocnet.errors import OcnetInputError
from ocnet.problems.cases import PLAN_PSI_BOUNDS_DEG, PLAN_THETA_BOUNDS_DEG, PlanCase
from ocnet.solvers.compiled import c_compiler, compiled_nlpsol
from ocnet.solvers.ipopt import ACCEPTABLE, FUEL_SCALE_KG, SOLVED, _silhouette_axes, is_answer
from ocnet.solvers.reduced import ReducedModel, ReducedOptions

POSITION_SCALE_M = 10.0
VELOCITY_SCALE_M_S = 2.0
T_SCALE_S = 5.0
F_REGULARISATION = 1e-4
"""Weight of F (over its range) in the objective, against the fuel over ``FUEL_SCALE_KG``."""


JIT_LEVELS = ("off", "O0", "O1")


@dataclass
class ShootingOptions:
    """Settings of :class:`PlanProblem` (the transcription and IPOPT)."""

    max_burn_time_s: float = 10.0
    """Upper bound of the burn time T, s, [1, the closing cap] (the guidance nominal's is 6.8 s)."""
    max_step_s: float = 0.05
    """Longest RK4 step, s, [0.001, 0.05]: the coarse net's threads make RK4 unstable above ~0.06 s, so
    each interval takes ``ceil(max_burn_time_s / (N · max_step_s))`` steps."""
    hessian: str = "limited-memory"
    """IPOPT's ``hessian_approximation``: ``limited-memory`` (L-BFGS) or ``exact``."""
    max_iter: int = 500
    max_wall_time_s: float = 150.0
    """IPOPT's wall-time limit, s, [1, 86400]: a solve still iterating then is a failure (its status says so)."""
    tol: float = 1e-6
    max_violation: float = 1e-4
    """Largest row violation (as posed) an answer may have."""
    accept_acceptable: bool = False
    print_level: int = 0
    jit: str = "off"
    """The NLP's functions compiled to C (:mod:`ocnet.solvers.compiled`): ``off``, or the C compiler's
    optimisation level ``O0`` or ``O1`` (needs ``cc`` or ``gcc`` on the PATH). A problem compiles once
    per machine (the library is kept on disk, keyed by its generated source), then every solve of it, in
    any process, is faster, to the same answer. Measured on the three-interval NLP (``python
    benchmarks/bench_shooting.py``, BENCHMARKS.md): ``O0`` compiles in about 90 s and solves 3 × faster,
    ``O1`` compiles for about 6.5 min and solves 9 × faster."""
    reduced: ReducedOptions = field(default_factory=ReducedOptions)

    def check(self) -> "ShootingOptions":
        if self.hessian not in ("limited-memory", "exact"):
            raise OcnetInputError("hessian", f"{self.hessian!r} is not allowed; allowed limited-memory, exact")
        if self.jit not in JIT_LEVELS:
            raise OcnetInputError("jit", f"{self.jit!r} is not allowed; allowed {', '.join(JIT_LEVELS)}")
        if self.jit != "off" and c_compiler() is None:
            raise OcnetInputError("jit", f"{self.jit!r} needs a C compiler (cc or gcc) on the PATH; none was found")
        for name, lo, hi in (("max_iter", 1, 100_000), ("print_level", 0, 12)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise OcnetInputError(name, f"{v!r} is out of range; allowed integers [{lo}, {hi}]")
        for name, lo, hi in (("tol", 1e-12, 1.0), ("max_violation", 0.0, 1.0), ("max_burn_time_s", 1.0, 1000.0),
                             ("max_wall_time_s", 1.0, 86400.0),
                             ("max_step_s", 0.001, 0.05)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise OcnetInputError(name, f"{v!r} is out of range; allowed [{lo:g}, {hi:g}]")
        self.reduced.check()
        return self

    def substeps(self, intervals: int) -> int:
        """RK4 steps per interval for N = ``intervals``."""
        return max(2, math.ceil(self.max_burn_time_s / (intervals * self.max_step_s) - 1e-9))


@dataclass
class PlanResult:
    """What IPOPT returned for Case 4; ``plan`` is ``None`` unless it succeeded."""

    status: str
    success: bool
    iterations: int
    build_time_s: float
    solve_time_s: float
    plan: ThrustPlan | None
    fuel_per_mu_kg: float | None
    fuel_by_mu_kg: list[float] | None
    burn_time_s: float | None
    closing_speed_m_s: float | None
    com_at_closing_m: list[float] | None
    mu_at_closing_m: list[list[float]] | None
    constraint_violation: float
    settings: dict[str, Any]
    warm_start: dict[str, Any]
    jacobian_time_s: float | None = None
    """Of ``solve_time_s``, IPOPT's wall time in the constraint Jacobian (what the JIT speeds up)."""

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in ("status", "success", "iterations", "build_time_s", "solve_time_s",
                                           "fuel_per_mu_kg", "fuel_by_mu_kg", "burn_time_s", "closing_speed_m_s",
                                           "com_at_closing_m", "mu_at_closing_m", "constraint_violation", "settings",
                                           "warm_start", "jacobian_time_s")}
        d["plan"] = None if self.plan is None else self.plan.to_dict()
        return d


class PlanProblem:
    """Case 4 as a multiple-shooting NLP on the reduced model, built once and solved by IPOPT.

    The target centre is an NLP parameter (:meth:`solve` takes any; no rebuild)."""

    def __init__(self, case: PlanCase, options: ShootingOptions | None = None, cache=None):
        import casadi as ca

        t0 = time.perf_counter()
        self.case = case
        self.options = o = (options or ShootingOptions()).check()
        N = case.intervals
        self.substeps = M = o.substeps(N)
        self.m0_range = m0_range = case.range_of("m0_kg")
        self.f_range = f_range = case.range_of("thrust_n")
        self.reduced = rm = ReducedModel(case.scenario, m0_range, o.reduced, cache)
        nx, B, C = rm.n_states, rm.n_bodies, rm.C
        rhs = rm.plan_rhs()
        S = np.concatenate([np.full(3 * B, POSITION_SCALE_M), np.full(3 * B, VELOCITY_SCALE_M_S)])
        self._S = S
        Sd = ca.DM(S)

        # ---- one interval: M RK4 steps of its own length; it returns the end state and the centre of mass
        # after each step
        x = ca.SX.sym("x", nx)
        tl = ca.SX.sym("t")
        v = ca.SX.sym("v", 20)
        hh = ca.SX.sym("h")
        k1 = rhs(x, tl, v)
        k2 = rhs(x + 0.5 * hh * k1, tl + 0.5 * hh, v)
        k3 = rhs(x + 0.5 * hh * k2, tl + 0.5 * hh, v)
        k4 = rhs(x + hh * k3, tl + hh, v)
        step = ca.Function("rk4", [x, tl, v, hh], [x + hh / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])
        xm, vm, hm = ca.MX.sym("x", nx), ca.MX.sym("v", 20), ca.MX.sym("h")
        traj = step.mapaccum("steps", M)(xm, ca.DM(np.arange(M)).T * hm, vm, hm)  # (nx, M)
        m_k = ca.repmat(vm[12:16], 1, M) - vm[16:20] @ (ca.DM(np.arange(1, M + 1)).T * hm)  # (4, M)
        pos = traj[: 3 * B, :]
        cw = ca.DM(rm.coarse_mass_kg)
        coms = []
        for d in range(3):
            net = ca.mtimes(cw.T, pos[d: 3 * C: 3, :])
            mus = ca.sum1(pos[3 * C + d:: 3, :] * m_k)
            coms.append((net + mus) / (float(rm.coarse_mass_kg.sum()) + ca.sum1(m_k)))
        self._interval = ca.Function("interval", [xm, vm, hm], [traj[:, M - 1], ca.vertcat(*coms)],
                                     ["x0", "v", "h"], ["x_end", "com"])

        # ---- decisions: T/T_SCALE, m0 and F in the unit box, then per interval the throttles, ψ, θ
        # (θ one per interval with tie_theta), then the scaled states at the N boundaries after the first
        n_th = 1 if case.tie_theta else 4
        per = 4 + 4 + n_th
        self._layout = (N, n_th, per)
        Ts = ca.MX.sym("Ts")
        um = ca.MX.sym("um")
        uf = ca.MX.sym("uf")
        U = ca.MX.sym("U", per * N)
        Xs = ca.MX.sym("Xs", nx * N)
        w = ca.vertcat(Ts, um, uf, U, Xs)
        self.n_w = w.numel()
        target = ca.MX.sym("target", 3)
        T = T_SCALE_S * Ts
        m0 = m0_range[0] + um * (m0_range[1] - m0_range[0])
        F = f_range[0] + uf * (f_range[1] - f_range[0])
        dt = T / N
        h = dt / M
        rate_n = rm.rate_per_n

        x0a, x0b = rm.state_vector(m0_range[0]), rm.state_vector(m0_range[1])
        s = 0.0 if m0_range[1] == m0_range[0] else (m0 - m0_range[0]) / (m0_range[1] - m0_range[0])
        X0 = ca.DM(x0a) + s * ca.DM(x0b - x0a)
        weights = ca.DM(rm.coarse_mass_kg)
        net_mass = float(rm.coarse_mass_kg.sum())

        def com_and_velocity(xk, m_mu):
            pos = ca.reshape(xk[: 3 * B], 3, B)
            vel = ca.reshape(xk[3 * B:], 3, B)
            total = net_mass + ca.sum1(m_mu)
            c = (ca.mtimes(pos[:, :C], weights) + ca.mtimes(pos[:, C:], m_mu)) / total
            vc = (ca.mtimes(vel[:, :C], weights) + ca.mtimes(vel[:, C:], m_mu)) / total
            return c, vc, pos

        g, lbg, ubg, names = [], [], [], []

        def add(expr, lo, hi, name):
            """A row block; ``lo``/``hi`` numbers, or functions of the case (the settings a search varies)."""
            g.append(expr)
            lbg.append((expr.numel(), lo))
            ubg.append((expr.numel(), hi))
            names.extend([name] * expr.numel())

        dc = rm.closing_distance_m
        m_mu = ca.repmat(m0 + rm.mu_extra_mass_kg, 4, 1)
        fuel_q = ca.MX.zeros(4)
        thr_rows, psi_rows, th_rows = [], [], []
        outside = []
        starts, vs = [X0], []
        for j in range(N):
            u = U[per * j: per * (j + 1)]
            thr, psi = u[0:4], u[4:8]
            th = ca.repmat(u[8], 4, 1) if case.tie_theta else u[8:12]
            thr_rows.append(thr)
            psi_rows.append(psi)
            th_rows.append(th)
            mag = thr * F
            dirs = ca.horzcat(ca.sin(th) * ca.cos(psi), ca.sin(th) * ca.sin(psi), -ca.cos(th))  # (4, 3)
            f = ca.vec((dirs * ca.repmat(mag, 1, 3)).T)  # MU after MU, xyz
            mdot = rate_n * mag
            vs.append(ca.vertcat(f, m_mu, mdot))
            m_mu = m_mu - mdot * dt
            fuel_q = fuel_q + mdot * dt
            starts.append(Sd * Xs[nx * j: nx * (j + 1)])
        for j in range(N):
            x_end, coms_j = self._interval(starts[j], vs[j], h)
            add((x_end - starts[j + 1]) / Sd, 0.0, 0.0, f"continuity@{j + 1}")
            rel = coms_j - ca.repmat(target, 1, M)
            dist2 = (ca.sum1(rel * rel) / dc ** 2).T
            outside.append(dist2 if j < N - 1 else dist2[: M - 1])
        xk = starts[N]
        add(ca.vertcat(*outside), 1.0, np.inf, "outside_closing_distance")
        cT, vT, posT = com_and_velocity(xk, m_mu)
        rT = cT - target
        add(ca.sumsqr(rT) / dc ** 2, 1.0, 1.0, "closing_distance")
        add(ca.sumsqr(vT) / 100.0, lambda c: c.min_arrival_speed_m_s ** 2 / 100.0,
            lambda c: c.max_arrival_speed_m_s ** 2 / 100.0, "arrival_speed")
        tgt = case.scenario.target
        e_ax, e_perp, end_on = _silhouette_axes(tgt.axis)
        half_ax0 = 0.5 * tgt.diameter_m if end_on else 0.5 * tgt.length_m
        half_perp0 = 0.5 * tgt.diameter_m
        ig = rm.ignition[0]
        com0 = (rm.coarse_mass_kg[:, None] * ig.pos[:C]).sum(0) / rm.coarse_mass_kg.sum()
        add(rT[2], 0.0, np.inf, "approach_side")
        add(rT[0] ** 2 + rT[1] ** 2, -np.inf, lambda c: c.lateral_offset_m ** 2, "lateral_offset")
        for q in range(4):
            rel = posT[:, C + q] - target
            side_ax = math.copysign(1.0, float(np.dot(ig.pos[C + q] - com0, e_ax)))
            side_perp = math.copysign(1.0, float(np.dot(ig.pos[C + q] - com0, e_perp)))
            add(-rel[2], lambda c: c.mu_depth_m, np.inf, f"mu{q + 1}_depth")
            add(side_ax * ca.dot(rel, ca.DM(e_ax)), lambda c: half_ax0 + c.spread_margin_m, np.inf, f"mu{q + 1}_axial")
            add(side_perp * ca.dot(rel, ca.DM(e_perp)), lambda c: half_perp0 + c.spread_margin_m, np.inf,
                f"mu{q + 1}_across")
        # dry mass with the controller's reserve (an NLP parameter), and one full-model step at F in hand
        reserve = ca.MX.sym("reserve")
        step_fuel = rate_n * F * case.scenario.time_step_s
        add((m0 - (1.0 + reserve) * fuel_q - step_fuel - case.dry_mass_kg) / 0.01, 0.0, np.inf, "dry_mass")
        self.constraint_names = names
        fuel = ca.sum1(fuel_q) / 4.0
        objective = fuel / FUEL_SCALE_KG + F_REGULARISATION * uf
        solver_options = {
            "ipopt.print_level": o.print_level, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": o.max_iter, "ipopt.max_wall_time": o.max_wall_time_s, "ipopt.tol": o.tol,
            "ipopt.hessian_approximation": o.hessian, "show_eval_warnings": False, "calc_lam_p": False,
        }
        symbolic = ca.nlpsol("plan_ocp", "ipopt", {"x": w, "p": ca.vertcat(target, reserve), "f": objective,
                                                   "g": ca.vertcat(*g)}, solver_options)
        self._solver, self.compile_info = compiled_nlpsol(symbolic, "plan_ocp", solver_options, o.jit)
        self._rows = (lbg, ubg)
        self._outputs = ca.Function("outputs", [w, target], [
            fuel, fuel_q, T, m0, F, ca.horzcat(*thr_rows), ca.horzcat(*psi_rows), ca.horzcat(*th_rows),
            ca.sqrt(ca.sumsqr(vT)), cT, posT[:, C:]])
        self.build_time_s = time.perf_counter() - t0
        self._set_case(case)

    def _set_case(self, case: PlanCase) -> None:
        """The bounds of the rows and of the decisions for ``case``'s settings."""
        def rows(blocks):
            return np.concatenate([np.full(n, b(case) if callable(b) else b, float) for n, b in blocks])

        self.case = case
        self._lbg, self._ubg = rows(self._rows[0]), rows(self._rows[1])
        o = self.options
        N, n_th, per = self._layout
        lb, ub = np.zeros(self.n_w), np.ones(self.n_w)
        lb[0], ub[0] = 0.5 / T_SCALE_S, min(o.max_burn_time_s, case.scenario.thrusters.closing_cap_s) / T_SCALE_S
        deg = math.pi / 180.0
        for j in range(N):
            b = 3 + per * j
            lb[b: b + 4], ub[b: b + 4] = case.min_throttle, case.max_throttle
            lb[b + 4: b + 8] = [p[0] * deg for p in PLAN_PSI_BOUNDS_DEG]
            ub[b + 4: b + 8] = [p[1] * deg for p in PLAN_PSI_BOUNDS_DEG]
            lb[b + 8: b + per], ub[b + 8: b + per] = PLAN_THETA_BOUNDS_DEG[0] * deg, PLAN_THETA_BOUNDS_DEG[1] * deg
        lb[3 + per * N:], ub[3 + per * N:] = -np.inf, np.inf
        self._lbx, self._ubx = lb, ub

    def with_case(self, case: PlanCase) -> "PlanProblem":
        """This NLP at another case's settings (the same N and θ form and scenario: no rebuild)."""
        mine = self.case
        if (case.intervals, case.tie_theta) != (mine.intervals, mine.tie_theta) or case.scenario != mine.scenario:
            raise OcnetInputError("case", "needs the same intervals, theta form and scenario to reuse the NLP")
        self._set_case(case)
        return self

    # ---------------------------------------------------------------- the initial guess
    def resample(self, plan: ThrustPlan, burn_time_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``plan`` on the N equal intervals of ``burn_time_s``: each interval's throttle is the plan's
        mean over it (clipped to the bounds), its angles the plan's at its middle."""
        N = self.case.intervals
        edges = np.linspace(0.0, burn_time_s, N + 1)
        starts = np.append(plan.start_times_s(), np.inf)
        thr, psi, th = np.zeros((N, 4)), np.zeros((N, 4)), np.zeros((N, 4))
        for j in range(N):
            a, b = edges[j], edges[j + 1]
            for i in range(plan.n_intervals):
                overlap = max(0.0, min(b, starts[i + 1]) - max(a, starts[i]))
                thr[j] += overlap / (b - a) * np.asarray(plan.throttle[i]) * plan.thrust_n
            mid = plan.interval_at(0.5 * (a + b))
            psi[j], th[j] = plan.psi_deg[mid], plan.theta_deg[mid]
        return thr, psi, th

    def warm_start(self, plan: ThrustPlan, target: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        """The decision vector of ``plan`` on this grid, its states flown forward (continuous), and the
        burn time refined to the reduced model's own arrival."""
        case, rm = self.case, self.reduced
        T = rm.simulate(plan, target).burn_time_s
        m0 = float(np.clip(plan.m0_kg, *self.m0_range))
        F = float(np.clip(plan.thrust_n, *self.f_range))
        def on_grid(T: float):
            thrust, psi, th = self.resample(plan, T)
            return np.clip(thrust / F, case.min_throttle, case.max_throttle), psi, th

        for _ in range(2):
            flown = case.to_plan(*on_grid(T), T, m0, F)
            T = rm.simulate(flown, target, dt_s=T / case.intervals / self.substeps).burn_time_s
        thr, psi, th = on_grid(T)
        w = self._pack(T, m0, F, thr, psi, th)
        return w, {"burn_time_s": T, "m0_kg": m0, "thrust_n": F, "plan": case.to_plan(thr, psi, th, T, m0, F).to_dict()}

    def _pack(self, T: float, m0: float, F: float, thr: np.ndarray, psi_deg: np.ndarray, th_deg: np.ndarray):
        """The decision vector of a plan on the grid, the boundary states flown by the NLP's own integrator."""
        case, rm = self.case, self.reduced
        N, _, per = self._layout
        M = self.substeps
        w = np.zeros(self.n_w)
        lo, hi = self.m0_range
        w[0] = T / T_SCALE_S
        w[1] = 0.0 if hi == lo else (m0 - lo) / (hi - lo)
        w[2] = (F - self.f_range[0]) / (self.f_range[1] - self.f_range[0])
        deg = math.pi / 180.0
        x = rm.state_vector(m0)  # the ignition state, interpolated in m0 as the NLP's X0 is
        m_mu = np.full(4, m0 + rm.mu_extra_mass_kg)
        h = T / N / M
        for j in range(N):
            b = 3 + per * j
            w[b: b + 4] = thr[j]
            w[b + 4: b + 8] = np.asarray(psi_deg[j]) * deg
            w[b + 8: b + per] = (np.mean(th_deg[j]) if case.tie_theta else np.asarray(th_deg[j])) * deg
            th = np.full(4, w[b + 8]) if case.tie_theta else w[b + 8: b + 12]
            ps = w[b + 4: b + 8]
            dirs = np.column_stack([np.sin(th) * np.cos(ps), np.sin(th) * np.sin(ps), -np.cos(th)])
            mag = thr[j] * F
            mdot = rm.rate_per_n * mag
            v = np.concatenate([(dirs * mag[:, None]).ravel(), m_mu, mdot])
            x = np.asarray(self._interval(x, v, h)[0]).ravel()
            m_mu = m_mu - mdot * T / N
            w[3 + per * N + rm.n_states * j: 3 + per * N + rm.n_states * (j + 1)] = x / self._S
        return w

    # ---------------------------------------------------------------- solve
    def solve(self, target_m=None, warm: ThrustPlan | None = None) -> PlanResult:
        """Solve for the target centre ``target_m`` (default: the scenario's), warm-started from ``warm``
        (default: the shipped guidance nominal)."""
        case = self.case
        target = np.asarray(case.scenario.target.centre_m if target_m is None else target_m, float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise OcnetInputError("target_m", "needs a finite target centre of 3 values")
        if warm is None:
            from ocnet.problems import guidance_nominal_plan

            warm = guidance_nominal_plan()
        w0, warm_info = self.warm_start(warm, target)
        t0 = time.perf_counter()
        p = np.append(target, case.fuel_reserve)
        sol = self._solver(x0=w0, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg, p=p)
        solve_time = time.perf_counter() - t0
        stats = self._solver.stats()
        wv = np.asarray(sol["x"]).ravel()
        gv = np.asarray(sol["g"]).ravel()
        viol = float(np.max(np.concatenate([self._lbg - gv, gv - self._ubg, [0.0]])))
        status = stats["return_status"]
        o = self.options
        ok = is_answer(status, viol, o.accept_acceptable, o.max_violation)
        if status in (SOLVED, ACCEPTABLE) and viol > o.max_violation:
            status += f", constraint violation {viol:.1e} > {o.max_violation:g}"
        common = dict(iterations=int(stats["iter_count"]), build_time_s=self.build_time_s, solve_time_s=solve_time,
                      constraint_violation=viol, settings={**case.settings(), "substeps": self.substeps,
                                                           "hessian": o.hessian, "jit": o.jit}, warm_start=warm_info,
                      jacobian_time_s=float(stats.get("t_wall_nlp_jac_g", math.nan)))
        if not ok:
            return PlanResult(status, False, plan=None, fuel_per_mu_kg=None, fuel_by_mu_kg=None, burn_time_s=None,
                              closing_speed_m_s=None, com_at_closing_m=None, mu_at_closing_m=None, **common)
        fuel, fuel_q, T, m0, F, thr, psi, th, speed, com, mus = (np.asarray(v) for v in self._outputs(wv, target))
        deg = 180.0 / math.pi
        fuel, T, m0, F, speed = (float(v.item()) for v in (fuel, T, m0, F, speed))
        plan = case.to_plan(np.clip(thr.T, 0.0, 1.0), psi.T * deg, th.T * deg, T, m0, F)
        return PlanResult(status, True, plan=plan, fuel_per_mu_kg=fuel, fuel_by_mu_kg=fuel_q.ravel().tolist(),
                          burn_time_s=T, closing_speed_m_s=speed, com_at_closing_m=com.ravel().tolist(),
                          mu_at_closing_m=mus.T.tolist(), **common)

