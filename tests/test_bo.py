"""Constrained Bayesian optimisation on the full model: a small real run, EI-plus, warm start, resume."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import kill_when
from ocnet.files import read_jsonl
from ocnet.problems import known_good_actions
from ocnet.problems.cases import case_study
from ocnet.solvers.bo import BayesianOptimisation, BOOptions, _Surrogate


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bo")
    bo = BayesianOptimisation(case_study(1), BOOptions(budget=8, init_points=12, workers=2, seed=3),
                              warm_start=[known_good_actions()])
    return bo.run(out), out


def test_small_run_finds_and_verifies_a_capture(small_run):
    res, out = small_run
    recs = read_jsonl(out / "evaluations.jsonl")
    assert sorted(r["index"] for r in recs) == list(range(20)) and res.evaluations == 20
    assert res.best_actions is not None and res.verified.success
    # the verified re-flight reproduces the logged evaluation exactly
    assert res.verified.fuel_per_mu_kg == res.best_fuel_per_mu_kg
    best_logged = min((r for r in recs if r["feasible"]), key=lambda r: r["fuel_per_mu_kg"])
    assert best_logged["fuel_per_mu_kg"] == res.best_fuel_per_mu_kg
    # warm start is the first point, and it is the known capture
    first = min(recs, key=lambda r: r["index"])
    kg = known_good_actions()
    assert np.allclose([first["x"][n] for n in ("psi1_deg", "psi2_deg", "theta_deg")],
                       [kg.psi_deg[0], kg.psi_deg[1], kg.theta_deg])
    assert first["feasible"]
    assert res.answer == "verified"
    # the history is the running best feasible fuel of the log, in design order (recomputed here)
    best, expected = None, []
    for r in sorted(recs, key=lambda r: r["index"]):
        if r["feasible"]:
            best = r["fuel_per_mu_kg"] if best is None else min(best, r["fuel_per_mu_kg"])
        expected.append(best)
    assert res.history_best_fuel == expected and res.first_feasible_evaluation == 1
    # feasibility in the log is the success rule applied to each logged outcome
    assert all(r["feasible"] == r["outcome"]["success"] for r in recs)
    result = json.loads((out / "result.json").read_text())
    assert {"case", "method", "actions", "fuel_per_mu_kg", "verified", "evaluations", "wall_time_s"} <= set(result)


def test_a_best_point_whose_re_flight_disagrees_is_reported_unverified(small_run):
    """The final answer is the re-flight's: logged as feasible at a fuel its re-flight does not give,
    or not captured on the re-flight, the best point is 'unverified', never the optimum."""
    from ocnet.runs import RunDir

    res, out = small_run
    run = RunDir.open(out, "solve --method bo", json.loads((out / "manifest.json").read_text())["settings"],
                      resume=True)
    records = {r["index"]: r for r in run.records("evaluations.jsonl")}
    best = min((r for r in records.values() if r["feasible"]), key=lambda r: (r["fuel_per_mu_kg"], r["index"]))
    bo = BayesianOptimisation(case_study(1), BOOptions(budget=8, init_points=12, workers=2, seed=3),
                              warm_start=[known_good_actions()])
    from ocnet.sim.mission import simulate

    tampered = dict(records)
    tampered[best["index"]] = dict(best, fuel_per_mu_kg=best["fuel_per_mu_kg"] * (1 - 1e-6))
    again = bo._finish(run, None, tampered, 0.0, [], 0, simulate)
    assert again.answer == "unverified" and again.verified.success
    assert json.loads((out / "result.json").read_text())["answer"] == "unverified"
    restored = bo._finish(run, None, records, 0.0, [], 0, simulate)
    assert restored.answer == "verified"


def test_ei_plus_widening_raises_the_posterior_spread_between_points():
    rng = np.random.default_rng(0)
    X = rng.random((30, 2))
    y = np.sin(6 * X[:, 0]) + X[:, 1]
    gp = _Surrogate(2, 0)
    gp.optimise(X, y)
    gp.fit(X, y)
    mid = np.array([[0.51, 0.49]])
    _, s0 = gp.predict(mid, return_std=True)
    wide = _Surrogate(2, 0).fit(X, y, gp.with_shorter_length_scales(4.0))
    _, s1 = wide.predict(mid, return_std=True)
    assert s1[0] > s0[0]
    # the fast posterior matches scikit-learn's own
    from skopt.learning import GaussianProcessRegressor

    ref = GaussianProcessRegressor(kernel=gp.kernel, optimizer=None, normalize_y=True).fit(X, y)
    assert np.allclose(gp.predict(mid)[0], ref.predict(mid)[0])


def test_over_exploitation_is_detected(tmp_path):
    """The fuel's fitted noise is tiny (it is deterministic): a large ratio makes the rule fire; the same
    run with the rule off (ratio 0: any posterior spread is enough) counts none — the count is the
    rule's, not a constant. (The known-good capture starts the design: the rule acts only once a
    feasible point exists.)"""
    events = {}
    for ratio in (1000.0, 0.0):
        bo = BayesianOptimisation(case_study(1), BOOptions(budget=4, init_points=10, workers=2, seed=1,
                                                           exploration_ratio=ratio),
                                  warm_start=[known_good_actions()])
        events[ratio] = bo.run(tmp_path / f"ratio-{ratio:g}").overexploit_events
    assert events[1000.0] > 0 and events[0.0] == 0


def _solve(*args, workers="2"):
    return [sys.executable, "-m", "ocnet.cli", "solve", "--case", "1", "--method", "bo", "--init-points", "6",
            "--budget", "6", "--workers", workers, "--seed", "2", "--json", *args]


def _kill_when(cmd, log, ready):
    """SIGKILL ``cmd`` as soon as ``ready(records)`` holds for ``log``; return the records left."""
    kill_when(cmd, lambda: ready(read_jsonl(log)))
    return read_jsonl(log)


def test_killed_runs_on_two_workers_resume_to_the_uninterrupted_answer(tmp_path):
    """Killed (SIGKILL) twice at seeded random moments — in the initial design and in a BO round, with
    two missions in flight — then resumed: every index once, the same points, the same answer."""
    full = tmp_path / "full"
    res = subprocess.run(_solve("--out", str(full)), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert {"case", "method", "actions", "fuel_per_mu_kg", "verified", "evaluations", "wall_time_s"} <= set(out)
    assert out["case"] == 1 and out["method"] == "bo" and out["evaluations"] == 12 and out["answer"] == "verified"
    assert set(out["actions"]) == {"psi", "theta", "m0", "thrust"} and len(out["actions"]["psi"]) == 4
    assert out["verified"]["fuel_per_mu_kg"] == out["fuel_per_mu_kg"] and out["verified"]["success"]
    assert (full / "convergence.png").stat().st_size > 10_000  # drawn by the command, not the solver
    part = tmp_path / "part"
    log = part / "evaluations.jsonl"
    rng = np.random.default_rng(12)
    first, second = int(rng.integers(1, 6)), int(rng.integers(7, 10))

    def mid_round(recs):  # a BO round on its way: proposed, one of its two missions still flying
        done = {r["index"] for r in recs}
        flying = [i for r in read_jsonl(part / "proposals.jsonl") for i in r["indices"] if i not in done]
        return len(recs) >= second and bool(flying)

    kept = [_kill_when(_solve("--out", str(part)), log, lambda recs: len(recs) >= first)]
    # the kill follows the poll by a few ms, so a mission may land in between: kill the resumed run again
    for _ in range(3):
        kept.append(_kill_when(_solve("--out", str(part), "--resume"), log, mid_round))
        if mid_round(kept[-1]):
            break
    assert all(len(k) < 12 for k in kept), "each kill should land before the end"
    assert max(r["index"] for r in kept[-1]) >= 6 and mid_round(kept[-1]), "the last kill lands inside a BO round"
    # (a resume that repeats or skips indices never ends: the issue-11 bug; a correct one takes seconds)
    res = subprocess.run(_solve("--out", str(part), "--resume"), capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    after = read_jsonl(log)
    for before, later in zip(kept, [*kept[1:], after]):
        assert later[: len(before)] == before  # finished records untouched
    assert sorted(r["index"] for r in after) == list(range(12))  # each index exactly once
    by_index = lambda recs: {r["index"]: r["u"] for r in recs}  # noqa: E731
    assert by_index(after) == by_index(read_jsonl(full / "evaluations.jsonl"))
    again = json.loads(res.stdout)
    assert again["actions"] == out["actions"] and again["fuel_per_mu_kg"] == out["fuel_per_mu_kg"]
    assert again["answer"] == "verified"


def test_resume_refuses_other_settings(tmp_path):
    out = tmp_path / "r"
    subprocess.run(_solve("--out", str(out), "--budget", "0", workers="1"), capture_output=True, text=True, timeout=600)
    res = subprocess.run([*_solve("--out", str(out), "--resume"), "--seed", "9"], capture_output=True, text=True)
    assert res.returncode == 2 and "--resume (seed)" in res.stderr
    res = subprocess.run(_solve("--out", str(out)), capture_output=True, text=True)
    assert res.returncode == 2 and "--resume" in res.stderr


def test_solve_refuses_bad_input_naming_the_field(tmp_path):
    for args, field in ((["--case", "5"], "--case"), (["--case", "1", "--z-offset", "nan"], "target.z_offset_m"),
                        (["--case", "1", "--budget", "-1"], "--budget"), (["--case", "1", "--bounds", "wide"], "--bounds")):
        res = subprocess.run([sys.executable, "-m", "ocnet.cli", "solve", *args, "--out", str(tmp_path / "x")],
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 2 and field in res.stderr, (args, res.stderr)
        assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_a_robust_evaluation_flies_every_target_and_scores_their_mean_and_worst(tmp_path):
    """Robust mode: each evaluation is the decision flown at every target (here Z −52, −50, −48 m); its
    fuel is their mean, it is feasible only if all three capture, its margin is ≤ 0 exactly then; the
    known-good warm point's missions are the ones ``simulate`` gives at each target, whatever order
    the two workers finish them in; the answer is re-flown at every target."""
    from ocnet.sim.mission import simulate

    case = case_study(1)
    targets = [case.scenario.with_changes(target={"z_offset_m": dz}) for dz in (-2.0, 0.0, 2.0)]
    bo = BayesianOptimisation(case, BOOptions(budget=2, init_points=4, workers=2, seed=1),
                              warm_start=[known_good_actions()], targets=targets)
    res = bo.run(tmp_path / "r")
    recs = sorted(read_jsonl(tmp_path / "r" / "evaluations.jsonl"), key=lambda r: r["index"])
    assert [r["index"] for r in recs] == list(range(6)) and "targets" in bo.settings()
    for r in recs:
        outs = r["outcomes"]
        assert len(outs) == 3
        assert r["fuel_per_mu_kg"] == pytest.approx(np.mean([o["fuel_per_mu_kg"] for o in outs]), rel=1e-12)
        assert r["feasible"] == all(o["success"] for o in outs) and r["captures"] == sum(o["success"] for o in outs)
        assert (r["margin"] <= 0) == r["feasible"]
        if not r["feasible"]:  # the mean violation over the targets, each target's margin capped at 5
            assert 0 < r["margin"] <= 5 * (3 - r["captures"]) / 3
    alone = [simulate(sc, known_good_actions()) for sc in targets]
    assert [o["burn_time_s"] for o in recs[0]["outcomes"]] == [o.burn_time_s for o in alone]
    assert len({o.burn_time_s for o in alone}) == 3  # the targets differ, so a mix-up would show
    assert recs[0]["feasible"] and res.answer == "verified" and res.verified is None
    assert len(res.verified_targets) == 3 and all(o.success for o in res.verified_targets)
    assert np.mean([o.fuel_per_mu_kg for o in res.verified_targets]) == res.best_fuel_per_mu_kg


def test_a_killed_robust_bo_resumes_to_the_uninterrupted_plan(tmp_path):
    """``ocnet solve --robust --method bo`` killed (SIGKILL) after its first evaluation landed, with
    missions of others in flight, then resumed: each evaluation logged once and whole, the same points
    and the same plan and verification as an uninterrupted run."""
    def cmd(out, *extra):
        return [sys.executable, "-m", "ocnet.cli", "solve", "--case", "1", "--robust", "--method", "bo",
                "--robust-flights", "2", "--z-range", "-2", "2", "--init-points", "3", "--budget", "1",
                "--samples", "2", "--seed", "1", "--workers", "2", "--json", "--out", str(out), *extra]

    whole = subprocess.run(cmd(tmp_path / "whole"), capture_output=True, text=True, timeout=600)
    assert whole.returncode in (0, 1), whole.stderr
    log = tmp_path / "part" / "bo" / "evaluations.jsonl"
    kept = _kill_when(cmd(tmp_path / "part"), log, lambda recs: len(recs) >= 1)
    assert 1 <= len(kept) < 4
    res = subprocess.run(cmd(tmp_path / "part", "--resume"), capture_output=True, text=True, timeout=600)
    after = read_jsonl(log)
    assert after[: len(kept)] == kept and sorted(r["index"] for r in after) == list(range(4))
    assert all(len(r["outcomes"]) == 2 for r in after if "outcomes" in r)
    u = lambda recs: {r["index"]: r["u"] for r in recs}  # noqa: E731
    assert u(after) == u(read_jsonl(tmp_path / "whole" / "bo" / "evaluations.jsonl"))
    a, b = json.loads(whole.stdout), json.loads(res.stdout)
    assert a["actions"] == b["actions"] and a["bo"]["fuel_per_mu_kg"] == b["bo"]["fuel_per_mu_kg"]
    assert res.returncode == whole.returncode
    if a["verified"] is not None:
        assert a["verified"]["successes"] == b["verified"]["successes"]
        assert a["verified"]["mean_fuel_per_mu_kg"] == b["verified"]["mean_fuel_per_mu_kg"]


def test_the_robust_margin_is_the_worst_when_all_are_met_else_the_mean_violation():
    from ocnet.solvers.bo import robust_margin

    assert robust_margin([-0.5, -0.1, -0.3]) == -0.1
    assert robust_margin([-0.5, 0.3, 0.9]) == pytest.approx(0.4)
    assert robust_margin([0.0, -1.0]) == 0.0


def test_a_feasible_warm_point_makes_the_run_a_local_refinement(tmp_path):
    """With ``budget_after_feasible_warm_start``, the warm points are flown first: one of them feasible,
    they are the whole initial design and at most that many evaluations follow; none feasible, the
    full design (warm points + Latin hypercube) and budget run as usual."""
    from ocnet import Actions

    miss = Actions((79.8, 0.1, -14.1, -0.6), 55.2)  # no capture at any Z (a robust run's log)
    opts = BOOptions(budget=3, init_points=4, workers=2, seed=1, budget_after_feasible_warm_start=1)
    local = BayesianOptimisation(case_study(1), opts, warm_start=[miss, known_good_actions()]).run(tmp_path / "a")
    recs = read_jsonl(tmp_path / "a" / "evaluations.jsonl")
    assert [r["feasible"] for r in sorted(recs, key=lambda r: r["index"])][:2] == [False, True]
    assert local.evaluations == 3 and local.init_points == 2 and local.answer == "verified"
    assert sorted(r["phase"] for r in recs) == ["bo", "init", "init"]
    full = BayesianOptimisation(case_study(1), opts, warm_start=[miss]).run(tmp_path / "b")
    assert full.evaluations == 7 and full.init_points == 4
