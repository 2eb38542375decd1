"""The learning task: the Gymnasium environment, the IPOPT expert, PPO distillation with resume, the
robustness comparison and the shipped policy."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import finish, kill_when, spaces_env, start
from ocnet.errors import OcnetInputError
from ocnet.files import read_jsonl
from ocnet.metrics import paper_reward
from ocnet.problems import SHIPPED_POLICY_PATH, decision_policies, known_good_actions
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


def test_an_action_at_the_edge_of_the_box_is_an_episode_not_a_crash():
    """PPO's clipped actions land on the box's faces; Case 3's m₀ face is the dry mass (empty tanks):
    the episode flies and fails by the dry-mass rule, with the paper's penalty for it."""
    env3 = TetherNetEnv(3)
    env3.reset(seed=0)
    a = -np.ones(7)
    assert env3.actions_for(a).m0_kg == Scenario().mu.dry_mass_kg
    _, reward, terminated, _, info = env3.step(a)
    o = info["outcome"]
    assert terminated and not info["success"] and o["final_mu_mass_kg"] < 2.0 and np.isfinite(reward)
    assert "dry mass" in o["failure"]


def test_expert_record_is_what_the_environment_scores(env, tmp_path):
    from ocnet.runs import RunDir
    from ocnet.solvers.rl.expert import ExpertOptions, expert_dataset

    params = [dict(nominal_params(), z_position_m=-51.0)]
    run = RunDir.open(tmp_path / "run", "test expert", {})
    # IPOPT's first variant only: on the paper's tether none of the four captures this target, and what
    # is checked here is the record of the decision flown, not the search among variants
    options = ExpertOptions(workers=1, refine=False)
    (rec,) = expert_dataset(params, run, options)
    assert rec.ipopt_status[0] == "Solve_Succeeded" and rec.action is not None
    assert np.all(np.abs(rec.action) <= 1.0 + 1e-6)
    assert rec.observation == pytest.approx(observe(params[0]).tolist())
    env.reset(options={"params": params[0]})
    _, reward, *_ , info = env.step(np.clip(rec.action, -1, 1))
    assert reward == pytest.approx(rec.reward, abs=1e-9) and info["success"] == rec.success
    # cached: asking again solves nothing and returns the same record
    t0 = time.perf_counter()
    (again,) = expert_dataset(params, run, options)
    assert again == rec and time.perf_counter() - t0 < 1.0


def _train_cmd(out, *extra):
    return [sys.executable, "-m", "ocnet.cli", "train", "--case", "2", "--vary", "z,x", "--expert-anchors", "robust",
            "--budget", "20", "--expert-samples", "3", "--workers", "1", "--n-steps", "8", "--out", str(out), "--json",
            *extra]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny distilled Case 2 run (angles and m0) over targets varying in Z and X, its expert the robust
    plan aimed at each target (then IPOPT), flown straight through, and the same run killed (SIGKILL)
    in its expert phase and again in its PPO phase, each time resumed."""
    base = tmp_path_factory.mktemp("train")
    full = base / "full"
    uninterrupted = start(_train_cmd(full))  # on the other core while this one is killed and resumed
    out = base / "run"
    log = out / "episodes.jsonl"
    kill_when(_train_cmd(out), lambda: len(read_jsonl(out / "expert.jsonl")) >= 1)
    expert_kept = len(read_jsonl(out / "expert.jsonl"))
    kill_when(_train_cmd(out, "--resume"), lambda: sum(r["phase"] == "ppo" for r in read_jsonl(log)) >= 10)
    killed_at = sum(r["phase"] == "ppo" for r in read_jsonl(log))
    res = subprocess.run(_train_cmd(out, "--resume"), capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    whole = finish(uninterrupted)
    assert whole.returncode == 0, whole.stderr
    return json.loads(res.stdout), out, (expert_kept, killed_at), full


def test_killed_training_resumes_to_the_uninterrupted_policy(trained):
    from stable_baselines3 import PPO

    result, out, (expert_kept, killed_at), full = trained
    assert 1 <= expert_kept < 3, "the first kill lands in the expert phase"
    assert 10 <= killed_at < result["ppo_episodes"], "the second kill lands in the PPO phase"
    eps = read_jsonl(out / "episodes.jsonl")
    ppo = [e["episode"] for e in eps if e["phase"] == "ppo"]
    assert ppo == list(range(1, result["ppo_episodes"] + 1))  # none lost, none twice
    assert sum(e["phase"] == "expert" for e in eps) == 3 and len(read_jsonl(out / "expert.jsonl")) == 3
    assert result["full_model_episodes"] == result["expert_flights"] + result["ppo_episodes"] <= 20
    # the same run: every episode (target, action, reward) and the final policy, to the bit
    assert eps == read_jsonl(full / "episodes.jsonl")
    a = PPO.load(out / "policy.zip", device="cpu").policy.state_dict()
    b = PPO.load(full / "policy.zip", device="cpu").policy.state_dict()
    assert a.keys() == b.keys() and all(bool((a[k] == b[k]).all()) for k in a)
    assert (out / "manifest.json").exists() and len(json.loads((out / "manifest.json").read_text())["resumes"]) == 2


def test_training_decides_the_named_case_over_the_named_targets(trained):
    """--case 2 --vary z,x --expert-anchors robust: the expert first flies the robust plan aimed at each
    target in Case 2's box (the very aim of ocnet.solvers.aim), then IPOPT where that misses; PPO's
    episodes draw X as well as Z (and nothing else), and the policy acts in Case 2's six values."""
    from ocnet.problems import robust_case1_actions
    from ocnet.problems.targets import scenario_for
    from ocnet.solvers.aim import Aimer
    from ocnet.solvers.rl.env import as_flown
    from ocnet.solvers.rl.evaluate import Policy

    result, out, _, _ = trained

    assert result["case"] == 2 and result["vary"] == ["z_position_m", "x_offset_m"]
    eps = read_jsonl(out / "episodes.jsonl")
    ppo = [e for e in eps if e["phase"] == "ppo"]
    for name in ("z_position_m", "x_offset_m"):
        assert len({e["params"][name] for e in ppo}) == len(ppo)  # drawn afresh each episode
    assert all(e["params"][n] == 0.0 for e in ppo for n in ("y_offset_m", "spin_x_rad_s", "spin_z_rad_s"))
    lo, hi = case_study(2).range_of("m0_kg")
    m0 = {e["actions"]["m0_kg"] for e in ppo}
    # PPO explores m0, Case 2's variable (Case 1 would fly 2.5 kg every time); the anchors sit at the
    # box's 2.5 kg bound, so about half the samples are clipped onto it
    assert all(lo <= v <= hi for v in m0) and sum(lo < v < hi for v in m0) >= 2
    experts = read_jsonl(out / "expert.jsonl")
    assert len({round(r["params"]["x_offset_m"], 9) for r in experts}) == len(experts)
    assert all(r["ipopt_status"][0] == "aimed robust" for r in experts)
    for r in experts:  # the aimed plan is kept when it captures; IPOPT is asked only when it misses
        assert (len(r["ipopt_status"]) == 1) == (r["extra"].get("anchor") == "robust" and r["success"])
    r = next(r for r in experts if r["extra"].get("anchor") == "robust")
    case = case_study(2)
    shot = Aimer(case).aim(robust_case1_actions(), scenario_for(case.scenario, r["params"]).target.centre_m)
    # flown as the environment flies it (through the float32 action and back)
    assert r["actions"] == as_flown(case, shot.actions).to_dict() and r["extra"]["aim_residual_m"] == shot.residual_m
    assert Policy(out / "policy.zip").case.number == 2


def test_pretraining_clones_the_expert_and_sets_the_noise(trained):
    """The policy before fine-tuning (cloned.zip) reproduces the expert's captured actions on the
    expert's own observations — measured here, from the run's expert log, not read from the training's
    report — where an untrained actor does not; its exploration noise is the set one."""
    from stable_baselines3 import PPO

    from ocnet.solvers.rl.distil import TrainOptions
    from ocnet.solvers.rl.evaluate import actor_mean

    result, out, _, _ = trained
    good = [r for r in read_jsonl(out / "expert.jsonl") if r["success"] and r["action"] is not None]
    assert result["pretrain"]["cloned_samples"] == len(good) >= 1

    def mse(model) -> float:
        mean = actor_mean(model)
        return float(np.mean([(mean(np.asarray(r["observation"], np.float32)) - np.clip(r["action"], -1, 1)) ** 2
                              for r in good]))

    cloned = PPO.load(out / "cloned.zip", device="cpu")
    assert mse(cloned) < 1e-3
    shaped = spaces_env(*cloned.observation_space.shape, *cloned.action_space.shape)()  # the cloned model's spaces
    assert (shaped.observation_space, shaped.action_space) == (cloned.observation_space, cloned.action_space)
    untrained = PPO("MlpPolicy", shaped, device="cpu", seed=0,
                    policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]}})
    assert mse(untrained) > 10 * 1e-3
    np.testing.assert_array_equal(cloned.policy.log_std.detach().numpy(), TrainOptions().init_log_std)
    model = PPO.load(out / "policy.zip", device="cpu")
    assert model.policy.log_std.detach().numpy().max() < -1.5  # still near the set −3 after a few updates


def test_the_cloned_policy_is_kept_and_rebuilt_to_the_bit(trained, tmp_path, monkeypatch):
    """A distilled run keeps its policy before fine-tuning (cloned.zip); rebuild_cloned makes it again,
    weight for weight, from the run's expert log and options, with torch set to one thread and to two
    (the network is built and fitted on one whatever the machine has; the control: built unpinned on
    two threads, the fit kept pinned as it is slow unpinned, it is not given back), and refuses a run it
    cannot rebuild."""
    import contextlib

    import torch
    from stable_baselines3 import PPO

    from ocnet.errors import OcnetInputError
    from ocnet.runs import RunDir
    from ocnet.solvers.rl import distil
    from ocnet.solvers.rl.distil import rebuild_cloned

    result, out, _, full = trained
    assert result["cloned_policy"] == str(out / "cloned.zip")
    weights = lambda p: PPO.load(p, device="cpu").policy.state_dict()  # noqa: E731

    def same(a, b) -> bool:
        return all(bool((a[k] == b[k]).all()) for k in a)

    cloned, tuned = weights(out / "cloned.zip"), weights(out / "policy.zip")
    assert not same(cloned, tuned)  # PPO moved it
    threads = torch.get_num_threads()
    try:
        for n in (1, 2):
            torch.set_num_threads(n)
            rebuilt = rebuild_cloned(full, tmp_path / f"rebuilt-{n}.zip")
            assert torch.get_num_threads() == n  # restored
            assert rebuilt["pretrain"] == json.loads((full / "pretrain.json").read_text())
            assert same(cloned, weights(tmp_path / f"rebuilt-{n}.zip")), f"rebuilt on {n} torch threads"
        real_new_model = distil.new_model

        def unpinned_new_model(*args, **kwargs):
            with monkeypatch.context() as m:
                m.setattr(distil, "one_torch_thread", contextlib.nullcontext)
                return real_new_model(*args, **kwargs)

        with monkeypatch.context() as m:  # the control: the network built unpinned on two threads
            m.setattr(distil, "new_model", unpinned_new_model)
            try:
                rebuild_cloned(full, tmp_path / "unpinned.zip")
                reproduced = same(cloned, weights(tmp_path / "unpinned.zip"))
            except OcnetInputError as exc:
                assert "differs from the run's" in str(exc), exc
                reproduced = False
        assert not reproduced, "the control shows no difference between one and two threads"
    finally:
        torch.set_num_threads(threads)
    with pytest.raises(OcnetInputError, match="^run: .* holds no ocnet run"):
        rebuild_cloned(tmp_path, tmp_path / "x.zip")
    with pytest.raises(OcnetInputError, match="^run: .* was made by `ocnet evaluate --policy`, not `ocnet train`"):
        rebuild_cloned(RunDir.open(tmp_path / "ev", "evaluate --policy", {}).path, tmp_path / "x.zip")


def _evaluate(policy, out, *extra, seed="7"):
    return [sys.executable, "-m", "ocnet.cli", "evaluate", "--policy", str(policy), "--samples", "2", "--seed", seed,
            "--vary", "z,x", "--workers", "1", "--out", str(out), "--json", *extra]


def test_policy_comparison_reports_every_contender_side_by_side(trained, tmp_path):
    """Each contender's figures are its log's, the policy's actions are the policy's and the fixed ones
    the shipped files', the best fixed action is the one of the highest mean reward, the targets are
    the held-out ones a fixed-action campaign with the same seed flies, and a killed evaluation resumes
    to the uninterrupted one."""
    from ocnet.solvers.rl.evaluate import CONTENDERS, FIXED, Policy, fixed_actions

    _, out, _, _ = trained
    policy_zip = out / "policy.zip"
    res = subprocess.run(_evaluate(policy_zip, tmp_path / "ev"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    recs = read_jsonl(tmp_path / "ev" / "evaluations.jsonl")
    assert sorted(r["who"] for r in recs) == sorted(list(CONTENDERS) * 2)
    for who in CONTENDERS:
        mine = [r for r in recs if r["who"] == who]
        assert d[who]["samples"] == 2 and d[who]["captures"] == sum(r["success"] for r in mine)
        # a target IPOPT gives no answer for is a miss, counted apart, without fuel or reward
        assert d[who]["unplanned"] == sum(r["actions"] is None for r in mine)
        for key, field in (("mean_fuel_per_mu_kg", "fuel_per_mu_kg"), ("mean_reward", "reward")):
            flown = [r[field] for r in mine if r[field] is not None]
            assert d[who][key] == (pytest.approx(np.mean(flown), rel=1e-12) if flown else None)
    policy, shipped = Policy(policy_zip), fixed_actions()
    for r in recs:
        if r["who"] == "policy":
            assert r["actions"] == policy.actions(r["params"]).to_dict()
        elif r["who"] in FIXED:
            assert r["actions"] == shipped[r["who"]].to_dict()
    assert d["best_fixed"]["mean_reward"] == max(d[who]["mean_reward"] for who in FIXED)
    assert d["best_fixed"]["policy_above"] == (d["policy"]["mean_reward"] > d["best_fixed"]["mean_reward"])
    assert 0.0 < d["policy"]["inference_ms"] < 41.0  # the paper's policy took 41 ms per decision
    # held-out targets: not the training ones, and the very targets of a fixed-action campaign
    train_z = {round(e["params"]["z_position_m"], 9) for e in read_jsonl(out / "episodes.jsonl")}
    assert not ({round(r["params"]["z_position_m"], 9) for r in recs} & train_z)
    fixed = subprocess.run([sys.executable, "-m", "ocnet.cli", "evaluate", "--psi", "60", "80", "-80", "-60",
                            "--theta", "45", "--samples", "2", "--seed", "7", "--vary", "z,x", "--workers", "1",
                            "--no-plot",
                            "--out", str(tmp_path / "fixed"), "--json"], capture_output=True, text=True, timeout=600)
    assert fixed.returncode == 0, fixed.stderr
    assert [r["params"] for r in sorted(read_jsonl(tmp_path / "fixed" / "evaluations.jsonl"), key=lambda r: r["index"])] \
        == [r["params"] for r in recs if r["who"] == "policy"]
    assert (tmp_path / "ev" / "captures_vs_z.png").stat().st_size > 10_000
    assert (tmp_path / "ev" / "capture_map.png").stat().st_size > 10_000
    # killed in the planners' phase (every fixed mission and one IPOPT answer logged), resumed: the same
    # records and figures as the uninterrupted run, the logged answer not solved again
    part = tmp_path / "part"
    kill_when(_evaluate(policy_zip, part, "--no-plot"), lambda: len(read_jsonl(part / "expert.jsonl")) >= 1)
    kept = read_jsonl(part / "evaluations.jsonl")
    kept_expert = read_jsonl(part / "expert.jsonl")
    assert 2 * (len(CONTENDERS) - 1) <= len(kept) < 2 * len(CONTENDERS) and 1 <= len(kept_expert) < 2
    res = subprocess.run(_evaluate(policy_zip, part, "--no-plot", "--resume"), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    after = read_jsonl(part / "evaluations.jsonl")
    key = lambda r: (r["who"], r["key"])  # noqa: E731
    assert after[: len(kept)] == kept and sorted(map(key, after)) == sorted(map(key, recs))
    assert read_jsonl(part / "expert.jsonl")[: len(kept_expert)] == kept_expert
    assert len(read_jsonl(part / "expert.jsonl")) == 2
    assert {key(r): r for r in after} == {key(r): r for r in recs}
    again = json.loads(res.stdout)
    for who in CONTENDERS:
        assert {k: v for k, v in again[who].items() if k != "inference_ms"} == \
            {k: v for k, v in d[who].items() if k != "inference_ms"}
    # another seed on --resume is another evaluation: refused
    res = subprocess.run(_evaluate(policy_zip, part, "--resume", seed="8"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 2 and "--resume (seed)" in res.stderr
    # --against narrows the contenders: the same missions on the same targets, the best fixed action
    # among those flown
    res = subprocess.run(_evaluate(policy_zip, tmp_path / "narrow", "--no-plot", "--against", "known_good"),
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    narrow = json.loads(res.stdout)
    assert list(narrow["contenders"]) == ["policy", "known_good"] and narrow["best_fixed"]["who"] == "known_good"
    mine = read_jsonl(tmp_path / "narrow" / "evaluations.jsonl")
    assert {key(r): r for r in mine} == {key(r): r for r in recs if r["who"] in ("policy", "known_good")}
    assert {k: narrow["policy"][k] for k in ("captures", "mean_reward")} == {k: d["policy"][k] for k in
                                                                            ("captures", "mean_reward")}


def test_policy_plans_each_closed_loop_mission_and_the_controller_tracks_its_plan(trained, tmp_path):
    """``evaluate --policy P --controller …``: each mission's plan is the policy's for the target as
    measured at launch (the truth plus the sensing's noise), every controller flies that plan, the
    LQR is designed for it (the record's plan is the one flown), and a killed campaign resumes to the
    uninterrupted one."""
    from ocnet.solvers.closed_loop import LAUNCH_STREAM, measured_at_launch
    from ocnet.solvers.rl.evaluate import Policy, file_sha256

    _, out, _, _ = trained
    policy_zip = out / "policy.zip"
    cmd = lambda d, *extra: [sys.executable, "-m", "ocnet.cli", "evaluate", "--policy", str(policy_zip),  # noqa: E731
                             "--controller", "open-loop", "lqr", "--samples", "2", "--seed", "3", "--vary", "z,x",
                             "--workers", "1", "--out", str(d), "--json", *extra]
    whole = start(cmd(tmp_path / "a"))
    part = tmp_path / "b"
    kill_when(cmd(part), lambda: len(read_jsonl(part / "evaluations.jsonl")) >= 1)
    kept = read_jsonl(part / "evaluations.jsonl")
    assert 1 <= len(kept) < 4
    res = subprocess.run(cmd(part, "--resume"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    done = finish(whole)
    assert done.returncode == 0, done.stderr
    a, b = json.loads(done.stdout), json.loads(res.stdout)
    recs = read_jsonl(tmp_path / "a" / "evaluations.jsonl")
    after = read_jsonl(part / "evaluations.jsonl")
    key = lambda r: (r["controller"], r["key"])  # noqa: E731
    # a mission is flown (its outcome) or, where the LQR cannot be designed for the policy's plan (its
    # reduced flight never arrives), logged as that design error — the same in both runs either way
    result = lambda r: r["outcome"]["cqi_settled"] if "outcome" in r else r["error"]  # noqa: E731
    assert after[: len(kept)] == kept and {key(r): result(r) for r in after} == {key(r): result(r) for r in recs}
    assert sum("outcome" in r for r in recs if r["controller"] == "lqr") >= 1  # the LQR did fly
    assert {c: a["controllers"][c]["successes"] for c in ("open-loop", "lqr")} == \
        {c: b["controllers"][c]["successes"] for c in ("open-loop", "lqr")}
    policy = Policy(policy_zip)
    assert a["plan"] == {"planner": {"policy_sha256": file_sha256(policy_zip), "case": 2}}
    sensing = policy.case.scenario.sensing
    for r in recs:
        i = int(r["key"])
        assert r["believed"] == measured_at_launch(r["params"], sensing, [3, 0, i, LAUNCH_STREAM]) != r["params"]
        assert r["plan"] == policy.actions(r["believed"]).to_dict()
        if "error" in r:
            assert r["controller"] == "lqr" and r["error"]["error"] == "design", r["error"]
            continue
        o = r["outcome"]
        assert o["controller"] == {"open-loop": "OpenLoop", "lqr": "LQRGuidance"}[r["controller"]]
        # the policy's m0 (Case 2) is what the MUs carry, whichever controller flies them
        assert o["final_mu_mass_kg"] == pytest.approx(r["plan"]["m0_kg"] - o["fuel_per_mu_max_kg"], abs=1e-9)
        assert r["controller"] == "open-loop" or o["controller_calls"] > 10


@pytest.mark.parametrize("path", decision_policies(), ids=lambda p: p.stem)
def test_shipped_policies_load_and_their_records_say_how_they_were_made(path):
    """Each record names a clean commit and the commands that made and evaluated exactly this file,
    and the case it decides is the one the file acts in; the default policy's decision at the
    nominal target is a capture on the full model."""
    from ocnet import Scenario, simulate
    from ocnet.solvers.rl.evaluate import Policy, file_sha256

    assert path.stat().st_size < 1_000_000
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["command"].startswith("ocnet train") and record["result"]["full_model_episodes"] > 0
    assert len(record["git_commit"].removesuffix("+rebuilt")) == 40 and not record["git_commit"].endswith("+dirty")

    assert record["policy_sha256"] == file_sha256(path)
    ev = record["held_out_evaluation"]
    argv = record["command"].split()
    assert ev["command"].startswith(f"ocnet evaluate --policy {argv[argv.index('--out') + 1]}/policy.zip")
    assert not ev["git_commit"].endswith("+dirty")
    assert ev["policy"]["captures"] == round(ev["policy"]["samples"] * ev["policy"]["success_rate"])
    p = Policy(path)
    assert f"--case {p.case.number}" in record["command"] or (p.case.number == 1 and "--case" not in record["command"])
    if path == SHIPPED_POLICY_PATH:
        assert simulate(Scenario(), p.actions(nominal_params())).success


@pytest.mark.parametrize("path", decision_policies(), ids=lambda p: p.stem)
def test_the_policys_decision_is_sb3_predicts_bit_for_bit(path):
    """Policy decides by the actor's mean computed directly (four times faster than SB3's predict);
    on held-out targets over the whole table it gives predict's action exactly, so every evaluation
    flown before it reproduces."""
    from ocnet.problems.targets import HELD_OUT, NAMES, TargetDistribution
    from ocnet.solvers.rl.evaluate import Policy

    p = Policy(path)
    assert p._mean is not None
    for params in TargetDistribution(NAMES).sample(200, 3, HELD_OUT):
        obs = observe(params)
        a, _ = p.model.predict(obs, deterministic=True)
        assert np.array_equal(p.action(obs), np.clip(np.asarray(a, dtype=float), -1.0, 1.0))


def test_a_policy_of_another_form_is_decided_by_sb3_predict(tmp_path):
    """The direct mean is the mode only for a Gaussian unsquashed policy; a state-dependent-noise
    policy (its own distribution) is decided by SB3's predict — seen by counting predict's calls, and
    by its action being predict's — while a Gaussian one never calls it."""
    from stable_baselines3 import PPO

    from ocnet.solvers.rl.evaluate import Policy, actor_mean

    Spaces = spaces_env(5, 5)

    assert actor_mean(PPO("MlpPolicy", Spaces(), device="cpu", seed=0)) is not None
    assert actor_mean(PPO("MlpPolicy", Spaces(), use_sde=True, device="cpu", seed=0)) is None
    obs = np.array([0.3, -0.2, 0.1, 0.05, -0.4], np.float32)
    for sde in (True, False):
        PPO("MlpPolicy", Spaces(), use_sde=sde, device="cpu", seed=0).save(tmp_path / f"sde-{sde}.zip")
        policy = Policy(tmp_path / f"sde-{sde}.zip")
        calls = []
        predict = policy.model.predict

        def counted(observation, deterministic=False, _predict=predict):
            calls.append(deterministic)
            return _predict(observation, deterministic=deterministic)

        policy.model.predict = counted
        a = policy.action(obs)
        assert calls == ([True] if sde else [])
        expected, _ = predict(obs, deterministic=True)
        np.testing.assert_array_equal(a, np.clip(np.asarray(expected, float), -1.0, 1.0))


@pytest.mark.parametrize("args,field", [(["train", "--budget", "0"], "--budget"),
                                        (["train", "--budget", "100", "--expert-samples", "200"], "--budget"),
                                        (["evaluate", "--policy", "nope.zip"], "--policy"),
                                        (["evaluate", "--policy", "x.zip", "--psi", "1", "2", "3", "4"], "--policy"),
                                        (["evaluate", "--against", "known_good,nope"], "--against"),
                                        (["evaluate", "--psi", "1", "2", "3", "4", "--against", "none"], "--against")])
def test_learning_commands_refuse_bad_input(tmp_path, args, field):
    res = subprocess.run([sys.executable, "-m", "ocnet.cli", *args, "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and field in res.stderr, res.stderr
    assert not (tmp_path / "x").exists()


def test_evaluate_without_flags_uses_the_shipped_policy(tmp_path):
    # seed 6: a held-out target whose IPOPT expert converges in tens of iterations (seed 11's took 430, 35 s)
    res = subprocess.run([sys.executable, "-m", "ocnet.cli", "evaluate", "--samples", "1", "--seed", "6",
                          "--workers", "1", "--no-plot", "--out", str(tmp_path / "ev"), "--json"],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["policy_path"] == str(SHIPPED_POLICY_PATH) and d["policy"]["samples"] == 1


def test_a_file_that_is_not_a_policy_is_refused_before_anything_is_written(tmp_path):
    bogus = tmp_path / "policy.zip"
    bogus.write_bytes(b"PK\x03\x04 not really a zip")
    res = subprocess.run([sys.executable, "-m", "ocnet.cli", "evaluate", "--policy", str(bogus), "--samples", "1",
                          "--out", str(tmp_path / "ev")], capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "--policy" in res.stderr and "not a PPO policy" in res.stderr
    assert not (tmp_path / "ev").exists()
