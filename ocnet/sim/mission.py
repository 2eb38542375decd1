"""A whole mission: deploy -> burn (through the control hook) -> close -> settle, with events,
recording and the outcome.

Phases (model §1):

1. **deploy** ``0 <= t < ignition_time_s``: MUs ejected, net opens, tether spools freely.
2. **burn** from ignition until the net's centre of mass comes within ``closing_distance_m`` of the
   target's (the paper's rule), or — on a miss — it has passed its closest approach to the target's
   (``closest_approach_margin_m`` above the minimum), or the miss cap ``closing_cap_s`` after ignition,
   or the controller ends it. At ignition the
   :class:`~ocnet.controller.Controller` is reset with the scenario and the plan; it is then called
   with the :class:`~ocnet.sensing.Sensor`'s observation every control period, and its command (each
   MU's thrust vector) is held until the next call, flown by the MUs' thrusters (``scenario.actuators``:
   at once, or through cold-gas valves and a finite slew rate; :mod:`.actuators`). MU mass falls as
   each MU burns.
3. **capture** for ``capture_duration_s``: thrusters off, winch locked, closing mechanism pulling and
   locking pairs. The settled CQI is the CQI at its end.

The kernels run in chunks that end at every recording sample and every control call, so Python runs
only there; chunking changes no result (see :mod:`ocnet.sim.integrators`).
"""

from __future__ import annotations

import math
import time
from typing import Callable, Generator

import numpy as np

from ..actions import Plan, ThrustPlan
from ..controller import Command, Controller, OpenLoop
from ..errors import ControllerError, OcnetInputError, check_range
from ..metrics import capture_quality, distance, enclosure, is_success, mean_over_mus, violations
from ..model import layout as L
from ..model.system import SystemModel, SystemState, build_model
from ..outcome import Event, Outcome, Trajectory
from ..scenario import Scenario
from ..sensing import Observation, PerfectSensor, Sensor
from .actuators import Actuators
from .cache import DeploymentCache
from .stepper import Stepper, ensure_compiled

def stepper(model: SystemModel, scenario: Scenario, state: SystemState | None = None) -> Stepper:
    """The stepper of ``model``'s integrator: ocnet's kernels, or the MuJoCo twin (imported only here)."""
    if model.integrator == "mujoco":
        from .mujoco import MujocoStepper

        return MujocoStepper(model, scenario, state)
    return Stepper(model, scenario, state)


def ignition_state(scenario: Scenario, m0_kg: float, cache: DeploymentCache | None = None):
    """(model, state) of the full model at ignition for MUs of mass ``m0_kg``: from ``cache`` (default:
    this process's cache in memory — the disk cache only where the caller asked for it) or flown and
    stored there. The deployment does not depend on the thrust, so the model is built with the
    reference thrust; only its constant arrays and the state matter."""
    from .cache import process_cache

    ensure_compiled()
    cache = cache if cache is not None else process_cache(None)

    model = build_model(scenario, m0_kg=m0_kg, thrust_n=scenario.thrusters.reference_thrust_n)
    state = cache.lookup(scenario, m0_kg, like=model.initial)
    if state is None:
        runner = stepper(model, scenario)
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
            r.thrust_dir * r.thrust_mag[:, None], s.mass[self.model.mu_index].copy(),
            s.pos[self.model.chaser_index + 1:].astype(np.float32), int(s.scalars[L.S_TETHER_N]),
        ))

    def finish(self, scenario: Scenario, events: list[Event]) -> Trajectory:
        rows = self.rows
        t = np.array([row[0] for row in rows])
        cqi = np.empty(len(t))
        dist = np.empty(len(t))
        references = scenario.cqi_references  # once, not per recorded sample
        for k, row in enumerate(rows):
            pts = np.concatenate([row[1], row[2]]).astype(float)
            if np.all(np.isfinite(pts)):
                q = capture_quality(pts, row[6], row[4], references)

                cqi[k], dist[k] = q.value, q.com_distance_m
            else:
                cqi[k] = dist[k] = np.nan

        def col(i: int) -> np.ndarray:
            return np.stack([row[i] for row in rows])

        return Trajectory(
            interval_s=self.interval_s, time_s=t, net_pos=col(1), mu_pos=col(2), chaser_pos=col(3),
            target_pos=col(4), target_quat=col(5), cqi=cqi, com_distance_m=dist, pair_distance_m=col(7),
            pair_locked=col(8), mu_thrust_n=col(9), mu_mass_kg=col(10),
            nodes_per_side=scenario.nodes_per_side, events=events,
            **({"tether_pos": col(11), "tether_paid_out": np.array([row[12] for row in rows])}
               if self.model.n_bodies > self.model.chaser_index + 1 else {}),
        )


def simulate(
    scenario: Scenario,
    plan: Plan,
    *,
    controller: Controller | None = None,
    sensor: Sensor | None = None,
    record: bool = False,
    record_interval_s: float | None = None,
    progress: Callable[[float, float], None] | None = None,
    deployment_cache: "DeploymentCache | None" = None,
) -> Outcome:
    """Fly one mission on the full model and return its :class:`~ocnet.Outcome`.

    Parameters
    ----------
    scenario
        The physical scenario (e.g. :class:`~ocnet.Scenario` ``()``, the paper's).
    plan
        The decision: :class:`~ocnet.Actions` (constant angles, m₀, F) or a :class:`~ocnet.ThrustPlan`.
        Its m₀ and F are the MUs' initial mass and thrust limit whatever the controller does.
    controller
        Who steers the burn (default :class:`~ocnet.controller.OpenLoop`: the plan as it is).
    sensor
        What the controller sees (default :class:`~ocnet.sensing.PerfectSensor`: the truth).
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
    >>> out = simulate(Scenario(), Actions(psi_deg=(60, 80, -80, -60), theta_deg=45))  # doctest: +SKIP
    >>> out.success  # doctest: +SKIP
    True
    """
    ensure_compiled()
    t_wall = time.perf_counter()
    controller = controller or OpenLoop()
    flight = mission_flight(scenario, plan, controller=controller, sensor=sensor, record=record,
                            record_interval_s=record_interval_s, progress=progress, deployment_cache=deployment_cache)
    control_time_s = 0.0
    try:
        kind, observation = next(flight)
        while True:
            call = controller if kind == "burn" else controller.assist
            t0 = time.perf_counter()
            command = call(observation)
            control_time_s += time.perf_counter() - t0
            kind, observation = flight.send(command)
    except StopIteration as stop:
        outcome = stop.value
    outcome.controller_time_s = control_time_s
    outcome.wall_time_s = time.perf_counter() - t_wall
    return outcome


def mission_flight(
    scenario: Scenario,
    plan: Plan,
    *,
    controller: Controller,
    sensor: Sensor | None = None,
    record: bool = False,
    record_interval_s: float | None = None,
    progress: Callable[[float, float], None] | None = None,
    deployment_cache: "DeploymentCache | None" = None,
) -> Generator[tuple[str, Observation], Command, Outcome]:
    """The mission :func:`simulate` flies, as a generator driven from outside: it yields ``(kind,
    observation)`` at every call of the control hook (``kind`` ``"burn"``, or ``"assist"`` for
    ``controller.assist`` during the closing), takes the :class:`~ocnet.controller.Command` back by
    ``send`` and returns the :class:`~ocnet.Outcome` (``StopIteration.value``). ``controller`` is still
    reset at ignition and asked for its ``control_period_s`` and ``closing_assist_s``; only its calls
    are the driver's. A learning environment steps a mission this way; :func:`simulate` drives the same
    generator with the controller itself, so both fly the same mission to the bit.
    The outcome's ``wall_time_s`` and ``controller_time_s`` are the driver's to fill (0 here)."""
    if not isinstance(scenario, Scenario):
        raise OcnetInputError("scenario", f"must be a Scenario, got {type(scenario).__name__}")
    plan.check_for(scenario.mu.dry_mass_kg)
    model = build_model(scenario, m0_kg=plan.m0_kg, thrust_n=plan.thrust_n)
    ensure_compiled()
    ignition = None if deployment_cache is None else deployment_cache.lookup(scenario, plan.m0_kg, like=model.initial)
    mission = _Mission(stepper(model, scenario, ignition), scenario, plan, controller, sensor or PerfectSensor(),
                       record, record_interval_s, progress)
    return mission.fly(deployed=ignition is not None, cache=deployment_cache)


class _Mission:
    """One flight through the phases; ``fly`` is its generator (:func:`mission_flight`)."""

    def __init__(self, runner: Stepper, scenario: Scenario, plan: Plan, controller: Controller, sensor: Sensor,
                 record: bool, record_interval_s: float | None, progress):
        self.runner, self.scenario, self.plan = runner, scenario, plan
        self.controller, self.sensor, self.progress = controller, sensor, progress
        dt = runner.model.dt
        th, mis = scenario.thrusters, scenario.mission
        interval = record_interval_s if record_interval_s is not None else mis.record_interval_s
        self.chunk = max(1, int(round(interval / dt)))
        self.ign_steps = int(round(th.ignition_time_s / dt))
        self.cap_steps = int(round(th.closing_cap_s / dt))
        self.capture_steps = int(round(mis.capture_duration_s / dt))
        self.max_time = (self.ign_steps + self.cap_steps + self.capture_steps) * dt
        self.recorder = _Recorder(runner.model, self.chunk * dt) if record else None
        self.events: list[Event] = []
        self.min_dist = math.inf
        self.calls = 0
        self.actuators = Actuators(scenario.actuators, dt, plan.thrust_n)

    def run_phase(self, n_steps: int, **flags) -> int:
        """Run ``n_steps`` in recording-aligned chunks; return the kernel status that ended it."""
        runner, chunk = self.runner, self.chunk
        end = runner.step + n_steps
        status = L.RUNNING
        while runner.step < end:
            n = min(chunk - (runner.step % chunk), end - runner.step)
            status, _ = runner.advance(n, **flags)
            if runner.step % chunk == 0 and status != L.DIVERGED:
                self.min_dist = min(self.min_dist, distance(runner.net_com(), runner.s.target_pos))
                if self.recorder is not None:
                    self.recorder.sample(runner)
            if self.progress is not None:
                self.progress(runner.time_s, self.max_time)
            if status != L.RUNNING:
                break
        return status

    def fly_command(self, cmd: Command, n_steps: int, **flags) -> int:
        """Hold ``cmd`` for ``n_steps`` through the MUs' thrusters (:mod:`.actuators`); return the kernel
        status that ended it."""
        status = L.RUNNING
        for k, thrust in self.actuators.segments(cmd, n_steps):
            self.runner.command(thrust)
            status = self.run_phase(k, **flags)
            if status != L.RUNNING:
                break
        return status

    def control_steps(self) -> int:
        """The controller's period in whole steps (the whole burn when it is called only once)."""
        period = self.controller.control_period_s
        if period is None:
            return self.cap_steps
        dt = self.runner.model.dt
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0.0):
            raise OcnetInputError("controller.control_period_s", f"{period!r} must be a positive number of seconds")
        steps = int(round(period / dt))
        if steps < 1:
            raise OcnetInputError("controller.control_period_s",
                                  f"{period:g} s is shorter than the integrator step ({dt:g} s); "
                                  f"allowed control rates up to {1.0 / dt:g} Hz")
        return steps

    def decide(self, ignition_step: int, kind: str = "burn") -> Generator[tuple[str, Observation], Command, Command]:
        """One call of the control hook: measure, yield ``(kind, observation)`` to the driver, check the
        command it sends back."""
        cmd = yield kind, self.sensor(self.runner.observe(ignition_step))
        self.calls += 1
        if not isinstance(cmd, Command):
            raise ControllerError(f"{type(self.controller).__name__} returned {type(cmd).__name__}, not a Command")
        return cmd.checked(self.plan.thrust_n)

    def burn(self, ignition_step: int) -> Generator[tuple[str, Observation], Command, tuple[int, str | None]]:
        """The burn through the control hook from ``ignition_step`` (now); returns (kernel status, what
        ended the burn)."""
        runner = self.runner
        plan: ThrustPlan = self.plan.to_plan()
        self.controller.reset(self.scenario, plan)
        self.sensor.reset(self.scenario)
        self.actuators.reset(plan.directions(0))
        period = self.control_steps()
        end = ignition_step + self.cap_steps
        runner.s.scalars[L.S_MIN_DIST] = math.inf
        status, burn_end = L.RUNNING, None
        while True:
            cmd = yield from self.decide(ignition_step)
            if cmd.end_burn:
                burn_end = "controller"
                break
            status = self.fly_command(cmd, min(period, end - runner.step), burning=True, closing=False,
                                      tether_locked=False, stop=True)
            if status == L.DIVERGED:
                break
            if status == L.CLOSING_DISTANCE_REACHED:
                burn_end = "closing_distance"
                break
            if status == L.CLOSEST_APPROACH_PASSED:
                burn_end = "closest_approach"
                break
            if runner.step >= end:
                burn_end = "closing_cap"
                break
        runner.command(Command.coast())
        return status, burn_end

    def assist_steps(self) -> int:
        """Steps of the capture phase in which the controller may help close the mouth (its optional
        ``closing_assist_s``; 0 for a controller without it)."""
        assist = check_range("controller.closing_assist_s", getattr(self.controller, "closing_assist_s", 0.0) or 0.0,
                             0.0, self.scenario.mission.capture_duration_s, unit="s")
        return int(round(assist / self.runner.model.dt))

    def assist(self, n_steps: int, ignition_step: int) -> Generator[tuple[str, Observation], Command, int]:
        """The first ``n_steps`` of the capture phase with the MUs thrusting as ``controller.assist`` says
        (called every control period, fuel counted as in the burn); returns the kernel status."""
        runner = self.runner
        end = runner.step + n_steps
        period = self.control_steps()
        status = L.RUNNING
        while runner.step < end:
            cmd = yield from self.decide(ignition_step, "assist")
            status = self.fly_command(cmd, min(period, end - runner.step), burning=True, closing=True,
                                      tether_locked=True, stop=False)
            if status == L.DIVERGED:
                break
        runner.command(Command.coast())
        return status

    def fly(self, deployed: bool, cache: DeploymentCache | None) -> Generator[tuple[str, Observation], Command, Outcome]:
        runner, scenario, plan, events, recorder = self.runner, self.scenario, self.plan, self.events, self.recorder
        dt = runner.model.dt
        if recorder is not None:
            recorder.sample(runner)
        status = L.RUNNING
        if not deployed:
            status = self.run_phase(self.ign_steps, burning=False, closing=False, tether_locked=False, stop=False)
            if cache is not None and status == L.RUNNING:
                cache.store(scenario, plan.m0_kg, runner.s)
        closing_time = com_offset = mu_offset = burn_end = None
        payout_at_closing = math.nan
        ignition_step = runner.step
        if status != L.DIVERGED:
            events.append(Event(runner.time_s, "ignition"))
            status, burn_end = yield from self.burn(ignition_step)
        if status != L.DIVERGED:
            closing_time = runner.time_s
            tp = runner.s.target_pos
            com_offset = (runner.net_com() - tp).tolist()
            payout_at_closing = float(runner.s.scalars[L.S_PAYOUT])
            mu_offset = (runner.s.pos[runner.model.mu_index] - tp).tolist()
            events.append(Event(closing_time, {"controller": "burn_ended"}.get(burn_end, burn_end)))
            events.append(Event(closing_time, "thrust_off"))
            if recorder is not None and runner.step % self.chunk != 0:
                recorder.sample(runner)  # the closing instant itself
            closed = burn_end in ("closing_distance", "controller")  # not a miss past its closest approach
            assisted = min(self.assist_steps(), self.capture_steps) if closed else 0
            if assisted:
                status = yield from self.assist(assisted, ignition_step)
                events.append(Event(runner.time_s, "assist_end"))
            if status != L.DIVERGED:
                status = self.run_phase(self.capture_steps - assisted, burning=False, closing=True,
                                        tether_locked=True, stop=False)
        diverged = status == L.DIVERGED
        s = runner.s
        for q in np.flatnonzero(s.locked):
            events.append(Event(float(s.lock_step[q]) * dt, "lock", int(q)))
        events.sort(key=lambda e: e.time_s)
        events.append(Event(runner.time_s, "diverged" if diverged else "end"))

        p = runner.model.params
        rate = float(p[L.P_PROP_RATE])
        fuel_by_mu = [rate * float(s.scalars[L.S_MU_BURN + k]) for k in range(4)]
        fuel = mean_over_mus(fuel_by_mu)
        m_final = plan.m0_kg - max(fuel_by_mu)
        n_locked = int(s.locked.sum())
        if diverged or not np.all(np.isfinite(runner.net_points())):
            diverged = True
            cqi_val, vol, area, dist = float("inf"), float("nan"), float("nan"), float("nan")
            enclosed = 0.0
        else:
            if recorder is not None and runner.step % self.chunk != 0:
                recorder.sample(runner)
            q = capture_quality(runner.net_points(), runner.net_com(), s.target_pos, scenario.cqi_references)
            cqi_val, vol, area, dist = q.value, q.hull_volume_m3, q.hull_area_m2, q.com_distance_m
            tgt = scenario.target
            enclosed = enclosure(runner.net_points(), s.target_pos, s.target_quat, 0.5 * tgt.diameter_m, tgt.length_m)
            self.min_dist = min(self.min_dist, dist)
        success = is_success(cqi_val, n_locked, m_final, scenario, diverged)
        failure = "diverged" if diverged else (None if success else "; ".join(violations(cqi_val, n_locked, m_final, scenario)))
        return Outcome(
            cqi_settled=cqi_val,
            locked_pairs=n_locked,
            fuel_per_mu_kg=fuel,
            final_mu_mass_kg=m_final,
            burn_time_s=float(s.scalars[L.S_BURN]),
            sim_time_s=runner.time_s,
            closing_triggered=burn_end == "closing_distance",
            closing_time_s=closing_time,
            success=success,
            diverged=diverged,
            failure=failure,
            wall_time_s=0.0,
            hull_volume_m3=vol,
            hull_area_m2=area,
            com_distance_m=dist,
            min_com_distance_m=float(self.min_dist),
            tether_payout_m=float(s.scalars[L.S_PAYOUT]),
            max_penetration_m=float(s.scalars[L.S_MAX_PEN]),
            lock_times_s=[float(s.lock_step[q]) * dt if s.locked[q] else None for q in range(12)],
            deployment_cached=deployed,
            integrator=runner.model.integrator,
            time_step_s=dt,
            com_offset_at_closing_m=com_offset,
            mu_offset_at_closing_m=mu_offset,
            fuel_by_mu_kg=fuel_by_mu,
            fuel_per_mu_max_kg=max(fuel_by_mu),
            enclosed_fraction=enclosed,
            brake_work_j=float(s.scalars[L.S_BRAKE_WORK]),
            brake_payout_m=(float(s.scalars[L.S_PAYOUT]) - payout_at_closing
                            if math.isfinite(p[L.P_BRAKE_TENSION]) and closing_time is not None else 0.0),
            burn_end=burn_end,
            controller=type(self.controller).__name__,
            controller_calls=self.calls,
            controller_time_s=0.0,
            trajectory=recorder.finish(scenario, events) if recorder is not None else None,
        )
