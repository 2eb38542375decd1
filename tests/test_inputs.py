"""Scenario and Actions validation, TOML round trip, and refusals that name the field."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from ocnet import Actions, OcnetInputError, Scenario
from ocnet.problems import DEFAULT_SCENARIO_PATH, default_scenario, known_good_actions


def test_default_file_matches_builtin_defaults():
    assert default_scenario() == Scenario()


def test_toml_round_trip(tmp_path):
    s = Scenario().with_changes(target={"z_offset_m": 2.5, "angular_velocity_rad_s": (0.0, 0.01, 0.0)},
                                closing={"force_n": 7.0})
    path = tmp_path / "s.toml"
    s.save(path)
    assert Scenario.load(path) == s


@pytest.mark.parametrize(
    "psi, theta, m0, thrust, field",
    [
        ((0, 0, 0, float("nan")), 40, 2.5, 8.9, "actions.psi_deg[3]"),
        ((0, 0, 0, 0), float("inf"), 2.5, 8.9, "actions.theta_deg"),
        ((0, 0, 0, 0), 190, 2.5, 8.9, "actions.theta_deg"),
        ((0, 0, 400, 0), 40, 2.5, 8.9, "actions.psi_deg[2]"),
        ((0, 0, 0, 0), 40, -1.0, 8.9, "actions.m0_kg"),
        ((0, 0, 0, 0), 40, 2.5, 0.0, "actions.thrust_n"),
        ((0, 0, 0), 40, 2.5, 8.9, "actions.psi_deg"),
    ],
)
def test_bad_actions_are_refused_by_field(psi, theta, m0, thrust, field):
    with pytest.raises(OcnetInputError) as exc:
        Actions(psi_deg=psi, theta_deg=theta, m0_kg=m0, thrust_n=thrust)
    assert exc.value.field == field
    assert "allowed" in str(exc.value) or "must be" in str(exc.value)


def test_m0_may_not_be_below_the_dry_mass():
    a = Actions(psi_deg=(0, 0, 0, 0), theta_deg=40, m0_kg=1.9)
    with pytest.raises(OcnetInputError, match=r"actions.m0_kg.*allowed \[2, 1000\] kg"):
        a.check_for(2.0)
    Actions(psi_deg=(0, 0, 0, 0), theta_deg=40, m0_kg=2.0).check_for(2.0)  # empty tanks: the box's edge


def test_out_of_range_and_impossible_scenarios():
    with pytest.raises(OcnetInputError, match=r"net.thread_radius_m: -0.001 is out of range; allowed \(0, 0.05\] m"):
        Scenario().with_changes(net={"thread_radius_m": -0.001})
    with pytest.raises(OcnetInputError, match="net.mesh_length_m: .*even integer"):
        Scenario().with_changes(net={"mesh_length_m": 0.7})
    with pytest.raises(OcnetInputError, match="net.stowed_side_length_m"):
        Scenario().with_changes(net={"stowed_side_length_m": 30.0})
    with pytest.raises(OcnetInputError, match=r"target.position_m\[2\]: must be finite"):
        Scenario().with_changes(target={"position_m": (0.0, 0.0, math.nan)})
    with pytest.raises(OcnetInputError, match="mission.reference_time_step_s"):
        Scenario().with_changes(mission={"reference_time_step_s": 1e-3})
    with pytest.raises(OcnetInputError, match="mission.integrator: 'rk4' is not allowed; allowed: fast, reference"):
        Scenario().with_changes(mission={"integrator": "rk4"})
    with pytest.raises(OcnetInputError, match="target.axis"):
        Scenario().with_changes(target={"axis": (0.0, 0.0, 0.0)})


def _broken(tmp_path, old: str, new: str):
    text = DEFAULT_SCENARIO_PATH.read_text().replace(old, new, 1)
    assert text != DEFAULT_SCENARIO_PATH.read_text()
    p = tmp_path / "broken.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("mass_kg = 9000.0", "", r"target.mass_kg: field missing"),
        ("mass_kg = 9000.0", "mass_kg = \"heavy\"", r"target.mass_kg: must be a number"),
        ("mass_kg = 9000.0", "mass_kg = 9000.0\nmas_kg = 1.0", r"target.mas_kg: unknown field"),
        ("[closing]", "[closing\n", r"scenario: .* is not valid TOML"),
        ("position_m = [", "position_m = [1.0, ", r"target.position_m: must be a list of 3 numbers"),
        ("mass_kg = 9000.0", "mass_kg = -5.0", r"target.mass_kg: -5 is out of range; allowed \(0, 1e\+07\] kg"),
    ],
)
def test_broken_scenario_files_are_refused_by_field(tmp_path, old, new, pattern):
    with pytest.raises(OcnetInputError, match=pattern):
        Scenario.load(_broken(tmp_path, old, new))


def test_missing_section_and_file(tmp_path):
    text = DEFAULT_SCENARIO_PATH.read_text()
    cut = text.index("[closing]")
    end = text.index("[capture_quality]")
    p = tmp_path / "s.toml"
    p.write_text(text[:cut] + text[end:])
    with pytest.raises(OcnetInputError, match="closing: section missing"):
        Scenario.load(p)
    with pytest.raises(OcnetInputError, match="scenario: cannot read"):
        Scenario.load(tmp_path / "nope.toml")


def test_known_good_actions_are_valid():
    a = known_good_actions()
    a.check_for(Scenario().mu.dry_mass_kg)
    assert len(a.psi_deg) == 4


# ---------------------------------------------------------------- cells are keys; flags checked up front
@pytest.mark.parametrize("argv, field", [
    (["evaluate", "--controller", "open-loop", "--control-rate", "nan"], "--control-rate"),
    (["evaluate", "--controller", "open-loop", "--control-rate", "-1"], "--control-rate"),
    (["evaluate", "--controller", "lqr", "--control-rate", "nan"], "--control-rate"),
    (["evaluate", "--controller", "lqr", "--control-rate", "2000"], "--control-rate"),
    (["simulate", "--controller", "lqr", "--control-rate", "nan"], "--control-rate"),
    (["evaluate", "--controller", "lqr", "--sensing", ""], "--sensing"),
    (["simulate", "--controller", "lqr", "--sensing", " "], "--sensing"),
    (["study", "tumbling", "--rates", "1", "1"], "--rates"),
    (["study", "tumbling", "--rates", "1", "1.0000001"], "--rates"),
    (["study", "tumbling", "--rates", "572.958"], "--rates"),
    (["study", "tumbling", "--axes", "x", "x"], "--axes"),
    (["study", "sensing", "--scales", "0.5", "0.5000001"], "--scales"),
    (["study", "sensing", "--scales", "2", "2"], "--scales"),
])
def test_closed_loop_flags_are_refused_before_anything_is_written(tmp_path, argv, field, capsys):
    """A rate open loop cannot use, out of range or NaN, an empty --sensing, two cells with one name: one
    line naming the flag, exit 2, and no run folder."""
    from ocnet.cli import main

    out = tmp_path / "run"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"error: {field}: " in err[0], err
    assert not out.exists()


def test_the_tumbling_rate_limit_in_the_help_is_the_one_enforced(tmp_path):
    """``--rates``' help prints the limit the study enforces, and the limit itself is taken."""
    import re

    from ocnet.solvers.closed_loop import RATE_LIMIT_DEG_S, check_rates

    r = subprocess.run([sys.executable, "-m", "ocnet.cli", "study", "tumbling", "--help"], capture_output=True,
                       text=True)
    shown = float(re.search(r"each in \[0, ([0-9.]+)\]", " ".join(r.stdout.split())).group(1))
    assert shown == RATE_LIMIT_DEG_S and check_rates([shown]) == [shown]


def test_a_noise_scale_that_leaves_the_sensing_range_is_refused():
    """The sensor flies with the scenario's noise_scale times each --scales: the product keeps to the
    field's range [0, 100]."""
    import dataclasses

    from ocnet.solvers.closed_loop import check_scales

    loud = dataclasses.replace(Scenario().sensing, noise_scale=50.0)
    assert check_scales([0.0, 2.0], loud) == [0.0, 2.0]
    with pytest.raises(OcnetInputError, match=r"^--scales: 4\.0 times the scenario's sensing\.noise_scale 50\.0"):
        check_scales([0.0, 4.0], loud)


# ---------------------------------------------------------------- files read with bounds
def _hostile_file(tmp_path, kind: str):
    import os

    path = tmp_path / f"{kind}.toml"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "dev-zero":
        path.symlink_to("/dev/zero")
    elif kind == "folder":
        path.mkdir()
    elif kind == "nested":
        path.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    elif kind == "huge":
        with open(path, "wb") as f:
            f.truncate(64 * 2**20)  # sparse: 64 MiB of zeros
    return path


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "folder", "nested", "huge"])
@pytest.mark.parametrize("argv", [["simulate", "--scenario", "{f}"],
                                  ["simulate", "--controller", "lqr", "--sensing", "{f}"]])
def test_an_unreadable_input_file_is_refused_in_one_line_without_blocking(tmp_path, kind, argv):
    """A FIFO (it would block), a link to /dev/zero (it would fill memory), a folder, TOML nested five
    thousand deep (Python's recursion limit), a 64 MiB file: refused naming the flag's field, exit 2,
    within the time limit, nothing written."""
    f = _hostile_file(tmp_path, kind)
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "ocnet.cli", *[a.format(f=f) for a in argv], "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    field = "scenario" if "--scenario" in argv else "--sensing"
    assert r.returncode == 2 and len(lines) == 1 and f"error: {field}: " in lines[0], r.stderr
    assert not out.exists()


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "nested"])
def test_a_manifest_that_cannot_be_read_whole_is_refused_on_resume(tmp_path, kind):
    from ocnet.runs import RunDir

    run = RunDir.open(tmp_path / "run", "evaluate", {"samples": 3})
    manifest = run.path / "manifest.json"
    manifest.unlink()
    if kind == "nested":
        manifest.write_text("[" * 100000 + "]" * 100000)
    else:
        _hostile_file(tmp_path, kind).rename(manifest)
    with pytest.raises(OcnetInputError, match=r"^--resume: .*manifest\.json is not a readable ocnet manifest"):
        RunDir.open(run.path, "evaluate", {"samples": 3}, resume=True)


@pytest.mark.parametrize("address, why", [("not a url", "is not a scheduler address"),
                                          ("tcp://127.0.0.1:0", "is not a scheduler address"),
                                          ("http://127.0.0.1:8786", "is not a scheduler address"),
                                          ("tcp://127.0.0.1:{closed}", "nothing answers at")])
def test_a_bad_or_unreachable_scheduler_is_refused_before_the_campaign(tmp_path, capsys, address, why):
    """A malformed address, or one where nothing listens (a loopback port just closed): one line, exit 2,
    no run folder."""
    import socket
    import time

    from ocnet.cli import main

    with socket.socket() as s:  # a port that was free a moment ago: nothing listens there now
        s.bind(("127.0.0.1", 0))
        closed = s.getsockname()[1]
    out = tmp_path / "run"
    t0 = time.time()
    code = main(["evaluate", "--psi", "60", "80", "-80", "-60", "--theta", "45", "--samples", "2",
                 "--scheduler", address.format(closed=closed), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "error: --scheduler: " in err[0] and why in err[0], err
    assert not out.exists() and time.time() - t0 < 15


def _cylinder_points(diameter: float, length: float, n: int = 720) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([0.5 * diameter * np.cos(a), np.zeros(n), 0.5 * diameter * np.sin(a)], axis=1)
    return np.concatenate([ring - [0, length / 2, 0], ring + [0, length / 2, 0]])


def test_the_cqi_references_follow_the_target_and_are_the_papers_for_its_target(tmp_path):
    """Left out, V_t, S_t and L_c are the paper's scaled by the target's cylinder: exactly 125.3 m³,
    159.9 m² and 1.95 m for the paper's 3.9 m × 11 m stage, and a net hugging a 2.5 m × 6 m target
    as closely as one hugging the paper's scores the same CQI (with the paper's numbers it would not)."""
    from ocnet.metrics import capture_quality
    from ocnet.scenario import PAPER_CQI_REFERENCES

    paper = Scenario()
    assert paper.cqi_references == PAPER_CQI_REFERENCES == (125.3, 159.9, 1.95)
    small = paper.with_changes(target={"diameter_m": 2.5, "length_m": 6.0})
    v, s, lc = small.cqi_references
    assert v == pytest.approx(125.3 * (1.25 / 1.95) ** 2 * 6 / 11) and lc == pytest.approx(1.25)
    assert s == pytest.approx(159.9 * (1.25 / 1.95) * (6 + 1.25) / (11 + 1.95))
    centre = np.zeros(3)
    own = capture_quality(_cylinder_points(2.5, 6.0), centre, centre, small.cqi_references).value
    ref = capture_quality(_cylinder_points(3.9, 11.0), centre, centre, paper.cqi_references).value
    stale = capture_quality(_cylinder_points(2.5, 6.0), centre, centre, PAPER_CQI_REFERENCES).value
    assert own == pytest.approx(ref, abs=1e-6) and stale > own + 0.1  # polygons: same shape, 720 sides
    given = small.with_changes(capture_quality={"target_volume_m3": 30.0})
    assert given.cqi_references == (30.0, s, lc)
    # a scenario file leaves them out (they follow the target) or gives them (used as they are)
    given.save(tmp_path / "given.toml")
    assert Scenario.load(tmp_path / "given.toml").cqi_references == (30.0, s, lc)
    small.save(tmp_path / "small.toml")
    assert "target_area_m2" not in (tmp_path / "small.toml").read_text()
    assert Scenario.load(tmp_path / "small.toml") == small


def test_an_unknown_field_is_refused_listing_the_known_ones():
    with pytest.raises(OcnetInputError, match=r"target.x_offset_m: unknown field; known: angular_velocity_rad_s, "
                                              r"axis, .*position_m.*scenario_for"):
        Scenario().with_changes(target={"x_offset_m": 3.0})
