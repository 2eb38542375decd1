"""Whole missions on the full model: deployment, capture, miss, closing, fuel, divergence."""

from __future__ import annotations

import numpy as np
import pytest

from ocnet import Actions, Scenario, simulate
from ocnet.errors import OcnetInputError
from ocnet.model.system import build_model
from ocnet.sim.mission import Stepper


def _deploy(dt: float, seconds: float) -> Stepper:
    sc = Scenario().with_changes(mission={"integrator": "reference", "reference_time_step_s": dt})
    st = Stepper.holding(sc, Actions(psi_deg=(60, 80, -80, -60), theta_deg=45))
    status, _ = st.advance(int(round(seconds / dt)), burning=False, closing=False, tether_locked=False, stop=False)
    assert status == 0
    return st


def test_net_opens_to_nearly_full_span_by_ignition():
    st = _deploy(1e-4, 15.0)
    corners = st.s.pos[st.model.topology.corners]
    edges = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)
    assert np.all(edges > 0.9 * 22.0), edges
    assert np.all(edges < 22.0 * 1.01)  # threads barely stretch
    # deployed along -Z, still centred on the Z axis (the ejection is symmetric; round-off, amplified
    # by the slack net's chaotic snapping, breaks the mirror symmetry by millimetres)
    com = st.s.pos[: st.model.n_net].mean(axis=0)
    assert com[2] < -10.0 and abs(com[0]) < 0.05 and abs(com[1]) < 0.05


def test_deployment_converges_as_the_step_shrinks():
    """MU positions after 4 s agree to millimetres as dt halves (the net's slack interior is chaotic,
    so the check is on the MUs and the net's centre of mass, which the dynamics determine)."""
    runs = [_deploy(dt, 4.0) for dt in (1e-4, 5e-5, 2.5e-5)]
    mus = [r.s.pos[r.model.mu_index] for r in runs]
    coms = [r.s.pos[: r.model.n_net].mean(axis=0) for r in runs]
    travelled = np.linalg.norm(mus[-1] - runs[-1].model.initial.pos[runs[-1].model.mu_index], axis=1).min()
    assert travelled > 8.0
    for a, b in ((0, 2), (1, 2)):
        assert np.linalg.norm(mus[a] - mus[b], axis=1).max() < 5e-3
        assert np.linalg.norm(coms[a] - coms[b]) < 5e-3


# The known-good angles' grid neighbour (θ 50° for 40°) whose burn reaches the closing distance on the
# paper's tether; the known-good's own burn ends at its closest approach, the line's drag keeping the
# centre of mass 4 m out (it closes there and captures).
REACHES_CLOSING = Actions(psi_deg=(60, 90, -90, -60), theta_deg=50)


@pytest.fixture(scope="module", params=["fast", "reference"])
def reaching(request):
    sc = Scenario().with_changes(mission={"integrator": request.param})
    return simulate(sc, REACHES_CLOSING, record=True, record_interval_s=0.1)


def test_default_capture_succeeds(capture):
    assert capture.success and not capture.diverged and capture.failure is None
    assert capture.cqi_settled <= 2.5
    assert capture.locked_pairs >= 8
    assert capture.burn_end == "closest_approach" and not capture.closing_triggered
    assert capture.final_mu_mass_kg >= 2.0
    # the net wrapped the target: the hull now surrounds it and the centres nearly coincide
    assert capture.com_distance_m < 2.5
    assert capture.hull_volume_m3 > 125.3
    tr = capture.trajectory
    assert tr.cqi[-1] == pytest.approx(capture.cqi_settled, rel=1e-5)  # samples are float32


def test_thrust_stops_at_the_closing_distance(reaching):
    capture = reaching
    assert capture.success and capture.closing_triggered and capture.burn_end == "closing_distance"
    tr = capture.trajectory
    assert capture.burn_time_s == pytest.approx(capture.closing_time_s - 15.0, abs=1e-6)
    before = tr.time_s < capture.closing_time_s - 1e-9
    assert np.all(tr.com_distance_m[before] > 2.5)
    k = int(np.argmin(np.abs(tr.time_s - capture.closing_time_s)))
    assert tr.com_distance_m[k] <= 2.5
    assert capture.fuel_per_mu_kg == pytest.approx(0.0121 * capture.burn_time_s)
    assert capture.final_mu_mass_kg == pytest.approx(2.5 - capture.fuel_per_mu_kg)
    assert capture.sim_time_s == pytest.approx(capture.closing_time_s + 20.0, abs=1e-6)


def test_closing_locks_only_below_lock_distance_and_pairs_stay_locked(capture):
    tr = capture.trajectory
    locked, dist = tr.pair_locked, tr.pair_distance_m
    assert locked[-1].sum() == capture.locked_pairs
    # no pair is locked before closing starts; once locked, always locked
    assert not locked[tr.time_s < capture.closing_time_s - 1e-9].any()
    assert np.all(np.diff(locked.astype(int), axis=0) >= 0)
    for q in range(12):
        if not locked[-1, q]:
            continue
        first = int(np.argmax(locked[:, q]))
        assert dist[first, q] < 2.0 + 0.05  # within one sample of the lock instant
        # locked pairs can no longer separate: the link only stretches elastically
        assert dist[first:, q].max() < 2.0 * 1.01
        t_lock = capture.lock_times_s[q]
        assert t_lock is not None and capture.closing_time_s <= t_lock <= tr.time_s[first]
    # pairs still open at the end are farther apart than the lock distance
    assert np.all(dist[-1][~locked[-1]] >= 2.0)


def test_deliberate_miss_fails_with_large_cqi(miss):
    assert not miss.success and not miss.diverged
    assert not miss.closing_triggered
    assert miss.cqi_settled > 20.0
    # aimed away, the net's centre of mass is nearest the target within a second of ignition: the burn
    # ends there, not at the 30 s miss cap
    assert miss.burn_end == "closest_approach" and 0.0 < miss.burn_time_s < 2.0
    assert miss.max_penetration_m == 0.0
    assert "settled CQI" in miss.failure


def test_a_near_miss_burns_to_its_closest_approach_not_to_the_cap():
    """The known-good angles against a target 4 m off in Y: the centre of mass passes 4.2 m from the
    target's, outside the 2.5 m closing distance. The burn ends as the distance passes its minimum (the
    minimum found on a recording of the same mission flown to the cap) and its fuel is that burn's, a
    sixth of the cap's 0.363 kg: no fuel cliff just outside the closing distance."""
    a = Actions(psi_deg=(60.0, 80.0, -80.0, -60.0), theta_deg=45.0)
    sc = Scenario().with_changes(target={"position_m": (9.0, 4.0, -50.0)})
    near = simulate(sc, a)
    capped = simulate(sc.with_changes(thrusters={"closest_approach_margin_m": 0.0}), a, record=True,
                      record_interval_s=0.05)
    assert capped.burn_end == "closing_cap" and capped.burn_time_s == pytest.approx(30.0, abs=1e-6)
    tr = capped.trajectory
    burning = (tr.time_s > 15.0) & (tr.time_s <= 15.0 + capped.burn_time_s)
    i = int(np.argmin(np.where(burning, tr.com_distance_m, np.inf)))
    assert tr.com_distance_m[i] > sc.thrusters.closing_distance_m
    assert near.burn_end == "closest_approach" and not near.closing_triggered
    assert near.burn_time_s == pytest.approx(tr.time_s[i] - 15.0, abs=0.1)
    # ended just past the minimum: the distance then is the minimum plus about the 1 cm margin
    assert np.linalg.norm(near.com_offset_at_closing_m) == pytest.approx(tr.com_distance_m[i], abs=0.03)
    assert near.fuel_per_mu_kg == pytest.approx(0.0121 * near.burn_time_s, rel=1e-9)
    assert near.fuel_per_mu_kg < capped.fuel_per_mu_kg / 5


def test_divergence_is_reported_never_a_capture():
    # threads 13x stiffer than the paper's 70 GPa break the explicit step's stability limit
    sc = Scenario().with_changes(net={"youngs_modulus_pa": 9e11},
                                 mission={"capture_duration_s": 1.0, "integrator": "reference"})
    out = simulate(sc, Actions(psi_deg=(60, 80, -80, -60), theta_deg=45))
    assert out.diverged and not out.success and out.failure == "diverged"
    assert out.cqi_settled == float("inf")
    assert out.to_dict()["cqi_settled"] is None  # JSON-safe
    assert out.sim_time_s < 15.0  # stopped where it blew up, long before the capture phase


def test_fast_integrator_reports_runaway_speed_as_divergence():
    # XPBD stays stable with those threads; its runaway detector is the same speed check, which a
    # 1 m/s limit trips as soon as the MUs leave at 2.5 m/s
    sc = Scenario().with_changes(mission={"max_speed_m_s": 1.0, "integrator": "fast"})
    out = simulate(sc, Actions(psi_deg=(60, 80, -80, -60), theta_deg=45))
    assert out.diverged and not out.success and out.sim_time_s <= 0.05 + 1e-9


def test_target_spin_and_z_offset_reach_the_model():
    sc = Scenario().with_changes(target={"z_offset_m": -3.0, "angular_velocity_rad_s": (0.0, 0.0, 0.05)})
    model = build_model(sc, m0_kg=2.5, thrust_n=8.9)
    assert np.allclose(model.initial.target_pos, (9.0, 0.0, -53.0))
    st = Stepper(model, sc)
    st.advance(int(round(2.0 / model.dt)), burning=False, closing=False, tether_locked=False, stop=False)
    # 2 s at 0.05 rad/s about Z: the cylinder's axis turned by 0.1 rad
    w, x, y, z = st.s.target_quat
    assert 2 * np.arctan2(np.linalg.norm([x, y, z]), w) == pytest.approx(0.1, rel=1e-4)



def test_the_settled_cqi_is_the_papers_formula_on_the_recorded_final_state(capture):
    """Recomputed here from the last recorded sample alone: the hull's volume and area summed facet by
    facet, the centre of mass from the model's masses (MUs at their recorded final mass), the paper's
    formula. The recording is float32, hence the 1e-5."""
    from scipy.spatial import ConvexHull

    from ocnet.model.system import build_model
    from ocnet.problems import default_scenario

    tr = capture.trajectory
    pts = np.concatenate([tr.net_pos[-1], tr.mu_pos[-1]]).astype(float)
    hull = ConvexHull(pts)
    inside = pts[hull.vertices].mean(axis=0)
    tri = pts[hull.simplices]  # (facets, 3, 3)
    volume = np.abs(np.einsum("ij,ij->i", tri[:, 0] - inside, np.cross(tri[:, 1] - inside, tri[:, 2] - inside))).sum() / 6
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    model = build_model(default_scenario(), m0_kg=2.5, thrust_n=8.9)
    mass = model.initial.mass[: model.n_net + 4].copy()
    mass[model.n_net:] = tr.mu_mass_kg[-1]
    com = (mass[:, None] * pts).sum(axis=0) / mass.sum()
    q = np.linalg.norm(com - tr.target_pos[-1])
    cqi = 0.1 * abs(volume - 125.3) / 125.3 + 0.1 * abs(area - 159.9) / 159.9 + 0.8 * q / 1.95
    assert tr.time_s[-1] == pytest.approx(capture.sim_time_s)
    assert capture.hull_volume_m3 == pytest.approx(volume, rel=1e-5) and capture.hull_area_m2 == pytest.approx(area, rel=1e-5)
    assert capture.com_distance_m == pytest.approx(q, rel=1e-5, abs=1e-6)
    assert capture.cqi_settled == pytest.approx(cqi, rel=1e-5)


@pytest.mark.parametrize("integrator", ["reference", "fast"])
def test_a_closing_pair_locks_below_the_lock_distance_and_not_above(integrator):
    """Two closing pairs set 1.9999 m and 2.01 m apart, everything else far apart and every thread slack:
    after one step of closing only the first is locked, at its own length, on that step."""
    sc = Scenario().with_changes(net={"side_length_m": 6.0, "stowed_side_length_m": 0.6},
                                 target={"position_m": (0.0, 0.0, -500.0)}, mission={"integrator": integrator})
    st = Stepper.holding(sc, Actions(psi_deg=(45, 135, -135, -45), theta_deg=30))
    st.model.thread_l0[:] = 1e3  # every thread slack: only the closing pull acts
    ring = st.model.ring
    angle = np.arange(12) * 2 * np.pi / 12
    st.s.pos[ring] = np.stack([40 * np.cos(angle), 40 * np.sin(angle), np.zeros(12)], axis=1)  # 21 m apart
    st.s.pos[ring[1]] = st.s.pos[ring[0]] + [1.9999, 0.0, 0.0]
    st.s.pos[ring[6]] = st.s.pos[ring[5]] + [0.0, 2.01, 0.0]
    st.s.vel[:] = 0.0
    st.advance(1, burning=False, closing=True, tether_locked=False, stop=False)
    assert st.s.locked.tolist() == [1] + [0] * 11
    # locked at its length when the rule was checked (before the step's motion on the reference, after it
    # on the fast integrator); one step of the 5 N pull moves a 10 g node by F/m·dt² ≤ 0.5 mm
    assert 1.9999 - 1e-3 < st.s.lock_len[0] <= 1.9999 + 1e-12
    assert st.s.lock_step[0] == 0.0 and np.linalg.norm(st.s.pos[ring[6]] - st.s.pos[ring[5]]) > 2.0


@pytest.mark.parametrize("m0", [2.03, 2.0])
def test_a_capture_that_burns_below_the_dry_mass_fails_for_that_alone_and_is_scored_so(m0):
    """Also at m₀ = the dry mass, the lower edge of the Case 2–3 box (empty tanks): flown and failed by
    the rule, not refused; below it, refused."""
    from ocnet.metrics import mission_reward

    a = Actions(psi_deg=(60, 90, -90, -60), theta_deg=40, m0_kg=m0)
    sc = Scenario()
    out = simulate(sc, a)
    assert out.cqi_settled <= 2.5 and out.locked_pairs >= 8  # the capture itself holds
    assert out.final_mu_mass_kg == pytest.approx(m0 - 0.0121 * out.burn_time_s, rel=1e-12)
    assert out.final_mu_mass_kg < 2.0
    assert not out.success and out.failure == f"final MU mass {out.final_mu_mass_kg:.3f} kg < dry mass 2 kg"
    expected = m0 - 1.2 * 0.0121 * out.burn_time_s - np.log((out.final_mu_mass_kg - 2.0) ** 2 + 1.0)
    assert mission_reward(out, a, sc) == pytest.approx(expected, rel=1e-12)  # no +10, no other penalty
    with pytest.raises(OcnetInputError, match=r"actions.m0_kg.*below the MU dry mass; allowed \[2, 1000\] kg"):
        simulate(sc, Actions(psi_deg=(60, 90, -90, -60), theta_deg=40, m0_kg=1.999))


@pytest.mark.parametrize("model", ["shell", "solid"])
def test_target_inertia_is_that_of_its_mass_distribution(model):
    """The principal moments against a Monte Carlo integral over the mass itself: points on the curved
    wall (a rocket stage's skin, the default) or through the volume (``inertia_model = "solid"``)."""
    from ocnet.model.system import target_inertia

    m, r, length = 9000.0, 1.95, 11.0
    rng = np.random.default_rng(0)
    n = 400_000
    phi = rng.uniform(0.0, 2 * np.pi, n)
    rho = np.full(n, r) if model == "shell" else r * np.sqrt(rng.uniform(0.0, 1.0, n))
    x, z, y = rho * np.cos(phi), rho * np.sin(phi), rng.uniform(-length / 2, length / 2, n)
    sampled = m * np.array([np.mean(y**2 + z**2), np.mean(x**2 + z**2), np.mean(x**2 + y**2)])
    np.testing.assert_allclose(target_inertia(m, r, length, model), sampled, rtol=0.01)
    built = build_model(Scenario().with_changes(target={"inertia_model": model}), m0_kg=2.5, thrust_n=8.9)
    np.testing.assert_allclose(built.target_inertia, target_inertia(m, r, length, model))
