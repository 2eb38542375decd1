"""The robustness study (SPEC §4): a policy, the fixed Case 1 optimum and the per-scenario IPOPT
expert, side by side on the same held-out noisy scenarios.

Held-out targets are drawn from ``default_rng([seed, 2])`` (training uses stream 1, see
:data:`~ocnet.solvers.rl.distil.TRAIN_SEED_STREAM`), so no evaluation target is a training one. Every
finished mission is appended to ``evaluations.jsonl``; ``resume=True`` skips the ones already there.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ...problems.cases import case_study
from ...runs import RunDir, append_jsonl, read_jsonl, write_json
from .env import OBS_NAMES, observe, reward_of, scenario_for
from .expert import ExpertOptions, expert_dataset, params_key, sample_params

EVAL_SEED_STREAM = 2


class Policy:
    """A trained SB3 PPO policy as a deterministic map: target parameters -> :class:`~ocnet.Actions`."""

    def __init__(self, path: str | Path):
        from stable_baselines3 import PPO

        self.path = Path(path)
        self.model = PPO.load(self.path, device="cpu")
        self.case = case_study(1)

    def action(self, observation: np.ndarray) -> np.ndarray:
        a, _ = self.model.predict(observation, deterministic=True)
        return np.clip(np.asarray(a, dtype=float), -1.0, 1.0)

    def actions(self, params: dict[str, float]):
        u = (self.action(observe(params)) + 1.0) / 2.0
        return self.case.to_actions(self.case.denormalise(u))

    def inference_ms(self, repeats: int = 2000) -> float:
        """Median wall time of one decision (observation in, action out), ms."""
        obs = observe({n: 0.0 for n in OBS_NAMES} | {"z_position_m": -50.0})
        for _ in range(50):
            self.action(obs)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            self.action(obs)
            times.append(time.perf_counter() - t0)
        return 1e3 * statistics.median(times)


def held_out_params(samples: int, seed: int) -> list[dict[str, float]]:
    return sample_params(samples, [seed, EVAL_SEED_STREAM])


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in rows if r.get("success") is not None]
    return {"samples": len(rows), "success_rate": float(np.mean([r["success"] for r in ok])) if ok else None,
            "captures": int(sum(r["success"] for r in ok)),
            "mean_fuel_per_mu_kg": float(np.mean([r["fuel_per_mu_kg"] for r in ok if r["fuel_per_mu_kg"] is not None]))
            if ok else None,
            "mean_reward": float(np.mean([r["reward"] for r in ok if r["reward"] is not None])) if ok else None,
            "z_position_m": [r["params"]["z_position_m"] for r in rows],
            "success": [r["success"] for r in rows]}


def compare(policy_path: str | Path, out_dir: str | Path, samples: int = 50, seed: int = 0, *,
            workers: int | None = None, resume: bool = False, fixed_actions=None,
            progress: Callable[[int, int], None] | None = None) -> dict[str, Any]:
    """Fly the policy, the fixed optimum and the expert on ``samples`` held-out targets."""
    from ...problems import case1_optimum_actions
    from ...sim.batch import iter_simulate

    run = RunDir(out_dir)
    log = run.file("evaluations.jsonl")
    done = {(r["who"], r["key"]): r for r in read_jsonl(log)} if (resume and log.exists()) else {}
    if not resume and log.exists():
        log.unlink()
    case = case_study(1)
    params = held_out_params(samples, seed)
    policy = Policy(policy_path)
    fixed = fixed_actions or case1_optimum_actions()
    jobs, meta = [], []
    for p in params:
        for who, actions in (("policy", policy.actions(p)), ("fixed_optimum", fixed)):
            if (who, params_key(p)) not in done:
                jobs.append((scenario_for(case.scenario, p), actions))
                meta.append((who, p, actions))
    total = 3 * len(params)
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
                       reward=reward_of(res, actions, scenario_for(case.scenario, p)),
                       cqi_settled=res.cqi_settled if np.isfinite(res.cqi_settled) else None,
                       locked_pairs=res.locked_pairs)
        else:
            rec.update(success=False, fuel_per_mu_kg=None, reward=None, error=res.to_dict())
        append_jsonl(log, rec)
        done[(who, rec["key"])] = rec
        tick()
    # the expert: IPOPT per target (cached in expert.jsonl), each answer flown on the full model
    experts = expert_dataset(params, run.file("expert.jsonl"), ExpertOptions(refine=False, workers=workers))
    for p, e in zip(params, experts):
        if ("expert", params_key(p)) not in done:
            rec = {"who": "expert", "key": params_key(p), "params": p, "actions": e.actions, "success": e.success,
                   "fuel_per_mu_kg": e.fuel_per_mu_kg, "reward": e.reward, "cqi_settled": e.cqi_settled,
                   "locked_pairs": e.locked_pairs, "ipopt_status": e.ipopt_status}
            append_jsonl(log, rec)
            done[("expert", rec["key"])] = rec
            tick()
    out: dict[str, Any] = {"samples": samples, "seed": seed, "policy_path": str(policy_path),
                           "fixed_actions": fixed.to_dict()}
    for who in ("policy", "fixed_optimum", "expert"):
        out[who] = _summary([done[(who, params_key(p))] for p in params])
    out["policy"]["inference_ms"] = policy.inference_ms()
    write_json(run.file("result.json"), out)
    return out
