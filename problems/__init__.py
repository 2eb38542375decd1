"""Scenario files and reference decisions shipped with ocnet (installed as ``ocnet.problems``).

* ``scenarios/default.toml`` — the paper's scenario (model §1) with ocnet's documented defaults.
* ``scenarios/known_good.toml`` — a capture of the default scenario, used by ``ocnet simulate`` when no
  action flags are given. How it was found is recorded in that file.
* ``scenarios/case1_optimum.toml`` — ocnet's Case 1 optimum (fixed angles), the baseline of the
  robustness study; how it was found is recorded in that file.
* ``scenarios/robust_case1.toml`` — ocnet's robust Case 1 plan (fixed angles that capture across the
  learning task's Z noise; robust Bayesian optimisation on the full model); how it was made is
  recorded in that file.
* ``scenarios/guidance_nominal.toml`` — the nominal plan the closed-loop controllers follow (a
  burn-then-coast :class:`~ocnet.ThrustPlan`); how it was chosen is recorded in that file.
* ``policies/ppo_case1.zip`` — the shipped PPO policy (``ocnet evaluate``'s default), with
  ``policies/ppo_case1.json`` recording how it was made.
* ``policies/ppo_caseN_table.zip`` — policies for Case N trained over the paper's whole target table
  (``ocnet evaluate --policy PATH --vary z,x,y,spin_x,spin_z``), each with its JSON record.
* ``policies/ppo_feedback.zip`` — the feedback policy (``--controller policy:PATH``): the LQR distilled
  by DAgger and fine-tuned by PPO (``ocnet train --feedback``), with its JSON record.
* ``models/capture_model.json`` — the learned CQI / N_L / capture models of the capture-aware NLP
  (:mod:`ocnet.solvers.capture_model`), with the command and commit that made them.
* :mod:`ocnet.problems.cases` — the three optimisation case studies (model §3).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from ocnet.actions import Actions, ThrustPlan
from ocnet.errors import OcnetInputError
from ocnet.scenario import Scenario

SCENARIO_DIR = Path(str(files(__name__).joinpath("scenarios")))
DEFAULT_SCENARIO_PATH = SCENARIO_DIR / "default.toml"
CAPTURE_SCENARIO_PATH = SCENARIO_DIR / "capture.toml"
KNOWN_GOOD_PATH = SCENARIO_DIR / "known_good.toml"
CASE1_OPTIMUM_PATH = SCENARIO_DIR / "case1_optimum.toml"
ROBUST_CASE1_PATH = SCENARIO_DIR / "robust_case1.toml"
GUIDANCE_NOMINAL_PATH = SCENARIO_DIR / "guidance_nominal.toml"
POLICY_DIR = Path(str(files(__name__).joinpath("policies")))
SHIPPED_POLICY_PATH = POLICY_DIR / "ppo_case1.zip"
FEEDBACK_POLICY_PATH = POLICY_DIR / "ppo_feedback.zip"


def decision_policies() -> list[Path]:
    """The shipped one-decision policies (the paper's MDP: one plan per target), not the feedback one."""
    return sorted(p for p in POLICY_DIR.glob("*.zip") if p != FEEDBACK_POLICY_PATH)
CAPTURE_MODEL_PATH = Path(str(files(__name__).joinpath("models"))) / "capture_model.json"


def default_scenario() -> Scenario:
    """The built-in default scenario, read from ``scenarios/default.toml``."""
    return Scenario.load(DEFAULT_SCENARIO_PATH)


def capture_scenario() -> Scenario:
    """The default scenario with the closing that won under the closed-loop controllers (a braked winch,
    a stronger drawstring), read from ``scenarios/capture.toml``."""
    return Scenario.load(CAPTURE_SCENARIO_PATH)


def _shipped_table(path: Path, table: str) -> dict:
    """The ``[table]`` of a shipped artefact, read like any input file (bounded, UTF-8, TOML checked);
    a broken or edited one is refused naming the file, never a traceback."""
    from ocnet.files import parse_toml, read_input_text

    data = parse_toml(read_input_text(path, str(path)), str(path), str(path))
    if not isinstance(data.get(table), dict):
        raise OcnetInputError(str(path), f"holds no [{table}] table; rebuild it with benchmarks/rebuild.py")
    return data[table]


def _shipped_actions(path: Path) -> Actions:
    return Actions.from_dict(_shipped_table(path, "actions"), source=str(path))


def known_good_actions() -> Actions:
    """The known-good capture of the default scenario (``scenarios/known_good.toml``)."""
    return _shipped_actions(KNOWN_GOOD_PATH)


def case1_optimum_actions() -> Actions:
    """ocnet's fixed Case 1 optimum (``scenarios/case1_optimum.toml``)."""
    return _shipped_actions(CASE1_OPTIMUM_PATH)


def robust_case1_actions() -> Actions:
    """ocnet's robust Case 1 plan (``scenarios/robust_case1.toml``)."""
    return _shipped_actions(ROBUST_CASE1_PATH)


def guidance_nominal_plan() -> ThrustPlan:
    """The nominal plan of the closed-loop controllers (``scenarios/guidance_nominal.toml``)."""
    return ThrustPlan.from_dict(_shipped_table(GUIDANCE_NOMINAL_PATH, "plan"), source=str(GUIDANCE_NOMINAL_PATH))

