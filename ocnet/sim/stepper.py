"""A mission's state advanced through an integrator's kernel ``n`` steps at a time: the low-level access
that :func:`~ocnet.sim.mission.simulate`, the probes, the MuJoCo twin and tests build on, and the
kernels' compile-once per process."""

from __future__ import annotations

import time

import numpy as np

from ..actions import Plan
from ..controller import Command
from ..linalg import matvec
from ..model import layout as L
from ..model.frames import quat_matrix
from ..model.system import SystemModel, SystemState, build_model
from ..scenario import Scenario
from ..sensing import Observation
from .integrators import INTEGRATORS

_COMPILE_TIME_S: float | None = None


def ensure_compiled() -> float:
    """Compile (or load from numba's cache) the kernels once per process; return the time it took."""
    global _COMPILE_TIME_S
    if _COMPILE_TIME_S is None:
        t0 = time.perf_counter()
        for integrator in INTEGRATORS:
            small = Scenario().with_changes(net={"side_length_m": 4.0, "stowed_side_length_m": 0.4},
                                            mission={"integrator": integrator})
            runner = Stepper(build_model(small, m0_kg=2.5, thrust_n=8.9), small)
            runner.command(Command(np.tile([0.0, 0.0, -1.0], (4, 1)), np.full(4, 8.9)))
            runner.advance(2, burning=True, closing=True, tether_locked=True, stop=True)
        _COMPILE_TIME_S = time.perf_counter() - t0
    return _COMPILE_TIME_S


class Stepper:
    """Low-level access: one mission's state and controls, advanced through the kernel ``n`` steps at
    a time. :func:`simulate` is built on it; tests and tools use it to run phases by hand."""

    def __init__(self, model: SystemModel, scenario: Scenario, state: SystemState | None = None):
        self.model = model
        self.scenario = scenario
        self.s = (state or model.initial).copy()
        self.force = np.zeros_like(self.s.pos)
        self.thrust_dir = np.zeros((4, 3))
        self.thrust_mag = np.zeros(4)

    @classmethod
    def holding(cls, scenario: Scenario, plan: Plan, state: SystemState | None = None) -> "Stepper":
        """A stepper for ``plan``'s MUs (m₀, F) holding its first thrust command, for phases run by hand."""
        p = plan.to_plan()
        runner = cls(build_model(scenario, m0_kg=p.m0_kg, thrust_n=p.thrust_n), scenario, state)
        runner.command(Command(p.directions(0), p.magnitudes_n(0)))
        return runner

    @property
    def step(self) -> int:
        return int(self.s.scalars[L.S_STEP])

    @property
    def time_s(self) -> float:
        return self.step * self.model.dt

    def command(self, cmd: Command) -> None:
        """Hold ``cmd`` (each MU's unit thrust direction and magnitude) from now on."""
        self.thrust_dir[:] = cmd.direction
        self.thrust_mag[:] = cmd.magnitude_n

    def advance(self, n_steps: int, *, burning: bool, closing: bool, tether_locked: bool, stop: bool) -> tuple[int, int]:
        m, s = self.model, self.s
        return INTEGRATORS[m.integrator](
            s.pos, s.vel, s.mass, m.radius, self.force,
            m.thread_i, m.thread_j, m.thread_l0, m.thread_k, m.thread_c,
            m.ring, s.locked, s.lock_len, s.lock_k, s.lock_c, s.lock_step,
            s.target_pos, s.target_vel, s.target_quat, s.target_omega, m.target_inertia,
            self.thrust_dir, self.thrust_mag, s.scalars, m.params,
            n_steps, burning, closing, tether_locked, stop,
        )

    def net_points(self) -> np.ndarray:
        """Positions of the net nodes and MUs (the CQI's point cloud)."""
        return self.s.pos[: self.model.n_net + 4]

    def pair_distances(self) -> np.ndarray:
        """Distance of each of the 12 closing pairs (ring order), m."""
        ring = self.model.ring
        p = self.s.pos
        return np.linalg.norm(p[np.roll(ring, -1)] - p[ring], axis=1)

    def net_com(self) -> np.ndarray:
        n = self.model.n_net + 4
        w = self.s.mass[:n]
        return (w[:, None] * self.s.pos[:n]).sum(axis=0) / w.sum()

    def observe(self, since_step: int = 0) -> Observation:
        """The true state as an :class:`~ocnet.sensing.Observation`, time counted from ``since_step``."""
        s, m = self.s, self.model
        n = m.n_net + 4
        w = s.mass[:n]
        mu = m.mu_index
        return Observation(
            time_s=(self.step - since_step) * m.dt,
            target_position_m=s.target_pos.copy(), target_velocity_m_s=s.target_vel.copy(),
            target_attitude=s.target_quat.copy(), target_rate_rad_s=matvec(quat_matrix(s.target_quat), s.target_omega),
            mu_position_m=s.pos[mu].copy(), mu_velocity_m_s=s.vel[mu].copy(), mu_mass_kg=s.mass[mu].copy(),
            net_com_m=self.net_com(),
            net_com_velocity_m_s=(w[:, None] * s.vel[:n]).sum(axis=0) / w.sum(),
            net_mass_kg=float(w.sum()),
        )
