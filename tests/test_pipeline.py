"""The default pipeline: IPOPT on the reduced model -> warm-started BO on the full model -> verification.

Its two-stage mechanics are checked on the massless tether, where IPOPT's Case 1 answer captures on the
full model (on the paper's tether, the default, the stand-ins place it where the net closes beside the
target and the BO finds the captures: RESULTS.md).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import kill_when
from ocnet import Scenario, simulate
from ocnet.files import read_jsonl
from ocnet.problems.cases import case_study
from ocnet.solvers.pipeline import seed_cloud

MASSLESS = Scenario().with_changes(tether={"mass_model": "massless"})


SMALL = ["--init-points", "8", "--seed-points", "4", "--budget", "4", "--workers", "2", "--seed", "1", "--json"]


def _solve(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "ocnet.cli", "solve", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def massless(tmp_path_factory) -> list[str]:
    """``--scenario FILE`` of the default scenario on the massless tether."""
    path = tmp_path_factory.mktemp("scenario") / "massless.toml"
    MASSLESS.save(path)
    return ["--scenario", str(path)]


@pytest.fixture(scope="module")
def pipeline_run(tmp_path_factory, massless):
    out = tmp_path_factory.mktemp("pipeline") / "run"
    res = _solve("--case", "1", "--out", str(out), *SMALL, *massless)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout), out


def test_pipeline_reports_both_stages_and_ends_on_a_verified_capture(pipeline_run):
    out, run = pipeline_run
    # IPOPT's answer captures on the full model, so the BO stage only refines it: the 4 seed points and
    # min(budget after capture, budget) = 4 evaluations, not the 8 + 4 of a cold design
    assert out["ipopt"]["full_model"]["success"]
    assert out["method"] == "pipeline" and out["warm_started"] and out["evaluations"] == 8
    assert {"actions", "fuel_per_mu_kg", "verified", "ipopt"} <= set(out)
    ip = out["ipopt"]
    assert ip["status"] == "Solve_Succeeded" and ip["success"]
    assert {"build_time_s", "solve_time_s", "actions", "fuel_per_mu_kg", "gap", "full_model"} <= set(ip)
    # the final answer is verified on the full model and is the best feasible evaluation of the log
    assert out["verified"]["success"] and out["verified"]["fuel_per_mu_kg"] == out["fuel_per_mu_kg"]
    recs = read_jsonl(run / "bo" / "evaluations.jsonl")
    assert out["fuel_per_mu_kg"] == min(r["fuel_per_mu_kg"] for r in recs if r["feasible"])
    # IPOPT's answer is the first full-model evaluation: fly it here, independently, and compare
    first = next(r for r in recs if r["index"] == 0)
    assert first["x"] == ip["x"]
    case = case_study(1, scenario=MASSLESS)
    mine = simulate(case.scenario, case.to_actions([ip["x"][n] for n in case.names])).mission_dict()
    assert {k: first["outcome"][k] for k in mine} == mine
    gap = ip["gap"]
    assert gap["fuel_per_mu_kg"]["full"] == mine["fuel_per_mu_kg"] and gap["fuel_per_mu_kg"]["reduced"] == ip["fuel_per_mu_kg"]
    assert gap["burn_time_s"]["difference"] == pytest.approx(mine["burn_time_s"] - ip["burn_time_s"], abs=1e-12)
    assert abs(gap["fuel_per_mu_kg"]["relative"]) < 1e-3 and abs(gap["burn_time_s"]["difference"]) < 0.01
    assert gap["com_miss_at_closing_m"] == pytest.approx(
        np.linalg.norm(np.asarray(mine["com_offset_at_closing_m"]) - (np.asarray(ip["com_at_closing_m"])
                                                                      - case.scenario.target.centre_m)), abs=1e-12)
    assert gap["com_miss_at_closing_m"] < 0.05
    # the seed points surround IPOPT's answer; the rest of the design covers the box
    u = np.array([r["u"] for r in sorted(recs, key=lambda r: r["index"])])
    assert np.abs(u[1:4] - u[0]).max() < 0.3 and (json.loads((run / "ipopt.json").read_text())["x"] == ip["x"])


def test_a_killed_pipeline_resumes_to_the_uninterrupted_answer(pipeline_run, tmp_path, massless):
    """SIGKILL once IPOPT's answer and three full-model evaluations are on disk, resume: IPOPT is not
    solved again, every evaluation is there once with the uninterrupted run's point, and the answer is
    the uninterrupted run's."""
    out, run = pipeline_run
    part = tmp_path / "part"
    log = part / "bo" / "evaluations.jsonl"
    kill_when([sys.executable, "-m", "ocnet.cli", "solve", "--case", "1", "--out", str(part), *SMALL, *massless],
              lambda: len(read_jsonl(log)) >= 3)
    kept = read_jsonl(log)
    assert 3 <= len(kept) < 8, "the kill should land in the BO stage"
    ipopt_before = (part / "ipopt.json").read_text()
    res = _solve("--case", "1", "--out", str(part), "--resume", *SMALL, *massless)
    assert res.returncode == 0, res.stderr
    again = json.loads(res.stdout)
    assert (part / "ipopt.json").read_text() == ipopt_before  # reused, not solved again
    after = read_jsonl(log)
    assert after[: len(kept)] == kept and sorted(r["index"] for r in after) == list(range(8))
    points = lambda recs: {r["index"]: r["u"] for r in recs}  # noqa: E731
    assert points(after) == points(read_jsonl(run / "bo" / "evaluations.jsonl"))
    assert again["actions"] == out["actions"] and again["fuel_per_mu_kg"] == out["fuel_per_mu_kg"]
    assert again["answer"] == out["answer"] == "verified"
    res = _solve("--case", "1", "--out", str(part), *SMALL, *massless)  # no --resume: refused, nothing touched

    assert res.returncode == 2 and "--resume" in res.stderr and read_jsonl(log) == after


def test_method_ipopt_returns_ipopts_answer_and_its_full_model_outcome(tmp_path):
    res = _solve("--case", "3", "--method", "ipopt", "--out", str(tmp_path / "ip"), "--json")
    out = json.loads(res.stdout)
    # exit code 0 exactly when the reduced-model answer captures on the full model
    assert res.returncode == (0 if out["verified"]["success"] else 1), res.stderr
    assert out["method"] == "ipopt" and out["actions"] == out["ipopt"]["actions"]
    assert out["verified"] == out["ipopt"]["full_model"]
    assert out["fuel_per_mu_kg"] == out["verified"]["fuel_per_mu_kg"]
    assert out["actions"]["thrust"] == pytest.approx(5.0, abs=0.01)
    assert (tmp_path / "ip" / "result.json").exists() and (tmp_path / "ip" / "manifest.json").exists()
    assert json.loads((tmp_path / "ip" / "ipopt_full.json").read_text()) == out["verified"]


def test_seed_cloud_keeps_m0_above_the_dry_mass_constraint():
    case = case_study(3)
    x = np.array([28.7, 16.6, -16.7, -28.7, 22.0, 2.038, 5.0])
    pts = seed_cloud(case, x, 30, 0.05, seed=0, fuel_per_mu_kg=0.0384)
    assert np.array_equal(pts[0], x) and len(pts) == 30
    i, j = case.names.index("m0_kg"), case.names.index("thrust_n")
    for p in pts[1:]:
        assert case.contains(p)
        assert p[i] >= 2.0 + 1.02 * 0.0384 * p[j] / 5.0 - 1e-12
    assert np.array_equal(np.array(pts), np.array(seed_cloud(case, x, 30, 0.05, 0, 0.0384)))  # seeded


def test_pipeline_refuses_bad_input_naming_the_field(tmp_path):
    for args, field in ((["--seed-points", "0"], "--seed-points"), (["--seed-points", "30"], "--seed-points"),
                        (["--init-points", "1"], "--init_points")):
        res = _solve("--case", "1", *args, "--out", str(tmp_path / "x"), timeout=120)
        assert res.returncode == 2 and field.replace("_", "-") in res.stderr, (args, res.stderr)
    assert not (tmp_path / "x").exists()
