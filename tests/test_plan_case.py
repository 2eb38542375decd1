"""Case 4: the thrust plan declared once, its multiple-shooting NLP on the reduced model, the closed-loop
search of its settings (its log and resume), ``--plan FILE`` and ``ocnet solve --case 4``'s refusals."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import finish, kill_when, run_cli, start
from ocnet.errors import OcnetInputError
from ocnet.problems.cases import plan_case


@pytest.mark.parametrize("settings, field", [
    ({"intervals": 0}, "--intervals"), ({"intervals": 41}, "--intervals"), ({"intervals": 2.5}, "--intervals"),
    ({"headroom": 0.95}, "headroom"), ({"headroom": float("nan")}, "headroom"),
    ({"min_arrival_speed_m_s": 5.0, "max_arrival_speed_m_s": 4.0}, "max_arrival_speed_m_s"),
    ({"min_throttle": 0.9, "headroom": 0.2}, "min_throttle"), ({"spread_margin_m": 99.0}, "spread_margin_m"),
    ({"no_such_setting": 1}, "no_such_setting"),
])
def test_bad_settings_are_refused_naming_the_field(settings, field):
    with pytest.raises(OcnetInputError) as err:
        plan_case(**settings)
    assert err.value.field == field


def test_a_decision_becomes_a_plan_with_a_closing_coast():
    case = plan_case(intervals=3, headroom=0.25)
    thr = [[0.5, 0.6, 0.7, 0.75], [0.0] * 4, [0.1] * 4]
    plan = case.to_plan(thr, [[40, 80, -80, -40]] * 3, [[45] * 4] * 3, 6.0, 2.2, 6.5)
    assert plan.durations_s[:3] == (2.0, 2.0, 2.0) and plan.throttle[3] == (0.0,) * 4
    assert plan.throttle[:3] == tuple(tuple(r) for r in thr)
    assert (plan.m0_kg, plan.thrust_n) == (2.2, 6.5)
    assert case.max_throttle == 0.75


@pytest.fixture(scope="module")
def solved():
    """One multiple-shooting solve (three intervals, an arrival of at least 3 m/s)."""
    from ocnet.solvers.shooting import PlanProblem

    problem = PlanProblem(plan_case(intervals=3, min_arrival_speed_m_s=3.0, headroom=0.3))
    return problem, problem.solve()


def test_the_multiple_shooting_answer_is_the_reduced_models_own_flight(solved):
    problem, result = solved
    assert result.success, result.status
    case, rm = problem.case, problem.reduced
    # the plan, flown forward by the reduced model at the NLP's own step, lands where the NLP says it does
    flight = rm.simulate(result.plan, dt_s=result.burn_time_s / case.intervals / problem.substeps)
    assert flight.closing_reached
    assert abs(flight.burn_time_s - result.burn_time_s) < 0.02
    assert np.linalg.norm(flight.com_at_closing_m - result.com_at_closing_m) < 0.05
    assert np.abs(flight.mu_at_closing_m - np.array(result.mu_at_closing_m)).max() < 0.05
    assert flight.fuel_per_mu_kg == pytest.approx(result.fuel_per_mu_kg, rel=5e-3)
    # and it honours what the case declares: headroom, the arrival window, the dry mass with the reserve
    assert max(max(r) for r in result.plan.throttle) <= case.max_throttle + 1e-6
    assert 3.0 - 1e-4 <= result.closing_speed_m_s <= 10.0 + 1e-4
    assert result.plan.m0_kg - 2.0 * max(result.fuel_by_mu_kg) >= case.dry_mass_kg - 1e-6


def test_the_nlp_takes_other_settings_without_a_rebuild(solved):
    problem, result = solved
    build = problem.build_time_s
    n_w, rows = problem.n_w, len(problem._lbg)
    throttle = slice(3, 7)  # the first interval's four throttles
    assert problem._ubx[throttle].tolist() == [0.7] * 4
    problem.with_case(plan_case(intervals=3, min_arrival_speed_m_s=4.5, headroom=0.5, spread_margin_m=1.0))
    try:
        assert problem.build_time_s == build and (problem.n_w, len(problem._lbg)) == (n_w, rows)
        assert problem._ubx[throttle].tolist() == [0.5] * 4
        speed = problem.constraint_names.index("arrival_speed")
        assert problem._lbg[speed] == pytest.approx(4.5 ** 2 / 100)
        axial = problem.constraint_names.index("mu1_axial")
        assert problem._lbg[axial] == pytest.approx(0.5 * problem.case.scenario.target.length_m + 1.0)
        with pytest.raises(OcnetInputError):
            problem.with_case(plan_case(intervals=4))
    finally:
        problem.with_case(plan_case(intervals=3, min_arrival_speed_m_s=3.0, headroom=0.3))


def _scorer(counts: str, hang_at: int | None = None):
    """An evaluation replaced by a cheap deterministic score of the settings (a full one is an NLP solve
    and ten missions); each start and end is noted in the file ``counts``; from ``hang_at`` on it hangs,
    to be killed mid-evaluation."""
    def note(what: str) -> None:
        with open(counts, "a", encoding="utf-8") as f:
            f.write(what + "\n")

    def evaluate(self, index, settings):
        note(f"start {index}")
        if hang_at is not None and index >= hang_at:
            time.sleep(600)
        s = (settings["headroom"] - 0.2) ** 2 + (settings["min_arrival_speed_m_s"] - 3.0) ** 2 / 10
        note(f"end {index}")
        return {"index": index, "settings": settings, "ipopt": {"plan": None}, "captures": 0, "flown": 0,
                "mean_fuel_per_mu_kg": None, "score": s + 0.01 * settings["intervals"]}

    return evaluate


SEARCH = {"budget": 7, "initial_points": 3, "targets": 2}


def _search_in_a_process(folder: str, counts: str, hang_at: int | None) -> None:
    """The search of :data:`SEARCH` into ``folder`` with :func:`_scorer` (the body of a child process)."""
    from ocnet import Scenario
    from ocnet.solvers import plan_search as ps

    ps.PlanSearch.evaluate = _scorer(counts, hang_at)
    search = ps.PlanSearch(Scenario(), ps.SearchOptions(**SEARCH))
    search.run(search.open(folder))


def _child(folder, counts, hang_at=None) -> list[str]:
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); import test_plan_case as t; "
            f"t._search_in_a_process({str(folder)!r}, {str(counts)!r}, {hang_at!r})")
    return [sys.executable, "-c", code]


def _counted(counts: Path, what: str) -> list[int]:
    lines = counts.read_text().splitlines() if counts.exists() else []
    return sorted(int(line.split()[1]) for line in lines if line.split()[0] == what)


def test_a_killed_search_resumes_to_the_uninterrupted_one(tmp_path, monkeypatch):
    """A search SIGKILLed mid-evaluation, its last record then torn as well, resumes to the uninterrupted
    search's log and answer: no logged evaluation run again, none lost, the torn and the killed one run
    once more. This checks the log and the optimiser's replay, not the physics (see :func:`_scorer`)."""
    from ocnet import Scenario
    from ocnet.solvers import plan_search as ps

    whole, part = tmp_path / "whole", tmp_path / "part"
    twin = start(_child(whole, tmp_path / "whole.counts"))  # the uninterrupted search, beside the killed one
    killed = tmp_path / "killed.counts"
    kill_when(_child(part, killed, hang_at=4), lambda: "start 4" in (killed.read_text() if killed.exists() else ""),
              deadline_s=300)
    assert finish(twin, 300).returncode == 0
    assert _counted(killed, "start") == [0, 1, 2, 3, 4] and _counted(killed, "end") == [0, 1, 2, 3]
    log = part / "search.jsonl"
    data = log.read_bytes()
    assert data.count(b"\n") == 4 and data.endswith(b"\n")  # killed in evaluation 4, with 0 … 3 logged
    last = data.rstrip(b"\n").rfind(b"\n") + 1
    log.write_bytes(data[:last + (len(data) - last) // 2])  # record 3 torn, as a kill mid-write leaves it

    resumed = tmp_path / "resumed.counts"
    monkeypatch.setattr(ps.PlanSearch, "evaluate", _scorer(str(resumed)))
    rest = ps.PlanSearch(Scenario(), ps.SearchOptions(**SEARCH))
    b = rest.run(rest.open(part, resume=True))
    assert _counted(resumed, "start") == _counted(resumed, "end") == [3, 4, 5, 6]
    assert _counted(tmp_path / "whole.counts", "end") == list(range(7))
    got, want = log.read_text().splitlines(), (whole / "search.jsonl").read_text().splitlines()
    assert got == want  # the uninterrupted search's records, each once, in order
    records = [json.loads(line) for line in want]
    assert [r["index"] for r in records] == list(range(7))
    assert b["evaluations"] == 7 and b["best"] == min(records, key=lambda r: (r["score"], r["index"]))
    # a log that is not this search's is refused
    lines = log.read_text().splitlines()
    bad = json.loads(lines[1])
    bad["settings"]["headroom"] = 0.123
    log.write_text("\n".join([lines[0], json.dumps(bad), *lines[2:]]) + "\n")
    again = ps.PlanSearch(Scenario(), ps.SearchOptions(**SEARCH))
    with pytest.raises(OcnetInputError, match="not the point the search asks"):
        again.run(again.open(part, resume=True))


@pytest.mark.parametrize("argv, field", [
    (["solve", "--case", "4", "--targets", "0"], "--targets"),
    (["solve", "--case", "4", "--budget", "3", "--init-points", "5"], "--init-points"),
    (["solve", "--case", "4", "--robust"], "--robust"),
    (["solve", "--case", "4", "--bounds", "paper"], "--bounds"),
    (["solve", "--case", "5"], "--case"),
    (["solve", "--case", "1", "--targets", "5"], "--targets"),
    (["solve", "--case", "3", "--jit", "O0"], "--jit"),
])
def test_solve_case4_refuses_bad_input_in_one_line(argv, field, tmp_path):
    code, out, err = run_cli([*argv, "--out", str(tmp_path / "run")])
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and field in err
    assert not (tmp_path / "run").exists()


def test_a_plan_file_is_what_simulate_flies(tmp_path):
    import tomli_w

    from ocnet import Scenario, ThrustPlan, simulate

    plan = ThrustPlan(durations_s=(2.5, 100.0), psi_deg=((50, 80, -80, -50),) * 2, theta_deg=((45,) * 4,) * 2,
                      throttle=((0.9,) * 4, (0.0,) * 4))
    path = tmp_path / "plan.toml"
    path.write_text(tomli_w.dumps({"plan": plan.to_dict()}), encoding="utf-8")
    code, out, err = run_cli(["simulate", "--plan", str(path), "--json"])
    assert code == 0, err
    flown = json.loads(out)
    direct = simulate(Scenario(), plan)
    assert flown["fuel_per_mu_kg"] == direct.fuel_per_mu_kg and flown["cqi_settled"] == direct.cqi_settled
    assert flown["fuel_per_mu_kg"] != simulate(Scenario(), ThrustPlan(
        durations_s=(2.5, 100.0), psi_deg=((50, 80, -80, -50),) * 2, theta_deg=((45,) * 4,) * 2)).fuel_per_mu_kg
    # refusals: a broken file, a file with no [plan], the plan beside action flags
    (tmp_path / "broken.toml").write_text("[plan\n", encoding="utf-8")
    (tmp_path / "empty.toml").write_text("x = 1\n", encoding="utf-8")
    for argv in (["--plan", str(tmp_path / "broken.toml")], ["--plan", str(tmp_path / "empty.toml")],
                 ["--plan", str(path), "--theta", "40"]):
        code, out, err = run_cli(["simulate", *argv])
        assert code == 2 and len(err.strip().splitlines()) == 1 and "--plan" in err, err


def test_with_one_interval_at_full_thrust_and_case_3s_stand_ins_case_4_returns_case_3s_answer():
    """The same problem transcribed twice: Case 3 (single shooting, constant decision) and Case 4 with one
    interval, the throttle fixed at 1 (no headroom), one θ, no arrival window, no reserve and Case 3's
    stand-ins (its mouth margins set to Case 4's one spread margin) — one optimum, to IPOPT's tolerance
    (measured: fuel within 4·10⁻¹¹ relative, the angles within 10⁻⁵ deg)."""
    from ocnet.problems.cases import case_study
    from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem
    from ocnet.solvers.shooting import PlanProblem

    margin, depth, lateral = 2.0, 0.0, 1.5
    c3 = ReducedProblem(case_study(3), IpoptOptions(mouth_margin_axial_m=margin, mouth_margin_across_m=margin,
                                                    mu_depth_m=depth, lateral_offset_m=lateral,
                                                    starts=((40.0, 70.0, -70.0, -40.0, 35.0),))).solve()
    case = plan_case(intervals=1, headroom=0.0, min_throttle=1.0, tie_theta=True, min_arrival_speed_m_s=0.0,
                     max_arrival_speed_m_s=20.0, spread_margin_m=margin, lateral_offset_m=lateral, mu_depth_m=depth,
                     fuel_reserve=0.0)
    c4 = PlanProblem(case).solve()
    assert c3.success and c4.success, (c3.status, c4.status)
    p = c4.plan
    assert p.throttle[0] == (1.0,) * 4 and len(set(p.theta_deg[0])) == 1
    assert c4.fuel_per_mu_kg == pytest.approx(c3.fuel_per_mu_kg, rel=1e-6)
    assert c4.burn_time_s == pytest.approx(c3.burn_time_s, abs=1e-5)
    assert p.m0_kg == pytest.approx(c3.x["m0_kg"], abs=1e-6) and p.thrust_n == pytest.approx(c3.x["thrust_n"], abs=1e-5)
    assert np.abs(np.array(p.psi_deg[0]) - [c3.x[f"psi{q}_deg"] for q in range(1, 5)]).max() < 1e-3
    assert abs(p.theta_deg[0][0] - c3.x["theta_deg"]) < 1e-3
    # a real comparison: Case 4 started elsewhere (the guidance nominal's angles on its one interval)
    start = c4.warm_start["plan"]
    assert np.abs(np.array(start["psi_deg"][0]) - p.psi_deg[0]).max() > 5.0


@pytest.mark.parametrize("options, field", [({"jit": "O3"}, "jit"), ({"jit": True}, "jit"), ({"hessian": "bfgs"}, "hessian"),
                                            ({"max_step_s": 0.2}, "max_step_s"), ({"max_iter": 0}, "max_iter")])
def test_bad_shooting_options_are_refused_naming_the_field(options, field):
    from ocnet.solvers.shooting import ShootingOptions

    with pytest.raises(OcnetInputError) as err:
        ShootingOptions(**options).check()
    assert err.value.field == field


def test_the_jit_needs_a_c_compiler(monkeypatch):
    import ocnet.solvers.shooting as shooting

    monkeypatch.setattr(shooting, "c_compiler", lambda: None)
    with pytest.raises(OcnetInputError, match="^jit: 'O0' needs a C compiler"):
        shooting.ShootingOptions(jit="O0").check()
    assert shooting.ShootingOptions(jit="off").check().jit == "off"
