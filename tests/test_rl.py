"""The learning task: the Gymnasium environment, the IPOPT expert, PPO distillation with resume, the
robustness comparison and the shipped policy."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ocnet.errors import OcnetInputError
from ocnet.files import read_jsonl
from ocnet.metrics import paper_reward
from ocnet.problems import SHIPPED_POLICY_PATH, known_good_actions
from ocnet.problems.cases import case_study
from ocnet.problems.targets import nominal_params, observe
from ocnet.scenario import Scenario
from ocnet.solvers.rl import ENV_ID, register
from ocnet.solvers.rl.env import TetherNetEnv, action_of


@pytest.fixture(scope="module")
def env():
    return TetherNetEnv(1)


def test_env_passes_the_gymnasium_and_sb3_checkers():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    register()
    made = gym.make(ENV_ID)
    check_env(made.unwrapped, skip_render_check=True)
    sb3_check_env(TetherNetEnv(1), warn=False)


def test_one_step_episode_scores_the_papers_reward_exactly(env):
    a = known_good_actions()
    obs, info = env.reset(seed=4, options={"params": {"z_position_m": -47.5}})
    assert obs[0] == pytest.approx(0.5) and np.all(obs[1:] == 0.0)
    _, reward, terminated, truncated, info = env.step(action_of(env.case, a))
    assert terminated and not truncated
    o = info["outcome"]
    rate = 0.0121 * a.thrust_n / 8.9
    expected = paper_reward(a.m0_kg, rate, o["burn_time_s"], o["cqi_settled"], o["locked_pairs"],
                            o["final_mu_mass_kg"], o["success"], Scenario())
    assert reward == pytest.approx(expected, rel=1e-12)
    assert info["success"] and reward > 12.0  # a capture: m0 - 1.2 λ t + 10
    np.testing.assert_allclose(info["actions"]["psi_deg"], a.psi_deg, atol=1e-4)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(action_of(env.case, a))  # one decision per episode


def test_reset_draws_the_z_position_from_its_range_and_is_seeded(env):
    zs = []
    for s in range(20):
        _, info = env.reset(seed=s)
        zs.append(info["params"]["z_position_m"])
        assert info["params"]["x_offset_m"] == 0.0
    assert min(zs) >= -55.0 and max(zs) <= -45.0 and np.std(zs) > 1.0
    _, again = env.reset(seed=3)
    assert again["params"]["z_position_m"] == zs[3]


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 0, 0], [0, 0, 1.5, 0, 0], [0, 0, 0]])
def test_bad_actions_are_refused_naming_the_field(env, bad):
    env.reset(seed=0)
    with pytest.raises(OcnetInputError, match="action"):
        env.step(np.array(bad, float))


def test_action_maps_onto_the_case_bounds_and_back(env):
    case = case_study(1)
    assert env.actions_for(-np.ones(5)).psi_deg == tuple(case.lower[:4])
    assert env.actions_for(np.ones(5)).theta_deg == case.upper[4]
    a = known_good_actions()
    back = env.actions_for(action_of(case, a))
    np.testing.assert_allclose(back.psi_deg, a.psi_deg, atol=1e-4)


def test_expert_record_is_what_the_environment_scores(env, tmp_path):
    from ocnet.runs import RunDir
    from ocnet.solvers.rl.expert import ExpertOptions, expert_dataset

    params = [dict(nominal_params(), z_position_m=-51.0)]
    run = RunDir.open(tmp_path / "run", "test expert", {})
    (rec,) = expert_dataset(params, run, ExpertOptions(workers=1))
    assert rec.ipopt_status[0] == "Solve_Succeeded" and rec.action is not None
    assert np.all(np.abs(rec.action) <= 1.0 + 1e-6)
    assert rec.observation == pytest.approx(observe(params[0]).tolist())
    env.reset(options={"params": params[0]})
    _, reward, *_ , info = env.step(np.clip(rec.action, -1, 1))
    assert reward == pytest.approx(rec.reward, abs=1e-9) and info["success"] == rec.success
    # cached: asking again solves nothing and returns the same record
    t0 = time.perf_counter()
    (again,) = expert_dataset(params, run, ExpertOptions(workers=1))
    assert again == rec and time.perf_counter() - t0 < 1.0


def _train_cmd(out, *extra):
    return [sys.executable, "-m", "ocnet.cli", "train", "--budget", "44", "--expert-samples", "4", "--workers", "1",
            "--n-steps", "8", "--out", str(out), "--json", *extra]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny distilled run, killed in its PPO phase and resumed."""
    out = tmp_path_factory.mktemp("train") / "run"
    proc = subprocess.Popen(_train_cmd(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = out / "episodes.jsonl"
    deadline = time.time() + 400
    while time.time() < deadline and not (log.exists() and sum(r["phase"] == "ppo" for r in read_jsonl(log)) >= 12):
        time.sleep(0.1)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed_at = sum(r["phase"] == "ppo" for r in read_jsonl(log))
    res = subprocess.run(_train_cmd(out, "--resume"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout), out, killed_at


def test_killed_training_resumes_from_its_checkpoint(trained):
    result, out, killed_at = trained
    assert 12 <= killed_at < result["ppo_episodes"]
    eps = read_jsonl(out / "episodes.jsonl")
    ppo = [e["episode"] for e in eps if e["phase"] == "ppo"]
    assert ppo == list(range(1, result["ppo_episodes"] + 1))  # none lost, none twice
    assert sum(e["phase"] == "expert" for e in eps) == 4
    assert result["full_model_episodes"] == result["expert_flights"] + result["ppo_episodes"] <= 44
    assert (out / "policy.zip").stat().st_size > 1000 and (out / "manifest.json").exists()


def test_pretraining_clones_the_expert_and_sets_the_noise(trained):
    from stable_baselines3 import PPO

    result, out, _ = trained
    assert result["pretrain"]["actor_mse"] < 1e-3 and result["pretrain"]["cloned_samples"] >= 1
    model = PPO.load(out / "checkpoint.zip", device="cpu")
    assert model.policy.log_std.detach().numpy().max() < -1.5  # still near the set −3 after a few updates


def test_policy_comparison_reports_the_three_side_by_side(trained, tmp_path):
    _, out, _ = trained
    res = subprocess.run([sys.executable, "-m", "ocnet.cli", "evaluate", "--policy", str(out / "policy.zip"),
                          "--samples", "2", "--seed", "7", "--workers", "1", "--out", str(tmp_path / "ev"), "--json"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    for who in ("policy", "fixed_optimum", "expert"):
        assert {"success_rate", "mean_fuel_per_mu_kg", "captures"} <= set(d[who]) and d[who]["samples"] == 2
        assert 0.0 <= d[who]["success_rate"] <= 1.0
    assert d["policy"]["inference_ms"] > 0
    recs = read_jsonl(tmp_path / "ev" / "evaluations.jsonl")
    assert sorted(r["who"] for r in recs) == ["expert"] * 2 + ["fixed_optimum"] * 2 + ["policy"] * 2
    # held-out targets differ from the training ones (separate seed streams)
    train_z = {round(e["params"]["z_position_m"], 9) for e in read_jsonl(out / "episodes.jsonl")}
    assert not ({round(r["params"]["z_position_m"], 9) for r in recs} & train_z)
    assert (tmp_path / "ev" / "captures_vs_z.png").stat().st_size > 10_000


def test_shipped_policy_loads_and_its_record_says_how_it_was_made():
    from ocnet.solvers.rl.evaluate import Policy

    assert SHIPPED_POLICY_PATH.stat().st_size < 1_000_000
    record = json.loads(SHIPPED_POLICY_PATH.with_suffix(".json").read_text())
    assert record["command"].startswith("ocnet train") and record["episodes"] > 0 and "git_commit" in record
    p = Policy(SHIPPED_POLICY_PATH)
    a = p.actions(nominal_params())
    assert all(math.isfinite(v) for v in a.psi_deg) and case_study(1).contains(case_study(1).from_actions(a))


@pytest.mark.parametrize("args,field", [(["train", "--budget", "0"], "--budget"),
                                        (["train", "--budget", "100", "--expert-samples", "200"], "--budget"),
                                        (["evaluate", "--policy", "nope.zip"], "--policy"),
                                        (["evaluate", "--policy", "x.zip", "--psi", "1", "2", "3", "4"], "--policy")])
def test_learning_commands_refuse_bad_input(tmp_path, args, field):
    res = subprocess.run([sys.executable, "-m", "ocnet.cli", *args, "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and field in res.stderr, res.stderr
    assert not (tmp_path / "x").exists()


def test_evaluate_without_flags_uses_the_shipped_policy(tmp_path):
    res = subprocess.run([sys.executable, "-m", "ocnet.cli", "evaluate", "--samples", "1", "--seed", "11",
                          "--workers", "1", "--no-plot", "--out", str(tmp_path / "ev"), "--json"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["policy_path"] == str(SHIPPED_POLICY_PATH) and d["policy"]["samples"] == 1
