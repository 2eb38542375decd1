"""A whole mission: deploy -> burn -> close -> settle, with events, recording and the outcome.

Phases (SPEC §1):

1. **deploy** ``0 <= t < ignition_time_s``: MUs ejected, net opens, tether spools freely.
2. **burn** from ignition until the net's centre of mass comes within ``closing_distance_m`` of the
   target's, or until the miss cap ``closing_cap_s`` after ignition. MU mass falls as propellant burns.
3. **capture** for ``capture_duration_s``: thrusters off, winch locked, closing mechanism pulling and
   locking pairs. The settled CQI is the CQI at its end.

The kernels run in chunks of one recording interval, so Python only runs once per sample.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ..actions import Actions
from ..metrics import capture_quality, is_success
from ..model.system import SystemModel, SystemState, build_model
from ..outcome import Event, Outcome, Trajectory
from ..scenario import Scenario
from . import kernels as K
from .cache import DeploymentCache
from .xpbd import advance_fast

_KERNELS = {"reference": K.advance, "fast": advance_fast}

_COMPILE_TIME_S: float | None = None


def ensure_compiled() -> float:
    """Compile (or load from numba's cache) the kernels once per process; return the time it took."""
    global _COMPILE_TIME_S
    if _COMPILE_TIME_S is None:
        t0 = time.perf_counter()
        for integrator in _KERNELS:
            small = Scenario().with_changes(net={"side_length_m": 4.0, "stowed_side_length_m": 0.4},
                                            mission={"integrator": integrator})
            model = build_model(small, Actions(psi_deg=(45, 135, 225, 315), theta_deg=45))
            Stepper(model, small).advance(2, burning=True, closing=True, tether_locked=True, stop=True)
        _COMPILE_TIME_S = time.perf_counter() - t0
    return _COMPILE_TIME_S


class Stepper:
    """Low-level access: one mission's state, advanced through the kernel ``n`` steps at a time.

    :func:`simulate` is built on it; tests and tools use it to run phases by hand.
    """

    def __init__(self, model: SystemModel, scenario: Scenario, state: SystemState | None = None):
        self.model = model
        self.scenario = scenario
        self.s = (state or model.initial).copy()
        self.force = np.zeros_like(self.s.pos)

    @property
    def step(self) -> int:
        return int(self.s.scalars[K.S_STEP])

    @property
    def time_s(self) -> float:
        return self.step * self.model.dt

    def advance(self, n_steps: int, *, burning: bool, closing: bool, tether_locked: bool, stop: bool) -> tuple[int, int]:
        m, s = self.model, self.s
        return _KERNELS[m.integrator](
            s.pos, s.vel, s.mass, m.radius, self.force,
            m.thread_i, m.thread_j, m.thread_l0, m.thread_k, m.thread_c,
            m.ring, s.locked, s.lock_len, s.lock_k, s.lock_c, s.lock_step,
            s.target_pos, s.target_vel, s.target_quat, s.target_omega, m.target_inertia,
            m.thrust_dir, s.scalars, m.params,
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


def ignition_state(scenario: Scenario, m0_kg: float, cache: DeploymentCache | None = None):
    """(model, state) of the full model at ignition for MUs of mass ``m0_kg``: from ``cache`` (default:
    this process's disk cache) or flown and stored there. The deployment does not depend on the thrust,
    so the model is built with placeholder angles; only its constant arrays and the state matter."""
    from .cache import default_cache_dir, process_cache

    ensure_compiled()
    cache = cache if cache is not None else process_cache(default_cache_dir())
    model = build_model(scenario, Actions(psi_deg=(45.0, 135.0, -135.0, -45.0), theta_deg=45.0, m0_kg=m0_kg))
    state = cache.lookup(scenario, m0_kg)
    if state is None:
        runner = Stepper(model, scenario)
        runner.advance(int(round(scenario.thrusters.ignition_time_s / model.dt)),
                       burning=False, closing=False, tether_locked=False, stop=False)
        state = runner.s
        cache.store(scenario, m0_kg, state)
    return model, state


class _Recorder:
    def __init__(self, model: SystemModel, interval_s: float):
        self.model = model
        self.interval_s = interval_s
        self.rows: list[tuple] = []

    def sample(self, r: Stepper) -> None:
        n = self.model.n_net
        s = r.s
        self.rows.append((
            r.time_s, s.pos[:n].astype(np.float32), s.pos[n:n + 4].astype(np.float32),
            s.pos[self.model.chaser_index].copy(), s.target_pos.copy(), s.target_quat.copy(),
            r.net_com(), r.pair_distances(), s.locked.astype(bool),
        ))

    def finish(self, scenario: Scenario, events: list[Event]) -> Trajectory:
        t = np.array([row[0] for row in self.rows])
        net = np.stack([row[1] for row in self.rows])
        mus = np.stack([row[2] for row in self.rows])
        cqi = np.empty(len(t))
        dist = np.empty(len(t))
        for k, row in enumerate(self.rows):
            pts = np.concatenate([row[1], row[2]]).astype(float)
            if np.all(np.isfinite(pts)):
                q = capture_quality(pts, row[6], row[4], scenario.capture_quality)
                cqi[k], dist[k] = q.value, q.com_distance_m
            else:
                cqi[k] = dist[k] = np.nan
        return Trajectory(
            interval_s=self.interval_s, time_s=t, net_pos=net, mu_pos=mus,
            chaser_pos=np.stack([row[3] for row in self.rows]), target_pos=np.stack([row[4] for row in self.rows]),
            target_quat=np.stack([row[5] for row in self.rows]), cqi=cqi, com_distance_m=dist,
            pair_distance_m=np.stack([row[7] for row in self.rows]),
            pair_locked=np.stack([row[8] for row in self.rows]),
            nodes_per_side=scenario.nodes_per_side, events=events,
        )


def simulate(
    scenario: Scenario | None = None,
    actions: Actions | None = None,
    *,
    record: bool = False,
    record_interval_s: float | None = None,
    progress: Callable[[float, float], None] | None = None,
    deployment_cache: "DeploymentCache | None" = None,
) -> Outcome:
    """Fly one mission on the full model and return its :class:`~ocnet.Outcome`.

    Parameters
    ----------
    scenario
        The physical scenario (default: :class:`~ocnet.Scenario` ``()``, the paper's).
    actions
        Thrust angles, m₀ and F (default: ocnet's known-good capture of the default scenario).
    record
        Keep a :class:`~ocnet.outcome.Trajectory` sampled every ``record_interval_s``.
    record_interval_s
        Sampling interval (default ``scenario.mission.record_interval_s``); rounded to whole steps.
    progress
        Called as ``progress(sim_time_s, max_sim_time_s)`` after every chunk.
    deployment_cache
        Reuse (or fill) a :class:`~ocnet.sim.cache.DeploymentCache` of states at ignition, so only the
        approach and capture are flown. A recorded trajectory then starts at ignition.

    Examples
    --------
    >>> from ocnet import Scenario, Actions, simulate
    >>> out = simulate(Scenario(), Actions(psi_deg=(24, 40, -40, -24), theta_deg=42))  # doctest: +SKIP
    >>> out.success  # doctest: +SKIP
    True
    """
    scenario = scenario or Scenario()
    if actions is None:
        from ..problems import known_good_actions

        actions = known_good_actions()
    model = build_model(scenario, actions)
    ensure_compiled()
    t_wall = time.perf_counter()
    ignition = deployment_cache.lookup(scenario, actions.m0_kg) if deployment_cache is not None else None
    runner = Stepper(model, scenario, ignition)
    outcome = _fly(runner, scenario, actions, record, record_interval_s, progress,
                   deployed=ignition is not None, cache=deployment_cache)
    outcome.wall_time_s = time.perf_counter() - t_wall
    return outcome


def _fly(runner: Stepper, scenario: Scenario, actions: Actions, record: bool,
         record_interval_s: float | None, progress, deployed: bool = False, cache=None) -> Outcome:
    dt = runner.model.dt
    th, mis = scenario.thrusters, scenario.mission
    interval = record_interval_s if record_interval_s is not None else mis.record_interval_s
    chunk = max(1, int(round(interval / dt)))
    ign_steps = int(round(th.ignition_time_s / dt))
    cap_steps = int(round(th.closing_cap_s / dt))
    capture_steps = int(round(mis.capture_duration_s / dt))
    max_time = (ign_steps + cap_steps + capture_steps) * dt
    recorder = _Recorder(runner.model, chunk * dt) if record else None
    events: list[Event] = []
    min_dist = [np.inf]

    def run_phase(n_steps: int, **flags) -> int:
        """Run ``n_steps`` in recording-aligned chunks; return the kernel status that ended it."""
        end = runner.step + n_steps
        status = K.RUNNING
        while runner.step < end:
            to_boundary = chunk - (runner.step % chunk)
            n = min(to_boundary, end - runner.step)
            status, _ = runner.advance(n, **flags)
            on_sample = runner.step % chunk == 0
            if on_sample and status != K.DIVERGED:
                min_dist[0] = min(min_dist[0], float(np.linalg.norm(runner.net_com() - runner.s.target_pos)))
                if recorder is not None:
                    recorder.sample(runner)
            if progress is not None:
                progress(runner.time_s, max_time)
            if status != K.RUNNING:
                break
        return status

    if recorder is not None:
        recorder.sample(runner)
    if deployed:
        status = K.RUNNING
    else:
        status = run_phase(ign_steps, burning=False, closing=False, tether_locked=False, stop=False)
        if cache is not None and status == K.RUNNING:
            cache.store(scenario, actions.m0_kg, runner.s)
    closing_triggered = False
    closing_time = None
    com_offset = mu_offset = None
    if status != K.DIVERGED:
        events.append(Event(runner.time_s, "ignition"))
        status = run_phase(cap_steps, burning=True, closing=False, tether_locked=False, stop=True)
    if status != K.DIVERGED:
        closing_triggered = status == K.CLOSING_DISTANCE_REACHED
        closing_time = runner.time_s
        tp = runner.s.target_pos
        com_offset = (runner.net_com() - tp).tolist()
        mu_offset = (runner.s.pos[runner.model.mu_index] - tp).tolist()
        events.append(Event(closing_time, "closing_distance" if closing_triggered else "closing_cap"))
        events.append(Event(closing_time, "thrust_off"))
        if recorder is not None and runner.step % chunk != 0:
            recorder.sample(runner)  # the closing instant itself
        status = run_phase(capture_steps, burning=False, closing=True, tether_locked=True, stop=False)
    diverged = status == K.DIVERGED
    s = runner.s
    for q in np.flatnonzero(s.locked):
        events.append(Event(float(s.lock_step[q]) * dt, "lock", int(q)))
    events.sort(key=lambda e: e.time_s)
    events.append(Event(runner.time_s, "diverged" if diverged else "end"))

    burn = float(s.scalars[K.S_BURN])
    rate = actions.propellant_rate_kg_s(th.reference_thrust_n, th.reference_propellant_rate_kg_s)
    fuel = rate * burn
    m_final = actions.m0_kg - fuel
    n_locked = int(s.locked.sum())
    if diverged or not np.all(np.isfinite(runner.net_points())):
        diverged = True
        cqi_val, vol, area, dist = float("inf"), float("nan"), float("nan"), float("nan")
    else:
        if recorder is not None and runner.step % chunk != 0:
            recorder.sample(runner)
        q = capture_quality(runner.net_points(), runner.net_com(), s.target_pos, scenario.capture_quality)
        cqi_val, vol, area, dist = q.value, q.hull_volume_m3, q.hull_area_m2, q.com_distance_m
        min_dist[0] = min(min_dist[0], dist)
    cq = scenario.capture_quality
    success = is_success(cqi_val, n_locked, m_final, scenario.mu.dry_mass_kg, cq, diverged)
    failure = None
    if diverged:
        failure = "diverged"
    elif not success:
        reasons = []
        if not cqi_val <= cq.max_settled_cqi:
            reasons.append(f"settled CQI {cqi_val:.2f} > {cq.max_settled_cqi:g}")
        if n_locked < cq.min_locked_pairs:
            reasons.append(f"N_L {n_locked} < {cq.min_locked_pairs}")
        if m_final < scenario.mu.dry_mass_kg:
            reasons.append(f"final MU mass {m_final:.3f} kg < dry mass {scenario.mu.dry_mass_kg:g} kg")
        failure = "; ".join(reasons)
    lock_times = [float(s.lock_step[q]) * dt if s.locked[q] else None for q in range(12)]
    return Outcome(
        cqi_settled=cqi_val,
        locked_pairs=n_locked,
        fuel_per_mu_kg=fuel,
        final_mu_mass_kg=m_final,
        burn_time_s=burn,
        sim_time_s=runner.time_s,
        closing_triggered=closing_triggered,
        closing_time_s=closing_time,
        success=success,
        diverged=diverged,
        failure=failure,
        wall_time_s=0.0,
        hull_volume_m3=vol,
        hull_area_m2=area,
        com_distance_m=dist,
        min_com_distance_m=float(min_dist[0]),
        tether_payout_m=float(s.scalars[K.S_PAYOUT]),
        max_penetration_m=float(s.scalars[K.S_MAX_PEN]),
        lock_times_s=lock_times,
        deployment_cached=deployed,
        integrator=runner.model.integrator,
        time_step_s=runner.model.dt,
        com_offset_at_closing_m=com_offset,
        mu_offset_at_closing_m=mu_offset,
        trajectory=recorder.finish(scenario, events) if recorder is not None else None,
    )
