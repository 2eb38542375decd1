"""The robustness study (SPEC §4): a policy, the fixed Case 1 optimum and the per-scenario IPOPT
expert, side by side on the same held-out targets.

Held-out targets come from :class:`~ocnet.problems.targets.TargetDistribution` on the
:data:`~ocnet.problems.targets.HELD_OUT` stream (training uses :data:`~ocnet.problems.targets.TRAIN`),
so no evaluation target is a training one, and a fixed-action campaign with the same seed flies the
same targets. Every finished mission is appended to ``evaluations.jsonl``; ``resume=True`` skips the
ones already there, in a run directory whose manifest pins the policy (its SHA-256), the seed and
the number of targets.
"""

from __future__ import annotations

import hashlib
import statistics
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ocnet.errors import OcnetInputError
from ocnet.metrics import mission_reward
from ocnet.problems.cases import case_study
from ocnet.problems.targets import HELD_OUT, NAMES, TargetDistribution, observe, params_key, scenario_for
from ocnet.runs import RunDir
from ocnet.solvers.rl.expert import ExpertOptions, expert_dataset
from ocnet.solvers.robustness import check_samples

COMMAND = "evaluate --policy"
LOG_NAME = "evaluations.jsonl"
CONTENDERS = ("policy", "fixed_optimum", "expert")


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class Policy:
    """A trained SB3 PPO policy as a deterministic map: target parameters -> :class:`~ocnet.Actions`."""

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
        self.case = case_study(1)
        if self.model.observation_space.shape != (len(NAMES),) or self.model.action_space.shape != (self.case.dim,):
            raise OcnetInputError("--policy", f"{self.path} observes {self.model.observation_space.shape} and acts "
                                              f"{self.model.action_space.shape}; a Case 1 policy needs ({len(NAMES)},) "
                                              f"and ({self.case.dim},)")

    def action(self, observation: np.ndarray) -> np.ndarray:
        a, _ = self.model.predict(observation, deterministic=True)
        return np.clip(np.asarray(a, dtype=float), -1.0, 1.0)

    def actions(self, params: dict[str, float]):
        u = (self.action(observe(params)) + 1.0) / 2.0
        return self.case.to_actions(self.case.denormalise(u))

    def inference_ms(self, repeats: int = 2000) -> float:
        """Median wall time of one decision (observation in, action out), ms."""
        obs = observe({n: 0.0 for n in NAMES} | {"z_position_m": -50.0})
        for _ in range(50):
            self.action(obs)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            self.action(obs)
            times.append(time.perf_counter() - t0)
        return 1e3 * statistics.median(times)


def held_out_params(samples: int, seed: int) -> list[dict[str, float]]:
    return TargetDistribution().sample(samples, seed, HELD_OUT)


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
    from ocnet.problems import case1_optimum_actions
    from ocnet.sim.batch import iter_simulate

    check_samples(samples)
    policy = Policy(policy_path)  # refused before anything is written
    fixed = fixed_actions or case1_optimum_actions()
    case = case_study(1)
    params = held_out_params(samples, seed)
    settings = {"policy_sha256": file_sha256(policy_path), "samples": samples, "seed": seed,
                "fixed_actions": fixed.to_dict(), "targets": TargetDistribution().describe(),
                "scenario": case.scenario.to_dict()}
    run = RunDir.open(out_dir, COMMAND, settings, resume=resume, seed=seed,
                      details={"policy_path": str(policy_path), "workers": workers}, scenario=case.scenario)
    done = {(r["who"], r["key"]): r for r in run.records(LOG_NAME)}
    jobs, meta = [], []
    for p in params:
        for who, actions in (("policy", policy.actions(p)), ("fixed_optimum", fixed)):
            if (who, params_key(p)) not in done:
                jobs.append((scenario_for(case.scenario, p), actions))
                meta.append((who, p, actions))
    total = len(CONTENDERS) * len(params)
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
    # the expert: IPOPT per target (cached in expert.jsonl), each answer flown on the full model
    experts = expert_dataset(params, run, ExpertOptions(refine=False, workers=workers))
    for p, e in zip(params, experts):
        if ("expert", params_key(p)) not in done:
            rec = {"who": "expert", "key": params_key(p), "params": p, "actions": e.actions, "success": e.success,
                   "fuel_per_mu_kg": e.fuel_per_mu_kg, "reward": e.reward, "cqi_settled": e.cqi_settled,
                   "locked_pairs": e.locked_pairs, "ipopt_status": e.ipopt_status}
            run.append(LOG_NAME, rec)
            done[("expert", rec["key"])] = rec
            tick()
    out: dict[str, Any] = {"samples": samples, "seed": seed, "policy_path": str(policy_path),
                           "fixed_actions": fixed.to_dict()}
    for who in CONTENDERS:
        out[who] = _summary([done[(who, params_key(p))] for p in params])
    out["policy"]["inference_ms"] = policy.inference_ms()
    run.write_json("result.json", out)
    return out
