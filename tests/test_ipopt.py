"""The case studies on the reduced-order model, solved by IPOPT: answers, structure, gap, failures —
the transcription itself, with the geometric stand-ins (the learned capture constraints are tested in
test_capture.py)."""

from __future__ import annotations

import numpy as np
import pytest

from ocnet import simulate
from ocnet.errors import OcnetInputError
from ocnet.problems.cases import case_study
from ocnet.solvers.ipopt import IpoptOptions, ReducedProblem

STAND_INS = IpoptOptions(capture_constraints="stand-ins")


@pytest.fixture(scope="module")
def solved():
    out = {}
    for n in (1, 2, 3):
        problem = ReducedProblem(case_study(n), STAND_INS)
        out[n] = (problem, problem.solve())
    return out


@pytest.mark.parametrize("n", [1, 2, 3])
def test_each_case_is_solved_and_the_answer_is_consistent(solved, n):
    problem, res = solved[n]
    case = problem.case
    assert res.success and res.status == "Solve_Succeeded"
    assert res.actions is not None and case.contains(case.from_actions(res.actions))
    assert res.constraint_violation < 1e-6
    # the reduced model flown forward (RK4 at 10 ms, an independent integration) reaches the closing
    # distance when IPOPT says
    flight = problem.reduced.simulate(res.actions)
    assert flight.closing_reached
    assert flight.burn_time_s == pytest.approx(res.burn_time_s, abs=0.01)
    # the fuel is λ(F)·T and the dry-mass constraint holds
    assert res.fuel_per_mu_kg == pytest.approx(problem.reduced.rate_per_n * res.actions.thrust_n * res.burn_time_s)
    assert res.actions.m0_kg - res.fuel_per_mu_kg >= case.dry_mass_kg
    # the stand-ins hold at the answer: net centred, MUs past the target and around it
    target = np.asarray(case.scenario.target.centre_m)
    com = np.asarray(res.com_at_closing_m) - target
    assert np.hypot(com[0], com[1]) <= problem.options.lateral_offset_m + 1e-6 and com[2] >= 0
    mus = np.asarray(res.mu_at_closing_m) - target
    assert np.all(mus[:, 2] <= -problem.options.mu_depth_m + 1e-6)
    assert np.all(np.abs(mus[:, 1]) >= 0.5 * case.scenario.target.length_m + problem.options.mouth_margin_axial_m - 1e-6)


def test_case3_has_the_papers_structure(solved):
    """Dry-mass constraint active (m0 = 2.0 kg + fuel) and F at its lower bound, as the paper found."""
    _, res = solved[3]
    a = res.actions
    assert a.thrust_n == pytest.approx(5.0, abs=0.01)
    assert a.m0_kg - 2.0 - res.fuel_per_mu_kg == pytest.approx(0.0, abs=1e-4)
    _, res2 = solved[2]
    assert res2.actions.m0_kg - 2.0 - res2.fuel_per_mu_kg == pytest.approx(0.0, abs=1e-4)
    # more freedom, less fuel
    assert solved[3][1].fuel_per_mu_kg < solved[2][1].fuel_per_mu_kg < solved[1][1].fuel_per_mu_kg


@pytest.mark.parametrize("n", [1, 3])
def test_the_reduced_answer_flies_on_the_full_model_with_the_predicted_fuel(solved, n):
    problem, res = solved[n]
    full = simulate(problem.case.scenario, res.actions)
    assert full.closing_triggered
    assert full.fuel_per_mu_kg == pytest.approx(res.fuel_per_mu_kg, rel=1e-3)
    com_miss = np.linalg.norm(np.asarray(full.com_offset_at_closing_m)
                              - (np.asarray(res.com_at_closing_m) - problem.case.scenario.target.centre_m))
    assert com_miss < 0.05
    if n == 3:  # on the dry-mass constraint, with one full-model step of propellant in hand: still >= 2.0 kg
        step_fuel = problem.reduced.rate_per_n * res.actions.thrust_n * problem.case.scenario.time_step_s
        assert 2.0 <= full.final_mu_mass_kg < 2.0 + 3 * step_fuel


def test_the_target_is_a_parameter_a_closer_target_needs_a_shorter_burn(solved):
    problem, nominal = solved[1]
    closer = problem.solve(target_m=np.asarray(problem.case.scenario.target.centre_m) + [0.0, 0.0, 3.0])
    assert closer.success and closer.burn_time_s < nominal.burn_time_s - 0.1


def test_an_ipopt_failure_is_reported_not_returned_as_an_answer(solved):
    res = ReducedProblem(case_study(1), IpoptOptions(capture_constraints="stand-ins", max_iter=2)).solve()
    assert not res.success and res.actions is None and res.fuel_per_mu_kg is None
    assert res.status == "Maximum_Iterations_Exceeded"
    assert all(not t["success"] for t in res.starts) and len(res.starts) == 2
    # Solve_Succeeded outside the violation limit is no answer either, and the status says why
    problem, ok = solved[1]
    assert 0.0 < ok.constraint_violation
    strict = ReducedProblem(case_study(1), IpoptOptions(capture_constraints="stand-ins", max_violation=0.0)).solve()
    assert not strict.success and strict.actions is None
    assert strict.status.startswith("Solve_Succeeded, constraint violation")


def test_only_solve_succeeded_is_an_answer_unless_the_acceptable_level_is_asked_for(solved):
    problem, _ = solved[1]
    assert problem.is_answer("Solve_Succeeded", 1e-9)
    for status in ("Solved_To_Acceptable_Level", "Feasible_Point_Found", "Maximum_Iterations_Exceeded",
                   "Restoration_Failed", "Infeasible_Problem_Detected"):
        assert not problem.is_answer(status, 0.0), status
    assert not problem.is_answer("Solve_Succeeded", 2e-4)  # IPOPT's default constr_viol_tol is 1e-4
    lenient = ReducedProblem.__new__(ReducedProblem)
    lenient.options = IpoptOptions(accept_acceptable=True)
    assert lenient.is_answer("Solved_To_Acceptable_Level", 0.0) and not lenient.is_answer("Feasible_Point_Found", 0.0)


@pytest.mark.parametrize("bad", [{"steps": 1}, {"hessian": "bfgs"}, {"lateral_offset_m": -1.0}, {"starts": ()},
                                 {"capture_constraints": "oracle"}, {"min_lock_probability": 1.0},
                                 {"min_capture_probability": float("nan")}, {"cqi_backoff": 9.0}])
def test_bad_ipopt_options_are_refused_by_name(bad):
    with pytest.raises(OcnetInputError, match=next(iter(bad)).replace("_", "[_-]")):
        IpoptOptions(**bad).check()


def test_closing_speed_objective_and_cap(solved):
    """The slowest arrival is slower than the fuel-optimal one; capping the speed there + 0.25 m/s costs fuel
    and holds the cap."""
    problem, fuel_opt = solved[1]
    slowest = ReducedProblem(case_study(1), IpoptOptions(capture_constraints="stand-ins",
                                                         objective="closing_speed")).solve()
    assert slowest.success and slowest.closing_speed_m_s < fuel_opt.closing_speed_m_s - 0.3
    cap = slowest.closing_speed_m_s + 0.25
    capped = problem.solve(max_closing_speed_m_s=cap)
    assert capped.success and capped.closing_speed_m_s <= cap + 1e-6
    assert capped.fuel_per_mu_kg > fuel_opt.fuel_per_mu_kg
