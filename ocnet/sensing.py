"""What a controller sees: the :class:`Observation` of the state, and the :class:`Sensor` that makes it.

The mission builds the *true* observation from the full model's state at every control instant and
hands it to the sensor, whose output is all the controller ever sees. The default
:class:`PerfectSensor` passes the truth through unchanged (noise-free); :class:`NoisySensor` measures
as the scenario's ``[sensing]`` section says (:class:`~ocnet.scenario.SensingParams`: seeded Gaussian
noise, latency, refresh rate). A noisy sensor measures the MUs and the target only: the net's centre
of mass is not observable directly and comes back as NaN, so a controller must estimate it.

Everything is in the world frame and SI units; times are seconds since ignition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np

from .model.frames import quat_from_rotation_vector, quat_multiply
from .scenario import Scenario, SensingParams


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
    latency_s: float = 0.0
    """Age of the measurement: it describes the state ``latency_s`` before ``time_s``."""
    fresh: bool = True
    """False when the sensor had no new measurement since the last call (the last one is repeated)."""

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


class NoisySensor:
    """Measurements as ``params`` (default: the scenario's ``[sensing]``) say: each quantity with
    independent Gaussian noise, ``latency_s`` old, refreshed at ``rate_hz``.

    The noise comes from ``numpy.random.default_rng(seed)`` restarted at every :meth:`reset`, so the
    same mission with the same seed sees the same measurements. The latency and the refresh rate act
    on the control instants the mission calls at: a measurement is the truth of the newest earlier
    instant at least ``latency_s`` old (the oldest one at the start of the burn).

    Examples
    --------
    >>> from ocnet import Scenario
    >>> from ocnet.sensing import NoisySensor
    >>> sensor = NoisySensor(seed=[0, 7])
    >>> sensor.reset(Scenario())
    """

    def __init__(self, params: SensingParams | None = None, seed: int | list[int] | tuple[int, ...] = 0):
        self.params = params
        self.seed = seed

    def reset(self, scenario: Scenario) -> None:
        self._p = self.params if self.params is not None else scenario.sensing
        self._rng = np.random.default_rng(self.seed)
        self._history: list[Observation] = []
        self._last: Observation | None = None
        self._last_time = -math.inf

    def __call__(self, truth: Observation) -> Observation:
        p, eps = self._p, 1e-9
        self._history.append(truth)
        if self._last is not None and truth.time_s - self._last_time < 1.0 / p.rate_hz - eps:
            age = truth.time_s - self._last.time_s + self._last.latency_s
            return replace(self._last, time_s=truth.time_s, latency_s=age, fresh=False)
        old = [o for o in self._history if o.time_s <= truth.time_s - p.latency_s + eps]
        seen = old[-1] if old else self._history[0]
        del self._history[: max(0, len(old) - 1)]
        k, rng = p.noise_scale, self._rng

        def noisy(x: np.ndarray, sigma: float) -> np.ndarray:
            return x + rng.normal(0.0, k * sigma, np.shape(x)) if k * sigma > 0.0 else x.copy()

        turn = noisy(np.zeros(3), math.radians(p.target_attitude_sigma_deg))
        nan3 = np.full(3, np.nan)
        self._last = Observation(
            time_s=truth.time_s,
            target_position_m=noisy(seen.target_position_m, p.target_position_sigma_m),
            target_velocity_m_s=noisy(seen.target_velocity_m_s, p.target_velocity_sigma_m_s),
            target_attitude=quat_multiply(quat_from_rotation_vector(turn), seen.target_attitude),
            target_rate_rad_s=noisy(seen.target_rate_rad_s, math.radians(p.target_rate_sigma_deg_s)),
            mu_position_m=noisy(seen.mu_position_m, p.mu_position_sigma_m),
            mu_velocity_m_s=noisy(seen.mu_velocity_m_s, p.mu_velocity_sigma_m_s),
            mu_mass_kg=seen.mu_mass_kg.copy(),
            net_com_m=nan3, net_com_velocity_m_s=nan3.copy(), net_mass_kg=seen.net_mass_kg,
            latency_s=truth.time_s - seen.time_s,
        )
        self._last_time = truth.time_s
        return self._last
