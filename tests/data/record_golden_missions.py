"""Record the missions that ``tests/test_control.py`` holds the current code to, bit for bit.

They were first recorded on commit 7a91745, the last one before the control hook, and the hook was
shown to reproduce them bit for bit. The fidelity changes of issue 15 (commit 4ae480b: the tether's
damping sized on the flying net, the reference's friction cap, the thin-shell target, a missed burn
ending at its closest approach) change every capture phase on purpose, so they were re-recorded on
that commit with the reference integrator (strict IEEE arithmetic, so the bits do not depend on the
CPU):

    git worktree add /tmp/ocnet-4ae480b 4ae480b
    PYTHONPATH=/tmp/ocnet-4ae480b python tests/data/record_golden_missions.py > tests/data/golden_missions.json

The script uses only the API both commits share (``simulate(scenario, actions, ...)``).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np

import ocnet
from ocnet import Actions, Scenario
from ocnet.sim.mission import simulate

KNOWN_GOOD = Actions(psi_deg=(60.0, 80.0, -80.0, -60.0), theta_deg=45.0, m0_kg=2.5, thrust_n=8.9)
MISSIONS = {
    # name: (target changes, actions, record interval) — capture and miss are the suite's own fixtures
    "capture": ({}, KNOWN_GOOD, 0.1),
    "miss": ({}, Actions(psi_deg=(180.0, 180.0, 180.0, 180.0), theta_deg=120.0), 0.5),
    "case3_like": ({}, Actions(psi_deg=(40.9, 78.8, -87.9, -38.2), theta_deg=40.8, m0_kg=2.07, thrust_n=5.12), 1.0),
    "dry_floor": ({}, Actions(psi_deg=(60.0, 80.0, -80.0, -60.0), theta_deg=45.0, m0_kg=2.03), 1.0),
}
VOLATILE = ("wall_time_s", "deployment_cached", "controller_time_s")  # the last only exists after the hook


def trajectory_digest(tr) -> str:
    """SHA-256 of the recorded positions and attitudes (float32 net and MUs, float64 bodies)."""
    h = hashlib.sha256()
    for a in (tr.net_pos, tr.mu_pos, tr.target_pos, tr.target_quat, tr.chaser_pos):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def main() -> None:
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ocnet.__path__[0], capture_output=True,
                            text=True).stdout.strip()
    out = {"recorded_with": f"tests/data/record_golden_missions.py on ocnet commit {commit}",
           "integrator": "reference", "missions": {}}
    for name, (target, actions, interval) in MISSIONS.items():
        sc = Scenario().with_changes(target=target, mission={"integrator": "reference"})
        o = simulate(sc, actions, record=True, record_interval_s=interval)
        d = {k: v for k, v in o.to_dict().items() if k not in VOLATILE}
        out["missions"][name] = {"target": target, "actions": actions.to_dict(), "record_interval_s": interval,
                                 "outcome": d, "trajectory_sha256": trajectory_digest(o.trajectory)}
        print(name, d["cqi_settled"], file=sys.stderr)
    json.dump(out, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
