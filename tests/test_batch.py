"""Batches of missions: local process pool and a real Dask LocalCluster; failures stay in their slot."""

from __future__ import annotations

import pytest

from ocnet import Actions, Scenario
from ocnet.problems import known_good_actions
from ocnet.sim.batch import MissionError, simulate_many

KG = known_good_actions()
SHORT = {"capture_duration_s": 2.0}


def _jobs():
    good = [(Scenario().with_changes(target={"z_offset_m": z}, mission=SHORT), KG) for z in (-2.0, 2.0)]
    too_light = (Scenario(), Actions(KG.psi_deg, KG.theta_deg, m0_kg=1.9))  # below the 2 kg dry mass
    diverging = (Scenario().with_changes(net={"youngs_modulus_pa": 9e11},
                                         mission={"integrator": "reference", **SHORT}), KG)
    return [good[0], too_light, diverging, good[1]]


def _check(results, serial):
    assert len(results) == 4
    assert isinstance(results[1], MissionError) and "actions.m0_kg" in results[1].message
    assert results[2].diverged and not results[2].success
    for k in (0, 3):
        assert not results[k].diverged
        # the same mission in another process gives the same numbers
        assert results[k].cqi_settled == serial[k].cqi_settled
        assert results[k].burn_time_s == serial[k].burn_time_s


@pytest.fixture(scope="module")
def serial():
    return simulate_many(_jobs(), workers=1)


def test_process_pool_keeps_every_slot(serial):
    seen = []
    results = simulate_many(_jobs(), workers=2, on_result=lambda i, r: seen.append(i))
    assert sorted(seen) == [0, 1, 2, 3]
    _check(results, serial)


def test_dask_local_cluster(serial):
    import distributed  # a declared dependency (ocnet[dask]): it must be there, and run

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        results = simulate_many(_jobs(), scheduler=cluster.scheduler_address)
    _check(results, serial)


def test_a_sigkilled_campaign_leaves_no_pool_workers_behind(tmp_path):
    """Only the main process is killed (SIGKILL, not its process group, as an out-of-memory killer or
    a crashed shell does): its pool workers end by themselves instead of flying on, orphaned."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import psutil

    cmd = [sys.executable, "-m", "ocnet.cli", "evaluate", "--psi", "60", "80", "-80", "-60", "--theta", "45",
           "--samples", "40", "--workers", "2", "--no-progress", "--out", str(tmp_path / "ev")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        main = psutil.Process(proc.pid)
        deadline = time.time() + 120
        while time.time() < deadline and len(main.children()) < 2:
            time.sleep(0.05)
        workers = main.children()
        assert len(workers) >= 2, "the campaign never started its pool"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        gone, alive = psutil.wait_procs(workers, timeout=10)
        assert alive == [], [p.pid for p in alive]
    finally:
        with __import__("contextlib").suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
