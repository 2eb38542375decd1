"""``ocnet study sensitivity``: the design reaches the model, the study resumes after a kill to the
uninterrupted one, and bad input is refused in one line."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import finish, kill_when, small_scenario, start
from ocnet import Actions, Scenario
from ocnet.files import read_jsonl
from ocnet.solvers.sensitivity import FACTORS, design, factor_named, mission, outputs_of

OCNET = [sys.executable, "-m", "ocnet.cli", "study", "sensitivity"]


def test_every_factor_reaches_the_mission_it_names():
    around = Actions(psi_deg=(60.0, 80.0, -80.0, -60.0), theta_deg=45.0, m0_kg=2.5, thrust_n=8.9)
    base = Scenario()
    rows = design(FACTORS, 8, seed=1)
    assert rows.shape == (8 * (len(FACTORS) + 2), len(FACTORS))
    lo, hi = np.array([f.low for f in FACTORS]), np.array([f.high for f in FACTORS])
    assert np.all(rows >= lo) and np.all(rows <= hi)
    for row in rows[:5]:
        sc, act = mission(row, FACTORS, around, base)
        v = dict(zip((f.name for f in FACTORS), row))
        assert sc.closing.force_n == v["closing_force"] and sc.contact.frequency_rad_s == v["contact_frequency"]
        assert sc.contact.damping_ratio == v["contact_damping"] and sc.contact.friction_coefficient == v["friction"]
        assert sc.net.node_radius_m == v["node_radius"] and sc.net.knot_mass_kg == v["knot_mass"]
        assert sc.tether.damping_ratio == v["tether_damping"] and sc.mu.ejection_speed_m_s == v["ejection_speed"]
        assert sc.mu.shooting_angle_deg == v["ejection_angle"]
        assert sc.target.position_m == pytest.approx((9.0, v["target_y"], -50.0 + v["target_z"]))
        assert sc.target.angular_velocity_rad_s == (v["target_spin_x"], 0.0, 0.0)
        assert act.thrust_n == pytest.approx(8.9 * (1 + v["thrust_error"])) and act.psi_deg == around.psi_deg
    # a diverged mission is no capture, at the CQI cap
    assert outputs_of({"outcome": {"diverged": True, "cqi_settled": None, "locked_pairs": 3, "success": False}}) \
        == (3.0, 3.0, 0.0)


def test_a_killed_study_resumes_to_the_uninterrupted_one(tmp_path):
    """On the small net with the target 20 m to its side, out of reach: 3 factors, N = 16 (80 missions).
    Friction acts only in contact, so its total index is exactly zero; the Z offset moves the target
    along the approach, so its total index's lower bound must be above friction's upper bound (a check
    that a noisier estimate, its interval wider, can only fail)."""
    scenario = tmp_path / "small.toml"
    small_scenario(target={"position_m": (20.0, 0.0, -4.5)}).save(scenario)
    args = ["--scenario", str(scenario), "--base-samples", "16", "--factors", "target_z", "knot_mass", "friction",
            "--seed", "2", "--workers", "1", "--json", "--no-plot"]
    whole = start(OCNET + args + ["--out", str(tmp_path / "a")])
    log = tmp_path / "b" / "evaluations.jsonl"
    kill_when(OCNET + args + ["--out", str(tmp_path / "b")], lambda: log.exists() and len(read_jsonl(log)) >= 5)
    kept = read_jsonl(log)
    assert 5 <= len(kept) < 80
    r = subprocess.run(OCNET + args + ["--out", str(tmp_path / "b"), "--resume"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    a = finish(whole)
    assert a.returncode == 0, a.stderr
    after = read_jsonl(log)
    assert after[: len(kept)] == kept and sorted(x["index"] for x in after) == list(range(80))
    strip = lambda recs: {x["index"]: {**x, "outcome": {k: v for k, v in x["outcome"].items() if k != "wall_time_s"}}
                          for x in recs}  # noqa: E731
    assert strip(after) == strip(read_jsonl(tmp_path / "a" / "evaluations.jsonl"))
    resumed, uninterrupted = json.loads(r.stdout), json.loads(a.stdout)
    assert resumed["indices"] == uninterrupted["indices"] and resumed["missions"] == 80
    cqi = resumed["indices"]["log10_cqi"]
    st, conf = cqi["ST"], cqi["ST_conf"]
    assert st["friction"] == conf["friction"] == 0.0, "friction acted: the target was touched"
    assert st["target_z"] - conf["target_z"] > st["friction"] + conf["friction"], (st, conf)
    assert cqi["ranking"][0] == "target_z"

    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["seed"] == 2 and len(manifest["resumes"]) == 1


@pytest.mark.parametrize("args, field", [
    (["--base-samples", "100"], "--base-samples"),
    (["--base-samples", "4"], "--base-samples"),
    (["--factors", "friction", "bogus"], "--factors"),
    (["--factors", "friction"], "--factors"),
])
def test_bad_input_is_refused_in_one_line(tmp_path, args, field):
    r = subprocess.run(OCNET + args + ["--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert r.returncode == 2 and field in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


# The study's brief (issue 15): the paper-silent defaults — closing force, contact stiffness and damping,
# friction, node radius, knot mass, the tether — and the mission's uncertainties — ejection speed and
# angle, the target's position and spin, the MUs' thrust error — each as where a factor acts. The tether
# enters through its damping ratio (its mass model is a choice of model, measured on its own in
# RESULTS.md, not a range to sample).
ISSUE_LIST = {
    "closing force": ("scenario", "closing.force_n"),
    "contact stiffness": ("scenario", "contact.frequency_rad_s"),
    "contact damping": ("scenario", "contact.damping_ratio"),
    "friction": ("scenario", "contact.friction_coefficient"),
    "node radius": ("scenario", "net.node_radius_m"),
    "knot mass": ("scenario", "net.knot_mass_kg"),
    "tether": ("scenario", "tether.damping_ratio"),
    "ejection speed": ("scenario", "mu.ejection_speed_m_s"),
    "ejection angle": ("scenario", "mu.shooting_angle_deg"),
    "target position": ("target_offset", None),
    "target spin": ("target_spin", None),
    "thrust error": ("thrust_error", None),
}


def test_factor_names_are_unique_and_cover_the_issue_list():
    names = [f.name for f in FACTORS]
    assert len(set(names)) == len(names) >= 10
    assert factor_named(["friction", "target_z"])[1].name == "target_z"
    where = {(f.kind, f.field) for f in FACTORS}
    kinds = {f.kind for f in FACTORS}
    missing = [item for item, (kind, field) in ISSUE_LIST.items()
               if (kind, field) not in where and not (field is None and kind in kinds)]
    assert missing == []
    # each scenario factor's range holds the scenario's own default (the study varies around it)
    default = Scenario().to_dict()
    for f in FACTORS:
        if f.kind == "scenario":
            section, field = f.field.split(".")
            assert f.low <= default[section][field] <= f.high, f.name
