"""What a controller sees: the :class:`Observation` of the state, and the :class:`Sensor` that makes it.

The mission builds the *true* observation from the full model's state at every control instant and
hands it to the sensor, whose output is all the controller ever sees. The default
:class:`PerfectSensor` passes the truth through unchanged (noise-free); a noisy or delayed sensor is
any object with the same two methods.

Everything is in the world frame and SI units; times are seconds since ignition.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np

from .scenario import Scenario


@dataclass(frozen=True)
class Observation:
    """The state as the controller sees it at one control instant."""

    time_s: float
    """Seconds since ignition."""
    target_position_m: np.ndarray
    """(3,) the target's centre."""
    target_velocity_m_s: np.ndarray
    """(3,)"""
    target_attitude: np.ndarray
    """(4,) unit quaternion (w, x, y, z), body -> world; the body y axis is the cylinder's axis."""
    target_rate_rad_s: np.ndarray
    """(3,) angular velocity, world frame."""
    mu_position_m: np.ndarray
    """(4, 3) each MU's centre."""
    mu_velocity_m_s: np.ndarray
    """(4, 3)"""
    mu_mass_kg: np.ndarray
    """(4,) each MU's current (wet) mass."""
    net_com_m: np.ndarray
    """(3,) centre of mass of the net nodes and MUs (what the closing distance is measured from)."""
    net_com_velocity_m_s: np.ndarray
    """(3,)"""
    net_mass_kg: float
    """Mass of the net nodes and MUs together (falls as the MUs burn)."""

    def with_changes(self, **fields) -> "Observation":
        return replace(self, **fields)


@runtime_checkable
class Sensor(Protocol):
    """Turns the true :class:`Observation` into the one the controller gets."""

    def reset(self, scenario: Scenario) -> None:
        """Called at ignition, before the first measurement of a mission."""

    def __call__(self, truth: Observation) -> Observation:
        """The measurement at this control instant."""


class PerfectSensor:
    """Noise-free, instantaneous sensing: the controller sees the truth."""

    def reset(self, scenario: Scenario) -> None:
        pass

    def __call__(self, truth: Observation) -> Observation:
        return truth

