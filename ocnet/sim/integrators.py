"""The two integrators of the full model, behind one interface.

Each is a compiled kernel with the same signature (see
:func:`ocnet.sim.reference.advance_reference`): the state arrays (advanced in place), the model's
constant arrays, the controls (each MU's unit thrust direction and magnitude, held through the
call), the parameter vector, a number of steps and the phase flags ``burning``, ``closing``,
``tether_locked``, ``stop_at_closing_distance``. Each returns ``(status, steps_done)`` with the status
codes of :mod:`ocnet.model.layout`. Splitting a run into calls of any length changes nothing: a call
carries no state of its own beyond the arrays it is given, and the divergence check counts steps
from t = 0.

* ``reference`` — semi-implicit Euler on explicit forces at 0.1 ms: the ground truth.
* ``fast`` — XPBD with one Gauss–Seidel pass at 1 ms (the default), checked against the reference.
"""

from __future__ import annotations

from .reference import advance_reference
from .xpbd import advance_fast

INTEGRATORS = {"reference": advance_reference, "fast": advance_fast}
