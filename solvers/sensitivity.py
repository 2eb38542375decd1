"""Global sensitivity of a capture to the defaults the paper leaves open and to the mission's
uncertainties: variance-based (Sobol') indices on the full model.

Each :class:`Factor` is one scenario default (closing force, contact stiffness and damping, friction,
node radius, knot mass, tether damping) or one uncertainty of the mission (ejection speed and angle,
target position and spin, MU thrust), varied uniformly over a documented range around one fixed
decision (``around``: the known-good action or the Case 1 optimum). Saltelli's design (SALib's
``sobol`` sampler, scrambled, seeded; ``N·(D + 2)`` missions for ``D`` factors without second-order
terms) is flown on the full model, each mission appended to ``evaluations.jsonl`` as it lands so a
killed study resumes with nothing lost or doubled, and SALib's estimator gives the first-order
(``S1``) and total (``ST``) indices with bootstrap 95 % confidence intervals for three outputs:

* ``log10_cqi`` — the settled CQI on a log scale (capped at 10³; a diverged mission counts there);
* ``locked_pairs`` — N_L;
* ``capture`` — the success indicator, whose variance decomposition is that of P(capture).

SALib is a well-kept library made for exactly this (samplers with the right balance properties,
estimators with their confidence intervals); writing Saltelli's estimators again here would add
nothing but risk.

Examples
--------
>>> from ocnet.problems import known_good_actions
>>> from ocnet.solvers.sensitivity import sensitivity_study
>>> res = sensitivity_study(known_good_actions(), base_samples=256, out_dir="runs/sens")  # doctest: +SKIP
>>> res["indices"]["capture"]["ST"]  # doctest: +SKIP
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ocnet.actions import Actions
from ocnet.errors import OcnetInputError
from ocnet.outcome import outcome_schema
from ocnet.records import COUNT, NUMBERS
from ocnet.runs import RunDir
from ocnet.scenario import Scenario
from ocnet.sim.batch import mission_record

LOG_NAME = "evaluations.jsonl"
KEPT = ("success", "diverged", "cqi_settled", "locked_pairs", "fuel_per_mu_kg", "burn_end", "wall_time_s")
"""The outcome fields a record keeps."""
RECORD = mission_record({"index": COUNT, "x": NUMBERS}, outcome_schema(KEPT))
"""A record of :data:`LOG_NAME`: the design row, then the outcome's kept fields or the error."""
COMMAND = "study sensitivity"
OUTPUTS = ("log10_cqi", "locked_pairs", "capture")
CQI_CAP = 1e3  # a settled CQI above this (or a diverged mission) counts as this on the log scale
MAX_BASE_SAMPLES = 65_536


@dataclass(frozen=True)
class Factor:
    """One varied input: ``name``, its range ``[low, high]`` in ``unit`` and what it is.

    ``kind`` says where it goes: ``"scenario"`` sets ``section.field`` of the scenario to the value;
    ``"target_offset"`` adds it to one axis of the target's nominal position (``field`` x, y or z);
    ``"target_spin"`` sets that axis of the target's angular velocity (rad/s); ``"thrust_error"``
    multiplies the decision's thrust by ``1 + value`` (the MU delivers more or less than commanded)."""

    name: str
    kind: str
    field: str
    low: float
    high: float
    unit: str
    doc: str


FACTORS: tuple[Factor, ...] = (
    # ---- defaults the paper leaves open (ocnet's value in the middle or at the end of the range)
    Factor("closing_force", "scenario", "closing.force_n", 2.0, 10.0, "N", "closing pull between points (5)"),
    Factor("contact_frequency", "scenario", "contact.frequency_rad_s", 1000.0, 4000.0, "rad/s",
           "contact stiffness as ω = √(k/m) (2000)"),
    Factor("contact_damping", "scenario", "contact.damping_ratio", 0.2, 0.8, "", "contact damping ratio (0.5)"),
    Factor("friction", "scenario", "contact.friction_coefficient", 0.1, 0.5, "", "Coulomb friction μ (0.3)"),
    Factor("node_radius", "scenario", "net.node_radius_m", 0.025, 0.1, "m", "contact radius of a net node (0.05)"),
    Factor("knot_mass", "scenario", "net.knot_mass_kg", 0.0, 0.01, "kg", "mass of a knot (0)"),
    Factor("tether_damping", "scenario", "tether.damping_ratio", 0.02, 0.2, "", "tether damping ratio (0.106)"),
    # ---- uncertainties of the mission
    Factor("ejection_speed", "scenario", "mu.ejection_speed_m_s", 2.25, 2.75, "m/s", "MU ejection speed (2.5 ± 10 %)"),
    Factor("ejection_angle", "scenario", "mu.shooting_angle_deg", 33.87, 39.87, "deg",
           "MU shooting angle (36.87 ± 3°)"),
    Factor("target_z", "target_offset", "z", -5.0, 5.0, "m", "target Z offset (the paper's noise, ± 5 m)"),
    Factor("target_y", "target_offset", "y", -2.0, 2.0, "m", "target Y offset (± 2 m)"),
    Factor("target_spin_x", "target_spin", "x", -0.05, 0.05, "rad/s", "target spin about X (± 0.05 rad/s)"),
    Factor("thrust_error", "thrust_error", "", -0.05, 0.05, "", "relative MU thrust error (± 5 %)"),
)


def factor_named(names: Sequence[str] | None) -> tuple[Factor, ...]:
    """The factors called ``names`` (all of :data:`FACTORS` for ``None``); an unknown one is refused."""
    if names is None:
        return FACTORS
    by_name = {f.name: f for f in FACTORS}
    bad = [n for n in names if n not in by_name]
    if bad or len(set(names)) != len(names) or len(names) < 2:
        raise OcnetInputError("--factors", f"{', '.join(bad) or 'a repeated name or fewer than two'} is not allowed; "
                                           f"name two or more of: {', '.join(by_name)}")
    return tuple(by_name[n] for n in names)


def salib_problem(factors: Sequence[Factor]) -> dict[str, Any]:
    """The factors as SALib's problem dictionary."""
    return {"num_vars": len(factors), "names": [f.name for f in factors], "bounds": [[f.low, f.high] for f in factors]}


def design(factors: Sequence[Factor], base_samples: int, seed: int) -> np.ndarray:
    """Saltelli's design for first-order and total indices: ``base_samples·(D + 2)`` rows (scrambled
    Sobol' points, seeded)."""
    from SALib.sample import sobol as sobol_sample

    return sobol_sample.sample(salib_problem(factors), base_samples, calc_second_order=False, scramble=True,
                               seed=seed)


def mission(row: Sequence[float], factors: Sequence[Factor], around: Actions, scenario: Scenario
            ) -> tuple[Scenario, Actions]:
    """The (scenario, decision) of one design row."""
    changes: dict[str, dict[str, Any]] = {}
    position = list(scenario.target.position_m)
    spin = list(scenario.target.angular_velocity_rad_s)
    actions = around
    for f, v in zip(factors, row):
        v = float(v)
        if f.kind == "scenario":
            section, name = f.field.split(".")
            changes.setdefault(section, {})[name] = v
        elif f.kind == "target_offset":
            position["xyz".index(f.field)] += v
        elif f.kind == "target_spin":
            spin["xyz".index(f.field)] = v
        elif f.kind == "thrust_error":
            actions = Actions(around.psi_deg, around.theta_deg, around.m0_kg, around.thrust_n * (1.0 + v))
    changes.setdefault("target", {}).update(position_m=tuple(position), angular_velocity_rad_s=tuple(spin))
    return scenario.with_changes(**changes), actions


def check_design(factors: Sequence[Factor], around: Actions, scenario: Scenario) -> None:
    """Refuse a design whose missions the scenario or the decision does not allow — each factor at both
    ends of its range (the others at their midpoints), then all at their low and all at their high end
    — before a run folder exists: a design row is a box corner at worst, so no row can fail later."""
    mid = [0.5 * (f.low + f.high) for f in factors]
    trials = [(f, [f.low if j == k else m for j, m in enumerate(mid)]) for k, f in enumerate(factors)]
    trials += [(f, [f.high if j == k else m for j, m in enumerate(mid)]) for k, f in enumerate(factors)]
    trials += [(None, [f.low for f in factors]), (None, [f.high for f in factors])]
    for f, row in trials:
        try:
            _, actions = mission(row, factors, around, scenario)
            actions.check_for(scenario.mu.dry_mass_kg)
        except OcnetInputError as exc:
            what = f"factor {f.name} over [{f.low}, {f.high}] {f.unit}".rstrip() if f else "the design's corners"
            raise OcnetInputError(exc.field, f"{str(exc)[len(exc.field) + 2:]} — reached by {what}") from None


def outputs_of(rec: dict[str, Any]) -> tuple[float, float, float]:
    """(log10 CQI, N_L, capture) of one log record; a diverged or failed-to-fly mission is no capture at
    the CQI cap."""
    out = rec.get("outcome")
    if out is None or out["diverged"] or out["cqi_settled"] is None:
        return math.log10(CQI_CAP), float(out["locked_pairs"]) if out else 0.0, 0.0
    cqi = min(max(float(out["cqi_settled"]), 1e-6), CQI_CAP)
    return math.log10(cqi), float(out["locked_pairs"]), float(bool(out["success"]))


def check_base_samples(n: Any) -> int:
    """The base sample count N of Saltelli's design: a power of two in [8, 65536] (SALib's Sobol'
    sequence keeps its balance only at powers of two)."""
    if (not isinstance(n, int) or isinstance(n, bool) or not 8 <= n <= MAX_BASE_SAMPLES or n & (n - 1)):
        raise OcnetInputError("--base-samples", f"{n!r} is not allowed; a power of two in [8, {MAX_BASE_SAMPLES}]")
    return n


def sensitivity_study(
    around: Actions,
    *,
    base_samples: int = 256,
    seed: int = 0,
    factors: Sequence[Factor] = FACTORS,
    scenario: Scenario | None = None,
    out_dir: str | Path,
    resume: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Fly Saltelli's design around ``around`` and return the indices (module docstring).

    The summary (also ``summary.json``) holds, per output, ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` by
    factor name (the ``_conf`` values are half-widths of the 95 % intervals), the ranking by ``ST``,
    the capture rate over the design, the missions flown and the wall time."""
    from SALib.analyze import sobol as sobol_analyze

    from ocnet.sim.batch import fly_logged

    scenario = scenario or Scenario()
    check_base_samples(base_samples)
    around.check_for(scenario.mu.dry_mass_kg)
    factors = tuple(factors)
    check_design(factors, around, scenario)

    rows = design(factors, base_samples, seed)
    settings = {"around": around.to_dict(), "base_samples": base_samples, "seed": seed,
                "factors": [f.__dict__ for f in factors], "scenario": scenario.to_dict()}
    run = RunDir.open(out_dir, COMMAND, settings, resume=resume, seed=seed,
                      details={"workers": workers, "missions": len(rows)}, scenario=scenario)

    def record(i: int, res) -> dict[str, Any]:
        rec: dict[str, Any] = {"index": i, "x": [float(v) for v in rows[i]]}
        if hasattr(res, "cqi_settled"):
            o = res.to_dict()
            rec["outcome"] = {k: o[k] for k in KEPT}
        else:
            rec["error"] = res.to_dict()
        return rec

    t0 = time.perf_counter()
    done = fly_logged(run, LOG_NAME, range(len(rows)), lambda i: mission(rows[i], factors, around, scenario), record,
                      lambda r: int(r["index"]), schema=RECORD, workers=workers, scheduler=scheduler,
                      progress=progress)

    y = np.array([outputs_of(done[i]) for i in range(len(rows))])
    problem = salib_problem(factors)
    indices: dict[str, Any] = {}
    for k, name in enumerate(OUTPUTS):
        col = y[:, k]
        if np.ptp(col) == 0.0:  # no variance to share out: every index is zero
            zeros = {f.name: 0.0 for f in factors}
            indices[name] = {"S1": zeros, "S1_conf": zeros, "ST": zeros, "ST_conf": zeros, "variance": 0.0}
            continue
        with warnings.catch_warnings():  # SALib warns when a resample happens to hold one value only
            warnings.simplefilter("ignore", UserWarning)
            si = sobol_analyze.analyze(problem, col, calc_second_order=False, num_resamples=1000, conf_level=0.95,
                                       seed=seed)
        indices[name] = {key: {f.name: float(si[key][j]) for j, f in enumerate(factors)}
                         for key in ("S1", "S1_conf", "ST", "ST_conf")}
        indices[name]["variance"] = float(np.var(col))
        indices[name]["ranking"] = sorted((f.name for f in factors), key=lambda n: -indices[name]["ST"][n])
    flown = [done[i] for i in range(len(rows))]
    summary = {
        "around": around.to_dict(), "base_samples": base_samples, "seed": seed, "missions": len(rows),
        "factors": [{"name": f.name, "range": [f.low, f.high], "unit": f.unit, "doc": f.doc} for f in factors],
        "capture_rate": float(y[:, 2].mean()),
        "diverged": sum(1 for r in flown if r.get("outcome", {}).get("diverged")),
        "errors": sum(1 for r in flown if "error" in r),
        "indices": indices,
        "widest_ci": max(2.0 * v for ix in indices.values() for key in ("S1_conf", "ST_conf")
                         for v in ix[key].values()),
        "study_wall_time_s": time.perf_counter() - t0,
        "mean_mission_wall_time_s": float(np.mean([r["outcome"]["wall_time_s"] for r in flown if "outcome" in r])),
    }
    run.write_json("summary.json", summary)
    summary["run_dir"] = str(run.path)
    return summary
