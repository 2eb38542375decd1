"""The paper's MDP (model §4) as a Gymnasium environment: one decision per episode, the full model
underneath.

Observation (``Box(-1, 1, (5,))``): the five target parameters of the paper's table
(:data:`ocnet.problems.targets.TABLE`: Z position −55 … −45 m, X and Y offsets ± 5 m, spin about X and
about Z ± 0.1 rad/s), each mapped linearly from its range onto [−1, 1]. Only the Z position varies by
default; ``vary`` switches the others on (each then drawn uniformly over its range).

Action (``Box(-1, 1, (dim,))``): the case's decision in its unit box, ``u = (a + 1)/2`` (Case 1: ψ₁..ψ₄,
θ on the case's bounds). A non-finite or out-of-range action is refused with
:class:`~ocnet.errors.OcnetInputError` (SB3's PPO clips its samples to the box before stepping).

Reward: the paper's, exactly (:func:`ocnet.metrics.paper_reward`); a diverged run, which has no
settled CQI, is scored as a CQI of 10⁶ (a penalty of −27.6) — a failure, never a capture.

The deployment is cached (:class:`~ocnet.sim.cache.DeploymentCache`, target-free keys): every Z offset
reuses one deployment, so a step costs the approach and capture only (~0.3 s).
"""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError
from ocnet.metrics import mission_reward
from ocnet.problems.cases import CaseStudy, case_study
from ocnet.problems.targets import NAMES as OBS_NAMES
from ocnet.problems.targets import TargetDistribution, nominal_params, observe, scenario_for
from ocnet.scenario import Scenario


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
        self.targets = TargetDistribution(tuple(vary))
        self.case = case if isinstance(case, CaseStudy) else case_study(int(case), scenario=scenario)
        self.base = scenario or self.case.scenario
        self.vary = self.targets.vary
        from ocnet.sim.cache import default_cache_dir, process_cache

        self.cache = process_cache(cache_dir if cache_dir is not None else default_cache_dir())
        self.observation_space = spaces.Box(-1.0, 1.0, (len(OBS_NAMES),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (self.case.dim,), np.float32)
        self.params: dict[str, float] | None = None

    def sample_params(self) -> dict[str, float]:
        """Draw the target parameters named in ``vary`` uniformly over their ranges."""
        return self.targets.draw(self.np_random, self.base)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new target; ``options={"params": {...}}`` sets it instead of drawing it."""
        super().reset(seed=seed)
        given = (options or {}).get("params")
        self.params = dict(nominal_params(self.base), **given) if given else self.sample_params()
        return observe(self.params), {"params": dict(self.params)}

    def get_state(self) -> dict[str, Any]:
        """What the next episodes depend on: the target generator's state and the pending target (so a
        training checkpoint can resume exactly)."""
        return {"rng": self.np_random.bit_generator.state, "params": self.params}

    def set_state(self, state: dict[str, Any]) -> None:
        self.np_random.bit_generator.state = state["rng"]
        self.params = None if state["params"] is None else dict(state["params"])

    def actions_for(self, action) -> Actions:
        """The normalised action as physical :class:`~ocnet.Actions` (refused if non-finite or out of range)."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (self.case.dim,) or not np.all(np.isfinite(a)):
            raise OcnetInputError("action", f"needs {self.case.dim} finite values in [-1, 1], got {action!r}")
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise OcnetInputError("action", f"{a.tolist()} is out of range; allowed [-1, 1] per component")
        return actions_from(self.case, a)

    def step(self, action):
        from ocnet.sim.mission import simulate

        if self.params is None:
            raise RuntimeError("call reset() before step(): every episode is one decision")
        actions = self.actions_for(action)
        scenario = scenario_for(self.base, self.params)
        outcome = simulate(scenario, actions, deployment_cache=self.cache)
        reward = mission_reward(outcome, actions, scenario)
        out = outcome.mission_dict()  # timings and the cache are not part of the step's result
        info = {"params": dict(self.params), "success": outcome.success, "outcome": out,
                "actions": actions.to_dict()}
        self.params = None
        return np.zeros(len(OBS_NAMES), np.float32), float(reward), True, False, info


def action_of(case: CaseStudy, actions: Actions) -> np.ndarray:
    """Physical actions -> the environment's normalised action (the inverse of ``actions_for``)."""
    return (2.0 * case.normalise(case.from_actions(actions)) - 1.0).astype(np.float32)


def actions_from(case: CaseStudy, action) -> Actions:
    """The environment's normalised action -> physical :class:`~ocnet.Actions` (clipped to [-1, 1])."""
    a = np.asarray(action, dtype=float).reshape(-1)
    return case.to_actions(case.denormalise((np.clip(a, -1.0, 1.0) + 1.0) / 2.0))


def as_flown(case: CaseStudy, actions: Actions) -> Actions:
    """``actions`` as the environment flies them: through its float32 action and back. The capture is
    chaotic, so a decision and its float32 rounding are two missions; the expert flies this one, and
    its record is then exactly what the environment scores for the recorded action."""
    return actions_from(case, action_of(case, actions))

