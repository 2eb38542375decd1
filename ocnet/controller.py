"""The control hook: what a controller is, what it returns, and the open-loop controller.

A mission flies its burn through a :class:`Controller`. At ignition the mission calls
``controller.reset(scenario, plan)``; from then on, every ``controller.control_period_s`` seconds of
the burn (``None``: only at ignition), it calls ``controller(observation)`` with what the
:class:`~ocnet.sensing.Sensor` measured and holds the returned :class:`Command` until the next call:
each MU's thrust vector in newtons, magnitude 0 … F (the plan's ``thrust_n``), and whether to end
the burn now. The burn also ends, whatever the controller says, at the closing distance or the miss
cap (model §1). Fuel is the integral of each MU's thrust magnitude times its propellant rate per
newton; the dry-mass rule applies to every MU.

A controller may also help close the mouth: with an attribute ``closing_assist_s`` > 0 and a method
``assist(observation) -> Command``, the mission keeps calling ``assist`` every control period for
the first ``closing_assist_s`` of the capture phase (when the burn ended at the closing distance or
by the controller's own trigger, never on a miss past its closest approach) and the MUs thrust as it
says while the drawstring closes; its fuel counts like the burn's.

:class:`OpenLoop` flies a decision as it is — :class:`~ocnet.Actions` (the paper's constant angles)
or a :class:`~ocnet.ThrustPlan` (a schedule) — and is what :func:`ocnet.simulate` uses when no
controller is given. Closed-loop controllers live in ``ocnet.solvers.control``.

Examples
--------
>>> import numpy as np
>>> from ocnet.controller import Command
>>> c = Command.from_vectors(np.array([[3.0, 4.0, 0.0]] * 4))
>>> c.magnitude_n.tolist(), c.direction[0].tolist()
([5.0, 5.0, 5.0, 5.0], [0.6, 0.8, 0.0])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .actions import Plan, ThrustPlan
from .errors import ControllerError
from .scenario import Scenario
from .sensing import Observation

MAGNITUDE_TOLERANCE = 1e-9
"""Relative slack on the thrust limit F when a command is checked (round-off, not a real excess)."""


@dataclass(frozen=True)
class Command:
    """Thrust of each MU until the next control call: unit ``direction`` (4, 3) and ``magnitude_n``
    (4,), N; ``end_burn`` stops the thrusters now and starts the closing."""

    direction: np.ndarray
    magnitude_n: np.ndarray
    end_burn: bool = False

    @classmethod
    def from_vectors(cls, thrust_n: np.ndarray, *, end_burn: bool = False) -> "Command":
        """A command from thrust vectors (4, 3), N."""
        v = np.asarray(thrust_n, float).reshape(4, 3)
        mag = np.linalg.norm(v, axis=1)
        direction = np.zeros_like(v)
        on = mag > 0.0
        direction[on] = v[on] / mag[on, None]
        return cls(direction, mag, end_burn)

    @classmethod
    def saturated(cls, thrust_n: np.ndarray, max_n: float, *, end_burn: bool = False) -> "Command":
        """Thrust vectors (4, 3), each shortened to at most ``max_n`` newtons (its direction kept)."""
        c = cls.from_vectors(thrust_n, end_burn=end_burn)
        return cls(c.direction, np.minimum(c.magnitude_n, max_n), end_burn)

    @classmethod
    def coast(cls, *, end_burn: bool = False) -> "Command":
        """No thrust."""
        return cls(np.zeros((4, 3)), np.zeros(4), end_burn)

    def vectors(self) -> np.ndarray:
        """Thrust vectors (4, 3), N."""
        return self.direction * self.magnitude_n[:, None]

    def checked(self, max_n: float) -> "Command":
        """This command as float arrays, or :class:`~ocnet.errors.ControllerError` if the MUs cannot fly it."""
        d = np.asarray(self.direction, float)
        m = np.asarray(self.magnitude_n, float)
        if d.shape != (4, 3) or m.shape != (4,):
            raise ControllerError(f"a command needs direction (4, 3) and magnitude_n (4,), got {d.shape} and {m.shape}")
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(m))):
            raise ControllerError(f"non-finite command: magnitude {m.tolist()}")
        if np.any(m < 0.0) or np.any(m > max_n * (1.0 + MAGNITUDE_TOLERANCE)):
            raise ControllerError(f"thrust magnitudes {m.tolist()} N outside [0, F = {max_n:g}] N")
        norms = np.linalg.norm(d, axis=1)
        if np.any((m > 0.0) & (np.abs(norms - 1.0) > 1e-6)):
            raise ControllerError(f"thrust directions must be unit vectors where the MU thrusts, got norms {norms.tolist()}")
        return Command(d, np.minimum(m, max_n), bool(self.end_burn))


@runtime_checkable
class Controller(Protocol):
    """What the mission's control hook calls (see the module docstring)."""

    control_period_s: float | None
    """Seconds between two calls during the burn, read after :meth:`reset`; ``None``: only at ignition.
    It must be at least one integrator step and is rounded to whole steps."""

    def reset(self, scenario: Scenario, plan: ThrustPlan) -> None:
        """Called at ignition with the scenario and the plan the mission flies (m₀, F, its schedule)."""

    def __call__(self, observation: Observation) -> Command:
        """The thrust until the next call."""


def _gcd_steps(steps: list[int]) -> int:
    g = 0
    for s in steps:
        g = math.gcd(g, s)
    return g


class OpenLoop:
    """Flies a plan as it is, switching exactly at its interval boundaries (whole integrator steps).

    ``OpenLoop()`` flies the plan the mission was given; ``OpenLoop(plan)`` flies ``plan`` instead.
    A one-interval plan (or :class:`~ocnet.Actions`) is called once, at ignition: the constant
    controller. A longer plan is called every gcd of its interval lengths, so each switch lands on a
    call.
    """

    def __init__(self, plan: Plan | None = None):
        self.plan = plan
        self.control_period_s: float | None = None

    def reset(self, scenario: Scenario, plan: ThrustPlan) -> None:
        p = (self.plan if self.plan is not None else plan).to_plan()
        dt = scenario.time_step_s
        lengths = [max(1, int(round(d / dt))) for d in p.durations_s[:-1]]
        self._dt = dt
        self._start_steps = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        self.control_period_s = _gcd_steps(lengths) * dt if lengths else None
        self._commands = [Command(p.directions(j), p.magnitudes_n(j)) for j in range(p.n_intervals)]

    def __call__(self, observation: Observation) -> Command:
        step = int(round(observation.time_s / self._dt))
        j = int(np.searchsorted(self._start_steps, step, side="right") - 1)
        return self._commands[j]
