"""The case studies posed on the reduced-order model and solved by IPOPT (model §5).

A case study (:mod:`ocnet.problems.cases`) becomes a free-final-time optimal-control problem on
:class:`~ocnet.solvers.reduced.ReducedModel`: the thrust angles, m₀ and F are constant through the
burn (as on the full model), the burn time ``T`` is free and ends when the closing distance is reached.

Objective and constraints
-------------------------
* **objective**: fuel per MU ``λ(F)·T`` (λ proportional to F), the case's own objective;
* **dry mass** (exact, with one full-model time step of propellant in hand because the full model
  burns in whole steps): ``m₀ − λ(F)·(T + Δt) ≥ m_dry``;
* **closing distance reached**: ``|r_com(T) − r_target| = d_close`` and ``≥ d_close`` at every
  interval boundary before (the burn ends at the *first* arrival, as on the full model);

and the stand-ins for the settled CQI and N_L, which the reduced model cannot compute (it has no
contact and no closing phase). They describe a capture geometry at the closing instant; their margins
were chosen by hand (issue 5) from closing states of BO logs that no script of the repository made.
``benchmarks/bench_stand_ins.py`` now measures what they stand for on a run anyone can repeat
(``ocnet solve --case 1 --method bo --init-points 80 --budget 220 --seed 0``: 207 of its 300 missions
reached the closing distance, 186 captured), and does **not** bear the margins out — a reason for
the capture-aware planning of issue 13:

* **net centred** on the target: the lateral (X–Y) offset of the centre of mass from the target's
  centre at most ``lateral_offset_m`` (1.5 m) and the net on the approach side
  (``z_com ≥ z_target``); the CQI weighs this distance most (0.8·q/L_c). Measured: captures at a
  median 1.6 m (90 % within 2.2 m), the rest at 1.7 m — the bound excludes most captures of that run;
* **MUs carried past it**: every MU at least ``mu_depth_m`` (0 m) beyond the target's centre plane
  (``z_MU ≤ z_target − depth``), so the drawstring closes behind the widest section. Measured: the
  highest MU of a capture at a median 0.08 m below the centre plane;
* **mouth open around it**: every MU outside the target's silhouette seen along the approach, on its
  own side, with margins to spare: along the axis ``mouth_margin_axial_m`` (3.5 m) beyond the half
  length, across it ``mouth_margin_across_m`` (2 m) beyond the radius, so the 12 closing points
  surround the body. Measured: the capture rate is flat in the axial opening (89 % with the MU nearest
  the axis within 7 m of the centre along it, 90 % at 7–9 m, 14 of 14 at 9–10 m), where the earlier,
  unrepeatable logs had shown it rising from 42 % to 90 %.

Two more knobs, for the learning task's expert (:mod:`ocnet.solvers.rl.expert`): an optional cap on the
net's speed at closing (``max_closing_speed_m_s``, or per solve; an NLP parameter) and
``objective="closing_speed"``, the slowest arrival the stand-ins allow. Fast arrivals capture less
often on the full model; the case studies keep the fuel objective and no cap (their captures are
verified by the BO stage).

Transcription
-------------
Single shooting. The thrust angles, m₀ and F are constants of the whole burn, so the NLP's only
decisions are the case's 5–7 variables (scaled to the unit box) and the burn time; the state is
eliminated by a fixed-step RK4 over normalised time τ = t/T (``steps`` steps, a CasADi ``mapaccum``,
differentiated by CasADi's AD) and IPOPT runs with an L-BFGS Hessian. (A Radau collocation of the same
problem, 6 246 variables, was tried first: its KKT systems were so badly conditioned that IPOPT needed
~100 s.) The initial state is the full model's state at ignition, reduced (affine in m₀ when m₀
varies). The initial guess of T is the reduced model flown forward from the start decision. Every
start is solved and the answer of least fuel among those that succeed is returned. An answer is IPOPT's
``Solve_Succeeded`` with every constraint met to ``max_violation`` (``Solved_To_Acceptable_Level`` only
when ``accept_acceptable`` asks for it, and the result then says so); anything else — a
``Feasible_Point_Found``, an iteration limit, a restoration failure — is returned as a failure, never
as an answer.

Examples
--------
>>> from ocnet.problems.cases import case_study
>>> from ocnet.solvers.ipopt import ReducedProblem
>>> problem = ReducedProblem(case_study(3))  # doctest: +SKIP
>>> result = problem.solve()  # doctest: +SKIP
>>> result.success, result.actions.thrust_n  # doctest: +SKIP
(True, 5.0)
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError, check_range
from ocnet.problems.cases import CaseStudy
from ocnet.solvers.compiled import check_level, compiled_nlpsol
from ocnet.solvers.reduced import ReducedModel, ReducedOptions

FUEL_SCALE_KG = 0.05
MAX_TARGETS = 25
"""Most targets one NLP flies the decision against (each adds a flight to the graph)."""
CAPTURE_CONSTRAINTS = ("learned", "stand-ins")
SOLVED = "Solve_Succeeded"
ACCEPTABLE = "Solved_To_Acceptable_Level"
ROW_SCALE = {"final_mu_mass_kg": 0.01}
"""Scale of the NLP row of each quantity the reduced model computes and a constraint bounds."""
DEFAULT_STARTS = ((60.0, 80.0, -80.0, -60.0, 45.0), (40.0, 70.0, -70.0, -40.0, 35.0))
"""Start decisions (ψ₁..ψ₄, θ in degrees; m₀ and F at mid-range): ocnet's known-good capture and a
flatter one; both are solved and the lighter answer kept."""


@dataclass
class IpoptOptions:
    """Settings of :class:`ReducedProblem` (the transcription, the stand-ins and IPOPT itself)."""

    steps: int = 200
    """RK4 steps over the burn (normalised time; the step is T/steps)."""
    arrival_checks: int = 20
    """Points before the end at which the centre of mass must still be outside the closing distance."""
    hessian: str = "limited-memory"
    """IPOPT's ``hessian_approximation``: ``limited-memory`` (L-BFGS) or ``exact``."""
    lateral_offset_m: float = 1.5
    """Net centred: largest X–Y offset of the net's centre of mass from the target's at closing, m."""
    mu_depth_m: float = 0.0
    """MUs past the target: each MU at least this far beyond the target's centre plane at closing, m."""
    mouth_margin_axial_m: float = 3.5
    """Mouth open: clearance of each MU beyond the target's end (along its axis) at closing, m."""
    mouth_margin_across_m: float = 2.0
    """Mouth open: clearance of each MU beyond the target's side (across its axis) at closing, m."""
    capture_constraints: str = "stand-ins"
    """How the NLP sees the settled CQI and N_L, which the reduced model cannot compute: ``stand-ins``
    (the hand-set geometric constraints below) or ``learned`` (models of the full model's outcome over
    the reduced model's closing state, :mod:`ocnet.solvers.capture_model`; what a robust plan uses).
    The stand-ins stay the default: measured on the same targets, the learned constraints captured no
    more often and IPOPT took several times longer with them (RESULTS.md)."""
    capture_model: str | None = None
    """Path of a capture model (``None``: the shipped ``problems/models/capture_model.json``)."""
    cqi_backoff: float = 0.5
    """Learned: the predicted log CQI at most log(2.5) minus this (0.5: a predicted CQI ≤ 1.52)."""
    min_lock_probability: float = 0.9
    """Learned: the predicted P(N_L ≥ 8) at least this."""
    min_capture_probability: float | None = None
    """Learned, optional: the predicted P(capture) at least this (a chance constraint; ``None``: none)."""
    max_closing_speed_m_s: float | None = None
    """Optional: the net's centre-of-mass speed at closing at most this, m/s (``None``: no limit)."""
    objective: str = "fuel"
    """``fuel`` (the case's objective) or ``closing_speed`` (the slowest arrival the stand-ins allow)."""
    max_iter: int = 500
    tol: float = 1e-6
    accept_acceptable: bool = False
    """Also take IPOPT's ``Solved_To_Acceptable_Level`` as an answer (the result then says so, in
    ``acceptable``); by default only ``Solve_Succeeded`` is one."""
    max_violation: float = 1e-4
    """Largest constraint violation (over the NLP's rows, as posed) an answer may have: IPOPT's own
    default ``constr_viol_tol``. A solve that ends further outside is a failure whatever its status."""
    print_level: int = 0
    """IPOPT's print level (0 silent … 12)."""
    starts: tuple[tuple[float, ...], ...] = DEFAULT_STARTS
    reduced: ReducedOptions = field(default_factory=ReducedOptions)
    compile: str = "auto"
    """How the NLP's functions are evaluated: ``auto`` (compiled to C at ``-O1`` and kept on disk where a
    C compiler is found, else ``off``), ``off`` (CasADi's virtual machine), ``O0`` or ``O1``
    (:mod:`ocnet.solvers.compiled`). The answers are the same to the bit; compiled, a solve takes about a
    quarter of the time, and the first build of a problem on a machine compiles it (seconds)."""

    def settings(self) -> dict:
        """What defines the answers (a resumed run must match it): every field but :attr:`compile`,
        which changes the speed only."""
        out = asdict(self)
        out.pop("compile")
        return out

    def check(self) -> None:
        check_level(self.compile)
        if self.capture_constraints not in CAPTURE_CONSTRAINTS:
            raise OcnetInputError("--capture-constraints", f"{self.capture_constraints!r} is not allowed; allowed "
                                                           f"{', '.join(CAPTURE_CONSTRAINTS)}")
        check_range("cqi_backoff", self.cqi_backoff, -2.0, 3.0)
        check_range("min_lock_probability", self.min_lock_probability, 0.01, 0.999)
        if self.min_capture_probability is not None:
            check_range("min_capture_probability", self.min_capture_probability, 0.01, 0.999)
        if self.objective not in ("fuel", "closing_speed"):
            raise OcnetInputError("objective", f"{self.objective!r} is not allowed; allowed fuel, closing_speed")
        if self.hessian not in ("limited-memory", "exact"):
            raise OcnetInputError("hessian", f"{self.hessian!r} is not allowed; allowed limited-memory, exact")
        for name, lo, hi in (("steps", 10, 100_000), ("arrival_checks", 1, 1000), ("max_iter", 1, 100_000),
                             ("print_level", 0, 12)):
            v = getattr(self, name)
            if not isinstance(v, int) or not lo <= v <= hi:
                raise OcnetInputError(name, f"{v!r} is out of range; allowed [{lo}, {hi}]")
        for name, lo, hi in (("lateral_offset_m", 0.0, 10.0), ("mu_depth_m", -10.0, 10.0),
                             ("mouth_margin_axial_m", -10.0, 20.0), ("mouth_margin_across_m", -10.0, 20.0), ("tol", 1e-12, 1.0),
                             ("max_violation", 0.0, 1.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise OcnetInputError(name, f"{v!r} is out of range; allowed [{lo:g}, {hi:g}]")
        if not self.starts or any(len(s) != 5 for s in self.starts):
            raise OcnetInputError("starts", "needs at least one start of 5 values (psi1..psi4, theta in degrees)")
        self.reduced.check()


@dataclass
class IpoptResult:
    """What IPOPT returned on the reduced model; ``actions`` is ``None`` unless it succeeded."""

    case: int
    status: str
    success: bool
    iterations: int
    build_time_s: float
    solve_time_s: float
    x: dict[str, float] | None
    actions: Actions | None
    fuel_per_mu_kg: float | None
    burn_time_s: float | None
    com_at_closing_m: list[float] | None
    mu_at_closing_m: list[list[float]] | None
    constraint_violation: float | None
    starts: list[dict[str, Any]]
    closing_speed_m_s: float | None = None
    """Predicted speed of the net's centre of mass at closing, m/s."""
    acceptable: bool = False
    """True when the answer is IPOPT's ``Solved_To_Acceptable_Level`` (only with ``accept_acceptable``)."""
    per_target: list[dict[str, Any]] | None = None
    """The answer against each target of the NLP (one, or the robust NLP's K): burn time, fuel, the
    closing state and, with learned constraints, the predicted CQI, P(N_L ≥ 8) and P(capture)."""
    compiled: str = "off"
    """How the NLP was evaluated: ``off``, or ``hit`` / ``compiled`` (its compiled library loaded from
    the cache, or compiled for this build; :mod:`ocnet.solvers.compiled`)."""

    def to_dict(self) -> dict[str, Any]:
        a = self.actions
        return {
            "status": self.status, "success": self.success, "iterations": self.iterations,
            "build_time_s": self.build_time_s, "solve_time_s": self.solve_time_s, "compiled": self.compiled,
            "x": self.x,
            "actions": None if a is None else {"psi": list(a.psi_deg), "theta": a.theta_deg, "m0": a.m0_kg,
                                               "thrust": a.thrust_n},
            "fuel_per_mu_kg": self.fuel_per_mu_kg, "burn_time_s": self.burn_time_s,
            "com_at_closing_m": self.com_at_closing_m, "mu_at_closing_m": self.mu_at_closing_m,
            "constraint_violation": self.constraint_violation, "starts": self.starts,
            "closing_speed_m_s": self.closing_speed_m_s, "acceptable": self.acceptable,
            "per_target": self.per_target,
        }


class ReducedProblem:
    """A case study as an NLP on the reduced-order model, built once and solved by IPOPT.

    Build it (CasADi graph + IPOPT instance, timed as ``build_time_s``), then :meth:`solve` it for the
    scenario's target or any other target position (a parameter: no rebuild).
    """

    def __init__(self, case: CaseStudy, options: IpoptOptions | None = None, cache=None, n_targets: int = 1):
        import casadi as ca

        t0 = time.perf_counter()
        if not isinstance(n_targets, int) or not 1 <= n_targets <= MAX_TARGETS:
            raise OcnetInputError("--robust-targets", f"{n_targets!r} is out of range; allowed [1, {MAX_TARGETS}]")
        self.n_targets = n_targets
        self.case = case
        self.options = options or IpoptOptions()
        self.options.check()
        o = self.options
        m0_range = case.range_of("m0_kg")
        self.reduced = rm = ReducedModel(case.scenario, m0_range, o.reduced, cache)
        f = rm.rhs()
        nx, B, C = rm.n_states, rm.n_bodies, rm.C

        # ---- one RK4 step of normalised time: x' = T f(x, t, u), t = T τ
        x = ca.MX.sym("x", nx)
        tau = ca.MX.sym("tau")
        uc = ca.MX.sym("uc", 7)
        Tm = ca.MX.sym("T")
        h = 1.0 / o.steps
        k1 = Tm * f(x, Tm * tau, uc)
        k2 = Tm * f(x + 0.5 * h * k1, Tm * (tau + 0.5 * h), uc)
        k3 = Tm * f(x + 0.5 * h * k2, Tm * (tau + 0.5 * h), uc)
        k4 = Tm * f(x + h * k3, Tm * (tau + h), uc)
        step = ca.Function("rk4", [x, tau, uc, Tm], [x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)])
        flight = step.mapaccum("burn", o.steps)

        # ---- decision: the case's variables in the unit box, and the burn time / T_SCALE
        dim = case.dim
        K = self.n_targets
        un = ca.MX.sym("u", dim)
        T_s = ca.MX.sym("T_s", K)
        self.T_SCALE = 5.0
        dec = case.decision(case.physical([un[i] for i in range(dim)]))
        deg = math.pi / 180.0
        psi = [p * deg for p in dec["psi_deg"]]
        theta = dec["theta_deg"] * deg
        m0, thrust = dec["m0_kg"], dec["thrust_n"]
        ctrl = ca.vertcat(*psi, theta, m0, thrust)
        targets = ca.MX.sym("targets", 3, K)
        vcap = ca.MX.sym("vcap")  # cap on the closing speed, m/s (a parameter: no rebuild per cap)

        x0a = rm.state_vector(m0_range[0])
        x0b = rm.state_vector(m0_range[1])
        s = 0.0 if m0_range[1] == m0_range[0] else (m0 - m0_range[0]) / (m0_range[1] - m0_range[0])
        X0 = ca.DM(x0a) + s * ca.DM(x0b - x0a)
        taus = ca.DM(np.arange(o.steps) * h).T

        rate = rm.rate_per_n * thrust
        m_mu0 = m0 + rm.mu_extra_mass_kg
        weights = ca.DM(rm.coarse_mass_kg)
        net_mass = float(rm.coarse_mass_kg.sum())

        def com(xk, t):
            pos = ca.reshape(xk[: 3 * B], 3, B)
            m_mu = m_mu0 - rate * t
            return (ca.mtimes(pos[:, :C], weights) + m_mu * ca.sum2(pos[:, C:])) / (net_mass + 4 * m_mu)

        dc = rm.closing_distance_m
        g, lbg, ubg, names = [], [], [], []

        def add(expr, lo, hi, name):
            g.append(expr)
            lbg.append(lo)
            ubg.append(hi)
            names.append(name)

        tgt = case.scenario.target
        e_ax, e_perp, end_on = _silhouette_axes(tgt.axis)
        half_ax = (0.5 * tgt.diameter_m if end_on else 0.5 * tgt.length_m) + o.mouth_margin_axial_m
        half_perp = 0.5 * tgt.diameter_m + o.mouth_margin_across_m
        ig = rm.ignition[0]
        com0 = (rm.coarse_mass_kg[:, None] * ig.pos[:C]).sum(0) / rm.coarse_mass_kg.sum()
        learned = self.capture_model = None
        if o.capture_constraints == "learned":
            from ocnet.solvers.capture_model import closing_features, load_capture_model

            learned = self.capture_model = load_capture_model(o.capture_model)
            from ocnet.solvers.provenance import check_model

            check_model(o.capture_model or "the shipped capture model", learned.record, case.scenario)
            features = closing_features(rm)
        cqi_limit = next(c.limit for c in case.constraints if c.quantity == "cqi_settled")
        self.stands_in_for = []
        fuels, burn_times, coms, mus_T, speeds, heads_out = [], [], [], [], [], []
        for k in range(K):
            at = f"@target{k + 1}" if K > 1 else ""
            target = targets[:, k]
            T = self.T_SCALE * T_s[k]
            X = flight(X0, taus, ctrl, T)  # (nx, steps): the state after each step
            # the burn ends at the first arrival at the closing distance (outside it at the check points before)
            every = max(1, o.steps // o.arrival_checks)
            for j in range(every - 1, o.steps - 1, every):
                r = com(X[:, j], T * (j + 1) * h) - target
                add(ca.sumsqr(r) / dc**2, 1.0, ca.inf, f"outside_closing_distance@{j + 1}{at}")
            XT = X[:, o.steps - 1]
            rT = com(XT, T) - target
            add(ca.sumsqr(rT) / dc**2, 1.0, 1.0, "closing_distance" + at)

            # ---- the case's quantities that the reduced model computes: its objective and constraints read
            # them (the full model burns in whole time steps and stops on the step that reaches the closing
            # distance, so it may burn up to one step longer than T: the final mass keeps that step in hand)
            dt_full = case.scenario.time_step_s
            quantities = {"fuel_per_mu_kg": rate * T, "final_mu_mass_kg": m0 - rate * (T + dt_full)}
            for con in case.constraints:
                if con.quantity in quantities:
                    add(con.slack(quantities) / ROW_SCALE[con.quantity], 0.0, ca.inf, con.name + at)

            posT = ca.reshape(XT[: 3 * B], 3, B)
            velT = ca.reshape(XT[3 * B:], 3, B)
            m_muT = m_mu0 - rate * T
            vcom = (ca.mtimes(velT[:, :C], weights) + m_muT * ca.sum2(velT[:, C:])) / (net_mass + 4 * m_muT)
            speed2 = ca.sumsqr(vcom)
            add((speed2 - vcap**2) / 100.0, -ca.inf, 0.0, "closing_speed" + at)

            # ---- the quantities it cannot compute (no contact, no closing phase): learned, or stood in for
            if learned is not None:
                phi = features(XT, target, ca.repmat(m_muT, 4, 1))
                out = [learned.heads[name].expression(phi) for name in ("log_cqi", "locks_ok", "capture")]
                heads_out.append(ca.vertcat(*out))
                add(out[0], -ca.inf, math.log(cqi_limit) - o.cqi_backoff, "cqi_learned" + at)
                add(out[1], _logit(o.min_lock_probability), ca.inf, "locked_pairs_learned" + at)
                if o.min_capture_probability is not None:
                    add(out[2], _logit(o.min_capture_probability), ca.inf, "capture_learned" + at)
                self.stands_in_for = []
            else:
                # net centred on the target and on the approach side (settled CQI); every MU past the target's
                # centre plane and outside its silhouette, the mouth open around it (N_L)
                add(rT[2], 0.0, ca.inf, "approach_side" + at)
                add((rT[0] ** 2 + rT[1] ** 2) / max(o.lateral_offset_m, 1e-3) ** 2, -ca.inf, 1.0, "lateral_offset" + at)
                for q in range(4):
                    rel = posT[:, C + q] - target
                    side_ax = math.copysign(1.0, float(np.dot(ig.pos[C + q] - com0, e_ax)))
                    side_perp = math.copysign(1.0, float(np.dot(ig.pos[C + q] - com0, e_perp)))
                    add(-rel[2], o.mu_depth_m, ca.inf, f"mu{q + 1}_depth{at}")
                    add(side_ax * ca.dot(rel, ca.DM(e_ax)), half_ax, ca.inf, f"mu{q + 1}_axial{at}")
                    add(side_perp * ca.dot(rel, ca.DM(e_perp)), half_perp, ca.inf, f"mu{q + 1}_across{at}")
                self.stands_in_for = sorted({"cqi_settled", "locked_pairs"} & {c.quantity for c in case.constraints})
            fuels.append(quantities["fuel_per_mu_kg"])
            burn_times.append(T)
            coms.append(rT + target)
            mus_T.append(posT[:, C:])
            speeds.append(ca.sqrt(speed2))
        self.constraint_names = names

        fuel = sum(fuels) / K
        speed2_mean = sum(sp**2 for sp in speeds) / K
        w = ca.vertcat(un, T_s)
        q_mean = {"fuel_per_mu_kg": fuel}
        objective = case.objective_value(q_mean) / FUEL_SCALE_KG if o.objective == "fuel" else speed2_mean / 100.0
        nlp = {"x": w, "p": ca.vertcat(ca.vec(targets), vcap), "f": objective, "g": ca.vertcat(*g)}
        solver_options = {
            "ipopt.print_level": o.print_level, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": o.max_iter, "ipopt.tol": o.tol,
            "ipopt.hessian_approximation": o.hessian, "show_eval_warnings": False,
            "calc_lam_p": False,
        }
        symbolic = ca.nlpsol("reduced_ocp", "ipopt", nlp, solver_options)
        self._solver, self.compile_info = compiled_nlpsol(symbolic, "reduced_ocp", solver_options, o.compile)
        self._lbg, self._ubg = np.array(lbg, float), np.array(ubg, float)
        per_target = [ca.vertcat(fuels[k], burn_times[k], ca.vec(coms[k]), ca.vec(mus_T[k]), speeds[k],
                                 heads_out[k] if heads_out else ca.DM.nan(3)) for k in range(K)]
        self._outputs = ca.Function("outputs", [w, targets], [fuel, ca.horzcat(*per_target)])
        self.dim = dim
        self.n_w = dim + K
        self.build_time_s = time.perf_counter() - t0

    # ---------------------------------------------------------------- solve
    def start_decisions(self) -> list[np.ndarray]:
        """The unit-box start points: each of ``options.starts`` with m₀ and F at mid-range."""
        names = ("psi1_deg", "psi2_deg", "psi3_deg", "psi4_deg", "theta_deg")
        return [self.case.unit_point(dict(zip(names, s))) for s in self.options.starts]

    def initial_guess(self, u: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(u, T_k / T_SCALE for each target) with T_k the burn time of the reduced model flown forward
        from ``u`` against target k."""
        case = self.case
        a = case.to_actions(case.denormalise(u))
        Ts = [max(self.reduced.simulate(a, t).burn_time_s, 0.5) / self.T_SCALE for t in targets]
        return np.concatenate([u, Ts])

    def targets(self, target_m: Sequence[float] | Sequence[Sequence[float]] | None) -> np.ndarray:
        """(K, 3) target centres: the scenario's for ``None``, else one centre (K = 1) or K of them."""
        if target_m is None:
            t = np.tile(np.asarray(self.case.scenario.target.centre_m, float), (self.n_targets, 1))
        else:
            t = np.atleast_2d(np.asarray(target_m, float))
        if t.shape != (self.n_targets, 3) or not np.all(np.isfinite(t)):
            raise OcnetInputError("target_m", f"needs {self.n_targets} finite target centre(s) of 3 values")
        return t

    def solve(self, target_m: Sequence[float] | Sequence[Sequence[float]] | None = None,
              max_closing_speed_m_s: float | None = None) -> IpoptResult:
        """Solve from every start; return the answer of least fuel among those that succeed, or the
        first failure.

        ``target_m`` (one centre, or ``n_targets`` of them) and ``max_closing_speed_m_s`` override the
        scenario's target centre and the options' speed cap (NLP parameters: no rebuild)."""
        case = self.case
        targets = self.targets(target_m)
        cap = max_closing_speed_m_s if max_closing_speed_m_s is not None else self.options.max_closing_speed_m_s
        p = np.append(targets.ravel(), 1e3 if cap is None else float(cap))  # column k = target k (vec order)
        lbx = np.zeros(self.n_w)
        ubx = np.ones(self.n_w)
        lbx[self.dim:] = 0.2 / self.T_SCALE
        ubx[self.dim:] = case.scenario.thrusters.closing_cap_s / self.T_SCALE
        t0 = time.perf_counter()
        tries, best, failure = [], None, None
        for u0 in self.start_decisions():
            w0 = self.initial_guess(u0, targets)
            sol = self._solver(x0=w0, lbx=lbx, ubx=ubx, lbg=self._lbg, ubg=self._ubg, p=p)
            stats = self._solver.stats()
            wv = np.asarray(sol["x"]).ravel()
            gv = np.asarray(sol["g"]).ravel()
            viol = float(np.max(np.concatenate([self._lbg - gv, gv - self._ubg, [0.0]])))
            fuel = float(self._outputs(wv, targets.T)[0])
            ok = self.is_answer(stats["return_status"], viol)
            status = stats["return_status"]
            if status in (SOLVED, ACCEPTABLE) and viol > self.options.max_violation:
                status += f", constraint violation {viol:.1e} > {self.options.max_violation:g}"
            tries.append({"start": case.to_actions(case.denormalise(u0)).to_dict(), "status": status,
                          "success": ok, "iterations": int(stats["iter_count"]), "fuel_per_mu_kg": fuel,
                          "constraint_violation": viol})
            if ok and (best is None or fuel < best[0]):
                best = (fuel, wv, dict(stats), viol)
            if not ok and failure is None:
                failure = (status, viol)
        solve_time = time.perf_counter() - t0
        iters = sum(t["iterations"] for t in tries)
        if best is None:
            status, viol = failure
            return IpoptResult(case.number, status, False, iters, self.build_time_s, solve_time,
                               None, None, None, None, None, None, viol, tries, compiled=self._compiled())
        fuel, wv, stats, viol = best
        u = np.clip(wv[: self.dim], 0.0, 1.0)
        x = case.denormalise(u)
        per = np.asarray(self._outputs(wv, targets.T)[1])  # (21, K)
        rows = [_per_target(per[:, k], targets[k]) for k in range(self.n_targets)]
        first = rows[0]
        return IpoptResult(
            case.number, stats["return_status"], True, iters, self.build_time_s, solve_time,
            case.named(x), case.to_actions(x), fuel, first["burn_time_s"], first["com_at_closing_m"],
            first["mu_at_closing_m"], viol, tries, first["closing_speed_m_s"], stats["return_status"] != SOLVED,
            rows, self._compiled(),
        )

    def _compiled(self) -> str:
        info = self.compile_info
        return info["cache"] if info["compiled"] else "off"

    def is_answer(self, status: str, violation: float) -> bool:
        """Whether IPOPT's return is an answer: ``Solve_Succeeded`` (or, if accepted, the acceptable
        level) with the constraints met to ``max_violation``. CasADi's own ``success`` flag is also true
        for a mere ``Feasible_Point_Found``, so it is not read."""
        return is_answer(status, violation, self.options.accept_acceptable, self.options.max_violation)


def is_answer(status: str, violation: float, accept_acceptable: bool, max_violation: float) -> bool:
    """IPOPT's status discipline: ``Solve_Succeeded`` (or the acceptable level, when accepted) with every
    row met to ``max_violation``."""
    accepted = status == SOLVED or (accept_acceptable and status == ACCEPTABLE)
    return accepted and violation <= max_violation


def _per_target(v: np.ndarray, target: np.ndarray) -> dict[str, Any]:
    """One target's column of the NLP's outputs (fuel, T, centre of mass, MUs, speed, learned heads)."""
    heads = v[18:21]
    out = {"target_m": target.tolist(), "fuel_per_mu_kg": float(v[0]), "burn_time_s": float(v[1]),
           "com_at_closing_m": v[2:5].tolist(), "mu_at_closing_m": v[5:17].reshape(4, 3).tolist(),
           "closing_speed_m_s": float(v[17])}
    if np.all(np.isfinite(heads)):
        out.update(predicted_cqi=float(math.exp(heads[0])), predicted_lock_probability=float(1 / (1 + math.exp(-heads[1]))),
                   predicted_capture_probability=float(1 / (1 + math.exp(-heads[2]))))
    return out


def _logit(p: float) -> float:
    return math.log(p / (1.0 - p))


def _silhouette_axes(axis: Sequence[float]) -> tuple[np.ndarray, np.ndarray, bool]:
    """Unit vectors in the X–Y plane along the target's axis and across it (its silhouette seen along
    −Z), and whether the axis points along the approach (a round silhouette: any pair will do)."""
    a = np.array([axis[0], axis[1], 0.0], float)
    end_on = bool(np.linalg.norm(a) < 0.5 * np.linalg.norm(axis))
    if np.linalg.norm(a) < 1e-9:
        a = np.array([0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    return a, np.cross(a, [0.0, 0.0, 1.0]), end_on
