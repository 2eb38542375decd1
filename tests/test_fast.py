"""The fast (XPBD) integrator against the explicit reference, its convergence, and the ignition cache."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import rewrite_entry
from ocnet import Actions, Scenario, simulate
from ocnet.problems import known_good_actions
from ocnet.problems.agreement import TARGETS, agreement_cases
from ocnet.sim.batch import simulate_many
from ocnet.sim.cache import DeploymentCache, deployment_keys
from ocnet.sim.mission import Stepper

KG = known_good_actions()


@pytest.fixture(scope="module")
def pairs():
    """Each agreement scenario flown on both integrators (10 missions on 2 workers)."""
    fast, ref = agreement_cases("fast"), agreement_cases("reference")
    names = list(TARGETS)
    res = simulate_many([fast[n] for n in names] + [ref[n] for n in names], workers=2, reuse_deployment=False)
    return {n: (res[k], res[len(names) + k]) for k, n in enumerate(names)}


@pytest.mark.parametrize("name", list(TARGETS))
def test_fast_agrees_with_reference(pairs, name):
    """Scenario by scenario, what the approach decides agrees tightly: burn time, fuel, whether the
    closing distance was reached; captures stay captures with N_L >= 8 and the miss stays a miss.
    (The settled CQI of one scenario is not compared to a tolerance: the capture phase is chaotic and
    the reference disagrees with itself by up to 340 % when only its step changes; see BENCHMARKS.md.
    Its distribution is compared in the next test.)"""
    fast, ref = pairs[name]
    assert not fast.diverged and not ref.diverged
    # (measured: at most 0.006 % apart; 0.1 %, a burn-time error of 5 ms, still separates the integrators
    # from a mistake in the thrust or the closing-distance test)
    assert fast.burn_time_s == pytest.approx(ref.burn_time_s, rel=1e-3)
    assert fast.fuel_per_mu_kg == pytest.approx(ref.fuel_per_mu_kg, rel=1e-3)
    assert fast.closing_triggered == ref.closing_triggered
    if name == "miss":
        assert not fast.success and not ref.success
        assert fast.cqi_settled > 20 and ref.cqi_settled > 20
    else:  # each is a capture on both (BENCHMARKS.md's agreement table), not merely near one
        assert fast.success and ref.success
        assert fast.locked_pairs >= 8 and ref.locked_pairs >= 8 and fast.cqi_settled <= 2.5 and ref.cqi_settled <= 2.5


def test_fast_and_reference_capture_statistics_agree():
    """Over eight noisy targets, the two integrators give the same capture statistics."""
    from ocnet.problems.targets import HELD_OUT, TargetDistribution

    zs = [p["z_position_m"] + 50.0 for p in TargetDistribution().sample(8, 11, HELD_OUT)]
    jobs = [(Scenario().with_changes(target={"z_offset_m": float(z)}, mission={"integrator": integ}), KG)
            for integ in ("fast", "reference") for z in zs]
    res = simulate_many(jobs, workers=2)
    fast, ref = res[:8], res[8:]
    assert abs(sum(o.success for o in fast) - sum(o.success for o in ref)) <= 2
    cf = np.median([o.cqi_settled for o in fast])
    cr = np.median([o.cqi_settled for o in ref])
    assert 1 / 1.5 < cf / cr < 1.5
    assert abs(np.mean([o.locked_pairs for o in fast]) - np.mean([o.locked_pairs for o in ref])) < 1.5
    for f, r in zip(fast, ref):
        assert f.burn_time_s == pytest.approx(r.burn_time_s, rel=0.01)


def test_deployment_state_agrees_with_reference():
    """During deployment the MUs and the net's centre of mass agree with the reference to about 1 cm
    after 4 s (8 m of flight) and a few cm after 15 s, at every fast step from 2 ms down. (Measured:
    the gap stays ~1 cm at 4 s from 2 ms to 0.1 ms: a step that does not resolve the threads,
    h·ω > 1, leaves an error at the first snaps that the deployment's chaos then carries; the next
    test shows the convergence once the step resolves them; BENCHMARKS.md.)"""
    def deployed(T, integrator, **mission):
        sc = Scenario().with_changes(mission={"integrator": integrator, **mission})
        st = Stepper.holding(sc, KG)
        st.advance(int(round(T / st.model.dt)), burning=False, closing=False, tether_locked=False, stop=False)
        n = st.model.n_net
        return st.s.pos[n:n + 4].copy(), st.s.pos[:n].mean(axis=0)

    for T, tol in ((4.0, 0.02), (15.0, 0.06)):
        ref_mu, ref_com = deployed(T, "reference")
        for h in (2e-3, 1e-3, 5e-4):
            mu, com = deployed(T, "fast", fast_time_step_s=h)
            assert np.linalg.norm(mu - ref_mu, axis=1).max() < tol
            assert np.linalg.norm(com - ref_com) < tol


def test_fast_deployment_converges_to_the_reference_at_first_order_once_the_step_resolves_the_threads():
    """A 6 m net of the default mesh at its first snaps (0.6 s, before the deployment's chaos grows
    differences): once h·ω of its threads (ω ≈ 7 400 rad/s) is below 0.4 the nodes' RMS gap from the
    reference halves with the step (measured orders 1.00, 0.94, 0.95 from 50 µs to 6.25 µs; 0.1–0.6 at
    1 ms–0.1 ms, where XPBD holds the threads nearly rigid). The truth (reference at 3.125 µs) sits
    ≥ 10× below the smallest gap (its own step-halving gap: 0.035 mm against 1.1 mm)."""
    def nodes(integrator, h):
        sc = Scenario().with_changes(net={"side_length_m": 6.0, "stowed_side_length_m": 0.6}).flown_by(integrator, h)
        st = Stepper.holding(sc, KG)
        st.advance(int(round(0.6 / h)), burning=False, closing=False, tether_locked=False, stop=False)
        return st.s.pos[: st.model.n_net].copy()

    truth = nodes("reference", 3.125e-6)
    gap = lambda pos: float(np.sqrt(np.mean(np.sum((pos - truth) ** 2, axis=1))))  # noqa: E731
    gaps = [gap(nodes("fast", h)) for h in (5e-5, 2.5e-5, 1.25e-5, 6.25e-6)]
    assert all(coarse / fine >= 1.8 for coarse, fine in zip(gaps, gaps[1:])), gaps
    assert gap(nodes("reference", 6.25e-6)) < gaps[-1] / 10


def test_burn_time_converges_as_the_fast_step_halves():
    burns = [simulate(Scenario().with_changes(mission={"fast_time_step_s": h}), KG).burn_time_s
             for h in (2e-3, 1e-3, 5e-4)]
    ref = simulate(Scenario().with_changes(mission={"integrator": "reference"}), KG).burn_time_s
    errs = [abs(b - ref) for b in burns]
    assert errs[-1] <= errs[0] and errs[-1] < 1e-3 * ref


def test_cached_deployment_is_bit_identical_and_serves_every_z_offset():
    cache = DeploymentCache()
    first = simulate(Scenario(), KG, deployment_cache=cache)
    assert not first.deployment_cached and cache.misses == 1
    for z in (0.0, 3.0):
        sc = Scenario().with_changes(target={"z_offset_m": z})
        fresh = simulate(sc, KG)
        cached = simulate(sc, KG, deployment_cache=cache)
        assert cached.deployment_cached
        assert cached.mission_dict() == fresh.mission_dict()
    assert cache.hits == 2
    # the target's nominal Z (not its offset) sets the tether's nominal length and the chaser's mass: a
    # deployment of another nominal Z is not served (the sensitivity study moves it; it was, before)
    t = Scenario().target
    sc = Scenario().with_changes(target={"position_m": (t.position_m[0], t.position_m[1], t.position_m[2] - 3.0)})
    moved = simulate(sc, KG, deployment_cache=cache)
    assert not moved.deployment_cached and moved.mission_dict() == simulate(sc, KG).mission_dict()
    # another m0 or another thrust angle: angles do not matter, m0 does
    other_angles = Actions(psi_deg=(50, 70, -70, -50), theta_deg=40)
    assert simulate(Scenario(), other_angles, deployment_cache=cache).deployment_cached
    assert not simulate(Scenario(), Actions(KG.psi_deg, KG.theta_deg, m0_kg=2.3), deployment_cache=cache).deployment_cached
    # the closing mechanism and the contact law do not act before ignition on a net that never touched the
    # target: one deployment serves them all, bit for bit (the sensitivity study varies both)
    sc = Scenario().with_changes(closing={"force_n": 8.0}, contact={"friction_coefficient": 0.1,
                                                                    "frequency_rad_s": 3000.0, "damping_ratio": 0.7})
    fresh, cached = simulate(sc, KG), simulate(sc, KG, deployment_cache=cache)
    assert cached.deployment_cached and cached.mission_dict() == fresh.mission_dict()
    assert fresh.mission_dict() != first.mission_dict()  # and they do act in the capture


def test_cache_keys_and_disk_entries(tmp_path):
    s = Scenario()
    free, full = deployment_keys(s, 2.5)
    free2, full2 = deployment_keys(s.with_changes(target={"z_offset_m": 1.0}), 2.5)
    assert free == free2 and full != full2
    assert deployment_keys(s.with_changes(target={"angular_velocity_rad_s": (0.0, 0.1, 0.0)}), 2.5)[0] != free
    assert deployment_keys(s, 2.4)[0] != free
    other_law = s.with_changes(closing={"force_n": 8.0}, contact={"friction_coefficient": 0.1})
    assert deployment_keys(other_law, 2.5)[0] == free and deployment_keys(other_law, 2.5)[1] != full
    assert deployment_keys(s.with_changes(closing={"force_n": 8.0}), 2.5)[1] == full
    assert deployment_keys(s.with_changes(net={"node_radius_m": 0.08}), 2.5)[0] != free  # decides the touching
    disk = DeploymentCache(tmp_path)
    simulate(s, KG, deployment_cache=disk)
    assert len(list(tmp_path.glob("free-*.npz"))) == 1
    assert simulate(s, KG, deployment_cache=DeploymentCache(tmp_path)).deployment_cached  # a new process would


def test_the_disk_cache_keeps_to_its_budget_dropping_the_least_recently_used(tmp_path):
    import time

    s = Scenario()
    mem = DeploymentCache()
    simulate(s, KG, deployment_cache=mem)
    state = mem.lookup(s, KG.m0_kg)
    cache = DeploymentCache(tmp_path, max_disk_bytes=10**12)
    m0s = (2.00, 2.01, 2.02, 2.03, 2.04)
    cache.store(s, m0s[0], state)
    size = sum(f.stat().st_size for f in tmp_path.glob("*.npz"))
    cache.max_disk_bytes = int(4.5 * size)  # room for four entries
    for m0 in m0s[1:4]:
        time.sleep(0.02)
        cache.store(s, m0, state)
    time.sleep(0.02)
    assert DeploymentCache(tmp_path).lookup(s, m0s[0]) is not None  # read: now the most recently used
    time.sleep(0.02)
    cache.store(s, m0s[4], state)  # five entries: over the budget, down to 3/4 of it (three)
    fresh = DeploymentCache(tmp_path)
    assert [fresh.lookup(s, m0) is not None for m0 in m0s] == [True, False, False, True, True]
    assert sum(f.stat().st_size for f in tmp_path.glob("*.npz")) == 3 * size <= cache.max_disk_bytes


@pytest.mark.parametrize("value", ["nan", "0", "-5", "lots", "inf", "1e-300", "0.5"])
def test_a_bad_disk_budget_is_refused_naming_it(tmp_path, monkeypatch, capsys, value):
    """By the cache with a directory, and by every command before any work (one line, exit 2); a
    memory-only cache never reads it."""
    from ocnet.cli import main
    from ocnet.errors import OcnetInputError

    monkeypatch.setenv("OCNET_CACHE_MAX_MB", value)
    with pytest.raises(OcnetInputError, match="^OCNET_CACHE_MAX_MB: "):
        DeploymentCache(tmp_path)
    assert DeploymentCache().max_disk_bytes == 0
    assert main(["simulate", "--out", str(tmp_path / "run"), "--json"]) == 2 and not (tmp_path / "run").exists()
    err = capsys.readouterr().err
    assert err.startswith("ocnet simulate: error: OCNET_CACHE_MAX_MB: ") and err.count("\n") == 1
    monkeypatch.setenv("OCNET_CACHE_MAX_MB", "100")
    assert DeploymentCache(tmp_path).max_disk_bytes == 100_000_000


def test_deployment_that_touches_the_target_is_keyed_on_it():
    near = Scenario().with_changes(net={"side_length_m": 6.0, "stowed_side_length_m": 0.6},
                                   target={"position_m": (0.0, 0.0, -6.0)},
                                   thrusters={"ignition_time_s": 4.0})
    cache = DeploymentCache()
    simulate(near, KG, deployment_cache=cache)
    moved = near.with_changes(target={"z_offset_m": 1.0})
    assert not simulate(moved, KG, deployment_cache=cache).deployment_cached
    assert simulate(near, KG, deployment_cache=cache).deployment_cached


# ---------------------------------------------------------------- a cache that is only a cache
def _entry(tmp_path, scenario=None):
    """A disk cache in ``tmp_path`` holding the known-good deployment of ``scenario``; its file."""
    sc = scenario or Scenario()
    simulate(sc, KG, deployment_cache=DeploymentCache(tmp_path))
    (path,) = tmp_path.glob("free-*.npz")
    return path


@pytest.fixture(scope="module")
def uncached():
    """The known-good mission of the default scenario flown with no cache."""
    return simulate(Scenario(), KG).mission_dict()


def _served(folder, like=None) -> bool:
    return DeploymentCache(folder).lookup(Scenario(), KG.m0_kg, like=like) is not None


REFUSED_BY = {"a changed value": "digest", "another net": "model", "float32 positions": "model",
              "nan positions": "values", "infinite velocities": "values"}
"""The damages that only one check can refuse: the digest (a value changed, not signed anew), or — signed
anew, so the digest passes — the comparison with the model's state (shape, dtype) or the values."""


@pytest.mark.parametrize("damage", ["truncated", "not a zip", "a changed value", "nan positions", "infinite velocities",
                                    "another net", "float32 positions", "another key", "a folder", "a field missing"])
def test_a_damaged_entry_is_a_miss_and_the_mission_flies_its_deployment(tmp_path, damage, uncached):
    """Never trusted, never a crash: a torn file, garbage, a value changed under the old digest, NaN or
    infinity signed anew, a state of another model signed anew (a 7 x 7 net's, or float32 positions, under
    the default's key), a good entry copied under another key's name, a folder, a missing array — each
    read as a miss, by the check named in REFUSED_BY where only one can refuse it; the mission equals one
    flown with no cache, and the store puts a good entry in its place."""
    from ocnet.model.system import build_model

    like = build_model(Scenario(), m0_kg=KG.m0_kg, thrust_n=KG.thrust_n).initial  # what a mission asks with
    path = _entry(tmp_path)
    with np.load(path) as data:
        pos, vel = data["pos"].copy(), data["vel"].copy()
    rewrite_entry(path, sign=True)
    assert _served(tmp_path, like)  # signed anew by the test, the whole entry is served: its signing is the cache's
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "not a zip":
        path.write_bytes(b"not an npz at all")
    elif damage == "a changed value":
        pos[5, 1] += 0.25
        rewrite_entry(path, pos=pos)
    elif damage == "nan positions":
        pos[5, 1] = np.nan
        rewrite_entry(path, sign=True, pos=pos)
    elif damage == "infinite velocities":
        vel[7, 2] = -np.inf
        rewrite_entry(path, sign=True, vel=vel)
    elif damage == "another net":
        small = tmp_path / "small"
        other = _entry(small, Scenario().with_changes(net={"side_length_m": 6.0, "stowed_side_length_m": 0.6}))
        with np.load(other) as data:
            rewrite_entry(path, sign=True, **{k: data[k] for k in data.files if k != "_key"})
    elif damage == "float32 positions":
        rewrite_entry(path, sign=True, pos=pos.astype(np.float32))
    elif damage == "another key":
        rewrite_entry(path, _key=np.array("free-" + "0" * 24))
    elif damage == "a folder":
        path.unlink()
        path.mkdir()
    else:
        rewrite_entry(path, drop=("lock_c",))
    cache = DeploymentCache(tmp_path)
    assert cache.lookup(Scenario(), KG.m0_kg, like=like) is None
    check = REFUSED_BY.get(damage)
    if check == "digest":  # the very same arrays, signed anew, are served: it was the digest
        twin = tmp_path / "signed"
        twin.mkdir()
        (twin / path.name).write_bytes(path.read_bytes())
        rewrite_entry(twin / path.name, sign=True)
        assert _served(twin, like)
    elif check == "model":  # looked up without the model's state it is served: it was the comparison
        assert _served(tmp_path)
    elif check == "values":  # of the model's shapes and dtypes, yet refused even without them: the values
        assert not _served(tmp_path)
    out = simulate(Scenario(), KG, deployment_cache=cache)
    assert not out.deployment_cached and out.mission_dict() == uncached
    if damage != "a folder":
        assert _served(tmp_path)  # replaced by a good one


def test_pruning_removes_only_entries_the_cache_wrote(tmp_path):
    """A user's own .npz, a file named like an entry but not written by the cache, and a folder are left
    alone however small the budget; the cache's own least recently used entries go."""
    import time

    s = Scenario()
    mem = DeploymentCache()
    simulate(s, KG, deployment_cache=mem)
    state = mem.lookup(s, KG.m0_kg)
    np.savez(tmp_path / "my_results.npz", x=np.arange(10000.0))
    np.savez(tmp_path / ("free-" + "a" * 24 + ".npz"), x=np.arange(10000.0))  # looks like one, is not
    (tmp_path / ("full-" + "b" * 24 + ".npz")).mkdir()
    mine = {p.name: p.read_bytes() for p in tmp_path.glob("*.npz") if p.is_file()}
    cache = DeploymentCache(tmp_path, max_disk_bytes=1)  # every store is over the budget
    for m0 in (2.00, 2.01, 2.02):
        time.sleep(0.02)
        cache.store(s, m0, state)
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.npz") if p.name in mine} == mine
    assert (tmp_path / ("full-" + "b" * 24 + ".npz")).is_dir()
    assert [DeploymentCache(tmp_path).lookup(s, m0) is not None for m0 in (2.00, 2.01, 2.02)] == [False, False, True]


def test_an_unwritable_cache_folder_means_no_disk_cache_said_once(tmp_path, capsys):
    """``$OCNET_CACHE_DIR`` naming a file: the command still flies (from memory), with one warning."""
    import subprocess
    import sys

    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    cache = DeploymentCache(blocker / "deployments")
    simulate(Scenario(), KG, deployment_cache=cache)
    simulate(Scenario().with_changes(target={"z_offset_m": 1.0}), KG, deployment_cache=cache)
    err = capsys.readouterr().err
    assert err.count("cannot be written") == 1 and cache.directory is None and blocker.read_text() == "not a folder"
    assert simulate(Scenario(), KG, deployment_cache=cache).deployment_cached  # the memory still serves
    r = subprocess.run([sys.executable, "-m", "ocnet.cli", "simulate", "--reuse-deployment", "--json"],
                       env={**__import__("os").environ, "OCNET_CACHE_DIR": str(blocker)}, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert len([line for line in r.stderr.splitlines() if "warning" in line]) == 1
