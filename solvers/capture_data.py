"""Full-model flights over the case boxes and the target range: the data the learned capture
constraints are fitted on (:mod:`ocnet.solvers.capture_model`).

Each record is one decision (ψ₁..ψ₄, θ, m₀, F) flown on the full model against one target (its Z drawn
over the paper's nominal ± 5 m) — the settled CQI, N_L, success and the closing geometry. The
reduced-order model's own prediction of the closing state is *not* stored: it is recomputed from the
decision when a model is fitted, so the flights (the expensive part) stay valid when the reduced model
changes.

Where the decisions come from (all from ``default_rng([seed, 11])``, drawn before anything is flown, so
a resumed run flies exactly the missions an uninterrupted one would):

* 30 % uniform over the ``default`` box, 20 % uniform over the ``paper`` (mirrored) box;
* 50 % Gaussian clouds (σ 8° in ψ, 4° in θ) around captures known to exist — ocnet's known-good action,
  the paper's three optima under the mirrored reading, ocnet's Case 1 optimum and today's Case 3
  answer — where the constraints' boundaries near the optima are;
* m₀ on a 0.025 kg grid over (2.0, 2.5] (a few deployments, each cached) and F uniform over [5, 12] N; every third decision is a Case 1
  decision (m₀ = 2.5 kg, F = 8.9 N), the slice Case 1 lives on.

Records are appended to ``evaluations.jsonl`` as missions finish (a :class:`~ocnet.runs.RunDir`);
``resume=True`` continues a killed run without flying anything twice.

**Refinement rounds** (:func:`refinement_proposals`): a model fitted on random decisions is exploited
by IPOPT where no flight went — it finds odd, asymmetric decisions that the model scores well and the
full model does not capture. Each round flies where the planner goes with the current model (IPOPT's
answers and small perturbations of them, on training targets) and the model is refitted on
everything; ``benchmarks/ship_capture_model.py`` runs the rounds, each resumable like the base set.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ocnet.actions import Actions
from ocnet.outcome import outcome_schema
from ocnet.problems.cases import BOUNDS
from ocnet.problems.targets import TargetDistribution, scenario_for
from ocnet.records import ANY_OBJECT, COUNT, NUMBER_MAP
from ocnet.runs import RunDir
from ocnet.scenario import Scenario
from ocnet.sim.batch import mission_record

LOG_NAME = "evaluations.jsonl"
COMMAND = "capture-data"
STREAM = 11
"""Seed stream of the decisions; the targets use ``STREAM + 1`` (neither is an evaluation stream)."""
ANCHORS = (
    (60.0, 80.0, -80.0, -60.0, 45.0),  # ocnet's known-good action
    (40.8, 84.7, -86.0, -43.2, 37.3),  # the paper's Case 1 optimum, mirrored reading
    (37.1, 78.4, -84.3, -40.3, 41.7),  # Case 2
    (40.9, 78.8, -87.9, -38.2, 40.8),  # Case 3
    (24.3, 12.3, -12.3, -24.3, 21.8),  # ocnet's Case 1 optimum (default box)
    (28.5, 17.6, -16.3, -25.9, 20.0),  # ocnet's Case 3 answer (default box)
)
"""Decisions known to capture at the nominal target (ψ₁..ψ₄, θ in degrees, ocnet's MU numbering)."""


def draw_decisions(n: int, seed: int) -> list[Actions]:
    """``n`` decisions from the mix of the module docstring."""
    rng = np.random.default_rng([seed, STREAM])
    names = ("psi1_deg", "psi2_deg", "psi3_deg", "psi4_deg", "theta_deg")
    wide = BOUNDS["default"]
    out = []
    for i in range(n):
        u = rng.uniform()
        if u < 0.3:
            x = [rng.uniform(*wide[k]) for k in names]
        elif u < 0.5:
            x = [rng.uniform(*BOUNDS["paper"][k]) for k in names]
        else:
            a = ANCHORS[int(rng.integers(len(ANCHORS)))]
            x = [a[j] + rng.normal(0.0, 8.0 if j < 4 else 4.0) for j in range(5)]
            x = [float(np.clip(v, *wide[k])) for v, k in zip(x, names)]
        m0 = 2.0 + 0.025 * int(rng.integers(1, 21))
        thrust = float(rng.uniform(5.0, 12.0))
        if i % 3 == 0:
            m0, thrust = 2.5, 8.9
        out.append(Actions(psi_deg=tuple(round(v, 3) for v in x[:4]), theta_deg=round(x[4], 3), m0_kg=round(m0, 3),
                           thrust_n=round(thrust, 3)))
    return out


def draw_targets(n: int, seed: int, base: Scenario) -> list[dict[str, float]]:
    """``n`` targets, Z over the nominal ± 5 m (never an evaluation target: not the held-out stream)."""
    return TargetDistribution().sample(n, seed, STREAM + 1, base)


def capture_dataset(samples: int, seed: int, out_dir: str | Path, *, scenario: Scenario | None = None,
                    resume: bool = False, workers: int | None = None,
                    progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:
    """Fly ``samples`` (decision, target) pairs on the full model into ``out_dir``; the records in order."""
    from ocnet.solvers.robustness import check_samples

    scenario = scenario or Scenario()
    check_samples(samples)
    settings = {"samples": samples, "seed": seed, "scenario": scenario.to_dict()}
    run = RunDir.open(out_dir, COMMAND, settings, resume=resume, seed=seed, details={"workers": workers},
                      scenario=scenario)
    return fly_records(run, LOG_NAME, draw_decisions(samples, seed), draw_targets(samples, seed, scenario), scenario,
                       workers=workers, progress=progress)


def fly_records(run: RunDir, log: str, decisions: list[Actions], targets: list[dict[str, float]], scenario: Scenario,
                *, workers: int | None = None, progress: Callable[[int, int], None] | None = None
                ) -> list[dict[str, Any]]:
    """Fly decision i against target i for every i not yet in ``run``'s ``log``, appending each record as
    its mission finishes; all the records, in order."""
    from ocnet.sim.batch import fly_logged

    def record(i: int, res) -> dict[str, Any]:
        rec: dict[str, Any] = {"index": i, "actions": decisions[i].to_dict(), "params": targets[i]}
        if hasattr(res, "cqi_settled"):
            rec["outcome"] = {key: v for key, v in res.to_dict().items() if key in KEPT}
        else:
            rec["error"] = res.to_dict()
        return rec

    n = len(decisions)
    done = fly_logged(run, log, range(n), lambda i: (scenario_for(scenario, targets[i]), decisions[i]), record,
                      lambda r: int(r["index"]), schema=RECORD, workers=workers, progress=progress)
    return [done[i] for i in range(n)]


KEPT = ("success", "diverged", "cqi_settled", "locked_pairs", "fuel_per_mu_kg", "final_mu_mass_kg", "burn_time_s",
        "closing_triggered", "burn_end", "com_offset_at_closing_m", "mu_offset_at_closing_m", "failure")
"""The outcome fields a record keeps."""
RECORD = mission_record({"index": COUNT, "actions": ANY_OBJECT, "params": NUMBER_MAP}, outcome_schema(KEPT))
"""A record of a capture-data log: the decision and the target, then the outcome's kept fields or the error."""



def refinement_proposals(model_path: str | Path, round_no: int, seed: int, scenario: Scenario,
                         workers: int | None = None) -> tuple[list[Actions], list[dict[str, float]]]:
    """Where the planner goes with the current model: IPOPT's answers with the learned constraints (model
    at ``model_path``) for Cases 1–3 in both bounds presets, without and with a chance constraint on
    P(capture) (0.8, 0.9), each against three training targets, plus two perturbations of each answer
    (σ 3° in the angles, 0.01 kg, 0.2 N) at the same target; and robust Case 1 plans (5 targets over
    the Z range, both presets, P(capture) ≥ 0.8 and 0.9) flown against six targets each. Flying these
    and refitting keeps IPOPT from exploiting the model where it has seen no flight. The solves run on
    ``workers`` processes; every target and perturbation is drawn here first, so the result does not
    depend on the number of workers."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    rng = np.random.default_rng([seed, STREAM + 2, round_no])
    dist = TargetDistribution()
    jobs = []
    for n in (1, 2, 3):
        for bounds in ("default", "paper"):
            for p_cap in (None, 0.8, 0.9):
                params = [dist.draw(rng, scenario) for _ in range(3)]
                noise = rng.normal(size=(3, 2, 7))
                jobs.append((str(model_path), scenario, n, bounds, p_cap, params, noise, None))
    for bounds in ("default", "paper"):
        for p_cap in (0.8, 0.9):
            jobs.append((str(model_path), scenario, 1, bounds, p_cap, [dist.draw(rng, scenario) for _ in range(6)],
                         None, (-5.0, 5.0, 5)))
    decisions: list[Actions] = []
    targets: list[dict[str, float]] = []
    from ocnet.sim.batch import die_with_parent

    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, initializer=die_with_parent,
                             initargs=(os.getpid(),)) as pool:
        for ds, ts in pool.map(_propose, jobs):
            decisions += ds
            targets += ts
    return decisions, targets


def _propose(job) -> tuple[list[Actions], list[dict[str, float]]]:
    """One refinement job: IPOPT's answer per target (and its perturbations), or one robust plan flown
    at every target."""
    from ocnet.problems.cases import case_study
    from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

    model_path, scenario, n, bounds, p_cap, params, noise, robust = job
    case = case_study(n, bounds, scenario)
    options = IpoptOptions(capture_constraints="learned", capture_model=model_path, min_capture_probability=p_cap)
    decisions, targets = [], []
    if robust is not None:
        centre = np.asarray(scenario.target.centre_m, float)
        ks = [centre + [0.0, 0.0, dz] for dz in np.linspace(*robust)]
        res = ReducedProblem(case, options, n_targets=len(ks)).solve(ks)
        if res.success:
            decisions += [_rounded(res.actions)] * len(params)
            targets += list(params)
        return decisions, targets
    problem = ReducedProblem(case, options)
    for k, p in enumerate(params):
        res = problem.solve(scenario_for(scenario, p).target.centre_m)
        if not res.success:
            continue
        x = np.array([res.x[v] for v in case.names])
        for j in range(3):
            xj = x if j == 0 else _perturbed(case, x, noise[k, j - 1, : case.dim])
            decisions.append(_rounded(case.to_actions(xj)))
            targets.append(p)
    return decisions, targets


def _perturbed(case, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``x`` moved by standard normals ``z`` scaled to σ 3° (angles), 0.01 kg (m₀), 0.2 N (F)."""
    sigma = {"m0_kg": 0.01, "thrust_n": 0.2}
    y = np.array([v + zk * sigma.get(k, 3.0) for k, v, zk in zip(case.names, x, z)])
    y = np.clip(y, case.lower, case.upper)
    if "m0_kg" in case.names:  # keep the answer's propellant margin: a perturbation is not a dry-mass test
        i = case.names.index("m0_kg")
        y[i] = max(y[i], x[i])
    return y


def _rounded(a: Actions) -> Actions:
    return Actions(psi_deg=tuple(round(v, 3) for v in a.psi_deg), theta_deg=round(a.theta_deg, 3),
                   m0_kg=round(a.m0_kg, 4), thrust_n=round(a.thrust_n, 3))


def captured(outcome: dict[str, Any], scenario: Scenario) -> bool:
    """CQI and N_L met on a run that did not diverge (the dry mass is computed exactly by the NLP)."""
    cq = scenario.capture_quality
    cqi = outcome.get("cqi_settled")
    return (not outcome["diverged"] and cqi is not None and math.isfinite(cqi) and cqi <= cq.max_settled_cqi
            and outcome["locked_pairs"] >= cq.min_locked_pairs)
