"""The robustness study (model §4): a policy beside the shipped fixed actions (ocnet's Case 1 optimum,
the known-good action, the robust Case 1 plan) and two per-target planners of the policy's case (the
robust plan aimed by the reduced model, :mod:`ocnet.solvers.aim`, and IPOPT's answer), on the same
held-out targets — drawn over the Z noise alone (the paper's) or over any part of the
observation table (``vary``).

Held-out targets come from :class:`~ocnet.problems.targets.TargetDistribution` on the
:data:`~ocnet.problems.targets.HELD_OUT` stream (training uses :data:`~ocnet.problems.targets.TRAIN`),
so no evaluation target is a training one, and a fixed-action campaign with the same seed flies the
same targets. Every finished mission is appended to ``evaluations.jsonl``; ``resume=True`` skips the
ones already there, in a run directory whose manifest pins the policy (its SHA-256), the seed and
the number of targets.
"""

from __future__ import annotations

import math
import statistics
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError
from ocnet.files import file_sha256  # noqa: F401 - part of this module's interface (ship_policy)
from ocnet.metrics import mission_reward
from ocnet.problems.cases import case_study
from ocnet.problems.targets import (
    HELD_OUT,
    NAMES,
    PARAMS_SCHEMA,
    TargetDistribution,

    nominal_params,
    observe,
    params_key,
    scenario_for,
)
from ocnet.records import ANY_OBJECT, BOOLEAN, NUMBER, STRING, nullable, obj

from ocnet.runs import RunDir
from ocnet.solvers.rl.expert import ExpertOptions, anchor_actions, expert_dataset
from ocnet.solvers.robustness import check_samples

COMMAND = "evaluate --policy"
LOG_NAME = "evaluations.jsonl"
RECORD = obj({"who": STRING, "key": STRING, "params": PARAMS_SCHEMA, "actions": nullable(ANY_OBJECT),
              "success": nullable(BOOLEAN),
              "fuel_per_mu_kg": nullable(NUMBER), "reward": nullable(NUMBER)},
             {"cqi_settled": nullable(NUMBER), "locked_pairs": nullable({"type": "integer"})})
"""A record of :data:`LOG_NAME`: a contender's flight against one target."""
LABELS = {"policy": "PPO policy", "fixed_optimum": "fixed Case 1 optimum", "known_good": "known-good action",
          "robust": "robust Case 1 plan", "aimed": "robust plan, aimed", "expert": "IPOPT expert"}
"""Every contender of :func:`compare`, in the order reported, with its label."""
CONTENDERS = tuple(LABELS)
FIXED = ("fixed_optimum", "known_good", "robust")
"""The contenders that fly one fixed action on every target."""


def check_against(names) -> tuple[str, ...]:
    """The contenders flown beside the policy, in :data:`CONTENDERS` order; ``policy`` itself is always
    flown and may not be named. An unknown or repeated name is refused."""
    names = tuple(names)
    allowed = CONTENDERS[1:]
    bad = [n for n in names if n not in allowed]
    if bad or len(set(names)) != len(names):
        what = ", ".join(map(repr, bad)) or "a repeated name"
        raise OcnetInputError("--against", f"{what} is not allowed; name any of {', '.join(allowed)} (or none)")
    return tuple(n for n in allowed if n in names)


def fixed_actions() -> dict[str, Actions]:
    """The shipped fixed actions a policy is put beside (:data:`FIXED`): ocnet's Case 1 optimum and the
    expert's anchors."""
    from ocnet.problems import case1_optimum_actions

    return {"fixed_optimum": case1_optimum_actions(), "known_good": anchor_actions("known_good"),
            "robust": anchor_actions("robust")}


def actor_mean(model) -> Callable[[np.ndarray], np.ndarray] | None:
    """The deterministic action of an SB3 PPO model with a Gaussian, unsquashed policy (every policy
    ``ocnet train`` writes): its actor network's mean clipped to the action space, by the same float32
    torch operations as ``model.predict(obs, deterministic=True)`` — so the same action bit for bit
    (tested) — without predict's per-call checks and conversions, which are three quarters of its
    time (``python benchmarks/bench_inference.py``). None for a policy of another form (squashed,
    state-dependent noise, another distribution)."""
    import torch
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy

    policy = model.policy
    if not isinstance(policy, ActorCriticPolicy) or policy.squash_output \
            or type(policy.action_dist) is not DiagGaussianDistribution:
        return None
    low, high = model.action_space.low, model.action_space.high
    shape = (1, *model.observation_space.shape)

    def mean(observation: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            obs = torch.as_tensor(np.asarray(observation)).reshape(shape)
            latent = policy.mlp_extractor.forward_actor(policy.extract_features(obs, policy.pi_features_extractor))
            return np.clip(policy.action_net(latent).numpy()[0], low, high)

    return mean


class Policy:
    """A trained SB3 PPO policy as a deterministic map: target parameters -> :class:`~ocnet.Actions`
    (and so a closed-loop campaign's planner).

    Its case study is read from its action space (5 values: Case 1, 6: Case 2, 7: Case 3)."""

    def __init__(self, path: str | Path):
        from stable_baselines3 import PPO

        self.path = Path(path)
        if not self.path.is_file():
            raise OcnetInputError("--policy", f"{self.path} is not a file (a policy.zip written by ocnet train)")
        try:
            self.model = PPO.load(self.path, device="cpu")
        except Exception as exc:  # noqa: BLE001 - SB3 raises whatever its zip reader or torch raises
            raise OcnetInputError("--policy", f"{self.path} is not a PPO policy written by ocnet train "
                                              f"({type(exc).__name__})") from None
        by_dim = {case_study(n).dim: n for n in (1, 2, 3)}
        shape = self.model.action_space.shape
        if self.model.observation_space.shape != (len(NAMES),) or len(shape or ()) != 1 or shape[0] not in by_dim:
            raise OcnetInputError("--policy", f"{self.path} observes {self.model.observation_space.shape} and acts "
                                              f"{shape}; a policy needs ({len(NAMES)},) and "
                                              f"({' or '.join(map(str, sorted(by_dim)))},) (Cases 1, 2, 3)")
        self.case = case_study(by_dim[shape[0]])
        self._mean = actor_mean(self.model)
        from ocnet.solvers.provenance import model_mismatch, policy_record

        # it plans on the default scenario (the study's), whose model its record must name
        self._record = policy_record(self.path)
        self.model_mismatch = model_mismatch(self._record, self.case.scenario)

    def warn_model(self) -> None:
        """Say in one line, once, when the policy was made on another model than it now plans on
        (called once the command's input is accepted, so a refusal stays one line)."""
        from ocnet.solvers.provenance import check_model

        check_model(str(self.path), self._record, self.case.scenario)

    def action(self, observation: np.ndarray) -> np.ndarray:
        """The deterministic decision in [−1, 1]: the actor's mean (:func:`actor_mean`), or SB3's
        ``predict`` for a policy of another form."""
        if self._mean is None:
            return self.predicted_action(observation)
        return np.clip(np.asarray(self._mean(observation), dtype=float), -1.0, 1.0)

    def predicted_action(self, observation: np.ndarray) -> np.ndarray:
        """The same decision through SB3's ``predict`` (what :meth:`action` reproduces, faster)."""
        a, _ = self.model.predict(observation, deterministic=True)
        return np.clip(np.asarray(a, dtype=float), -1.0, 1.0)

    def actions(self, params: dict[str, float]):
        u = (self.action(observe(params)) + 1.0) / 2.0
        return self.case.to_actions(self.case.denormalise(u))

    def plan_for(self, params: dict[str, float]):
        """The policy as the planner of a closed-loop campaign (:class:`~ocnet.solvers.closed_loop.Planner`)."""
        return self.actions(params)

    def describe(self) -> dict[str, Any]:
        return {"policy_sha256": file_sha256(self.path), "case": self.case.number}

    def inference_ms(self, repeats: int = 2000) -> float:
        """Median wall time of one decision (observation in, action out) at the nominal target, ms."""
        return decision_ms(self.action, observe(nominal_params()), repeats)


def decision_ms(decide: Callable[[np.ndarray], Any], observation: np.ndarray, repeats: int = 2000) -> float:
    """Median wall time of ``decide(observation)`` over ``repeats`` calls after 50 to warm up, ms."""
    for _ in range(50):
        decide(observation)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        decide(observation)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def held_out_params(samples: int, seed: int, vary: tuple[str, ...] = ("z_position_m",)) -> list[dict[str, float]]:
    return TargetDistribution(vary).sample(samples, seed, HELD_OUT)


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """A contender's figures over its rows: a target it made no decision for (IPOPT failed) counts as
    a miss and is counted in ``unplanned``; fuel and reward are means over the missions flown."""
    ok = [r for r in rows if r.get("success") is not None]
    fuel = [r["fuel_per_mu_kg"] for r in ok if r["fuel_per_mu_kg"] is not None]
    reward = [r["reward"] for r in ok if r["reward"] is not None]
    return {"samples": len(rows), "success_rate": float(np.mean([r["success"] for r in ok])) if ok else None,
            "captures": int(sum(r["success"] for r in ok)),
            "unplanned": sum(1 for r in rows if r.get("actions") is None),
            "mean_fuel_per_mu_kg": float(np.mean(fuel)) if fuel else None,
            "mean_reward": float(np.mean(reward)) if reward else None,
            "per_target": {"success": [r["success"] for r in rows],
                           **{name: [r["params"][name] for r in rows] for name in NAMES}}}


def compare(policy_path: str | Path, out_dir: str | Path, samples: int = 50, seed: int = 0, *,
            vary: tuple[str, ...] = ("z_position_m",), against: tuple[str, ...] = CONTENDERS[1:],
            workers: int | None = None, resume: bool = False,
            progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Fly the policy and the contenders ``against`` (default all: the shipped fixed actions and the two
    per-target planners) on ``samples`` held-out targets drawn over ``vary``; ``best_fixed`` names the
    fixed action of the highest mean reward on these targets (``None`` when no fixed action is flown).

    A smaller ``against`` makes a cheap evaluation (e.g. of a checkpoint, or of the cloned policy beside
    the fine-tuned one): the planners cost one or more IPOPT solves per target, the rest one mission."""
    from ocnet.sim.batch import iter_simulate

    check_samples(samples)
    against = check_against(against)
    policy = Policy(policy_path)  # refused before anything is written
    distribution = TargetDistribution(tuple(vary))
    fixed = {who: a for who, a in fixed_actions().items() if who in against}
    case = policy.case
    distribution.check_for(case.scenario)
    params = held_out_params(samples, seed, distribution.vary)

    settings = {"policy_sha256": file_sha256(policy_path), "samples": samples, "seed": seed, "case": case.number,
                "fixed_actions": {k: a.to_dict() for k, a in fixed.items()}, "targets": distribution.describe(),
                "scenario": case.scenario.to_dict()}
    flown = ("policy", *against)
    if flown != CONTENDERS:  # recorded only when it differs, so the run directories of every contender resume
        settings["against"] = list(against)
    run = RunDir.open(out_dir, COMMAND, settings, resume=resume, seed=seed,
                      details={"policy_path": str(policy_path), "workers": workers}, scenario=case.scenario)
    done = {(r["who"], r["key"]): r for r in run.records(LOG_NAME, RECORD)}
    policy.warn_model()

    jobs, meta = [], []
    for p in params:
        for who, actions in (("policy", policy.actions(p)), *fixed.items()):
            if (who, params_key(p)) not in done:
                jobs.append((scenario_for(case.scenario, p), actions))
                meta.append((who, p, actions))
    total = len(flown) * len(params)
    count = [len(done)]

    def tick():
        count[0] += 1
        if progress is not None:
            progress(count[0], total)

    for k, res in iter_simulate(jobs, workers=workers):
        who, p, actions = meta[k]
        rec = {"who": who, "key": params_key(p), "params": p, "actions": actions.to_dict()}
        if hasattr(res, "success"):
            rec.update(success=bool(res.success), fuel_per_mu_kg=res.fuel_per_mu_kg,
                       reward=mission_reward(res, actions, scenario_for(case.scenario, p)),
                       cqi_settled=res.cqi_settled if np.isfinite(res.cqi_settled) else None,
                       locked_pairs=res.locked_pairs)
        else:
            rec.update(success=False, fuel_per_mu_kg=None, reward=None, error=res.to_dict())
        run.append(LOG_NAME, rec)
        done[(who, rec["key"])] = rec
        tick()
    # the planners per target, each answer flown on the full model: the robust plan aimed by the reduced
    # model (cached in aimed.jsonl) and IPOPT's answer (expert.jsonl)
    for who, log, options in (
            ("aimed", "aimed.jsonl", ExpertOptions(case=case.number, refine=False, anchors=("robust",), variants=(),
                                                   workers=workers)),
            ("expert", "expert.jsonl", ExpertOptions(case=case.number, refine=False, workers=workers))):
        if who not in against:
            continue
        for p, e in zip(params, expert_dataset(params, run, options, log=log)):
            if (who, params_key(p)) not in done:
                rec = {"who": who, "key": params_key(p), "params": p, "actions": e.actions, "success": e.success,
                       "fuel_per_mu_kg": e.fuel_per_mu_kg, "reward": e.reward, "cqi_settled": e.cqi_settled,
                       "locked_pairs": e.locked_pairs, "ipopt_status": e.ipopt_status}
                run.append(LOG_NAME, rec)
                done[(who, rec["key"])] = rec
                tick()
    out: dict[str, Any] = {"samples": samples, "seed": seed, "policy_path": str(policy_path), "case": case.number,
                           "targets": distribution.describe(), "fixed_actions": settings["fixed_actions"],
                           "contenders": {who: LABELS[who] for who in flown}}
    for who in flown:
        out[who] = _summary([done[(who, params_key(p))] for p in params])
    out["policy"]["inference_ms"] = policy.inference_ms()
    out["best_fixed"] = None
    if fixed:
        best = max(fixed, key=lambda who: out[who]["mean_reward"] if out[who]["mean_reward"] is not None
                   else -math.inf)
        out["best_fixed"] = {"who": best, "mean_reward": out[best]["mean_reward"],
                             "policy_above": out["policy"]["mean_reward"] is not None
                             and out[best]["mean_reward"] is not None
                             and out["policy"]["mean_reward"] > out[best]["mean_reward"]}
    run.write_json("result.json", out)
    return out
