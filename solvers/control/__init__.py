"""Closed-loop guidance of the MUs through the mission's control hook (model §6).

* :mod:`.nominal` — the nominal path (the plan flown in the reduced model against the nominal target)
  and the centre of mass's linearised dynamics (CasADi's Jacobian).
* :mod:`.estimator` — the Kalman filter (``control.dlqe``).
* :mod:`.lqr` — gain-scheduled LQR guidance (``control.dlqr``) with that filter.
* :mod:`.mpc` — model-predictive guidance: a shrinking-horizon QP on the LQR's filter (CasADi ``conic``).
* :mod:`.pid` — decentralised PID guidance, the baseline.
* :mod:`.policy` — a learnt feedback policy on the LQR's filter (``policy:PATH``, ``ocnet train --feedback``).

:func:`design_controller` builds any of them by name from a scenario and a nominal plan; the design
sees the scenario's *nominal* target (or, for a plan chosen at launch, the target as measured then),
never the one a mission meets.

Examples
--------
>>> from ocnet.solvers.control import CONTROLLERS
>>> CONTROLLERS
('open-loop', 'pid', 'lqr', 'mpc')
"""

from __future__ import annotations

from ocnet.actions import Plan
from ocnet.controller import Controller, OpenLoop
from ocnet.errors import OcnetInputError
from ocnet.scenario import Scenario
from ocnet.solvers.control.names import CONTROLLERS, POLICY_PREFIX, is_policy  # noqa: F401 - the names, re-exported


def check_name(name: str) -> str:
    """``name`` if it is a controller: one of :data:`CONTROLLERS` or ``policy:PATH`` with PATH a file."""
    if is_policy(name):
        from pathlib import Path

        path = name[len(POLICY_PREFIX):]
        if not path or not Path(path).is_file():
            raise OcnetInputError("--controller", f"{name!r}: {path or 'the path'} is not a file; give policy:PATH with "
                                                  "a feedback policy saved by ocnet train --feedback")
        from ocnet.solvers.control.policy import load_policy

        load_policy(path)  # refuses a zip that is not a feedback policy, before anything is flown
        return name
    if name not in CONTROLLERS:
        raise OcnetInputError("--controller", f"{name!r} is not a controller; allowed {', '.join(CONTROLLERS)} or "
                                              "policy:PATH")
    return name


def check_control_rate(rate, scenario: Scenario) -> None:
    """A closed-loop controller's rate: (0, the integrator's rate] Hz (``None``: its default)."""
    dt = scenario.time_step_s
    if rate is not None and (not isinstance(rate, (int, float)) or not rate * dt <= 1.0 + 1e-9 or rate <= 0.0):
        raise OcnetInputError("--control-rate", f"{rate!r} Hz is out of range; allowed (0, {1.0 / dt:g}] Hz "
                                                "(the integrator's rate)")


def design_controller(name: str, scenario: Scenario, plan: Plan, options=None, cache=None,
                      target: dict[str, float] | None = None) -> Controller:
    """The controller ``name`` (one of :data:`CONTROLLERS`, or ``policy:PATH``) for ``plan`` in
    ``scenario``: open loop flies the plan as it is; PID, LQR and a feedback policy follow its nominal
    path (:mod:`.nominal`), designed against the nominal target or, for a plan chosen per target,
    against the believed ``target``."""
    check_name(name)
    if name == "open-loop":
        return OpenLoop()
    from ocnet.solvers.control.nominal import design_flight

    if is_policy(name):
        from ocnet.solvers.control.policy import PolicyGuidance, load_policy

        from ocnet.solvers.provenance import check_model, policy_record

        path = name[len(POLICY_PREFIX):]
        policy = load_policy(path)
        check_control_rate(getattr(options, "control_rate_hz", None), scenario)
        check_model(path, policy_record(path), scenario)
        return PolicyGuidance(design_flight(scenario, plan, cache, target), policy, options)
    if name == "pid":
        from ocnet.solvers.control.pid import PIDGuidance as cls
    elif name == "mpc":
        from ocnet.solvers.control.mpc import MPCGuidance as cls
    else:
        from ocnet.solvers.control.lqr import LQRGuidance as cls
    check_control_rate(getattr(options, "control_rate_hz", None), scenario)
    return cls(design_flight(scenario, plan, cache, target), options)
