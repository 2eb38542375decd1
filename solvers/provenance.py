"""Which model a shipped artefact was made on, and one line when it is flown on another.

A policy or the capture model learns the physics of the scenario it was made on; flown on a scenario
whose physics differ (above all another tether model: the massless line against the paper's
discretised one) it answers for the other model, without any error. Each shipped artefact's record
(the JSON beside it, or the capture model's own ``record``) carries ``model``: the
:meth:`~ocnet.scenario.Scenario.model_digest` of the scenario it was made on and that scenario's
tether model. :func:`check_model` compares it with the scenario at hand and prints one warning line
per artefact and process when they differ; an artefact without that entry (one a user trained) is
not judged.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ocnet.scenario import Scenario

_WARNED: set[tuple[str, str]] = set()


def record_model(record: dict[str, Any] | None) -> dict[str, Any] | None:
    """The ``model`` entry of an artefact's record, if it has a well-formed one."""
    model = (record or {}).get("model")
    if isinstance(model, dict) and isinstance(model.get("digest"), str):
        return model
    return None


def policy_record(path: str | Path) -> dict[str, Any] | None:
    """The record beside a policy zip (``NAME.json`` for ``NAME.zip``), or ``None``."""
    p = Path(path).with_suffix(".json")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def model_mismatch(record: dict[str, Any] | None, scenario: Scenario) -> str | None:
    """Why the artefact's model is not ``scenario``'s (``None``: the same, or not recorded)."""
    model = record_model(record)
    if model is None or model["digest"] == scenario.model_digest():
        return None
    made, here = model.get("tether_mass_model"), scenario.tether.mass_model
    if made and made != here:
        return f"it was made on the {made} tether, this scenario flies the {here} one"
    return "it was made on a scenario of other physics than this one"


def check_model(name: str, record: dict[str, Any] | None, scenario: Scenario) -> str | None:
    """Warn once per artefact and process, on stderr, when ``record``'s model is not ``scenario``'s;
    return the reason (or ``None``)."""
    why = model_mismatch(record, scenario)
    if why is not None and (name, scenario.model_digest()) not in _WARNED:
        _WARNED.add((name, scenario.model_digest()))
        print(f"ocnet: warning: {name}: {why}; its decisions are that model's (rebuild it: python "
              f"benchmarks/rebuild.py)", file=sys.stderr)
    return why
