"""Capture-aware planning: the learned capture models (fit, CasADi form, features, files), the capture
dataset, and IPOPT with the learned constraints — nominal and robust — checked on the full model."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from ocnet import Actions, Scenario, simulate
from ocnet.errors import OcnetInputError
from ocnet.problems.cases import case_study
from ocnet.solvers.capture_model import (
    FEATURES,
    MLP,
    CaptureModel,
    closing_features,
    fit_mlp,
    flight_features,
    shipped_capture_model,
)
from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

OCNET = [sys.executable, "-m", "ocnet.cli"]
LEARNED = IpoptOptions(capture_constraints="learned")
FITTED_ON = Scenario().with_changes(tether={"mass_model": "massless"})
"""The scenario the shipped capture model was fitted on: the default of its record's commit (c925d02),
the massless tether. Its rebuild on the paper's tether (``python benchmarks/rebuild.py --only
capture_model``: 3 000 missions and three refinement rounds of learned-constraint IPOPT solves) did not
fit in the change that made that tether the default; IPOPT's learned answers are checked on the line
the model knows."""


# ---------------------------------------------------------------- the networks
def test_a_fitted_classifier_recovers_a_known_logistic_law():
    """y ~ Bernoulli(σ(2 x₀ − x₁)) on 4 000 points: the fit ranks and scores held-out points as well as the
    true law does (Brier within 0.01 of the truth's, 0.01 ≈ 3 standard errors of a Brier difference here)."""
    rng = np.random.default_rng(0)
    X = rng.normal(size=(6000, 3))
    p_true = 1.0 / (1.0 + np.exp(-(2.0 * X[:, 0] - X[:, 1])))
    y = (rng.uniform(size=len(p_true)) < p_true).astype(float)
    m = fit_mlp(X[:4000], y[:4000], "logistic", hidden=6, l2=1e-3)
    p = m.predict(X[4000:])
    brier_fit, brier_true = np.mean((p - y[4000:]) ** 2), np.mean((p_true[4000:] - y[4000:]) ** 2)
    assert brier_fit < brier_true + 0.01
    assert np.corrcoef(p, p_true[4000:])[0, 1] > 0.97


def test_a_fitted_regression_reaches_the_noise_floor():
    rng = np.random.default_rng(1)
    X = rng.uniform(-2, 2, size=(3000, 2))
    y = np.sin(2 * X[:, 0]) + 0.5 * X[:, 1] + rng.normal(0, 0.1, len(X))
    m = fit_mlp(X[:2000], y[:2000], "regression", hidden=12, l2=1e-4)
    rmse = np.sqrt(np.mean((m.predict(X[2000:]) - y[2000:]) ** 2))
    assert rmse < 0.13  # the noise σ is 0.10


def test_the_casadi_expression_is_the_numpy_network_and_survives_a_file(tmp_path):
    import casadi as ca

    rng = np.random.default_rng(2)
    d, H = len(FEATURES), 5
    heads = {name: MLP(kind, rng.normal(size=d), rng.uniform(0.5, 2, d), rng.normal(size=(H, d)), rng.normal(size=H),
                       rng.normal(size=H), 0.3, 1.2, 0.7)
             for name, kind in (("log_cqi", "regression"), ("locks_ok", "logistic"), ("capture", "logistic"))}
    model = CaptureModel(heads, {"note": 1}, {"seed": 0})
    phi = ca.SX.sym("phi", d)
    X = rng.normal(size=(7, d))
    for name, head in heads.items():
        f = ca.Function("f", [phi], [head.expression(phi)])
        got = np.array([float(f(x)) for x in X])
        np.testing.assert_allclose(got, head.output(X), rtol=1e-12, atol=1e-12)
    model.save(tmp_path / "m.json")
    back = CaptureModel.load(tmp_path / "m.json")
    for name in heads:
        np.testing.assert_allclose(back.heads[name].predict(X), heads[name].predict(X), rtol=1e-15)


@pytest.mark.parametrize("content", ["{not json", json.dumps({"features": ["x"], "heads": {}}), json.dumps({})])
def test_a_broken_capture_model_file_is_refused_by_name(tmp_path, content):
    path = tmp_path / "m.json"
    path.write_text(content)
    with pytest.raises(OcnetInputError, match="capture_model") as exc:
        CaptureModel.load(path)
    assert "\n" not in str(exc.value)


# ---------------------------------------------------------------- features
def test_closing_features_are_the_closing_state_of_the_flight_and_mirror_with_it():
    """The features of a reduced flight are its closing state relative to the centre of mass (and the
    centre of mass relative to the target); the mirror-image decision (ψ → (−ψ₄, −ψ₃, −ψ₂, −ψ₁)) flies
    the mirror-image flight, whose features are :func:`mirrored`'s image of the first."""
    from ocnet.solvers.capture_fit import mirrored
    from ocnet.solvers.reduced import ReducedModel

    base = Scenario()
    rm = ReducedModel(base, (2.5, 2.5))
    a = Actions((55.0, 85.0, -70.0, -40.0), 42.0)
    flight = rm.simulate(a)
    phi = flight_features(flight)
    assert phi.shape == (len(FEATURES),)
    target = np.asarray(base.target.centre_m)
    com = flight.com_at_closing_m
    np.testing.assert_allclose(phi[0:3], com - target, atol=1e-9)
    assert np.linalg.norm(phi[0:3]) == pytest.approx(base.thrusters.closing_distance_m, abs=0.02)
    j = FEATURES.index("mu2_dx_m")
    np.testing.assert_allclose(phi[j: j + 3], flight.mu_at_closing_m[1] - com, atol=1e-9)
    mirror = rm.simulate(Actions(tuple(-p for p in reversed(a.psi_deg)), 42.0))
    # the deployment the reduced model starts from is mirror-symmetric to millimetres (the slack net's
    # chaotic snapping amplifies round-off: 1.8 mm in the centre of mass on the discretised tether, as
    # test_mission's deployment allows 5 mm), the lumps' layout to metres: a wrong permutation fails by metres
    np.testing.assert_allclose(flight_features(mirror)[:6], mirrored(phi[None, :])[0, :6], atol=5e-3)

    np.testing.assert_allclose(flight_features(mirror), mirrored(phi[None, :])[0], atol=0.1)
    assert closing_features(rm) is closing_features(rm)  # built once per model


# ---------------------------------------------------------------- the dataset
def test_the_capture_dataset_resumes_to_the_uninterrupted_one(tmp_path):
    from ocnet.solvers.capture_data import capture_dataset, draw_decisions

    assert draw_decisions(6, 0) == draw_decisions(6, 0) and draw_decisions(6, 0) != draw_decisions(6, 1)
    whole = capture_dataset(3, 0, tmp_path / "a", workers=1)

    class Stop(Exception):
        pass

    def stop_after_one(done, total):
        if done >= 1:
            raise Stop

    with pytest.raises(Stop):
        capture_dataset(3, 0, tmp_path / "b", workers=1, progress=stop_after_one)
    assert len((tmp_path / "b" / "evaluations.jsonl").read_text().splitlines()) == 1
    resumed = capture_dataset(3, 0, tmp_path / "b", workers=1, resume=True)
    assert len((tmp_path / "b" / "evaluations.jsonl").read_text().splitlines()) == 3
    assert [r["outcome"] for r in resumed] == [r["outcome"] for r in whole]


# ---------------------------------------------------------------- IPOPT with the learned constraints
@pytest.fixture(scope="module")
def learned():
    out = {}
    for n in (1, 3):
        problem = ReducedProblem(case_study(n, scenario=FITTED_ON), LEARNED)
        out[n] = (problem, problem.solve())
    return out


@pytest.mark.parametrize("n", [1, 3])
def test_ipopts_answer_meets_the_learned_constraints_and_captures_on_the_full_model(learned, n):
    problem, res = learned[n]
    o = problem.options
    assert res.success and o.capture_constraints == "learned" and problem.stands_in_for == []
    pt = res.per_target[0]
    assert math.log(pt["predicted_cqi"]) <= math.log(2.5) - o.cqi_backoff + 1e-4
    assert pt["predicted_lock_probability"] >= o.min_lock_probability - 1e-4
    # what the NLP predicts at its answer is what the shipped model says of the reduced model's own flight
    flight = problem.reduced.simulate(res.actions)
    pred = shipped_capture_model().predict(flight_features(flight)[None, :])
    assert float(np.exp(pred["log_cqi"][0])) == pytest.approx(pt["predicted_cqi"], rel=0.05)
    full = simulate(problem.case.scenario, res.actions)
    assert full.success, (full.failure, full.cqi_settled, full.locked_pairs)


def test_the_learned_constraints_bind_and_cost_fuel(learned):
    """Case 1: the learned rows are what the answer pays for — at least one of them is active at the
    learned answer (the predicted CQI at its backed-off bound, or P(N_L ≥ 8) at its minimum), and the
    learned answer burns more than the stand-ins' (a different point: the rows moved it)."""
    problem, res = learned[1]
    o = problem.options
    pt = res.per_target[0]
    cqi_slack = math.log(2.5) - o.cqi_backoff - math.log(pt["predicted_cqi"])
    lock_slack = pt["predicted_lock_probability"] - o.min_lock_probability
    assert min(cqi_slack, lock_slack) < 1e-3, (cqi_slack, lock_slack)
    stand = ReducedProblem(case_study(1, scenario=FITTED_ON), IpoptOptions(capture_constraints="stand-ins")).solve()

    assert stand.success and res.x != stand.x
    assert res.fuel_per_mu_kg > stand.fuel_per_mu_kg


def test_the_robust_problem_refuses_targets_it_was_not_built_for():
    case = case_study(1)
    with pytest.raises(OcnetInputError, match="--robust-targets"):
        ReducedProblem(case, LEARNED, n_targets=0)


@pytest.mark.parametrize("args, field", [
    (["--robust", "--robust-flights", "0"], "--robust-flights"),
    (["--robust", "--z-range", "5", "-5"], "--z-range max"),
    (["--robust", "--robust-targets", "0"], "--robust-targets"),
    (["--robust", "--samples", "0"], "--samples"),
    (["--robust", "--method", "ipopt", "--capture-constraints", "stand-ins"], "--robust"),
])
def test_solve_refuses_bad_robust_input_in_one_line(tmp_path, args, field):
    r = subprocess.run(OCNET + ["solve", "--case", "1", "--out", str(tmp_path / "r"), *args], capture_output=True,
                       text=True)
    assert r.returncode == 2 and field in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "r").exists()


def test_a_killed_robust_solve_resumes_to_the_uninterrupted_result(tmp_path):
    """``ocnet solve --robust --method ipopt`` (two targets over Z −52 … −48 m): IPOPT's plan is written first, then each
    verification mission as it finishes; a run killed during the verification resumes without solving
    again, to what an uninterrupted verification of the same plan gives."""
    from conftest import kill_when
    from ocnet import Actions
    from ocnet.problems.targets import TargetDistribution
    from ocnet.solvers.robustness import robustness_campaign

    args = ["solve", "--case", "1", "--robust", "--method", "ipopt", "--robust-targets", "2", "--z-range", "-2", "2",
            "--samples", "3", "--seed", "3", "--workers", "1", "--json"]
    log = tmp_path / "b" / "campaign" / "evaluations.jsonl"
    kill_when(OCNET + args + ["--out", str(tmp_path / "b")], lambda: log.exists() and len(log.read_text().splitlines()) >= 1)
    assert 1 <= len(log.read_text().splitlines()) < 3
    plan = (tmp_path / "b" / "ipopt.json").read_text()
    r = subprocess.run(OCNET + args + ["--out", str(tmp_path / "b"), "--resume"], capture_output=True, text=True)
    resumed = json.loads(r.stdout)
    assert (tmp_path / "b" / "ipopt.json").read_text() == plan  # not solved again
    assert len(log.read_text().splitlines()) == 3
    a = resumed["actions"]
    whole = robustness_campaign(Actions(tuple(a["psi"]), a["theta"], a["m0"], a["thrust"]), samples=3, seed=3,
                                distribution=TargetDistribution(ranges={"z_position_m": (-2.0, 2.0)}),
                                out_dir=tmp_path / "a", workers=1).summary
    for key in ("successes", "mean_fuel_per_mu_kg", "max_fuel_per_mu_kg"):
        assert resumed["verified"][key] == whole[key]
    assert r.returncode == (0 if resumed["answer"] == "verified" else 1)
    # the robust NLP: one decision, one burn per target (the farther, the longer), mean fuel, the learned
    # rows met at every target
    per = resumed["ipopt"]["per_target"]
    assert len(per) == 2 and per[0]["target_m"][2] < per[1]["target_m"][2]
    assert per[0]["burn_time_s"] > per[1]["burn_time_s"]
    assert resumed["ipopt"]["fuel_per_mu_kg"] == pytest.approx(np.mean([t["fuel_per_mu_kg"] for t in per]), rel=1e-9)
    o = IpoptOptions()
    for t in per:
        assert t["predicted_lock_probability"] >= o.min_lock_probability - 1e-4
        assert math.log(t["predicted_cqi"]) <= math.log(2.5) - o.cqi_backoff + 1e-4
