"""Closed-loop campaigns: one nominal plan flown by several controllers against the same targets, with
the same sensor noise, written to disk as each mission finishes and resumable after a kill.

* :func:`closed_loop_campaign` — held-out targets of a :class:`~ocnet.problems.targets.TargetDistribution`
  (``ocnet evaluate --controller …``).
* :func:`tumbling_study` — a map over tumbling axis × rate (``ocnet study tumbling``): each cell's
  targets are held-out Z draws (the paper's noise) spinning about that axis at that rate.
* :func:`sensing_study` — success against the sensing noise level (``ocnet study sensing``): the same
  held-out targets at each multiple of the default noise.

Every controller is designed once, before the first mission, from the base scenario and the nominal
plan (:func:`ocnet.solvers.control.design_controller`: the nominal target only). Mission ``i`` of a
campaign with seed ``S`` senses with ``NoisySensor(seed=[S, cell, i])`` whatever the controller, so
controllers are compared on identical measurements' noise.

A campaign may take a :class:`Planner` (a learnt policy) instead of one plan: for each mission the
planner chooses the plan from the target as measured at launch (:func:`measured_at_launch`, its noise
from ``[S, cell, i, 1]``), and each controller is designed for that plan against that measured target,
so the controller tracks the planner's decision. A design that finds no path is that controller's
miss on that target, recorded with the reason. Records land in ``evaluations.jsonl``
(one line per controller and mission); ``summary.json`` holds, per controller (and cell), the
success rate, the mean and largest fuel per MU, the lightest final MU and the controller's time per
call.

Examples
--------
>>> from ocnet.problems import guidance_nominal_plan
>>> from ocnet.solvers.closed_loop import closed_loop_campaign
>>> res = closed_loop_campaign(guidance_nominal_plan(), ["open-loop", "lqr"], samples=50, seed=0,
...                            out_dir="runs/cl")  # doctest: +SKIP
>>> res["controllers"]["lqr"]["success_rate"]  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from ocnet.actions import Actions, Plan, ThrustPlan
from ocnet.errors import OcnetInputError, check_range
from ocnet.problems.targets import HELD_OUT, NAMES, SPIN_LIMIT_RAD_S, TargetDistribution, scenario_for
from ocnet.records import ANY_OBJECT, COUNT, NUMBER, NUMBER_MAP, NUMBERS, STRING
from ocnet.runs import RunDir
from ocnet.scenario import Scenario, SensingParams
from ocnet.sensing import NoisySensor, PerfectSensor
from ocnet.sim.batch import mission_record
from ocnet.solvers.control import check_name, design_controller
from ocnet.solvers.robustness import check_samples

LOG_NAME = "evaluations.jsonl"
RECORD = mission_record({"controller": STRING, "key": STRING, "cell": {}, "index": COUNT,
                         "params": {"type": "object", "additionalProperties": {"anyOf": [NUMBER, NUMBERS]}}},

                        optional={"believed": NUMBER_MAP, "plan": ANY_OBJECT})
"""A record of :data:`LOG_NAME`: the controller and the mission (its study cell, the target, with a planner
the target it was planned for and the plan), then its outcome or why it was not flown."""
AXES: dict[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0),
    "xz": (math.sqrt(0.5), 0.0, math.sqrt(0.5)), "xy": (math.sqrt(0.5), math.sqrt(0.5), 0.0),
    "yz": (0.0, math.sqrt(0.5), math.sqrt(0.5)),
}
"""Tumbling axes by name: X across the approach (and the body), Y along the body, Z along the approach,
and the diagonals between them."""
DEFAULT_AXES = ("x", "xz", "z", "y")
DEFAULT_RATES_DEG_S = (0.0, 1.0, 2.0, 5.0, 10.0)


LAUNCH_STREAM = 1
"""Last word of the seed of a mission's launch measurement, ``[S, cell, i, 1]`` (its sensor's is
``[S, cell, i]``)."""


class Planner(Protocol):
    """Chooses the plan of each mission at launch (e.g. :class:`~ocnet.solvers.rl.evaluate.Policy`)."""

    def plan_for(self, params: dict[str, float]) -> Plan:
        """The plan for a target believed to have ``params`` (physical values keyed by ``NAMES``)."""

    def describe(self) -> dict[str, Any]:
        """What a run directory records to tell this planner from another."""


def measured_at_launch(params: dict[str, float], sensing: SensingParams | None, seed: list[int]) -> dict[str, float]:
    """The target's parameters as measured at launch: each position with the target-position noise
    (per axis), each spin with the target-rate noise, both times ``noise_scale``; the truth when
    ``sensing`` is ``None``."""
    if sensing is None:
        return {n: float(params[n]) for n in NAMES}
    k = sensing.noise_scale
    sigma = {"z_position_m": k * sensing.target_position_sigma_m, "x_offset_m": k * sensing.target_position_sigma_m,
             "y_offset_m": k * sensing.target_position_sigma_m,
             "spin_x_rad_s": k * math.radians(sensing.target_rate_sigma_deg_s),
             "spin_z_rad_s": k * math.radians(sensing.target_rate_sigma_deg_s)}
    noise = np.random.default_rng(seed).standard_normal(len(NAMES))
    return {n: float(params[n] + sigma[n] * e) for n, e in zip(NAMES, noise)}


def check_controllers(names: Sequence[str]) -> list[str]:
    out = []
    for n in names:
        if check_name(n) not in out:
            out.append(n)
    if not out:
        raise OcnetInputError("--controller", "name at least one controller")
    return out


def policy_files(controllers: Sequence[str]) -> dict[str, str]:
    """The SHA-256 of each ``policy:PATH`` controller's file, recorded in a run's settings: a resumed
    run whose policy file changed is refused, and a shipped policy's record can name its evaluation."""
    from ocnet.files import file_sha256
    from ocnet.solvers.control import POLICY_PREFIX, is_policy

    return {c: file_sha256(c[len(POLICY_PREFIX):]) for c in controllers if is_policy(c)}


def cell_key(value: float) -> str:
    """A study cell's name in its log and summary (``f"{value:g}"``, six significant digits)."""
    return f"{value:g}"


def distinct_cells(flag: str, values: Sequence[float]) -> list[float]:
    """``values`` as a study's cells: refused when two are the same cell — equal, or so close that
    their names (:func:`cell_key`) coincide and one cell would hold both."""
    seen: dict[str, float] = {}
    for v in values:
        k = cell_key(v)
        if k in seen:
            raise OcnetInputError(flag, f"{seen[k]!r} and {v!r} are the same cell ({k}); give distinct values "
                                        "(they differ in the first six significant digits)")
        seen[k] = v
    return list(values)


def check_axes(names: Sequence[str]) -> list[str]:
    for n in names:
        if n not in AXES:
            raise OcnetInputError("--axes", f"{n!r} is not a tumbling axis; allowed {', '.join(AXES)}")
    if not names:
        raise OcnetInputError("--axes", "name at least one axis")
    if len(set(names)) != len(names):
        raise OcnetInputError("--axes", f"{' '.join(names)} names an axis twice; name each once")
    return list(names)


RATE_LIMIT_DEG_S = math.floor(math.degrees(SPIN_LIMIT_RAD_S) * 1000.0) / 1000.0
"""The fastest tumbling rate a study takes, deg/s: the scenario's spin limit (10 rad/s) in degrees, to
the thousandth below it — the number ``ocnet study tumbling --help`` prints."""


def check_rates(rates_deg_s: Sequence[float]) -> list[float]:
    limit = RATE_LIMIT_DEG_S
    out = []
    for r in rates_deg_s:
        out.append(check_range("--rates", r, 0.0, limit, unit="deg/s"))
    if not out:
        raise OcnetInputError("--rates", "give at least one rate")
    return distinct_cells("--rates", out)


def check_scales(scales: Sequence[float], sensing: SensingParams) -> list[float]:
    """Noise multiples of a sensing study: each in [0, 100], distinct, and each times the scenario's own
    ``noise_scale`` inside that field's range (the product is what the sensor flies with)."""
    hi = SensingParams.__dataclass_fields__["noise_scale"].metadata["range"][1]
    out = []
    for k in scales:
        check_range("--scales", k, 0.0, 100.0)
        if not k * sensing.noise_scale <= hi:
            raise OcnetInputError("--scales", f"{k!r} times the scenario's sensing.noise_scale "
                                              f"{sensing.noise_scale!r} is {k * sensing.noise_scale:g}; allowed "
                                              f"at most {hi:g}")
        out.append(float(k))
    if not out:
        raise OcnetInputError("--scales", "give at least one noise scale")
    return distinct_cells("--scales", out)


def _plain(params: Any) -> Any:
    return dataclasses.asdict(params) if dataclasses.is_dataclass(params) else params


def _sensor(sensing: SensingParams | None, seed: list[int]):
    return PerfectSensor() if sensing is None else NoisySensor(sensing, seed)


def _summary(records: list[dict[str, Any]], dry_mass_kg: float) -> dict[str, Any]:
    ok = [r for r in records if "outcome" in r]
    outs = [r["outcome"] for r in ok]
    calls = sum(o["controller_calls"] for o in outs)
    return {
        "samples": len(records),
        "successes": sum(1 for o in outs if o["success"]),
        "success_rate": sum(1 for o in outs if o["success"]) / len(records) if records else float("nan"),
        "mean_fuel_per_mu_kg": float(np.mean([o["fuel_per_mu_kg"] for o in outs])) if outs else None,
        "max_fuel_per_mu_kg": float(max(o["fuel_per_mu_max_kg"] for o in outs)) if outs else None,
        "min_final_mu_mass_kg": float(min(o["final_mu_mass_kg"] for o in outs)) if outs else None,
        "below_dry_mass": sum(1 for o in outs if o["final_mu_mass_kg"] < dry_mass_kg),
        "diverged": sum(1 for o in outs if o["diverged"]),
        "errors": len(records) - len(ok),
        "controller_ms_per_call": 1e3 * sum(o["controller_time_s"] for o in outs) / calls if calls else None,
        "mean_wall_time_s": float(np.mean([o["wall_time_s"] for o in outs])) if outs else None,
    }


def _fly(run: RunDir, missions: list[dict[str, Any]], plan: Plan | None, controllers: list[str], scenario: Scenario,
         sensing: SensingParams | None, workers: int | None, progress: Callable[[int, int], None] | None,
         options: dict[str, Any] | None) -> dict[tuple[str, str], dict[str, Any]]:
    """Fly every (controller, mission) not yet in the log; return all records by (controller, key).
    ``plan`` ``None``: each mission carries its own ``plan`` and the ``believed`` target it was chosen for."""
    from ocnet.sim.batch import MissionError, fly_logged

    by_key = {m["key"]: m for m in missions}
    key_of = lambda r: (r["controller"], r["key"])  # noqa: E731
    designed: dict[Any, Any] = {}  # each controller designed once (per mission for a planner's plans), if still to fly

    def design(key: tuple[str, str]):
        c, m = key[0], by_key[key[1]]
        slot = c if plan is not None else key
        if slot not in designed:
            try:
                designed[slot] = design_controller(c, scenario, m.get("plan", plan), (options or {}).get(c),
                                                   target=m.get("believed"))
            except OcnetInputError as exc:
                if plan is not None:
                    raise
                designed[slot] = MissionError("design", str(exc))
        return designed[slot]

    def job(key: tuple[str, str]) -> tuple:
        m = by_key[key[1]]
        return m["scenario"], m.get("plan", plan), design(key), _sensor(m.get("sensing", sensing), m["sensor_seed"])

    def record(key: tuple[str, str], res) -> dict[str, Any]:
        m = by_key[key[1]]
        rec: dict[str, Any] = {"controller": key[0], "key": m["key"], "cell": m["cell"], "index": m["index"],
                               "params": m["params"]}
        if plan is None:
            rec.update(believed=m["believed"], plan=m["plan"].to_dict())
        if hasattr(res, "cqi_settled"):
            rec["outcome"] = res.to_dict()
        else:
            rec["error"] = res.to_dict()
        return rec

    keys = [(c, m["key"]) for c in controllers for m in missions]
    if plan is None:  # a planner's plan the controller finds no path for: that controller's miss, not flown
        logged = {key_of(r) for r in run.records(LOG_NAME, RECORD)}
        for key in keys:
            if key not in logged and isinstance(design(key), MissionError):
                run.append(LOG_NAME, record(key, designed[key]))
    return fly_logged(run, LOG_NAME, keys, job, record, key_of, schema=RECORD, workers=workers, progress=progress)



def closed_loop_campaign(
    plan: Plan | Planner,
    controllers: Sequence[str],
    *,
    samples: int = 50,
    seed: int = 0,
    scenario: Scenario | None = None,
    distribution: TargetDistribution | None = None,
    sensing: SensingParams | None = None,
    out_dir: str | Path,
    resume: bool = False,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Fly ``plan`` — one plan for every target, or a :class:`Planner`'s plan per target — under each of
    ``controllers`` against ``samples`` held-out targets (module docstring).

    ``sensing`` ``None`` is noise-free (the truth); ``options`` maps a controller name to its options
    (:class:`~ocnet.solvers.control.lqr.LQROptions`, :class:`~ocnet.solvers.control.pid.PIDOptions`).
    """
    scenario = scenario or Scenario()
    distribution = distribution or TargetDistribution()
    controllers = check_controllers(controllers)
    check_samples(samples)
    fixed = plan if isinstance(plan, (Actions, ThrustPlan)) else None
    if fixed is not None:
        fixed.check_for(scenario.mu.dry_mass_kg)
    targets = distribution.sample(samples, seed, HELD_OUT, scenario)
    chosen = fixed.to_dict() if fixed is not None else {"planner": plan.describe()}
    settings = {"plan": chosen, "controllers": controllers, "policies": policy_files(controllers),
                "samples": samples, "seed": seed,
                "targets": distribution.describe(), "sensing": _plain(sensing),
                "options": {k: _plain(v) for k, v in (options or {}).items()},
                "scenario": scenario.to_dict()}
    run = RunDir.open(out_dir, "evaluate", settings, resume=resume, seed=seed, details={"workers": workers},
                      scenario=scenario)
    missions = [{"key": str(i), "cell": None, "index": i, "params": targets[i],
                 "scenario": scenario_for(scenario, targets[i]), "sensor_seed": [seed, 0, i]} for i in range(samples)]
    if fixed is None:
        for m in missions:
            m["believed"] = measured_at_launch(m["params"], sensing, [*m["sensor_seed"], LAUNCH_STREAM])
            m["plan"] = plan.plan_for(m["believed"])
            m["plan"].check_for(scenario.mu.dry_mass_kg)
    t0 = time.perf_counter()
    done = _fly(run, missions, fixed, controllers, scenario, sensing, workers, progress, options)
    summary = {
        "samples": samples, "seed": seed, "targets": distribution.describe(), "plan": chosen,
        "sensing": settings["sensing"], "campaign_wall_time_s": time.perf_counter() - t0,
        "controllers": {c: _summary([done[(c, str(i))] for i in range(samples)], scenario.mu.dry_mass_kg)
                        for c in controllers},
    }
    run.write_json("summary.json", summary)
    summary["run_dir"] = str(run.path)
    return summary


def tumbling_study(
    plan: Plan,
    controllers: Sequence[str],
    *,
    axes: Sequence[str] = DEFAULT_AXES,
    rates_deg_s: Sequence[float] = DEFAULT_RATES_DEG_S,
    samples: int = 10,
    seed: int = 0,
    scenario: Scenario | None = None,
    sensing: SensingParams | None = None,
    out_dir: str | Path,
    resume: bool = False,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Success over tumbling axis × rate for each controller (module docstring); ``summary["map"]``
    holds ``controller -> axis -> [success rate per rate]``. ``options``: a controller's options by
    name, as in :func:`closed_loop_campaign`."""
    scenario = scenario or Scenario()
    controllers = check_controllers(controllers)
    axes = check_axes(list(axes))
    rates = check_rates(list(rates_deg_s))
    check_samples(samples)
    plan.check_for(scenario.mu.dry_mass_kg)
    zs = TargetDistribution().sample(samples, seed, HELD_OUT, scenario)
    settings = {"plan": plan.to_dict(), "controllers": controllers, "policies": policy_files(controllers),
                "axes": axes, "rates_deg_s": rates,
                "samples": samples, "seed": seed, "sensing": _plain(sensing),
                "scenario": scenario.to_dict()}
    if options:  # recorded when given (a study of the controllers' defaults keeps its settings as before)
        settings["options"] = {k: _plain(v) for k, v in options.items()}
    run = RunDir.open(out_dir, "study tumbling", settings, resume=resume, seed=seed, details={"workers": workers},
                      scenario=scenario)
    missions = []
    for a, axis in enumerate(axes):
        for r, rate in enumerate(rates):
            omega = tuple(math.radians(rate) * c for c in AXES[axis])
            for i, z in enumerate(zs):
                sc = scenario_for(scenario, z).with_changes(target={"angular_velocity_rad_s": omega})
                missions.append({"key": f"{axis}/{cell_key(rate)}/{i}", "cell": [axis, rate], "index": i,
                                 "params": {**z, "omega_rad_s": list(omega)}, "scenario": sc,
                                 "sensor_seed": [seed, 1 + a * len(rates) + r, i]})
    t0 = time.perf_counter()
    done = _fly(run, missions, plan, controllers, scenario, sensing, workers, progress, options)
    cells: dict[str, Any] = {}
    grid: dict[str, dict[str, list[float]]] = {}
    for c in controllers:
        grid[c] = {}
        for axis in axes:
            row = []
            for rate in rates:
                recs = [done[(c, f"{axis}/{cell_key(rate)}/{i}")] for i in range(samples)]
                s = _summary(recs, scenario.mu.dry_mass_kg)
                cells[f"{c}/{axis}/{cell_key(rate)}"] = s
                row.append(s["success_rate"])
            grid[c][axis] = row
    summary = {"axes": axes, "rates_deg_s": rates, "samples": samples, "seed": seed, "plan": plan.to_dict(),
               "sensing": settings["sensing"], "map": grid, "cells": cells,
               "campaign_wall_time_s": time.perf_counter() - t0}
    run.write_json("summary.json", summary)
    summary["run_dir"] = str(run.path)
    return summary


DEFAULT_NOISE_SCALES = (0.0, 0.5, 1.0, 2.0, 4.0)


def sensing_study(
    plan: Plan,
    controllers: Sequence[str],
    *,
    scales: Sequence[float] = DEFAULT_NOISE_SCALES,
    samples: int = 20,
    seed: int = 0,
    scenario: Scenario | None = None,
    distribution: TargetDistribution | None = None,
    out_dir: str | Path,
    resume: bool = False,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    options: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Success against the sensing noise (each scale multiplies every standard deviation of the
    scenario's ``[sensing]``; the latency and rate stay); ``summary["curve"]`` holds
    ``controller -> [success rate per scale]``. The controllers are designed for the default noise."""
    scenario = scenario or Scenario()
    distribution = distribution or TargetDistribution()
    controllers = check_controllers(controllers)
    out_scales = check_scales(scales, scenario.sensing)
    check_samples(samples)
    plan.check_for(scenario.mu.dry_mass_kg)
    targets = distribution.sample(samples, seed, HELD_OUT, scenario)
    settings = {"plan": plan.to_dict(), "controllers": controllers, "policies": policy_files(controllers),
                "scales": out_scales, "samples": samples,
                "seed": seed, "targets": distribution.describe(), "scenario": scenario.to_dict()}
    if options:
        settings["options"] = {k: _plain(v) for k, v in options.items()}
    run = RunDir.open(out_dir, "study sensing", settings, resume=resume, seed=seed, details={"workers": workers},
                      scenario=scenario)
    missions = []
    for j, k in enumerate(out_scales):
        sensing = dataclasses.replace(scenario.sensing, noise_scale=scenario.sensing.noise_scale * k)
        for i, t in enumerate(targets):
            missions.append({"key": f"{cell_key(k)}/{i}", "cell": k, "index": i, "params": t, "sensing": sensing,
                             "scenario": scenario_for(scenario, t), "sensor_seed": [seed, 0, i]})
    t0 = time.perf_counter()
    done = _fly(run, missions, plan, controllers, scenario, scenario.sensing, workers, progress, options)
    cells = {f"{c}/{cell_key(k)}": _summary([done[(c, f"{cell_key(k)}/{i}")] for i in range(samples)],
                                           scenario.mu.dry_mass_kg)
             for c in controllers for k in out_scales}
    curve = {c: [cells[f"{c}/{cell_key(k)}"]["success_rate"] for k in out_scales] for c in controllers}
    summary = {"scales": out_scales, "samples": samples, "seed": seed, "targets": distribution.describe(),
               "plan": plan.to_dict(), "curve": curve, "cells": cells, "campaign_wall_time_s": time.perf_counter() - t0}
    run.write_json("summary.json", summary)
    summary["run_dir"] = str(run.path)
    return summary
