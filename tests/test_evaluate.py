"""``ocnet evaluate``: the robustness campaign, its files, and resuming a killed run."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import finish, kill_when, start
from ocnet import Actions, Scenario, simulate
from ocnet.files import read_jsonl
from ocnet.metrics import mission_reward
from ocnet.outcome import VOLATILE_FIELDS
from ocnet.problems.targets import HELD_OUT, TargetDistribution, scenario_for

OCNET = [sys.executable, "-m", "ocnet.cli", "evaluate", "--psi", "60", "80", "-80", "-60", "--theta", "45"]


def _run(*args, check=True):
    res = subprocess.run([*OCNET, *args], capture_output=True, text=True, timeout=600)
    if check:
        assert res.returncode == 0, res.stderr
    return res


def _strip(rec):
    out = dict(rec)
    out["outcome"] = {k: v for k, v in rec["outcome"].items() if k not in VOLATILE_FIELDS}
    return out


def test_campaign_json_files_and_noise(tmp_path):
    out = tmp_path / "ev"
    res = _run("--samples", "6", "--seed", "3", "--workers", "2", "--json", "--out", str(out))
    summary = json.loads(res.stdout)
    recs = read_jsonl(out / "evaluations.jsonl")
    # the summary is the log's, and the log's missions are the ones flown here independently
    outs = [r["outcome"] for r in sorted(recs, key=lambda r: r["index"])]
    assert summary["samples"] == 6 and summary["successes"] == sum(o["success"] for o in outs)
    assert summary["success_rate"] == summary["successes"] / 6
    assert summary["mean_fuel_per_mu_kg"] == pytest.approx(np.mean([o["fuel_per_mu_kg"] for o in outs]), rel=1e-12)
    kg = Actions(psi_deg=(60, 80, -80, -60), theta_deg=45)
    for r in sorted(recs, key=lambda r: r["index"])[:2]:
        mine = simulate(scenario_for(Scenario(), r["params"]), kg)
        assert {k: r["outcome"][k] for k in mine.mission_dict()} == mine.mission_dict()
        assert r["reward"] == pytest.approx(mission_reward(mine, kg, Scenario()), rel=1e-12)
    assert sorted(r["index"] for r in recs) == list(range(6))
    zs = {r["index"]: r["z_offset_m"] for r in recs}
    # the held-out stream: the very targets a policy evaluation with --seed 3 flies
    assert np.allclose([zs[i] for i in range(6)],
                       [p["z_position_m"] + 50.0 for p in TargetDistribution().sample(6, 3, HELD_OUT)])
    assert all(-5.0 <= z <= 5.0 for z in zs.values())
    for name in ("manifest.json", "scenario.toml", "summary.json", "captures_vs_z.png", "distributions.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "manifest.json").read_text())["seed"] == 3


def test_killed_campaign_resumes_without_repeating_or_losing(tmp_path):
    full = tmp_path / "full"
    uninterrupted = start([*OCNET, "--samples", "8", "--seed", "5", "--workers", "1", "--no-plot", "--out", str(full)])
    part = tmp_path / "part"
    log = part / "evaluations.jsonl"
    kill_when([*OCNET, "--samples", "8", "--seed", "5", "--workers", "1", "--no-plot", "--out", str(part)],
              lambda: len(read_jsonl(log)) >= 3)
    assert finish(uninterrupted).returncode == 0
    before = read_jsonl(log)
    assert 3 <= len(before) < 8, "the kill should land mid-campaign"
    res = _run("--samples", "8", "--seed", "5", "--workers", "1", "--no-plot", "--out", str(part), "--resume", "--json")
    summary = json.loads(res.stdout)
    assert summary["resumed_from"] == len(before)
    after = read_jsonl(log)
    assert sorted(r["index"] for r in after) == list(range(8))  # nothing repeated, nothing lost
    assert after[: len(before)] == before  # finished records untouched
    by_index = {r["index"]: _strip(r) for r in after}
    assert [by_index[i] for i in range(8)] == [_strip(r) for r in sorted(read_jsonl(full / "evaluations.jsonl"),
                                                                         key=lambda r: r["index"])]


def test_resume_refuses_other_settings_and_reuse_needs_resume(tmp_path):
    out = tmp_path / "ev"
    _run("--samples", "2", "--seed", "1", "--workers", "1", "--no-plot", "--out", str(out))
    res = _run("--samples", "2", "--seed", "2", "--out", str(out), "--resume", check=False)
    assert res.returncode == 2 and "--resume (seed)" in res.stderr
    res = _run("--samples", "2", "--seed", "1", "--out", str(out), check=False)
    assert res.returncode == 2 and "--resume" in res.stderr
    res = _run("--samples", "0", "--out", str(tmp_path / "x"), check=False)
    assert res.returncode == 2 and "--samples" in res.stderr
