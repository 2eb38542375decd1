"""The controllers' names, as ``--controller`` takes them: apart from the controllers so that a
controller module and the command line can name them without importing one another."""

from __future__ import annotations

CONTROLLERS = ("open-loop", "pid", "lqr", "mpc")
"""The names ``--controller`` takes, beside ``policy:PATH`` (a feedback policy's zip)."""
POLICY_PREFIX = "policy:"
"""The prefix of a feedback policy's name: ``policy:PATH``."""


def is_policy(name: str) -> bool:
    """Whether ``name`` is ``policy:PATH``."""
    return isinstance(name, str) and name.startswith(POLICY_PREFIX)
