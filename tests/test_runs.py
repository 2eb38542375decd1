"""Run directories: one set of rules for every command — create, refuse, resume — and nothing existing
is ever changed by a refused run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import tree
from ocnet.cli import main
from ocnet.errors import OcnetInputError
from ocnet.runs import RunDir


def test_a_new_run_records_its_command_settings_seed_and_provenance(tmp_path):
    run = RunDir.open(tmp_path / "r", "evaluate", {"samples": 3, "pair": (1, 2)}, seed=5, details={"workers": 2})
    m = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert m["command"] == "evaluate" and m["settings"] == {"samples": 3, "pair": [1, 2]} and m["seed"] == 5
    assert m["details"] == {"workers": 2} and m["versions"]["numpy"] and "git_commit" in m and m["resumes"] == []
    assert not run.resumed and run.records("log.jsonl") == []
    run.append("log.jsonl", {"i": 0})
    again = RunDir.open(tmp_path / "r", "evaluate", {"samples": 3, "pair": [1, 2]}, resume=True, details={"workers": 1})
    assert again.resumed and again.records("log.jsonl") == [{"i": 0}]
    # the resume entry is written last: with the resumed run's first write, after every check
    assert json.loads((tmp_path / "r" / "manifest.json").read_text())["resumes"] == []
    again.append("log.jsonl", {"i": 1})
    m = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert m["created_utc"] and [r["details"] for r in m["resumes"]] == [{"workers": 1}]
    assert again.records("log.jsonl") == [{"i": 0}, {"i": 1}]



@pytest.mark.parametrize("setup, kwargs, message", [
    ("run", {}, "already holds a run of `ocnet evaluate`"),
    ("run", {"command": "train", "resume": True}, "made by `ocnet evaluate`, not `ocnet train`"),
    ("run", {"settings": {"samples": 4}, "resume": True}, "--resume (samples): the run in"),
    ("foreign", {}, "already holds files that are not an ocnet run"),
    ("foreign", {"resume": True}, "holds no ocnet run to resume"),
    ("broken", {"resume": True}, "is not a readable ocnet manifest"),
    ("file", {}, "is a file, not a run directory"),
])
def test_refusals_name_what_is_wrong_and_change_nothing(tmp_path, setup, kwargs, message):
    target = tmp_path / "r"
    if setup == "run":
        RunDir.open(target, "evaluate", {"samples": 3}).append("log.jsonl", {"i": 0})
    elif setup == "foreign":
        target.mkdir()
        (target / "notes.txt").write_text("mine")
    elif setup == "broken":
        target.mkdir()
        (target / "manifest.json").write_text("{not json")
    else:
        target.write_text("a file")
    before = tree(tmp_path)
    args = {"command": "evaluate", "settings": {"samples": 3}} | kwargs
    with pytest.raises(OcnetInputError) as exc:
        RunDir.open(target, args.pop("command"), args.pop("settings"), **args)
    assert message in str(exc.value) and "\n" not in str(exc.value)
    assert tree(tmp_path) == before


def test_a_run_read_back_is_the_run_written_and_reading_writes_nothing(tmp_path):
    run = RunDir.open(tmp_path / "r", "train", {"budget": 8}, seed=3)
    run.append("log.jsonl", {"i": 0})
    before = tree(tmp_path)
    back = RunDir.read(tmp_path / "r", "train")
    assert back.manifest == run.manifest and back.records("log.jsonl") == [{"i": 0}] and not back.resumed
    assert RunDir.read(tmp_path / "r").manifest["seed"] == 3
    assert tree(tmp_path) == before


@pytest.mark.parametrize("setup, command, message", [
    ("run", "evaluate", "run: " + "{path} was made by `ocnet train`, not `ocnet evaluate`"),
    ("foreign", None, "run: {path} holds no ocnet run (no manifest.json)"),
    ("broken", None, "run: {path}/manifest.json is not a readable ocnet manifest"),
])
def test_reading_a_run_refuses_a_foreign_folder_naming_the_field(tmp_path, setup, command, message):
    target = tmp_path / "r"
    if setup == "run":
        RunDir.open(target, "train", {"budget": 8})
    else:
        target.mkdir()
        if setup == "broken":
            (target / "manifest.json").write_text("{not json")
    with pytest.raises(OcnetInputError) as exc:
        RunDir.read(target, command)
    assert str(exc.value) == message.format(path=target)


ACTION = ["--psi", "60", "80", "-80", "-60", "--theta", "45"]
COMMANDS = {
    "simulate": ["simulate", "--json"],
    "evaluate (fixed action)": ["evaluate", *ACTION, "--samples", "2", "--workers", "1", "--json"],
    "evaluate --policy": ["evaluate", "--samples", "2", "--workers", "1", "--json"],
    "train": ["train", "--budget", "44", "--expert-samples", "4", "--workers", "1", "--n-steps", "8", "--json"],
    "train --from-scratch": ["train", "--from-scratch", "--budget", "16", "--workers", "1", "--n-steps", "8", "--json"],
    "solve --method pipeline": ["solve", "--case", "1", "--init-points", "4", "--seed-points", "2", "--budget", "0", "--json"],
    "solve --method ipopt": ["solve", "--case", "1", "--method", "ipopt", "--json"],
    "solve --method bo": ["solve", "--case", "1", "--method", "bo", "--init-points", "4", "--budget", "0", "--json"],
    "evaluate (controllers)": ["evaluate", "--controller", "lqr", "--samples", "2", "--workers", "1", "--json"],
    "study tumbling": ["study", "tumbling", "--samples", "1", "--rates", "0", "--workers", "1", "--json"],
    "study sensing": ["study", "sensing", "--samples", "1", "--scales", "1", "--workers", "1", "--json"],
}


@pytest.fixture
def other_run(tmp_path):
    """A directory holding another command's run (made here as `ocnet simulate` would)."""
    run = RunDir.open(tmp_path / "run", "simulate", {"actions": "known-good"})
    run.write_json("outcome.json", {"success": True})
    return run.path


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_refuses_another_commands_directory(name, other_run, capsys):
    before = tree(other_run)
    for resume in ([], ["--resume"]) if name != "simulate" else ([],):
        assert main([*COMMANDS[name], "--out", str(other_run), *resume]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        if resume:
            assert "`ocnet simulate`" in err[0] and f"`ocnet {name.split(' (')[0]}" in err[0], err[0]
        else:
            assert "already holds a run of `ocnet simulate`" in err[0], err[0]
    assert tree(other_run) == before


def test_solve_refuses_to_resume_another_cases_run_and_changes_nothing(tmp_path, capsys):
    out = tmp_path / "ip"
    # a finished run (exit 1: IPOPT's answer does not capture on the full model, as on the paper's tether)
    assert main(["solve", "--case", "1", "--method", "ipopt", "--out", str(out), "--json"]) in (0, 1)
    assert json.loads((out / "result.json").read_text())["method"] == "ipopt"

    capsys.readouterr()
    before = tree(out)
    assert main(["solve", "--case", "2", "--method", "ipopt", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume (case." in err[0]
    assert main(["solve", "--case", "1", "--method", "bo", "--out", str(out), "--resume"]) == 2
    assert "made by `ocnet solve --method ipopt`, not `ocnet solve --method bo`" in capsys.readouterr().err
    assert tree(out) == before


def test_an_out_that_is_a_file_is_refused_before_the_mission_flies(tmp_path, capsys):
    f = tmp_path / "results.txt"
    f.write_text("mine")
    assert main(["simulate", "--plot", "--json", "--out", str(f)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # no outcome: refused before the mission, not after it
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "is a file, not a run directory" in err[0] and f.read_text() == "mine"


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize("script, args", [
    ("cloned_policy.py", ["{run}", "--out", "{tmp}/x.zip"]),
    ("ship_policy.py", ["{run}", "{run}", "--name", "never_shipped"]),
    ("bench_planner_tracking.py", ["{run}"]),
    ("bench_sensitivity.py", ["--out", "{run}", "--known-good-samples", "8", "--optimum-samples", "8"]),
    ("bench_sensitivity.py", ["--out", "{parent}", "--known-good-samples", "8", "--optimum-samples", "8"]),
])
def test_benchmark_scripts_refuse_a_foreign_run_folder_in_one_line_with_exit_2(tmp_path, script, args):
    """A run folder of another command given to a script that reads or continues runs: refused like
    the CLI's refusals (one line naming the field, exit 2), the folder untouched, nothing shipped."""
    import subprocess
    import sys

    run = RunDir.open(tmp_path / "known-good", "simulate", {"actions": "known-good"})  # also a study's name
    run.write_json("outcome.json", {"success": True})
    before = tree(tmp_path)
    argv = [a.format(run=run.path, parent=tmp_path, tmp=tmp_path) for a in args]
    r = subprocess.run([sys.executable, str(BENCHMARKS / script), *argv], capture_output=True, text=True,
                       timeout=300)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith(script.removesuffix(".py") + ": ") and "Traceback" not in r.stderr
    assert tree(tmp_path) == before
    assert not (BENCHMARKS.parent / "problems" / "policies" / "never_shipped.zip").exists()


# ---------------------------------------------------------------- the rebuild of shipped artefacts
def _rebuild():
    import importlib.util

    import sys

    spec = importlib.util.spec_from_file_location("rebuild", BENCHMARKS / "rebuild.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("rebuild", mod)  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_every_shipped_artefact_has_a_rebuild_rule_whose_commands_parse():
    """Every file under problems/scenarios, models and policies is either made by a rule of
    benchmarks/rebuild.py or one of the two hand-written inputs; every ocnet step parses with ocnet's
    own parser (flags and values as the command takes them) and every script step exists."""
    from ocnet.cli import build_parser

    rb = _rebuild()
    shipped = {str(p.relative_to(rb.PROBLEMS)) for d in ("scenarios", "models", "policies")
               for p in (rb.PROBLEMS / d).iterdir() if p.is_file()}
    made = [f for a in rb.ARTEFACTS for f in a.files]
    assert len(made) == len(set(made)) and shipped == set(made) | set(rb.HAND_WRITTEN)
    parser = build_parser()
    for a in rb.ARTEFACTS:
        for step in a.steps:
            argv = [s.replace("{runs}", "/tmp/r") for s in step]
            if argv[0] == "ocnet":
                assert parser.parse_args(argv[1:]).command == argv[1], step
            else:
                assert (BENCHMARKS.parent / argv[1]).is_file(), step


def test_the_rebuild_refuses_an_unknown_artefact_and_a_dirty_tree(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, str(BENCHMARKS / "rebuild.py"), "--check", "nope"], capture_output=True,
                       text=True)
    assert r.returncode == 2 and r.stderr.startswith("rebuild: --check nope: unknown; allowed robust_case1")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(BENCHMARKS.parent), str(clone)], check=True)
    (clone / "README.md").write_text("changed\n")
    r = subprocess.run([sys.executable, str(clone / "benchmarks" / "rebuild.py"), "--only", "robust_case1",
                        "--runs", str(tmp_path / "runs")], capture_output=True, text=True, cwd=clone)
    assert r.returncode == 2 and "uncommitted changes" in r.stderr, r.stderr
    assert not (tmp_path / "runs").exists()


def test_a_rebuilds_own_outputs_mark_the_commit_rebuilt_anything_else_dirty(tmp_path, monkeypatch):
    """A step run after the rebuild wrote an earlier artefact records ``SHA+rebuilt``; a change to any
    other file is ``+dirty`` as always, and a clean tree is the bare SHA."""
    import os
    import subprocess

    from ocnet.runs import REBUILT_ENV, git_commit

    repo = tmp_path / "repo"
    (repo / "problems").mkdir(parents=True)
    for name in ("problems/plan.toml", "README.md"):
        (repo / name).write_text("v1\n")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "one"], check=True)
    sha = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    monkeypatch.setenv(REBUILT_ENV, os.pathsep.join(["problems/plan.toml", "problems/other.json"]))
    assert git_commit(repo) == sha
    (repo / "problems" / "plan.toml").write_text("v2\n")
    assert git_commit(repo) == sha + "+rebuilt"
    (repo / "README.md").write_text("v2\n")
    assert git_commit(repo) == sha + "+dirty"
    (repo / "README.md").write_text("v1\n")
    monkeypatch.delenv(REBUILT_ENV)
    assert git_commit(repo) == sha + "+dirty"  # outside a rebuild every change is dirty


@pytest.mark.parametrize("tail, kept", [('{"i": 2, "par', [{"i": 0}, {"i": 1}]),  # torn: dropped

                                        ('{"i": 2}', [{"i": 0}, {"i": 1}, {"i": 2}])])  # whole, unterminated
def test_a_resume_ends_a_killed_logs_last_line_before_it_appends(tmp_path, tail, kept):
    """A kill mid-write leaves a last line without its newline: the resume drops it when torn (the
    mission flies again) or ends it when whole, so the next record never lands on the same line."""
    run = RunDir.open(tmp_path / "r", "evaluate", {"samples": 3})
    run.append("log.jsonl", {"i": 0})
    run.append("log.jsonl", {"i": 1})
    with open(tmp_path / "r" / "log.jsonl", "a") as f:
        f.write(tail)
    again = RunDir.open(tmp_path / "r", "evaluate", {"samples": 3}, resume=True)
    assert again.records("log.jsonl") == kept
    again.append("log.jsonl", {"i": 9})
    assert RunDir.open(tmp_path / "r", "evaluate", {"samples": 3}, resume=True).records("log.jsonl") == [*kept, {"i": 9}]


def test_a_distribution_that_can_leave_the_scenario_is_refused_for_every_seed(tmp_path):
    """A target offset that leaves the scenario's range only for some draws is refused whatever the
    seed — before a run folder exists — naming the field and the offset that reaches it."""
    from ocnet.errors import OcnetInputError
    from ocnet.problems.targets import HELD_OUT, TargetDistribution
    from ocnet.scenario import Scenario

    edge = Scenario().with_changes(target={"position_m": (9.0, 9998.0, -50.0)})  # Y ± 5 m reaches 10003
    dist = TargetDistribution(("y_offset_m",))
    for seed in range(3):
        with pytest.raises(OcnetInputError, match=r"target.position_m\[1\].*Y offset"):
            dist.sample(1, seed, HELD_OUT, edge)
    assert len(TargetDistribution(("y_offset_m",), {"y_offset_m": (-1.0, 1.0)}).sample(3, 0, HELD_OUT, edge)) == 3


def test_a_sensitivity_design_that_leaves_the_scenario_is_refused_before_its_folder(tmp_path):
    from ocnet.errors import OcnetInputError
    from ocnet.problems import known_good_actions
    from ocnet.scenario import Scenario
    from ocnet.solvers.sensitivity import factor_named, sensitivity_study

    edge = Scenario().with_changes(target={"position_m": (9.0, -9999.0, -50.0)})  # target_y ± 2 m reaches -10001
    with pytest.raises(OcnetInputError, match=r"target.position_m\[1\].*factor target_y"):
        sensitivity_study(known_good_actions(), base_samples=8, factors=factor_named(["target_y", "friction"]),
                          scenario=edge, out_dir=tmp_path / "s")
    from ocnet import Actions
    from ocnet.actions import THRUST_MAX_N

    near_cap = Actions((60, 80, -80, -60), 45, 2.5, 0.99 * THRUST_MAX_N)  # · (1 + 5 %) passes the cap
    with pytest.raises(OcnetInputError, match=r"thrust_n.*factor thrust_error"):
        sensitivity_study(near_cap, base_samples=8, factors=factor_named(["thrust_error", "friction"]),
                          out_dir=tmp_path / "s")
    assert not (tmp_path / "s").exists()


def test_the_nominal_screen_resumes_after_a_kill_to_the_uninterrupted_screen(tmp_path):
    """``benchmarks/ship_nominal.py`` appends each flight to its log as it lands: killed (SIGKILL) after
    a few, rerun, it flies only the rest — nothing lost, nothing twice — and picks what an uninterrupted
    screen picks (one target per candidate here, so the screen is short, not meaningful)."""
    import subprocess
    import sys

    from conftest import finish, kill_when, start
    from ocnet.files import read_jsonl

    def cmd(log):
        return [sys.executable, str(BENCHMARKS / "ship_nominal.py"), "--samples", "1", "--confirm", "1",
                "--log", str(log)]

    whole = start(cmd(tmp_path / "whole.jsonl"))
    part = tmp_path / "part.jsonl"
    kill_when(cmd(part), lambda: part.exists() and len(part.read_text().splitlines()) >= 3)
    kept = part.read_text().splitlines()
    assert 3 <= len(kept) < 16  # killed mid-screen
    resumed = subprocess.run(cmd(part), capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    done = finish(whole)
    assert done.returncode == 0, done.stderr
    after = part.read_text().splitlines()
    assert after[: len(kept)] == kept  # the logged flights are kept, not flown again

    def flights(path):
        return sorted(json.dumps({k: v for k, v in r.items() if k not in ("wall_s", "commit")}, sort_keys=True)
                      for r in read_jsonl(path))

    assert flights(part) == flights(tmp_path / "whole.jsonl")  # the same flights, each once
    best = lambda out: json.loads(out.strip().splitlines()[-1])["best"]  # noqa: E731
    assert {k: best(resumed.stdout)[k] for k in ("psi_deg", "theta_deg", "burn_s")} == \
        {k: best(done.stdout)[k] for k in ("psi_deg", "theta_deg", "burn_s")}
