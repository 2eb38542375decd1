"""Aiming a proven plan at another target with the reduced model.

A fixed decision that captures the nominal target (the known-good action, the robust Case 1 plan)
misses a target moved metres sideways: its net arrives beside it. What the reduced model predicts
well is the centre of mass's flight (RESULTS.md: the flown burn is a point mass's to within 1 %),
not the capture. So :meth:`Aimer.aim` keeps the plan's capture geometry and moves only its aim: it finds
the decision nearest the plan (least-norm Gauss–Newton in the case's unit box, finite-difference
Jacobians of reduced flights) whose reduced-model *miss vector* at the new target — the centre of
mass minus the target's centre, across the approach (X, Y), at the closing instant, or at the
closest approach when the closing distance is never reached — equals the plan's own miss vector at
the nominal target. The result is checked on the full model by whoever uses it (the learning task's
expert, :mod:`ocnet.solvers.rl.expert`).

Examples
--------
>>> from ocnet.problems import robust_case1_actions
>>> from ocnet.problems.cases import case_study
>>> from ocnet.solvers.aim import Aimer
>>> aimer = Aimer(case_study(1))                                        # doctest: +SKIP
>>> shot = aimer.aim(robust_case1_actions(), target_m=(14.0, 0.0, -50.0))  # doctest: +SKIP
>>> shot.residual_m < 0.05                                              # doctest: +SKIP
True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError
from ocnet.problems.cases import CaseStudy


@dataclass(frozen=True)
class AimOptions:
    """Settings of :class:`Aimer` (documented defaults and ranges; ``check`` names any bad one)."""

    iterations: int = 8
    """Gauss–Newton steps at most, [1, 50]."""
    tolerance_m: float = 0.02
    """Stop once the miss vector is this close to the plan's own, m, (0, 1]."""
    fd_step: float = 1e-3
    """Finite-difference step in the unit box, (0, 0.1]."""
    max_step: float = 0.25
    """Largest change of the decision per step (unit-box norm), a trust region, (0, 1]."""
    dt_s: float = 0.01
    """Step of the reduced flights, s, (0, 0.1]."""

    def check(self) -> None:
        if not isinstance(self.iterations, int) or not 1 <= self.iterations <= 50:
            raise OcnetInputError("iterations", f"{self.iterations!r} is out of range; allowed [1, 50]")
        for name, hi in (("tolerance_m", 1.0), ("fd_step", 0.1), ("max_step", 1.0), ("dt_s", 0.1)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and 0.0 < v <= hi):
                raise OcnetInputError(name, f"{v!r} is out of range; allowed (0, {hi:g}]")


@dataclass(frozen=True)
class Shot:
    """An aimed decision: the actions, the miss vectors' remaining difference (m) and the steps taken."""

    actions: Actions
    residual_m: float
    iterations: int


class Aimer:
    """Aims decisions of ``case`` with one reduced model (built once: a deployment of the full model).

    Parameters
    ----------
    case
        The case study whose variables move (Case 1: the angles; Cases 2–3 also m₀ and F).
    options
        :class:`AimOptions`.
    """

    def __init__(self, case: CaseStudy, options: AimOptions | None = None, cache=None):
        from ocnet.solvers.reduced import ReducedModel

        self.case = case
        self.options = options or AimOptions()
        self.options.check()
        self.model = ReducedModel(case.scenario, case.range_of("m0_kg"), cache=cache)
        self.nominal_m = np.asarray(case.scenario.target.centre_m, float)

    def miss(self, actions: Actions, target_m: Sequence[float]) -> np.ndarray:
        """The reduced model's miss vector of ``actions`` at ``target_m`` (X, Y; see the module docstring)."""
        target = np.asarray(target_m, float)
        flight = self.model.simulate(actions, target, dt_s=self.options.dt_s)
        com = flight.com_at_closing_m if flight.closing_reached else flight.closest_com_m
        return (com - target)[:2]

    def aim(self, plan: Actions, target_m: Sequence[float]) -> Shot:
        """``plan`` moved, as little as the case's unit box allows, so that its miss vector at
        ``target_m`` is the one it has at the nominal target."""
        case, o = self.case, self.options
        target = np.asarray(target_m, float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise OcnetInputError("target_m", "needs 3 finite values")
        to_actions = lambda u: case.to_actions(case.denormalise(np.clip(u, 0.0, 1.0)))  # noqa: E731
        u = case.normalise(case.from_actions(plan))
        want = self.miss(to_actions(u), self.nominal_m)
        res = self.miss(to_actions(u), target) - want
        steps = 0
        while steps < o.iterations and np.linalg.norm(res) > o.tolerance_m:
            J = np.empty((2, len(u)))
            for j in range(len(u)):
                du = np.zeros(len(u))
                du[j] = o.fd_step if u[j] + o.fd_step <= 1.0 else -o.fd_step
                J[:, j] = (self.miss(to_actions(u + du), target) - want - res) / du[j]
            step = -np.linalg.lstsq(J, res, rcond=None)[0]  # least norm: the smallest change that aims
            norm = np.linalg.norm(step)
            if norm > o.max_step:
                step *= o.max_step / norm
            u = np.clip(u + step, 0.0, 1.0)
            res = self.miss(to_actions(u), target) - want
            steps += 1
        return Shot(to_actions(u), float(np.linalg.norm(res)), steps)
