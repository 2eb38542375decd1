"""The paper's MDP (SPEC §4) as a Gymnasium environment: one decision per episode, the full model
underneath.

Observation (``Box(-1, 1, (5,))``): the five target parameters of the paper's table, each mapped
linearly from its physical range onto [−1, 1]:

==  ==========================  ==============  ============================
#   parameter                   range           varies by default
==  ==========================  ==============  ============================
0   target Z position           −55 … −45 m     yes (nominal −50 m + U(−5, 5))
1   target X offset from 9 m    −5 … +5 m       no (0)
2   target Y offset             −5 … +5 m       no (0)
3   target spin about X         −0.1 … 0.1 rad/s  no (0)
4   target spin about Z         −0.1 … 0.1 rad/s  no (0)
==  ==========================  ==============  ============================

``vary`` switches the others on (each then drawn uniformly over its range).

Action (``Box(-1, 1, (dim,))``): the case's decision in its unit box, ``u = (a + 1)/2`` (Case 1: ψ₁..ψ₄,
θ on the case's bounds). A non-finite or out-of-range action is refused with
:class:`~ocnet.errors.OcnetInputError` (SB3's PPO clips its samples to the box before stepping).

Reward: the paper's, exactly (:func:`ocnet.metrics.paper_reward`); a diverged run, which has no
settled CQI, is scored as a CQI of 10⁶ (a penalty of −27.6) — a failure, never a capture.

The deployment is cached (:class:`~ocnet.sim.cache.DeploymentCache`, target-free keys): every Z offset
reuses one deployment, so a step costs the approach and capture only (~0.3 s).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ...actions import Actions
from ...errors import OcnetInputError
from ...problems.cases import CaseStudy, case_study
from ...scenario import Scenario

OBSERVATION = (
    # name, nominal, half range, unit
    ("z_position_m", -50.0, 5.0, "m"),
    ("x_offset_m", 0.0, 5.0, "m"),
    ("y_offset_m", 0.0, 5.0, "m"),
    ("spin_x_rad_s", 0.0, 0.1, "rad/s"),
    ("spin_z_rad_s", 0.0, 0.1, "rad/s"),
)
OBS_NAMES = tuple(o[0] for o in OBSERVATION)
DIVERGED_CQI = 1e6


def scenario_for(base: Scenario, params: dict[str, float]) -> Scenario:
    """``base`` with the target moved/spun as ``params`` (physical values keyed by :data:`OBS_NAMES`) say."""
    t = base.target
    z_nominal = t.position_m[2]
    return base.with_changes(target={
        "z_offset_m": float(params["z_position_m"] - z_nominal),
        "position_m": (t.position_m[0] + float(params["x_offset_m"]), t.position_m[1] + float(params["y_offset_m"]),
                       z_nominal),
        "angular_velocity_rad_s": (float(params["spin_x_rad_s"]), 0.0, float(params["spin_z_rad_s"])),
    })


def observe(params: dict[str, float]) -> np.ndarray:
    """Physical target parameters -> the normalised observation."""
    return np.array([(params[n] - c) / h for n, c, h, _ in OBSERVATION], dtype=np.float32)


def nominal_params() -> dict[str, float]:
    return {n: c for n, c, _, _ in OBSERVATION}


def reward_of(outcome, actions, scenario: Scenario) -> float:
    from ...metrics import paper_reward

    th = scenario.thrusters
    rate = actions.propellant_rate_kg_s(th.reference_thrust_n, th.reference_propellant_rate_kg_s)
    cqi = DIVERGED_CQI if outcome.diverged or not math.isfinite(outcome.cqi_settled) else outcome.cqi_settled
    return paper_reward(actions.m0_kg, rate, outcome.burn_time_s, cqi, outcome.locked_pairs,
                        outcome.final_mu_mass_kg, outcome.success, scenario.mu.dry_mass_kg, scenario.capture_quality)


class TetherNetEnv(gym.Env):
    """One-step tether-net capture on the full model (see the module docstring).

    Parameters
    ----------
    case
        The case study whose variables the action sets (default 1: ψ₁..ψ₄, θ).
    scenario
        The base scenario (default: the case's).
    vary
        Which observation parameters are drawn at reset (default only the Z position).
    cache_dir
        Where deployments are cached on disk (default ``$OCNET_CACHE_DIR`` or ``~/.cache/ocnet``).

    Examples
    --------
    >>> import gymnasium as gym
    >>> from ocnet.solvers.rl import ENV_ID, register
    >>> register()
    >>> env = gym.make(ENV_ID)  # doctest: +SKIP
    >>> obs, info = env.reset(seed=0)  # doctest: +SKIP
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())  # doctest: +SKIP
    """

    metadata = {"render_modes": []}

    def __init__(self, case: int | CaseStudy = 1, scenario: Scenario | None = None,
                 vary: Sequence[str] = ("z_position_m",), cache_dir: str | None = None):
        unknown = set(vary) - set(OBS_NAMES)
        if unknown:
            raise OcnetInputError("vary", f"unknown parameter(s) {sorted(unknown)}; allowed {', '.join(OBS_NAMES)}")
        self.case = case if isinstance(case, CaseStudy) else case_study(int(case), scenario=scenario)
        self.base = scenario or self.case.scenario
        self.vary = tuple(vary)
        from ...sim.cache import default_cache_dir, process_cache

        self.cache = process_cache(cache_dir if cache_dir is not None else default_cache_dir())
        self.observation_space = spaces.Box(-1.0, 1.0, (len(OBSERVATION),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.case.dim,), np.float32)
        self.params: dict[str, float] | None = None

    def sample_params(self) -> dict[str, float]:
        """Draw the target parameters named in ``vary`` uniformly over their ranges."""
        p = nominal_params()
        for n, c, h, _ in OBSERVATION:
            if n in self.vary:
                p[n] = float(c + h * self.np_random.uniform(-1.0, 1.0))
        return p

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new target; ``options={"params": {...}}`` sets it instead of drawing it."""
        super().reset(seed=seed)
        given = (options or {}).get("params")
        self.params = dict(nominal_params(), **given) if given else self.sample_params()
        return observe(self.params), {"params": dict(self.params)}

    def actions_for(self, action) -> Actions:
        """The normalised action as physical :class:`~ocnet.Actions` (refused if non-finite or out of range)."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (self.case.dim,) or not np.all(np.isfinite(a)):
            raise OcnetInputError("action", f"needs {self.case.dim} finite values in [-1, 1], got {action!r}")
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise OcnetInputError("action", f"{a.tolist()} is out of range; allowed [-1, 1] per component")
        return self.case.to_actions(self.case.denormalise((np.clip(a, -1.0, 1.0) + 1.0) / 2.0))

    def step(self, action):
        from ...sim.mission import simulate

        if self.params is None:
            raise RuntimeError("call reset() before step(): every episode is one decision")
        actions = self.actions_for(action)
        scenario = scenario_for(self.base, self.params)
        outcome = simulate(scenario, actions, deployment_cache=self.cache)
        reward = reward_of(outcome, actions, scenario)
        out = outcome.to_dict()
        for volatile in ("wall_time_s", "deployment_cached"):  # not part of the step's result
            out.pop(volatile)
        info = {"params": dict(self.params), "success": outcome.success, "outcome": out,
                "actions": actions.to_dict()}
        self.params = None
        return np.zeros(len(OBSERVATION), np.float32), float(reward), True, False, info


def action_of(case: CaseStudy, actions: Actions) -> np.ndarray:
    """Physical actions -> the environment's normalised action (the inverse of ``actions_for``)."""
    return (2.0 * case.normalise(case.from_actions(actions)) - 1.0).astype(np.float32)
