"""Errors raised for bad input.

Every refusal names the offending field and, where one exists, its allowed range, so that the CLI
can print it as a single line and exit with code 2.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator


class OcnetInputError(ValueError):
    """Input that ocnet refuses: an out-of-range value, a broken file, an impossible combination.

    Parameters
    ----------
    field
        Dotted name of the offending field, e.g. ``"net.mesh_length_m"`` or ``"actions.theta_deg"``.
    message
        What is wrong and what is allowed.
    """

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}")


@contextlib.contextmanager
def refusals(prog: str) -> Iterator[None]:
    """A script's refusals as the CLI's: an :class:`OcnetInputError` raised inside (a foreign run
    folder, a bad value) ends the script with one line on stderr, ``PROG: FIELD: why``, and exit code 2
    — not a traceback and exit code 1. For the scripts under ``benchmarks/``."""
    try:
        yield
    except OcnetInputError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def check_range(
    field: str,
    value: float,
    lo: float | None,
    hi: float | None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """Return ``value`` as a float after checking it is finite and inside ``[lo, hi]``.

    ``lo_open``/``hi_open`` make that end of the interval exclusive. ``None`` means unbounded.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise OcnetInputError(field, f"must be a number, got {value!r}") from None
    if isinstance(value, bool):
        raise OcnetInputError(field, f"must be a number, got {value!r}")
    allowed = describe_range(lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)
    if v != v or v in (float("inf"), float("-inf")):
        raise OcnetInputError(field, f"must be finite, got {v}; allowed {allowed}")
    bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
    bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
    if bad_lo or bad_hi:
        raise OcnetInputError(field, f"{v:g} is out of range; allowed {allowed}")
    return v


def describe_range(
    lo: float | None, hi: float | None, *, lo_open: bool = False, hi_open: bool = False, unit: str = ""
) -> str:
    """Human-readable interval, e.g. ``(0, 100] N``."""
    left = "(" if (lo_open or lo is None) else "["
    right = ")" if (hi_open or hi is None) else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}" + (f" {unit}" if unit else "")


class ControllerError(RuntimeError):
    """A controller returned a command the MUs cannot fly (wrong shape, non-finite, beyond F).

    Not bad *input*: a bug in the controller. A batch records it in the member's slot."""
