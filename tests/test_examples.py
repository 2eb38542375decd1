"""Every tutorial runs end to end (in its fast mode), so they never rot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_01_simulate_capture(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "01_simulate_capture.py"), "--fast", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "success                  yes" in res.stdout
    for name in ("snapshots.png", "cqi.png", "mu_tracks.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_02_bayesian_optimisation(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "02_bayesian_optimisation.py"), "--fast", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "verified: success True" in res.stdout
    assert (tmp_path / "fast" / "convergence.png").stat().st_size > 10_000


def test_03_reduced_order_ipopt(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "03_reduced_order_ipopt.py"), "--fast", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.count("IPOPT: Solve_Succeeded") == 2
    assert (tmp_path / "approach_case3.png").stat().st_size > 10_000


def test_04_case3_pipeline(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "04_case3_pipeline.py"), "--fast", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "verified: success True" in res.stdout and "F = 5.0" in res.stdout
    assert (tmp_path / "fast" / "bo" / "convergence.png").stat().st_size > 10_000


def test_05_distill_ppo(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "05_distill_ppo.py"), "--fast", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "cloned" in res.stdout and "policy inference" in res.stdout
    assert (tmp_path / "fast" / "train" / "policy.zip").exists()
    assert (tmp_path / "fast" / "evaluate" / "result.json").exists()


def test_06_closed_loop(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "06_closed_loop.py"), "--fast", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "LQR       success True" in res.stdout and "open loop success False" in res.stdout
    assert (tmp_path / "lqr_mu_tracks.png").stat().st_size > 10_000


def test_07_capture_aware_planning(tmp_path):
    res = subprocess.run([sys.executable, str(EXAMPLES / "07_capture_aware_planning.py"), "--fast", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Case 1, learned  " in res.stdout and "robust Case 1 plan (2 targets)" in res.stdout
    assert "on 4 held-out targets" in res.stdout
    assert "robust BO (3 targets per evaluation): 6 evaluations" in res.stdout
    assert (tmp_path / "robust-bo-fast" / "bo" / "evaluations.jsonl").exists()
    assert (tmp_path / "reliability.png").stat().st_size > 10_000
