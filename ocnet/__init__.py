"""ocnet: tether-net capture of space debris — a fast lumped-mass simulator of a thruster-steered net,
fuel-optimal planning of its corner thrusters, and learnt policies.

Public API::

    from ocnet import Scenario, Actions, ThrustPlan, Outcome, simulate, simulate_many
    from ocnet import Controller, Command, OpenLoop, Observation, Sensor, PerfectSensor, NoisySensor

The names load on first use, so ``import ocnet`` (and ``ocnet --help``) stays light: numba is loaded
with the simulator, and torch, Stable-Baselines3 or CasADi never here.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "Scenario": "ocnet.scenario",
    "Actions": "ocnet.actions",
    "ThrustPlan": "ocnet.actions",
    "Controller": "ocnet.controller",
    "Command": "ocnet.controller",
    "OpenLoop": "ocnet.controller",
    "Observation": "ocnet.sensing",
    "Sensor": "ocnet.sensing",
    "PerfectSensor": "ocnet.sensing",
    "NoisySensor": "ocnet.sensing",
    "SensingParams": "ocnet.scenario",
    "Outcome": "ocnet.outcome",
    "Trajectory": "ocnet.outcome",
    "simulate": "ocnet.sim.mission",
    "simulate_many": "ocnet.sim.batch",
    "DeploymentCache": "ocnet.sim.cache",
    "OcnetInputError": "ocnet.errors",
}
__all__ = [*_EXPORTS, "__version__"]

if TYPE_CHECKING:  # pragma: no cover
    from .actions import Actions, ThrustPlan
    from .controller import Command, Controller, OpenLoop
    from .errors import OcnetInputError
    from .outcome import Outcome, Trajectory
    from .scenario import Scenario
    from .scenario import SensingParams
    from .sensing import NoisySensor, Observation, PerfectSensor, Sensor
    from .sim.batch import simulate_many
    from .sim.cache import DeploymentCache
    from .sim.mission import simulate


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ocnet' has no attribute {name!r}")
