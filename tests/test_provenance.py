"""Shipped artefacts name the model they were made on, and flying one on another model says so in one
line (ocnet.solvers.provenance)."""

from __future__ import annotations

import json

import pytest

from ocnet import Scenario
from ocnet.problems import POLICY_DIR
from ocnet.solvers import provenance
from ocnet.solvers.capture_model import shipped_capture_model
from ocnet.solvers.provenance import check_model, model_mismatch, policy_record

MASSLESS = Scenario().with_changes(tether={"mass_model": "massless"})
MADE_ON = {"ppo_case1": "massless", "ppo_case1_table": "massless", "ppo_case2_table": "massless",
           "ppo_case3_table": "massless", "ppo_feedback": "discretised"}
"""The tether each shipped policy was made on: its recorded git_commit's default."""


def test_the_model_digest_is_the_physics_not_the_target_or_the_sensing():
    base = Scenario().model_digest()
    assert Scenario().with_changes(target={"z_offset_m": 3.0}, sensing={"noise_scale": 2.0}).model_digest() == base
    assert MASSLESS.model_digest() != base
    assert Scenario().with_changes(closing={"force_n": 10.0}).model_digest() != base


@pytest.mark.parametrize("name", sorted(MADE_ON))
def test_every_shipped_policy_names_its_model(name):
    record = policy_record(POLICY_DIR / f"{name}.zip")
    model = record["model"]
    assert model["tether_mass_model"] == MADE_ON[name]
    made = Scenario().with_changes(tether={"mass_model": MADE_ON[name]})
    assert model["digest"] == made.model_digest()
    assert model_mismatch(record, made) is None
    other = MASSLESS if MADE_ON[name] == "discretised" else Scenario()
    assert "tether" in model_mismatch(record, other)


def test_flying_an_artefact_on_another_model_warns_once_in_one_line(capsys, monkeypatch):
    monkeypatch.setattr(provenance, "_WARNED", set())
    record = shipped_capture_model().record
    assert check_model("the capture model", record, MASSLESS) is None  # made on the massless line
    assert capsys.readouterr().err == ""
    why = check_model("the capture model", record, Scenario())
    assert why == "it was made on the massless tether, this scenario flies the discretised one"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ocnet: warning: the capture model: " + why)
    check_model("the capture model", record, Scenario())
    assert capsys.readouterr().err == ""  # once per process


def test_an_artefact_without_a_model_entry_is_not_judged(tmp_path, capsys):
    (tmp_path / "mine.json").write_text(json.dumps({"what": "a user's policy"}))
    assert check_model("mine", policy_record(tmp_path / "mine.zip"), Scenario()) is None
    assert policy_record(tmp_path / "absent.zip") is None
    assert capsys.readouterr().err == ""


def test_the_policy_study_reports_the_shipped_policys_model_mismatch(capsys, monkeypatch):
    pytest.importorskip("stable_baselines3")
    from ocnet.solvers.rl.evaluate import Policy

    monkeypatch.setattr(provenance, "_WARNED", set())
    policy = Policy(POLICY_DIR / "ppo_case1.zip")
    assert policy.model_mismatch == "it was made on the massless tether, this scenario flies the discretised one"
    assert capsys.readouterr().err == ""  # said once the command's input is accepted, not at loading
    policy.warn_model()
    assert "ppo_case1.zip: it was made on the massless tether" in capsys.readouterr().err
