"""Bayesian optimisation of a case study on the full model (scikit-optimize surrogates).

What it does, step by step:

1. **Initial design**: the warm-start points (if any) and a maximin Latin hypercube from
   ``skopt.sampler.Lhs``, ``init_points`` in all, flown in parallel.
2. **Two Gaussian processes** (``skopt.learning.GaussianProcessRegressor``, Matérn 5/2 with one
   length scale per variable, plus a white-noise term): one on the fuel per MU, which every run
   defines and which is smooth in the decision; one on a continuous constraint margin
   (:meth:`CaseStudy.margin`, ≤ 0 exactly when the three constraints hold). Infeasible points never look
   good: the acquisition is **expected improvement over the best feasible fuel, times the probability
   of feasibility** (constrained EI, Gardner et al. 2014; MATLAB's ``bayesopt`` treats coupled
   constraints the same way). Before the first feasible point it maximises the probability of
   feasibility alone.
3. **Expected-improvement-plus**: if the chosen point's predicted standard deviation of the fuel is
   below ``exploration_ratio`` times the fitted noise standard deviation, the search is
   over-exploiting; the fuel kernel's length scales are then halved (up to
   ``max_overexploit_tries`` times), which raises the posterior spread between observations, and the
   point is chosen again. This mirrors MATLAB's rule, which modifies the kernel by a growing factor.
4. **Batches**: each round proposes one point per worker by the kriging believer (a proposed point
   is added to the surrogates at its predicted value before the next is chosen), and flies them in
   parallel.
5. **Surrogate cost**: hyperparameters are re-optimised only when the data reach a multiple of
   ``refit_every`` (on the data up to that multiple, so a resumed run refits identically); between
   refits the GPs are refitted with fixed hyperparameters (one Cholesky), and the acquisition is
   evaluated on ``candidates`` random points plus local perturbations of the best feasible ones, with
   the posterior computed from the Cholesky factor directly (skopt's own ``predict(return_std=True)``
   forms a dense product that cost 0.55 s per call at 500 points here).
6. **Log and resume**: each round's proposals are appended to ``proposals.jsonl`` before they are
   flown, and every finished evaluation to ``evaluations.jsonl`` at once (missions finish in any
   order on several workers), in a run directory (:class:`~ocnet.runs.RunDir`) whose manifest holds
   the settings. A run resumed with ``resume=True`` rereads both, flies exactly the initial-design
   points and proposals that have no evaluation yet, then goes on from the next index; the random
   candidates of each round are seeded by (seed, index of its first point) and every round sees all
   the evaluations before it, so the resumed run is the uninterrupted run: nothing is repeated, lost
   or chosen differently. The budget may grow on resume and the workers may change (a different
   number of workers proposes different rounds from there on).
7. **Verification**: the best feasible evaluation is flown again; the answer is ``verified`` only if
   that flight captures with the logged fuel, else it is reported ``unverified``, never as the optimum.

**Robust mode** (``targets``: several scenarios, e.g. the target at K positions along Z): one
evaluation flies the same decision against every one of them; its fuel is their mean, it is feasible
exactly when every target is captured, its margin is :func:`robust_margin` of theirs, and it is
logged once all of its missions are back (a kill loses at most the missions of the evaluations in
flight, which a resume flies again whole). Verification flies every target again.

**Local refinement** (``budget_after_feasible_warm_start``): the warm points are flown first, and when
one of them is feasible they are the whole initial design and a short budget follows.

The caller draws the figures (:func:`ocnet.viz.optimisation.convergence_figure` of
``BOResult.history_best_fuel``).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from scipy.linalg import solve_triangular
from scipy.stats import norm

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError
from ocnet.outcome import Outcome, outcome_schema
from ocnet.problems.cases import CaseStudy
from ocnet.records import BOOLEAN, COUNT, NUMBER, NUMBER_MAP, NUMBERS, STRING, obj
from ocnet.runs import RunDir
from ocnet.scenario import Scenario
from ocnet.sim.batch import MISSION_ERROR_SCHEMA

LOG_NAME = "evaluations.jsonl"
PROPOSALS = "proposals.jsonl"
RECORD = {**obj({"index": COUNT, "phase": STRING, "u": NUMBERS, "x": NUMBER_MAP}),
          "if": {"required": ["error"]}, "then": obj({"error": MISSION_ERROR_SCHEMA}),
          "else": {**obj({"fuel_per_mu_kg": NUMBER, "margin": NUMBER, "feasible": BOOLEAN}),
                   "if": {"required": ["outcomes"]},
                   "then": obj({"outcomes": {"type": "array", "items": outcome_schema()}, "captures": COUNT}),
                   "else": obj({"outcome": outcome_schema()})}}
"""A record of :data:`LOG_NAME`: the evaluation's point (normalised ``u`` and physical ``x``), then its fuel,
margin and feasibility with the mission's outcome (robust mode: one per target), or the error."""
PROPOSAL = obj({"indices": {"type": "array", "items": COUNT}, "u": {"type": "array", "items": NUMBERS}})
"""A record of :data:`PROPOSALS`: a batch of points proposed before they were flown."""
FUEL_SCALE_KG = 0.1
COMMAND = "solve --method bo"


@dataclass
class BOOptions:
    """Settings of :class:`BayesianOptimisation` (defaults: the paper's budget)."""

    budget: int = 500
    """Evaluations after the initial design (the paper: 500)."""
    init_points: int = 80
    """Size of the initial design, warm-start points included (the paper: 80)."""
    seed: int = 0
    workers: int | None = None
    """Missions flown at once (default: all cores)."""
    exploration_ratio: float = 0.5
    """EI-plus: over-exploiting when σ_fuel(x) < ratio × σ_noise (MATLAB's default 0.5). The fuel is a
    deterministic, smooth function of the decision, so its fitted noise sits near the floor and the
    rule seldom fires at 0.5 (no event in the three paper-budget runs)."""
    max_overexploit_tries: int = 5
    xi: float = 0.01
    """EI's improvement margin, in units of the scaled fuel (0.1 kg)."""
    candidates: int = 2000
    """Random candidate points per proposal (plus as many local ones again around the best feasible)."""
    refit_every: int = 20
    """Re-optimise the GP hyperparameters each time the data reach a multiple of this."""
    budget_after_feasible_warm_start: int | None = None
    """When a warm-start point turns out feasible, refine locally: the warm points are the whole
    initial design (no Latin hypercube) and at most this many evaluations follow them. ``None``: the
    full design and budget regardless. The warm points are flown first, so the choice is made on
    them (and made again identically on resume)."""

    @classmethod
    def paper(cls, **changes: Any) -> "BOOptions":
        """The paper's budget (80 initial points + 500 iterations): ``ocnet solve --method bo``'s default."""
        return cls(**changes)

    def settings(self) -> dict[str, Any]:
        """What defines the run (a resume must match it); the budget and the workers may change."""
        d = asdict(self)
        d.pop("budget")
        d.pop("workers")
        return d

    def check(self) -> None:
        for name, lo, hi in (("budget", 0, 100_000), ("init_points", 2, 100_000), ("candidates", 10, 10**6),
                             ("refit_every", 1, 10_000), ("max_overexploit_tries", 0, 50)):
            v = getattr(self, name)
            if not isinstance(v, int) or not lo <= v <= hi:
                raise OcnetInputError(f"--{name.replace('_', '-')}", f"{v!r} is out of range; allowed [{lo}, {hi}]")
        b = self.budget_after_feasible_warm_start
        if b is not None and (not isinstance(b, int) or isinstance(b, bool) or not 0 <= b <= 100_000):
            raise OcnetInputError("--budget-after-capture", f"{b!r} is out of range; allowed [0, 100000]")
        if self.workers is not None and not 1 <= self.workers <= 1024:
            raise OcnetInputError("--workers", f"{self.workers!r} is out of range; allowed [1, 1024]")
        if not 0.0 <= self.exploration_ratio <= 1e4:
            raise OcnetInputError("exploration_ratio", f"{self.exploration_ratio!r} is out of range; allowed [0, 10000]")


class _Surrogate:
    """A GP with a fast posterior: hyperparameters from skopt's GPR, predictions from its Cholesky."""

    def __init__(self, dim: int, seed: int):
        from skopt.learning import GaussianProcessRegressor
        from skopt.learning.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        self._GPR = GaussianProcessRegressor
        self.prior = (ConstantKernel(1.0, (1e-3, 1e3)) * Matern(np.full(dim, 0.3), (1e-2, 1e2), nu=2.5)
                      + WhiteKernel(1e-2, (1e-6, 1.0)))
        self.seed = seed
        self.kernel = None

    def optimise(self, X: np.ndarray, y: np.ndarray) -> None:
        import warnings

        from sklearn.exceptions import ConvergenceWarning

        gp = self._GPR(kernel=self.prior, normalize_y=True, n_restarts_optimizer=0, random_state=self.seed)
        with warnings.catch_warnings():
            # a length scale at its upper bound just means that variable barely matters
            warnings.simplefilter("ignore", ConvergenceWarning)
            gp.fit(X, y)
        self.kernel = gp.kernel_

    def fit(self, X: np.ndarray, y: np.ndarray, kernel=None) -> "_Surrogate":
        gp = self._GPR(kernel=kernel or self.kernel, optimizer=None, normalize_y=True)
        gp.fit(X, y)
        self.X, self.L, self.alpha = X, gp.L_, gp.alpha_
        self.y_mean, self.y_std = float(np.ravel(gp._y_train_mean)[0]), float(np.ravel(gp._y_train_std)[0])
        k = gp.kernel_
        self.latent, self.noise_std = k.k1, math.sqrt(k.k2.noise_level) * self.y_std
        self.fitted_kernel = k
        return self

    def predict(self, C: np.ndarray, return_std: bool = False):
        Ks = self.latent(C, self.X)
        mean = Ks @ self.alpha
        mean = np.ravel(mean) * self.y_std + self.y_mean
        if not return_std:
            return mean
        v = solve_triangular(self.L, Ks.T, lower=True, check_finite=False)
        var = self.latent.diag(C) - np.einsum("ij,ij->j", v, v)
        return mean, np.sqrt(np.maximum(var, 1e-12)) * self.y_std

    def with_shorter_length_scales(self, factor: float) -> Any:
        """The fitted kernel with its Matérn length scales divided by ``factor`` (EI-plus)."""
        from sklearn.base import clone

        k = clone(self.fitted_kernel)
        k.set_params(k1__k2__length_scale=self.fitted_kernel.k1.k2.length_scale / factor)
        return k


@dataclass
class BOResult:
    """What a run found, verified on the full model."""

    case: int
    best_x: dict[str, float] | None
    best_actions: Actions | None
    best_fuel_per_mu_kg: float | None
    verified: Outcome | None
    evaluations: int
    feasible_evaluations: int
    history_best_fuel: list[float | None]
    wall_time_s: float
    surrogate_time_s: dict[str, float]
    overexploit_events: int
    out_dir: Path
    first_feasible_evaluation: int | None = None
    """How many evaluations (in design order, 1-based) it took to reach the first verified capture."""
    init_points: int = 0
    """Size of the initial design (where the figures mark the start of the search)."""
    answer: str = "none"
    """``verified`` (the best point flown again captured, with the logged fuel), ``unverified`` (it
    did not: the point is reported, not offered as the optimum) or ``none`` (nothing feasible)."""
    verified_targets: list[Outcome] | None = None
    """Robust mode: the best point flown again against every target (``verified`` is then ``None``)."""

    def to_dict(self) -> dict[str, Any]:
        a = self.best_actions
        return {
            "case": self.case,
            "method": "bo",
            "actions": None if a is None else {"psi": list(a.psi_deg), "theta": a.theta_deg, "m0": a.m0_kg,
                                               "thrust": a.thrust_n},
            "fuel_per_mu_kg": self.best_fuel_per_mu_kg,
            "verified": None if self.verified is None else self.verified.to_dict(),
            "evaluations": self.evaluations,
            "feasible_evaluations": self.feasible_evaluations,
            "wall_time_s": self.wall_time_s,
            "surrogate_time_s": self.surrogate_time_s,
            "overexploit_events": self.overexploit_events,
            "first_feasible_evaluation": self.first_feasible_evaluation,
            "history_best_fuel": self.history_best_fuel,
            "init_points": self.init_points,
            "answer": self.answer,
            "run_dir": str(self.out_dir),
            **({} if self.verified_targets is None else
               {"verified_targets": [o.to_dict() for o in self.verified_targets]}),
        }


@dataclass
class _Data:
    index: list[int] = field(default_factory=list)
    u: list[np.ndarray] = field(default_factory=list)
    fuel: list[float] = field(default_factory=list)
    margin: list[float] = field(default_factory=list)
    feasible: list[bool] = field(default_factory=list)

    def add(self, rec: dict[str, Any]) -> None:
        if "outcome" not in rec and "outcomes" not in rec:
            return  # a member that could not be flown teaches the surrogates nothing
        self.index.append(int(rec["index"]))
        self.u.append(np.asarray(rec["u"], float))
        self.fuel.append(float(rec["fuel_per_mu_kg"]))
        self.margin.append(float(rec["margin"]))
        self.feasible.append(bool(rec["feasible"]))

    def arrays(self, upto: int | None = None):
        order = np.argsort(self.index)
        if upto is not None:
            order = order[np.asarray(self.index)[order] < upto]
        U = np.array([self.u[i] for i in order])
        return (U, np.array([self.fuel[i] for i in order]) / FUEL_SCALE_KG,
                np.array([self.margin[i] for i in order]), np.array([self.feasible[i] for i in order], bool))


class BayesianOptimisation:
    """Constrained Bayesian optimisation of ``case`` on the full model (see the module docstring).

    Examples
    --------
    >>> from ocnet.problems.cases import case_study
    >>> from ocnet.solvers.bo import BayesianOptimisation, BOOptions
    >>> bo = BayesianOptimisation(case_study(1), BOOptions(budget=40, init_points=20))
    >>> result = bo.run("runs/bo-case1")  # doctest: +SKIP
    >>> result.verified.success  # doctest: +SKIP
    True
    """

    def __init__(self, case: CaseStudy, options: BOOptions | None = None,
                 warm_start: Sequence[Actions | Sequence[float]] = (), targets: Sequence[Scenario] = ()):
        self.case = case
        self.options = options or BOOptions()
        self.options.check()
        self.targets = list(targets)
        """The scenarios every evaluation flies in robust mode (empty: ``case.scenario`` alone)."""
        self.design_size = self.options.init_points
        """The initial design's size in the last run (the warm points alone when they refined locally)."""
        self.warm_start = [self._as_x(w) for w in warm_start]
        if len(self.warm_start) > self.options.init_points:
            raise OcnetInputError("warm_start", f"{len(self.warm_start)} points exceed init_points")

    def _as_x(self, w) -> np.ndarray:
        x = self.case.from_actions(w) if isinstance(w, Actions) else np.asarray(w, float)
        if x.shape != (self.case.dim,) or not np.all(np.isfinite(x)):
            raise OcnetInputError("warm_start", f"a point needs {self.case.dim} finite values ({', '.join(self.case.names)})")
        return np.clip(x, self.case.lower, self.case.upper)

    # ---------------------------------------------------------------- design
    def initial_design(self) -> np.ndarray:
        """The unit-box points of the initial design (warm start first), deterministic in the seed."""
        from skopt.sampler import Lhs

        n_lhs = self.options.init_points - len(self.warm_start)
        pts = [self.case.normalise(x) for x in self.warm_start]
        if n_lhs > 0:
            lhs = Lhs(criterion="maximin", iterations=200)
            pts += [np.asarray(p) for p in lhs.generate([(0.0, 1.0)] * self.case.dim, n_lhs,
                                                         random_state=self.options.seed)]
        return np.array(pts)

    @property
    def scenarios(self) -> list[Scenario]:
        """What one evaluation flies: the robust targets, or the case's scenario."""
        return self.targets or [self.case.scenario]

    def settings(self) -> dict[str, Any]:
        """What defines this optimisation (a resumed run must match it)."""
        out = {"case": self.case.describe(), **self.options.settings(),
               "warm_start": [list(map(float, x)) for x in self.warm_start],
               "scenario": self.case.scenario.to_dict()}
        if self.targets:
            out["targets"] = [sc.to_dict() for sc in self.targets]
        return out

    def open(self, out_dir: str | Path, resume: bool = False) -> RunDir:
        """The run directory of ``ocnet solve --method bo`` (refused or resumed by :class:`~ocnet.runs.RunDir`)."""
        return RunDir.open(out_dir, COMMAND, self.settings(), resume=resume, seed=self.options.seed,
                           details={"budget": self.options.budget, "workers": self.options.workers},
                           scenario=self.case.scenario)

    # ---------------------------------------------------------------- run
    def run(self, run: RunDir | str | Path, *, resume: bool = False,
            progress: Callable[[int, int, float | None], None] | None = None) -> BOResult:
        """Optimise in ``run`` (a :class:`~ocnet.runs.RunDir`, or a folder opened with :meth:`open`);
        returns the best feasible point, re-flown and verified."""
        from ocnet.sim.batch import iter_simulate
        from ocnet.sim.mission import ensure_compiled, simulate

        opts, case = self.options, self.case
        if not isinstance(run, RunDir):
            run = self.open(run, resume)
        records = {int(r["index"]): r for r in run.records(LOG_NAME, RECORD)}
        proposed = {i: np.asarray(u, float)
                    for r in run.records(PROPOSALS, PROPOSAL) for i, u in zip(r["indices"], r["u"])}

        data = _Data()
        for rec in records.values():
            data.add(rec)
        total = opts.init_points + opts.budget
        ensure_compiled()
        t_start = time.perf_counter()
        surrogate_times: list[float] = []
        overexploits = [0]

        def report():
            if progress is not None:
                best = [f for f, ok in zip(data.fuel, data.feasible) if ok]
                progress(len(records), total, min(best) if best else None)

        scenarios = self.scenarios

        def fly(indices: list[int], us: list[np.ndarray], phase: str) -> None:
            k_sc = len(scenarios)
            jobs = [(sc, case.to_actions(case.denormalise(u))) for u in us for sc in scenarios]
            back: dict[int, dict[int, Any]] = {}
            for j, res in iter_simulate(jobs, workers=opts.workers):
                k = j // k_sc
                back.setdefault(k, {})[j % k_sc] = res
                if len(back[k]) < k_sc:
                    continue
                done = back.pop(k)
                results = [done[t] for t in range(k_sc)]
                rec = self._record(indices[k], us[k], phase, results)
                run.append(LOG_NAME, rec)
                records[rec["index"]] = rec
                data.add(rec)
                report()

        report()
        design = self.initial_design()
        n_warm = len(self.warm_start)
        if opts.budget_after_feasible_warm_start is not None and n_warm:
            missing = [i for i in range(n_warm) if i not in records]
            if missing:
                fly(missing, [design[i] for i in missing], "init")
            if any(records[i].get("feasible") for i in range(n_warm)):  # refine around a capture
                opts = replace(opts, init_points=n_warm, budget=min(opts.budget, opts.budget_after_feasible_warm_start))
                total = opts.init_points + opts.budget
                report()
        self.design_size = opts.init_points
        missing = [i for i in range(opts.init_points) if i not in records]
        if missing:
            fly(missing, [design[i] for i in missing], "init")
        pending = sorted(i for i in proposed if i not in records)  # a round a kill interrupted
        if pending:
            fly(pending, [proposed[i] for i in pending], "bo")

        f_gp, c_gp = _Surrogate(case.dim, opts.seed), _Surrogate(case.dim, opts.seed + 1)
        refit_at = None
        workers = opts.workers or _cores()
        n = max([opts.init_points - 1, *proposed]) + 1  # every index below n is proposed and flown
        while n < total:
            t0 = time.perf_counter()
            n_refit = max(opts.init_points, (n // opts.refit_every) * opts.refit_every)
            if refit_at != n_refit:
                U, y, m, _ = data.arrays(upto=n_refit)
                f_gp.optimise(U, y)
                c_gp.optimise(U, m)
                refit_at = n_refit
            q = min(workers, total - n)
            proposals = self._propose(data, f_gp, c_gp, q, n, overexploits)
            surrogate_times.append((time.perf_counter() - t0) / q)
            indices = list(range(n, n + q))
            run.append(PROPOSALS, {"indices": indices, "u": [[float(v) for v in u] for u in proposals]})
            fly(indices, proposals, "bo")
            n += q

        return self._finish(run, data, records, t_start, surrogate_times, overexploits[0], simulate)

    # ---------------------------------------------------------------- pieces
    def _record(self, index: int, u: np.ndarray, phase: str, results: list) -> dict[str, Any]:
        """The log record of one evaluation: one mission per scenario (robust mode: their mean fuel,
        worst margin, and how many captured)."""
        case = self.case
        x = case.denormalise(u)
        rec: dict[str, Any] = {"index": index, "phase": phase, "u": [float(v) for v in u],
                               "x": dict(zip(case.names, map(float, x)))}
        failed = [r for r in results if not isinstance(r, Outcome)]
        if failed:
            rec["error"] = failed[0].to_dict()
            return rec
        fuel = [case.objective_value(case.quantities(r)) for r in results]
        rec.update(fuel_per_mu_kg=float(np.mean(fuel)),
                   margin=robust_margin([case.margin(r) for r in results]),
                   feasible=all(case.is_feasible(r) for r in results))
        if self.targets:
            rec.update(outcomes=[r.to_dict() for r in results], captures=sum(case.is_feasible(r) for r in results))
        else:
            rec["outcome"] = results[0].to_dict()
        return rec

    def _propose(self, data: _Data, f_gp: _Surrogate, c_gp: _Surrogate, q: int, n: int,
                 overexploits: list[int]) -> list[np.ndarray]:
        from skopt.acquisition import gaussian_ei

        opts = self.options
        U, y, m, feas = data.arrays()
        rng = np.random.default_rng([opts.seed, n])
        chosen: list[np.ndarray] = []
        for _ in range(q):
            f_gp.fit(U, y)
            c_gp.fit(U, m)
            cand = rng.random((opts.candidates, self.case.dim))
            if feas.any():
                best = U[feas][np.argsort(y[feas])[:5]]
                local = best[rng.integers(0, len(best), opts.candidates)] + rng.normal(0, 0.05, (opts.candidates, self.case.dim))
                cand = np.concatenate([cand, np.clip(local, 0.0, 1.0)])
            mc, sc = c_gp.predict(cand, return_std=True)
            pof = norm.cdf(-mc / sc)
            if not feas.any():
                k = int(np.argmax(pof))
            else:
                y_best = float(y[feas].min())
                model = f_gp
                for attempt in range(opts.max_overexploit_tries + 1):
                    acq = gaussian_ei(cand, model, y_opt=y_best, xi=opts.xi) * pof
                    k = int(np.argmax(acq))
                    _, s_k = model.predict(cand[k:k + 1], return_std=True)
                    if s_k[0] >= opts.exploration_ratio * f_gp.noise_std or attempt == opts.max_overexploit_tries:
                        break
                    overexploits[0] += 1  # over-exploiting: widen the kernel's spread and choose again
                    model = _Surrogate(self.case.dim, opts.seed).fit(U, y, f_gp.with_shorter_length_scales(2.0 ** (attempt + 1)))
            x = cand[k]
            chosen.append(x)
            # kriging believer: pretend x came out at its predicted values before choosing the next
            U = np.vstack([U, x])
            y = np.append(y, f_gp.predict(x[None])[0])
            m = np.append(m, c_gp.predict(x[None])[0])
            feas = np.append(feas, False)
        return chosen

    def _finish(self, run: RunDir, data: _Data, records, t_start, surrogate_times, overexploits, simulate) -> BOResult:
        case = self.case
        order = sorted(records)
        history, best = [], None
        for i in order:
            r = records[i]
            if r.get("feasible"):
                best = r["fuel_per_mu_kg"] if best is None else min(best, r["fuel_per_mu_kg"])
            history.append(best)
        feasible = [records[i] for i in order if records[i].get("feasible")]
        first = next((k + 1 for k, i in enumerate(order) if records[i].get("feasible")), None)
        best_rec = min(feasible, key=lambda r: (r["fuel_per_mu_kg"], r["index"])) if feasible else None
        verified = actions = x = None
        answer = "none"
        flights: list = []  # Outcomes (a MissionError where a re-flight could not be flown)
        if best_rec is not None:
            x = best_rec["x"]
            actions = case.to_actions([x[nm] for nm in case.names])
            if self.targets:  # every target again, on the workers
                from ocnet.sim.batch import simulate_many

                flights = simulate_many([(sc, actions) for sc in self.targets], workers=self.options.workers)
            else:
                flights = [simulate(case.scenario, actions)]
            ok = all(isinstance(o, Outcome) and o.success and case.is_feasible(o) for o in flights)
            if ok:
                fuel = [case.objective_value(case.quantities(o)) for o in flights]
                ok = float(np.mean(fuel)) == best_rec["fuel_per_mu_kg"]
            answer = "verified" if ok else "unverified"
            verified = None if self.targets else flights[0]
        st = np.array(surrogate_times) if surrogate_times else np.array([0.0])
        result = BOResult(
            case=case.number, best_x=x, best_actions=actions,
            best_fuel_per_mu_kg=None if best_rec is None else best_rec["fuel_per_mu_kg"],
            verified=verified, evaluations=len(records), feasible_evaluations=len(feasible),
            history_best_fuel=history, wall_time_s=time.perf_counter() - t_start,
            surrogate_time_s={"median_per_point": float(np.median(st)), "max_per_point": float(st.max()),
                              "median_last_50_rounds": float(np.median(st[-50:])), "rounds": len(surrogate_times)},
            overexploit_events=overexploits, out_dir=run.path, first_feasible_evaluation=first,
            init_points=self.design_size, answer=answer,
            verified_targets=flights if self.targets else None,
        )
        run.write_json("result.json", result.to_dict())
        return result


def robust_margin(margins: Sequence[float]) -> float:
    """One margin for a decision flown at several targets, ≤ 0 exactly when every target's is: the
    worst when all are met, else the mean violation (how many targets fail and by how much — smoother
    in the decision than the worst alone, which one chaotic miss decides)."""
    m = np.asarray(margins, float)
    return float(m.max()) if np.all(m <= 0.0) else float(np.maximum(m, 0.0).mean())


def _cores() -> int:
    import os

    return os.cpu_count() or 1
