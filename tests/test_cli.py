"""The ``ocnet`` command line: JSON output, run directories, refusals with exit code 2, light start-up."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

OCNET = [sys.executable, "-m", "ocnet.cli"]
JSON_KEYS = {"cqi_settled", "locked_pairs", "fuel_per_mu_kg", "final_mu_mass_kg", "burn_time_s", "sim_time_s",
             "closing_triggered", "success", "diverged", "wall_time_s"}


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run([*OCNET, *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


def test_help_does_not_import_heavy_libraries():
    code = ("import sys, ocnet.cli\n"
            "try:\n    ocnet.cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'casadi', 'numba', 'skopt') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert "simulate" in out.stdout


def test_simulate_does_not_import_torch_sb3_or_casadi():
    # the whole command, mission included
    code = ("import sys, ocnet.cli\n"
            "assert ocnet.cli.main(['simulate', '--json']) == 0\n"
            "print(sorted(m for m in ('torch', 'stable_baselines3', 'casadi', 'skopt', 'gymnasium') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[0])["success"] is True
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_simulate_json_and_run_directory(tmp_path):
    out_dir = tmp_path / "run"
    res = run("simulate", "--json", "--plot", "--out", str(out_dir), "--record-interval", "0.2")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert JSON_KEYS <= set(data)
    assert data["success"] is True and data["diverged"] is False
    assert data["cqi_settled"] <= 2.5 and data["locked_pairs"] >= 8
    for name in ("outcome.json", "scenario.toml", "manifest.json", "snapshots.png", "cqi.png", "mu_tracks.png",
                 "trajectory.npz"):
        assert (out_dir / name).stat().st_size > 0, name
    manifest = json.loads((out_dir / "manifest.json").read_text())
    assert manifest["versions"]["numpy"] and "seed" in manifest and "git_commit" in manifest
    assert manifest["command"] == "simulate"
    assert manifest["settings"]["actions"]["psi_deg"] == data["actions"]["psi_deg"]
    assert json.loads((out_dir / "outcome.json").read_text())["cqi_settled"] == data["cqi_settled"]


def test_simulate_table_and_flags_reach_the_model():
    """Every flag reaches the mission: the command's JSON is the in-process mission of the same
    scenario and actions, bit for bit; and the table prints that miss as one."""
    from ocnet import Actions, simulate
    from ocnet.problems import default_scenario

    flags = ["--psi", "180", "180", "180", "180", "--theta", "120", "--m0", "2.4", "--thrust", "7.5", "--z-offset", "2"]
    res = run("simulate", *flags, "--json")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    mine = simulate(default_scenario().with_changes(target={"z_offset_m": 2.0}),
                    Actions(psi_deg=(180, 180, 180, 180), theta_deg=120, m0_kg=2.4, thrust_n=7.5)).mission_dict()
    assert {k: data[k] for k in mine} == mine and data["z_offset_m"] == 2.0
    # thrusting away, the burn ends at the closest approach (within a second), its fuel at 7.5 N
    assert data["burn_end"] == "closest_approach" and 0.0 < data["burn_time_s"] < 2.0
    assert data["fuel_per_mu_kg"] == pytest.approx(0.0121 * 7.5 / 8.9 * data["burn_time_s"], rel=1e-9)
    table = run("simulate", *flags)
    assert table.returncode == 0, table.stderr
    assert f"no (settled CQI {data['cqi_settled']:.2f} > 2.5" in table.stdout
    assert f"missed: closest approach passed at t = {15.0 + data['burn_time_s']:.2f} s" in table.stdout


@pytest.mark.parametrize(
    "args, field",
    [
        (["--psi", "10", "20", "30", "nan", "--theta", "40"], "actions.psi_deg[3]"),
        (["--theta", "inf"], "actions.theta_deg"),
        (["--theta", "200"], "actions.theta_deg"),
        (["--m0", "1.5"], "actions.m0_kg"),
        (["--thrust", "-3"], "actions.thrust_n"),
        (["--z-offset", "nan"], "target.z_offset_m"),
        (["--record-interval", "0"], "--record-interval"),
    ],
)
def test_bad_flags_exit_2_naming_the_field(tmp_path, args, field):
    out_dir = tmp_path / "never"
    res = run("simulate", *args, "--out", str(out_dir), "--plot")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and ("allowed" in lines[0] or "must" in lines[0])
    assert not out_dir.exists(), "nothing may be written for refused input"


def test_broken_scenario_file_and_unknown_flag_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[net]\nside_length_m = 22.0\n")
    res = run("simulate", "--scenario", str(bad))
    assert res.returncode == 2 and "field missing" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    res = run("simulate", "--bogus")
    assert res.returncode == 2 and "--bogus" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    res = run("simulate", "--psi", "1", "2")
    assert res.returncode == 2 and "--psi" in res.stderr


def test_simulate_integrator_flag_and_deployment_reuse(tmp_path):
    env = {**os.environ, "OCNET_CACHE_DIR": str(tmp_path / "cache")}

    def sim(*args):
        res = subprocess.run([*OCNET, "simulate", "--json", *args], capture_output=True, text=True, env=env, timeout=600)
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)

    ref = sim("--integrator", "reference")
    assert ref["integrator"] == "reference" and ref["time_step_s"] == 1e-4
    first = sim("--reuse-deployment")
    second = sim("--reuse-deployment", "--z-offset", "1.5")
    plain = sim("--z-offset", "1.5")
    assert first["integrator"] == "fast" and first["time_step_s"] == 1e-3
    assert not first["deployment_cached"] and second["deployment_cached"] and not plain["deployment_cached"]
    assert second["cqi_settled"] == plain["cqi_settled"]
    assert plain["compile_time_s"] >= 0 and plain["wall_time_s"] > 0
