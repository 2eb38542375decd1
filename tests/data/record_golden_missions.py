"""Record the missions that ``tests/test_control.py`` holds the current code to, bit for bit.

They were first recorded on commit 7a91745, the last one before the control hook, and the hook was
shown to reproduce them bit for bit. The fidelity changes of issue 15 (commit 4ae480b: the tether's
damping sized on the flying net, the reference's friction cap, the thin-shell target, a missed burn
ending at its closest approach) change every capture phase on purpose, so the reference integrator's
were re-recorded on that commit (``golden_missions.json``):

    git worktree add /tmp/ocnet-4ae480b 4ae480b
    PYTHONPATH=/tmp/ocnet-4ae480b python tests/data/record_golden_missions.py > tests/data/golden_missions.json

(that commit's version of this script). The fast integrator joined them when its kernels became
portable (no fast-math: the same bits on every x86-64 CPU, ``tests/test_portable.py``), recorded on
the commit that made them so (``golden_missions_fast.json``):

    python tests/data/record_golden_missions.py --integrator fast > tests/data/golden_missions_fast.json

Both files are the same missions; only the integrator differs. When the paper's (discretised) tether
became the default (commit fa089ef, issue 27) the default missions changed on purpose and both files
were re-recorded on it, with the known-good action re-chosen on that tether; the massless tether's
known-good capture, recorded before (the bits the discretised tether was shown to keep), stays as
``capture_massless``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import ocnet
from ocnet.solvers.portable import fly

KNOWN_GOOD = {"psi_deg": [60.0, 90.0, -90.0, -60.0], "theta_deg": 40.0, "m0_kg": 2.5, "thrust_n": 8.9}
KNOWN_GOOD_MASSLESS = {"psi_deg": [60.0, 80.0, -80.0, -60.0], "theta_deg": 45.0, "m0_kg": 2.5, "thrust_n": 8.9}
MISSIONS = {
    # name: (target changes, tether changes, actions, record interval) — capture and miss are the
    # suite's own fixtures
    "capture": ({}, {}, KNOWN_GOOD, 0.1),
    "miss": ({}, {}, {"psi_deg": [180.0, 180.0, 180.0, 180.0], "theta_deg": 120.0, "m0_kg": 2.5, "thrust_n": 8.9}, 0.5),
    "case3_like": ({}, {}, {"psi_deg": [40.9, 78.8, -87.9, -38.2], "theta_deg": 40.8, "m0_kg": 2.07, "thrust_n": 5.12},
                   1.0),
    "dry_floor": ({}, {}, {**KNOWN_GOOD, "m0_kg": 2.03}, 1.0),
    "capture_massless": ({}, {"mass_model": "massless"}, KNOWN_GOOD_MASSLESS, 0.1),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--integrator", choices=("reference", "fast"), default="reference")
    args = ap.parse_args()
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ocnet.__path__[0], capture_output=True,
                            text=True).stdout.strip()
    flown = fly({name: {"integrator": args.integrator, "target": target, "tether": tether, "actions": actions,
                        "record_interval_s": dt} for name, (target, tether, actions, dt) in MISSIONS.items()})
    out = {"recorded_with": f"tests/data/record_golden_missions.py --integrator {args.integrator} on ocnet commit {commit}",
           "integrator": args.integrator, "missions": {}}
    for name, (target, tether, actions, dt) in MISSIONS.items():
        out["missions"][name] = {"target": target, "tether": tether, "actions": actions, "record_interval_s": dt,
                                 **flown[name]}
        print(name, flown[name]["outcome"]["cqi_settled"], file=sys.stderr)
    json.dump(out, sys.stdout, indent=1)


if __name__ == "__main__":
    main()
