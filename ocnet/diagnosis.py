"""What happens after the closing trigger, in numbers, from a recorded mission (model §2b).

:func:`closing_diagnosis` reads a :class:`~ocnet.outcome.Trajectory` and its
:class:`~ocnet.Outcome` and measures, in the frame of the approach (the net's velocity relative to
the target at the trigger):

* the mouth (the centroid of the 12 drawstring points) against the target's centre at each lock —
  its *depth* past the target's centre along the approach, and its lateral offset;
* the net's speed relative to the target through the closing, and its *snap*: the most it moves
  back along the approach after the trigger, as a share of its approach speed;
* the line's peak tension after the trigger, from the chaser's acceleration (only the line moves the
  chaser);
* the end: the share of the target inside the closed net (:func:`ocnet.metrics.enclosure`), and, for
  a target not held inside, where it left the mouth — past the mouth the way the net came
  (``through_mouth``), off an end along its own axis (``along_axis``) or beside it (``beside``).

:func:`cause` names one cause per miss from these numbers (:data:`CAUSES`), the rows of the
diagnosis table.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .model.frames import quat_matrix
from .model.net import build_topology
from .outcome import Outcome, Trajectory
from .scenario import Scenario

CAUSES = ("held_off_centre", "snapped_back", "slid_off_axis", "passed_beside", "mouth_open", "captured")
"""A mission's cause: a capture; a miss holding the target inside the net, off-centre (enclosed ≥ ½);
or a miss whose target is outside the closed net — left the way the net came after the net snapped
back off the line, off an end of the target along its axis, beside it; or with too few pairs locked
(the mouth stayed open)."""

HELD_INSIDE = 0.5
"""A target at least this share inside the closed net is *held* (a miss then is off-centre or loose)."""


@dataclass(frozen=True)
class ClosingDiagnosis:
    """The closing phase of one mission in numbers (module docstring); lengths in m, speeds in m/s."""

    approach_speed_m_s: float
    """The net's speed towards the target at the trigger (its centre of mass relative to the target's)."""
    depth_at_trigger_m: float
    """The mouth's position past the target's centre along the approach at the trigger (< 0: short of it)."""
    lock_depth_m: list[float]
    """The mouth's depth at each lock, in lock order."""
    lock_lateral_m: list[float]
    """The mouth's lateral offset from the target's centre at each lock."""
    max_depth_m: float
    """The deepest the mouth went past the target's centre after the trigger."""
    final_depth_m: float
    snap_back_m_s: float
    """The fastest the net moved back along the approach after the trigger (≥ 0)."""
    snap_ratio: float
    """``snap_back_m_s`` over the approach speed: the share of its speed the net came back with."""
    peak_tension_n: float
    """The line's largest pull on the chaser after the trigger, from its acceleration over the samples."""
    final_relative_speed_m_s: float
    enclosed_fraction: float
    exit: str
    """``held`` (enclosed ≥ :data:`HELD_INSIDE`), ``through_mouth``, ``along_axis`` or ``beside``."""
    final_com_offset_m: float
    """The net's centre of mass from the target's at the end."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def closing_diagnosis(traj: Trajectory, outcome: Outcome, scenario: Scenario) -> ClosingDiagnosis:
    """The closing phase of a recorded mission (module docstring); the mission must have reached it."""
    if outcome.closing_time_s is None:
        raise ValueError("the mission never started closing")
    t = traj.time_s
    k0 = int(np.searchsorted(t, outcome.closing_time_s - 1e-9))
    k0 = min(max(k0, 1), len(t) - 2)
    pts = np.concatenate([traj.net_pos, traj.mu_pos], axis=1).astype(float)  # (T, nodes + MUs, 3)
    mouth = pts[:, build_topology(scenario.nodes_per_side).ring_bodies].mean(axis=1)  # the drawstring's centroid
    com = pts.mean(axis=1)  # unweighted (the CQI's centre of mass weights the MUs: centimetres apart)
    tp = traj.target_pos.astype(float)
    dt = np.gradient(t)
    rel_v = np.gradient(com - tp, axis=0) / dt[:, None]
    v0 = rel_v[k0]
    speed0 = float(np.linalg.norm(v0))
    axis = v0 / speed0 if speed0 > 0 else np.array([0.0, 0.0, -1.0])
    depth = (mouth - tp) @ axis  # past the target's centre along the approach
    lateral = np.linalg.norm((mouth - tp) - depth[:, None] * axis, axis=1)
    along = rel_v @ axis
    after = slice(k0, None)
    lock_k = [int(np.searchsorted(t, e.time_s - 1e-9)) for e in traj.events if e.kind == "lock"]
    lock_k = [min(k, len(t) - 1) for k in lock_k]
    ch = traj.chaser_pos.astype(float)
    acc = np.zeros(len(t))
    if len(t) > 2:
        a = (ch[2:] - 2.0 * ch[1:-1] + ch[:-2]) / (traj.interval_s ** 2)
        acc[1:-1] = np.linalg.norm(a, axis=1)
    tension = scenario.chaser.mass_kg * acc
    enclosed = float(outcome.enclosed_fraction)
    R = quat_matrix(traj.target_quat[-1])
    target_axis = R[:, 1]
    if enclosed >= HELD_INSIDE:
        exit_ = "held"
    elif depth[-1] < 0.0:
        exit_ = "through_mouth"
    elif abs(float((com[-1] - tp[-1]) @ target_axis)) > 0.5 * scenario.target.length_m:
        exit_ = "along_axis"
    else:
        exit_ = "beside"
    back = float(max(0.0, -along[after].min()))
    return ClosingDiagnosis(
        approach_speed_m_s=float(along[k0]),
        depth_at_trigger_m=float(depth[k0]),
        lock_depth_m=[float(depth[k]) for k in lock_k],
        lock_lateral_m=[float(lateral[k]) for k in lock_k],
        max_depth_m=float(depth[after].max()),
        final_depth_m=float(depth[-1]),
        snap_back_m_s=back,
        snap_ratio=back / speed0 if speed0 > 0 else 0.0,
        peak_tension_n=float(tension[k0:-1].max()) if len(t) > k0 + 1 else 0.0,
        final_relative_speed_m_s=float(np.linalg.norm(rel_v[-1])),
        enclosed_fraction=enclosed,
        exit=exit_,
        final_com_offset_m=float(np.linalg.norm(com[-1] - tp[-1])),
    )


def cause(outcome: Outcome, diagnosis: ClosingDiagnosis, scenario: Scenario) -> str:
    """One of :data:`CAUSES` for a mission (the diagnosis table's row)."""
    if outcome.success:
        return "captured"
    if outcome.locked_pairs < scenario.capture_quality.min_locked_pairs:
        return "mouth_open"
    if diagnosis.exit == "held":
        return "held_off_centre"
    if diagnosis.exit == "through_mouth":
        return "snapped_back"
    return "slid_off_axis" if diagnosis.exit == "along_axis" else "passed_beside"
