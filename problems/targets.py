"""Where the targets of a study come from: the paper's observation table, its ranges and the seed
streams (model §4, §6), defined once for every campaign, environment, expert and evaluation.

The five target parameters of the paper's table, each uniform over its range:

==================  ===========================================  ==============
name                meaning                                      default range
==================  ===========================================  ==============
``z_position_m``    the target's centre Z (the scenario's        nominal ± 5 m
                    nominal −50 m plus the task's noise)
``x_offset_m``      X offset from the nominal 9 m                ± 5 m
``y_offset_m``      Y offset from the nominal 0 m                ± 5 m
``spin_x_rad_s``    angular velocity about X                     ± 0.1 rad/s
``spin_z_rad_s``    angular velocity about Z                     ± 0.1 rad/s
==================  ===========================================  ==============

Only the parameters named in ``vary`` are drawn (the paper varies Z alone); the others stay nominal.
Draws come from ``numpy.random.default_rng([seed, stream])``: :data:`TRAIN` for training targets,
:data:`HELD_OUT` for every evaluation — so ``ocnet evaluate --seed S`` flies the same targets whether it
evaluates a policy or a fixed action, and no evaluation target is a training one.

Examples
--------
>>> from ocnet.problems.targets import TargetDistribution, HELD_OUT
>>> dist = TargetDistribution()
>>> targets = dist.sample(3, seed=0, stream=HELD_OUT)
>>> sorted(targets[0]), -55.0 <= targets[0]["z_position_m"] <= -45.0
(['spin_x_rad_s', 'spin_z_rad_s', 'x_offset_m', 'y_offset_m', 'z_position_m'], True)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ocnet.errors import OcnetInputError, check_range
from ocnet.records import NUMBER, obj

from ocnet.scenario import Scenario

TRAIN = 1
"""Seed stream of training targets."""
HELD_OUT = 2
"""Seed stream of evaluation targets (never trained on)."""
NOMINAL_Z_M = -50.0
"""The table's nominal Z (the default scenario's); a scenario with another nominal shifts it."""


@dataclass(frozen=True)
class TargetParameter:
    name: str
    nominal: float
    half_range: float
    unit: str
    description: str


TABLE: tuple[TargetParameter, ...] = (
    TargetParameter("z_position_m", NOMINAL_Z_M, 5.0, "m", "target centre Z"),
    TargetParameter("x_offset_m", 0.0, 5.0, "m", "target X offset from its nominal position"),
    TargetParameter("y_offset_m", 0.0, 5.0, "m", "target Y offset from its nominal position"),
    TargetParameter("spin_x_rad_s", 0.0, 0.1, "rad/s", "target angular velocity about X"),
    TargetParameter("spin_z_rad_s", 0.0, 0.1, "rad/s", "target angular velocity about Z"),
)
NAMES = tuple(p.name for p in TABLE)
PARAMS_SCHEMA = obj({n: NUMBER for n in NAMES})
"""A target's parameters as a log records them: every name of the table, a number each."""
_BY_NAME = {p.name: p for p in TABLE}
SPIN_LIMIT_RAD_S = 10.0
"""The largest spin a study may ask for (the scenario's own limit on the angular velocity)."""


def nominal_params(base: Scenario | None = None) -> dict[str, float]:
    """Every parameter at its nominal value (Z at the base scenario's nominal, −50 m by default)."""
    p = {t.name: t.nominal for t in TABLE}
    if base is not None:
        p["z_position_m"] = float(base.target.position_m[2])
    return p


def scenario_for(base: Scenario, params: dict[str, float]) -> Scenario:
    """``base`` with the target moved and spun as ``params`` (physical values keyed by :data:`NAMES`) say."""
    t = base.target
    z_nominal = t.position_m[2]
    return base.with_changes(target={
        "z_offset_m": float(params["z_position_m"] - z_nominal),
        "position_m": (t.position_m[0] + float(params["x_offset_m"]), t.position_m[1] + float(params["y_offset_m"]),
                       z_nominal),
        "angular_velocity_rad_s": (float(params["spin_x_rad_s"]), 0.0, float(params["spin_z_rad_s"])),
    })


def observe(params: dict[str, float]) -> np.ndarray:
    """Physical target parameters -> the paper's normalised observation (each on [−1, 1] over the table's range)."""
    return np.array([(params[t.name] - t.nominal) / t.half_range for t in TABLE], dtype=np.float32)


def parse_vary(text: str) -> tuple[str, ...]:
    """``"z,x,spin_z"`` -> the parameter names (short names: z, x, y, spin_x, spin_z)."""
    short = {"z": "z_position_m", "x": "x_offset_m", "y": "y_offset_m", "spin_x": "spin_x_rad_s",
             "spin_z": "spin_z_rad_s"}
    out = []
    for part in (s.strip() for s in text.split(",")):
        name = short.get(part, part)
        if name not in _BY_NAME:
            raise OcnetInputError("--vary", f"{part!r} is not a target parameter; allowed {', '.join(short)}")
        if name not in out:
            out.append(name)
    if not out:
        raise OcnetInputError("--vary", "name at least one parameter")
    return tuple(out)


@dataclass(frozen=True)
class TargetDistribution:
    """Targets drawn uniformly over the table (see the module docstring).

    Parameters
    ----------
    vary
        The parameters that are drawn (default only the Z position, the paper's task).
    ranges
        ``name -> (lo, hi)`` offsets from the nominal replacing the table's ± half range (e.g.
        ``{"z_position_m": (-2.0, 2.0)}``).
    """

    vary: tuple[str, ...] = ("z_position_m",)
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = [n for n in (*self.vary, *self.ranges) if n not in _BY_NAME]
        if unknown:
            raise OcnetInputError("vary", f"unknown parameter(s) {unknown}; allowed {', '.join(NAMES)}")
        object.__setattr__(self, "vary", tuple(self.vary))
        checked = {}
        for name, (lo, hi) in self.ranges.items():
            unit = _BY_NAME[name].unit
            limit = SPIN_LIMIT_RAD_S if unit == "rad/s" else 1e3
            lo = check_range(f"{name} range min", lo, -limit, limit, unit=unit)
            checked[name] = (lo, check_range(f"{name} range max", hi, lo, limit, unit=unit))
        object.__setattr__(self, "ranges", checked)

    def offset_range(self, name: str) -> tuple[float, float]:
        """(lo, hi) of a parameter's offset from its nominal."""
        t = _BY_NAME[name]
        return self.ranges.get(name, (-t.half_range, t.half_range))

    def draw(self, rng: Any, base: Scenario | None = None) -> dict[str, float]:
        """One target: each varied parameter ``nominal + centre + half·U(−1, 1)`` from ``rng`` (a numpy
        ``Generator``), in table order."""
        p = nominal_params(base)
        for t in TABLE:
            if t.name in self.vary:
                lo, hi = self.offset_range(t.name)
                centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
                p[t.name] = float((p[t.name] + centre) + half * rng.uniform(-1.0, 1.0))
        return p

    def check_for(self, base: Scenario) -> None:
        """Refuse a distribution that can draw a target ``base`` does not allow (the scenario's own range
        of the target's position, offset and spin) — for every seed, not only the draw in hand: each
        varied parameter at both ends of its range, the others nominal, then all at their low and all
        at their high end."""
        nominal = nominal_params(base)
        ends = {n: tuple(nominal[n] + e for e in self.offset_range(n)) for n in self.vary}
        trials = [(n, {**nominal, n: v}) for n in self.vary for v in ends[n]]
        trials += [(None, {**nominal, **{n: ends[n][k] for n in self.vary}}) for k in (0, 1)] if len(self.vary) > 1 else []
        for name, params in trials:
            try:
                scenario_for(base, params)
            except OcnetInputError as exc:
                t = _BY_NAME[name] if name else None
                what = (f"{t.description} range {list(self.offset_range(name))} {t.unit}" if t
                        else "the corners of the drawn targets' ranges")
                why = str(exc)[len(exc.field) + 2:]
                raise OcnetInputError(exc.field, f"{why} — reached by the {what}") from None


    def sample(self, n: int, seed: int, stream: int, base: Scenario | None = None) -> list[dict[str, float]]:
        """``n`` targets from ``default_rng([seed, stream])``; with ``base``, a distribution that could
        draw a target ``base`` does not allow is refused first (:meth:`check_for`)."""
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise OcnetInputError("--seed", f"{seed!r} is not allowed; allowed integers >= 0")
        if base is not None:
            self.check_for(base)
        rng = np.random.default_rng([seed, stream])

        return [self.draw(rng, base) for _ in range(n)]

    def describe(self) -> dict[str, Any]:
        """The drawn parameters and their ranges — offsets from the nominal target (Z from the
        scenario's nominal Z, X and Y from its position, spins from rest), m and rad/s — as run
        folders and summaries record them."""
        return {"vary": list(self.vary), "ranges": {n: list(self.offset_range(n)) for n in self.vary},
                "ranges_are": "offsets from the nominal target (m, rad/s)"}



def params_key(params: dict[str, float]) -> str:
    """A stable text key of one target (its parameters in table order, rounded to 1e-9)."""
    import json

    return json.dumps([round(float(params[n]), 9) for n in NAMES])
