"""The learned feedback controller (issue 31): its environment is the mission ``simulate`` flies, its
expert is the LQR, cloning a linear expert gives back its gains, training resumes after a kill, and
bad input is refused in one line."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import finish, kill_when, run_cli, spaces_env, start

from ocnet import Scenario, simulate
from ocnet.files import read_jsonl
from ocnet.problems import guidance_nominal_plan
from ocnet.problems.targets import HELD_OUT, NAMES, TargetDistribution, scenario_for
from ocnet.sensing import NoisySensor
from ocnet.solvers.control.policy import ACTIONS, FEATURES, MLPPolicy, PolicyGuidance


@pytest.fixture(scope="module")
def design():
    from ocnet.solvers.control.nominal import design_flight

    return design_flight(Scenario(), guidance_nominal_plan())


@pytest.fixture(scope="module")
def target():
    return TargetDistribution(NAMES).sample(1, 7, HELD_OUT, Scenario())[0]


def _random_policy(seed: int, gain: float = 0.3) -> MLPPolicy:
    """A small tanh MLP of the feedback policy's form with seeded weights (not the zero policy)."""
    rng = np.random.default_rng(seed)
    sizes = [len(FEATURES), 16, 16, len(ACTIONS)]
    return MLPPolicy(tuple((gain * rng.standard_normal((o, i)), 0.05 * rng.standard_normal(o))
                           for i, o in zip(sizes[:-1], sizes[1:])))


def test_the_expert_flies_the_lqrs_mission_to_the_bit(design, target):
    """DAgger's expert is the LQR itself, not an approximation: the same target and noise, the same
    mission to the last bit of every outcome field."""
    from ocnet.solvers.control import design_controller

    sc = Scenario()
    plan = guidance_nominal_plan()
    flown = [simulate(scenario_for(sc, target), plan, controller=c, sensor=NoisySensor(sc.sensing, [7, 0, 0]))
             for c in (design_controller("lqr", sc, plan), PolicyGuidance(design, None, record=True))]
    lqr, expert = (dict(o.mission_dict(), controller=None) for o in flown)
    assert lqr == expert and flown[1].controller == "PolicyGuidance"
    assert flown[0].controller_calls > 50


def test_the_mpc_expert_flies_the_mpcs_mission_and_labels_its_corrections(design, target):
    """With ``expert="mpc"`` the expert is the MPC on the same filter: flown, its mission is the MPC
    controller's to the bit; recording, every label is the MPC's correction at that call, over 2F."""
    from ocnet.solvers.control.mpc import MPCGuidance

    sc = Scenario()
    plan = guidance_nominal_plan()
    mpc, expert = MPCGuidance(design), PolicyGuidance(design, None, record=True, expert="mpc")
    corrections = []
    solve = mpc.plan_correction

    def kept(*args):
        u = solve(*args)
        corrections.append(u.copy())
        return u

    mpc.plan_correction = kept
    flown = [simulate(scenario_for(sc, target), plan, controller=c, sensor=NoisySensor(sc.sensing, [7, 0, 0]))
             for c in (mpc, expert)]
    a, b = (dict(o.mission_dict(), controller=None) for o in flown)
    assert a == b and flown[0].controller_calls > 50
    labels = np.array([lab for _, lab in expert.samples])
    np.testing.assert_array_equal(labels, np.clip(np.array(corrections) / (2.0 * plan.thrust_n), -1.0, 1.0))
    lqr = PolicyGuidance(design, None, record=True)
    simulate(scenario_for(sc, target), plan, controller=lqr, sensor=NoisySensor(sc.sensing, [7, 0, 0]))
    assert not np.array_equal(np.array([lab for _, lab in lqr.samples])[:20], labels[:20])  # another expert


def test_an_episode_is_the_mission_simulate_flies_with_the_policy(design, target):
    """Stepping the environment with a policy's actions and flying ``simulate`` with that policy as the
    controller give the same outcome to the bit, and the environment's reward is the paper's of it."""
    from ocnet.metrics import mission_reward
    from ocnet.solvers.rl.feedback_env import FeedbackEnv

    policy = _random_policy(3)
    env = FeedbackEnv()
    seed = [11, 12, 2]
    obs, info = env.reset(options={"params": target, "sensor_seed": seed})
    assert obs.shape == (len(FEATURES),) and obs.dtype == np.float32
    steps, done = 0, False
    while not done:
        obs, reward, done, truncated, info = env.step(policy(obs))
        steps += 1
        assert not truncated and (done or reward == 0.0)
    sc = scenario_for(Scenario(), target)
    out = simulate(sc, guidance_nominal_plan(), controller=PolicyGuidance(design, policy),
                   sensor=NoisySensor(Scenario().sensing, seed))
    assert info["outcome"] == out.mission_dict()
    assert steps == out.controller_calls == info["steps"]
    assert reward == mission_reward(out, guidance_nominal_plan(), sc)
    # a different policy is a different mission: the comparison can fail
    other = simulate(sc, guidance_nominal_plan(), controller=PolicyGuidance(design, _random_policy(4)),
                     sensor=NoisySensor(Scenario().sensing, seed))
    assert other.mission_dict() != out.mission_dict()


def test_env_passes_the_gymnasium_and_sb3_checkers_and_restores_mid_episode():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from ocnet.solvers.rl.feedback_env import FEEDBACK_ENV_ID, FeedbackEnv, register

    register()
    check_env(gym.make(FEEDBACK_ENV_ID).unwrapped, skip_render_check=True)
    env = FeedbackEnv()
    sb3_check_env(env, warn=False)
    # a state saved mid-episode and restored in a fresh environment continues the same episode
    env.reset(seed=5)
    for a in ([0.1, -0.2, 0.05], [0.0, 0.3, -0.1], [-0.2, 0.0, 0.0]):
        env.step(np.array(a, np.float32))
    state = json.loads(json.dumps(env.get_state()))
    twin = FeedbackEnv()
    twin.set_state(state)
    a = np.array([0.05, 0.05, 0.0])
    for _ in range(3):
        o1, *_ = env.step(a)
        o2, *_ = twin.step(a)
        assert np.array_equal(o1, o2)
    assert twin.np_random.bit_generator.state == env.np_random.bit_generator.state


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [0.0, 0.0], [np.inf, 1.0, 0.0]])
def test_a_bad_action_is_refused_naming_the_field(bad):
    from ocnet.errors import OcnetInputError
    from ocnet.solvers.rl.feedback_env import FeedbackEnv

    env = FeedbackEnv()
    env.reset(seed=0)
    with pytest.raises(OcnetInputError, match="action"):
        env.step(np.array(bad))


def _clone_linear_expert(B_scale: float, q: float):
    """DAgger on a linear system with a known answer: a discrete double integrator per lateral axis and
    the approach speed (the LQR's five regulated states), its gain from python-control's ``dlqr``;
    the student, the feedback policy's network, is fitted by the trainer's own ``fit_actor`` to the
    expert's labels on the states it visits itself. Returns (the expert's gain in the policy's units,
    the student's Jacobian at the origin)."""
    import control
    from stable_baselines3.common.vec_env import DummyVecEnv

    from ocnet.solvers.rl.feedback import FeedbackOptions, fit_actor, new_model
    from ocnet.solvers.rl.feedback_env import FeedbackEnv

    h = 0.1
    A = np.eye(5)
    A[0, 2] = A[1, 3] = h
    B = np.zeros((5, 3))
    B[0, 0] = B[1, 1] = 0.5 * h * h * B_scale
    B[2, 0] = B[3, 1] = B[4, 2] = h * B_scale
    K, _, _ = control.dlqr(A, B, np.diag([q, q, 1.0, 1.0, 1.0]), np.eye(3))
    K = np.asarray(K)
    rng = np.random.default_rng(0)

    def rollouts(student, n=12, steps=30):
        feats, labels = [], []
        for _ in range(n):
            x = rng.uniform(-0.5, 0.5, 5)
            for _ in range(steps):
                f = np.concatenate([x, [0.0, 0.0]]).astype(np.float32)
                label = np.clip(-K @ x, -1.0, 1.0)
                feats.append(f)
                labels.append(label)
                u = label if student is None else student(f)
                x = A @ x + B @ u
        return feats, labels

    env = DummyVecEnv([lambda: FeedbackEnv()])
    model = new_model(env, FeedbackOptions(seed=0))
    data_f, data_l, student = [], [], None
    for r in range(3):
        f, lab = rollouts(student)
        data_f += f
        data_l += lab
        fit_actor(model, np.array(data_f), np.array(data_l), 800, 3e-3, r)
        student = MLPPolicy.from_sb3(model)
    eps = 1e-3
    J = np.column_stack([(student(np.r_[eps * e, 0, 0]) - student(np.r_[-eps * e, 0, 0])) / (2 * eps)
                         for e in np.eye(5)])
    return -K, J


def test_a_policy_cloned_from_a_linear_expert_reproduces_its_gains():
    """The student's Jacobian is the expert's −K within 10 % of the gain matrix's norm, and a system
    with another input gain (a model change) gives another K that the clone follows too — the
    tolerance is well inside the difference between the two gains, so the check can fail."""
    expert_a, clone_a = _clone_linear_expert(1.0, 1.0)
    expert_b, clone_b = _clone_linear_expert(0.25, 4.0)
    gap = np.linalg.norm(expert_a - expert_b)
    assert gap > 0.5 * np.linalg.norm(expert_a)  # the model change moved the gains
    assert np.linalg.norm(clone_a - expert_a) < 0.1 * np.linalg.norm(expert_a) < 0.2 * gap
    assert np.linalg.norm(clone_b - expert_b) < 0.1 * np.linalg.norm(expert_b) < 0.2 * gap


def test_both_trainings_start_from_the_same_weights_on_any_torch_thread_count(monkeypatch):
    """PPO's orthogonal initialisation gives other weights on two torch threads than on one (the
    control: the same construction with ``one_torch_thread`` a no-op); both trainings build their
    network on one, so a seed gives one start on a machine of any core count."""
    import contextlib

    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from ocnet.solvers.rl import distil, feedback

    Spaces = spaces_env(len(FEATURES), len(ACTIONS))

    def same(a, b) -> bool:
        return all(bool((a[k] == b[k]).all()) for k in a)

    threads = torch.get_num_threads()
    try:
        for module, options in ((feedback, feedback.FeedbackOptions()), (distil, distil.TrainOptions())):
            weights, unpinned = [], []
            for n in (1, 2):
                torch.set_num_threads(n)
                weights.append(module.new_model(DummyVecEnv([Spaces]), options).policy.state_dict())
                assert torch.get_num_threads() == n  # restored
                with monkeypatch.context() as m:
                    m.setattr(module, "one_torch_thread", contextlib.nullcontext)
                    unpinned.append(module.new_model(DummyVecEnv([Spaces]), options).policy.state_dict())
            name = module.__name__
            assert not same(*unpinned), f"{name}: the control shows no difference between one and two threads"
            assert same(unpinned[0], weights[0]), f"{name}: on one thread, pinned or not"
            assert same(*weights), f"{name}: other weights on two torch threads"
    finally:
        torch.set_num_threads(threads)


def _train_cmd(out, *extra):
    return [sys.executable, "-m", "ocnet.cli", "train", "--feedback", "--budget", "4", "--rounds", "2",
            "--round-missions", "1", "--n-steps", "32", "--workers", "1", "--seed", "3", "--out", str(out), "--json",
            *extra]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny feedback training (2 DAgger rounds of 1 mission, then 2 PPO episodes), flown straight
    through, and the same run killed (SIGKILL) in its DAgger phase and again in its PPO phase, each
    time resumed."""
    base = tmp_path_factory.mktemp("feedback")
    full = base / "full"
    uninterrupted = start(_train_cmd(full))
    out = base / "run"
    kill_when(_train_cmd(out), lambda: len(read_jsonl(out / "dagger.jsonl")) >= 1)
    dagger_kept = len(read_jsonl(out / "dagger.jsonl"))
    kill_when(_train_cmd(out, "--resume"), lambda: len(read_jsonl(out / "episodes.jsonl")) >= 1)
    killed_at = len(read_jsonl(out / "episodes.jsonl"))
    res = subprocess.run(_train_cmd(out, "--resume"), capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    whole = finish(uninterrupted)
    assert whole.returncode == 0, whole.stderr
    return json.loads(res.stdout), out, (dagger_kept, killed_at), full


def test_a_killed_training_resumes_to_the_uninterrupted_policy(trained):
    from stable_baselines3 import PPO

    result, out, (dagger_kept, killed_at), full = trained
    assert dagger_kept == 1, "the first kill lands in the DAgger phase"
    assert 1 <= killed_at < result["ppo_episodes"], "the second kill lands in the PPO phase"
    assert read_jsonl(out / "dagger.jsonl") == read_jsonl(full / "dagger.jsonl")
    eps = read_jsonl(out / "episodes.jsonl")
    assert [e["episode"] for e in eps] == list(range(1, result["ppo_episodes"] + 1))  # none lost, none twice
    assert eps == read_jsonl(full / "episodes.jsonl")
    for name in ("cloned.zip", "policy.zip"):
        a = PPO.load(out / name, device="cpu").policy.state_dict()
        b = PPO.load(full / name, device="cpu").policy.state_dict()
        assert a.keys() == b.keys() and all(bool((a[k] == b[k]).all()) for k in a)
    assert result["full_model_missions"] == result["dagger_missions"] + result["ppo_episodes"]
    assert result["rounds"][0]["flown_by"] == "expert" and result["rounds"][1]["flown_by"] == "student"


def test_the_trained_policy_flies_through_every_command(trained, tmp_path):
    """``policy:PATH`` in simulate and evaluate: the mission is the policy's (its controller's name and
    calls), and the policy is decided by its weights (the cloned policy, another file, flies another
    mission)."""
    _, out, _, _ = trained
    outs = {}
    for name in ("policy.zip", "cloned.zip"):
        code, stdout, err = run_cli(["simulate", "--controller", f"policy:{out / name}", "--json"])
        assert code == 0, err
        outs[name] = json.loads(stdout)
        assert outs[name]["controller"] == "PolicyGuidance" and outs[name]["controller_calls"] > 50
    assert outs["policy.zip"]["cqi_settled"] != outs["cloned.zip"]["cqi_settled"]
    code, stdout, err = run_cli(["evaluate", "--controller", "lqr", f"policy:{out / 'policy.zip'}", "--vary",
                                 "z,x", "--samples", "2", "--seed", "0", "--out", str(tmp_path / "ev"), "--json",
                                 "--no-plot"])
    assert code == 0, err
    res = json.loads(stdout)
    assert set(res["controllers"]) == {"lqr", f"policy:{out / 'policy.zip'}"}


@pytest.mark.parametrize("args, refusal", [
    (["train", "--feedback", "--case", "2"], "--case"),
    (["train", "--feedback", "--rounds", "0"], "--rounds"),
    (["train", "--feedback", "--budget", "10", "--rounds", "4", "--round-missions", "5"], "--budget"),
    (["train", "--rounds", "3"], "--rounds"),
    (["simulate", "--controller", "policy:/no/such/file.zip"], "--controller: .* is not a file"),
    (["simulate", "--controller", "policy:{shipped}"],
     r"--controller policy:.*ppo_case1\.zip: .* maps an observation \(5,\) to an action \(5,\); a feedback policy"),
    (["evaluate", "--controller", "policy:{tmp}/notes.md", "--samples", "2"],
     r"--controller policy:.*notes\.md: .* is not a policy zip"),
    (["simulate", "--controller", "policy:{tmp}/other.zip"],
     r"--controller policy:.*other\.zip: .* cannot be read as a PPO policy"),
    (["simulate", "--controller", "nmpc"], "--controller: 'nmpc' is not a controller"),
    (["train", "--feedback", "--expert", "pid"], "--expert"),
])
def test_bad_feedback_input_is_refused_in_one_line(args, refusal, tmp_path):
    """Each refusal is the one named (files by absolute path, so a missing file cannot stand in for a
    file of the wrong kind wherever the suite runs), in one line, before anything is written."""
    import zipfile

    from ocnet.problems import SHIPPED_POLICY_PATH

    (tmp_path / "notes.md").write_text("# not a policy\n")
    with zipfile.ZipFile(tmp_path / "other.zip", "w") as z:
        z.writestr("data", "not a policy")
    args = [a.format(tmp=tmp_path, shipped=SHIPPED_POLICY_PATH) for a in args]
    code, out, err = run_cli(args + ["--out", str(tmp_path / "never")] if args[0] != "simulate" else args)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(refusal, err), err
    assert not (tmp_path / "never").exists()
