"""Capture quality: convex hull, CQI, the success rule and the paper's reward (model §2, §4).

Examples
--------
>>> import numpy as np
>>> from ocnet.metrics import hull_volume_area
>>> box = np.array([[x, y, z] for x in (0, 2) for y in (0, 3) for z in (0, 4)], float)
>>> v, s = hull_volume_area(box)
>>> round(v, 6), round(s, 6)
(24.0, 52.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .linalg import norm
from .scenario import Scenario


def hull_volume_area(points: np.ndarray) -> tuple[float, float]:
    """Volume (m³) and surface area (m²) of the convex hull of ``points`` (n, 3).

    A flat (coplanar) cloud has zero volume and, as a degenerate solid, twice its planar hull's area;
    fewer than three distinct points give zeros.
    """
    pts = np.asarray(points, float)
    if not np.all(np.isfinite(pts)):
        raise ValueError("hull of non-finite points")
    try:
        hull = ConvexHull(pts)
        return float(hull.volume), float(hull.area)
    except (QhullError, ValueError):
        pass
    centred = pts - pts.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    if len(sv) < 2 or sv[1] < 1e-12 * max(sv[0], 1e-300):
        return 0.0, 0.0
    plane = centred @ vt[:2].T
    try:
        return 0.0, 2.0 * float(ConvexHull(plane).volume)  # 2-D "volume" is the area
    except (QhullError, ValueError):
        return 0.0, 0.0


@dataclass(frozen=True)
class CQI:
    """The capture quality index and its three parts."""

    value: float
    hull_volume_m3: float
    hull_area_m2: float
    com_distance_m: float


def capture_quality(points: np.ndarray, net_com: np.ndarray, target_com: np.ndarray,
                    references: tuple[float, float, float]) -> CQI:
    """``J = 0.1·|V − V_t|/V_t + 0.1·|S − S_t|/S_t + 0.8·|q|/L_c`` for the net's hull and COM distance;
    ``references`` is (V_t, S_t, L_c), :attr:`ocnet.Scenario.cqi_references`."""
    v_t, s_t, l_c = references
    v, s = hull_volume_area(points)
    q = distance(net_com, target_com)
    j = 0.1 * abs(v - v_t) / v_t + 0.1 * abs(s - s_t) / s_t + 0.8 * q / l_c
    return CQI(j, v, s, q)



def _target_samples(stations: int = 21, angles: int = 8) -> np.ndarray:
    """Points filling a unit cylinder (radius 1, length 1 along its own y axis, centred): on each of
    ``stations`` cross-sections its centre and two rings (radius ½ and 1) of ``angles`` points."""
    phi = 2.0 * np.pi * np.arange(angles) / angles
    disc = np.vstack([[0.0, 0.0]] + [np.column_stack([r * np.cos(phi), r * np.sin(phi)]) for r in (0.5, 1.0)])
    ys = np.linspace(-0.5, 0.5, stations)
    return np.array([[x, y, z] for y in ys for x, z in disc])


_TARGET_SAMPLES = _target_samples()


def enclosure(points: np.ndarray, target_pos: np.ndarray, target_quat: np.ndarray, radius_m: float,
              length_m: float) -> float:
    """The share of the target's cylinder inside the convex hull of ``points`` (the net's nodes and
    MUs), 0 … 1, on a fixed set of points filling the cylinder: 1 is a target wholly inside the closed
    net, 0 one wholly outside it. Reported beside the paper's verdict, never instead of it. A flat or
    degenerate hull encloses nothing."""
    from .model.frames import quat_matrix

    pts = np.asarray(points, float)
    if not np.all(np.isfinite(pts)):
        return 0.0
    try:
        hull = ConvexHull(pts)
    except (QhullError, ValueError):
        return 0.0
    body = _TARGET_SAMPLES * np.array([radius_m, length_m, radius_m])
    R = quat_matrix(np.asarray(target_quat, float))
    world = (R[None, :, :] * body[:, None, :]).sum(axis=2) + np.asarray(target_pos, float)[:3]
    eq = hull.equations  # outward normals n and offsets d: inside where n·x + d <= 0 for every facet
    side = (eq[None, :, :3] * world[:, None, :]).sum(axis=2) + eq[None, :, 3]
    return float(np.mean(np.all(side <= 1e-9, axis=1)))


def distance(a, b) -> float:
    """The distance ``‖a − b‖`` of two 3-vectors, :func:`ocnet.linalg.norm`: the same bits on every CPU
    (``np.linalg.norm`` goes through the BLAS ``dot``, whose kernel — FMA or not — depends on the CPU,
    and moved the settled CQI of a golden mission by one ulp between an AVX2 and an AVX-512 machine)."""
    return norm(np.asarray(a, np.float64)[:3] - np.asarray(b, np.float64)[:3])


def mean_over_mus(values) -> float:
    """The mean of four per-MU values, summed pairwise: exact when all four are equal (a constant
    decision's fuel is then the fuel of each MU, to the bit)."""
    return 0.25 * ((float(values[0]) + float(values[1])) + (float(values[2]) + float(values[3])))


def violations(cqi_settled: float, locked_pairs: int, final_mu_mass_kg: float, scenario: Scenario) -> list[str]:
    """Which of the three success constraints a run breaks (model §2), as readable reasons.

    The limits are the scenario's (``capture_quality.max_settled_cqi``, ``capture_quality.min_locked_pairs``,
    ``mu.dry_mass_kg``): their one home. A non-finite CQI breaks the first."""
    cq, dry = scenario.capture_quality, scenario.mu.dry_mass_kg
    out = []
    if not (math.isfinite(cqi_settled) and cqi_settled <= cq.max_settled_cqi):
        out.append(f"settled CQI {cqi_settled:.2f} > {cq.max_settled_cqi:g}")
    if locked_pairs < cq.min_locked_pairs:
        out.append(f"N_L {locked_pairs} < {cq.min_locked_pairs}")
    if not final_mu_mass_kg >= dry:
        out.append(f"final MU mass {final_mu_mass_kg:.3f} kg < dry mass {dry:g} kg")
    return out


def is_success(cqi_settled: float, locked_pairs: int, final_mu_mass_kg: float, scenario: Scenario,
               diverged: bool = False) -> bool:
    """Success = settled CQI ≤ its limit, N_L ≥ its minimum, every MU at or above the dry mass, and
    the run did not diverge."""
    return not diverged and not violations(cqi_settled, locked_pairs, final_mu_mass_kg, scenario)


def paper_reward(m0_kg: float, propellant_rate_kg_s: float, burn_time_s: float, cqi_settled: float,
                 locked_pairs: int, final_mu_mass_kg: float, success: bool, scenario: Scenario) -> float:
    """The paper's one-step reward R = r_fuel + r_CQI + r_NL + r_mass + r_end (model §4), its
    thresholds the scenario's success limits."""
    cq, dry_mass_kg = scenario.capture_quality, scenario.mu.dry_mass_kg
    r = m0_kg - 1.2 * propellant_rate_kg_s * burn_time_s
    if cqi_settled > cq.max_settled_cqi:
        r -= math.log((cqi_settled - cq.max_settled_cqi) ** 2 + 1.0)
    if locked_pairs < cq.min_locked_pairs:
        r -= math.log((locked_pairs - cq.min_locked_pairs) ** 2 + 1.0)
    if final_mu_mass_kg < dry_mass_kg:
        r -= math.log((final_mu_mass_kg - dry_mass_kg) ** 2 + 1.0)
    if success:
        r += 10.0
    return r


DIVERGED_CQI = 1e6
"""The settled CQI a diverged run is scored with (it has none): a penalty of −27.6, a failure."""


def mission_reward(outcome, plan, scenario: Scenario) -> float:
    """The paper's reward of one flown mission (an :class:`~ocnet.Outcome`) of ``plan`` (its m₀ and F):
    ``r_fuel`` uses the burn time at the plan's thrust, as the paper's constant decision does."""
    rate = scenario.thrusters.propellant_rate_kg_s(plan.thrust_n)
    cqi = DIVERGED_CQI if outcome.diverged or not math.isfinite(outcome.cqi_settled) else outcome.cqi_settled
    return paper_reward(plan.m0_kg, rate, outcome.burn_time_s, cqi, outcome.locked_pairs,
                        outcome.final_mu_mass_kg, outcome.success, scenario)
