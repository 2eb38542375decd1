"""What the control hook costs: a mission flown through it against the same mission before it existed.

Each measurement is a fresh process timing ``--repeats`` fast-integrator missions of the default
scenario with the known-good actions from a cached deployment (approach + 20 s of capture: the part
the hook touches), reporting the median wall time. Rounds alternate between the trees, so drift on a
shared machine hits both alike.

* ``open_loop``: ``simulate(scenario, actions)`` on this tree (the hook called once, at ignition);
* ``hook_10hz``: the same decision with the constant controller called every 0.1 s of the burn;
* ``plan_5``: a five-interval ThrustPlan (a switch every second);
* ``baseline``: ``simulate(scenario, actions)`` on ``--baseline-tree`` (e.g. a worktree of commit
  7a91745, the last without the hook), when given.

    git worktree add /tmp/ocnet-7a91745 7a91745
    python benchmarks/bench_hook.py --baseline-tree /tmp/ocnet-7a91745

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

TREE = Path(__file__).resolve().parent.parent

# Runs in a child process; only API that the baseline commit and this tree share unless ``variant`` asks.
CHILD = r"""
import json, statistics, sys
from ocnet import Actions, Scenario, simulate
from ocnet.sim.cache import DeploymentCache
from ocnet.sim.mission import ensure_compiled
variant, repeats = sys.argv[1], int(sys.argv[2])
kg = Actions(psi_deg=(60.0, 80.0, -80.0, -60.0), theta_deg=45.0)
kwargs = {}
if variant == "hook_10hz":
    from ocnet.controller import OpenLoop
    class Every(OpenLoop):
        def reset(self, scenario, plan):
            super().reset(scenario, plan)
            self.control_period_s = 0.1
    kwargs["controller"] = Every()
elif variant == "plan_5":
    from ocnet import ThrustPlan
    kg = ThrustPlan(durations_s=(1.0,) * 5, psi_deg=(kg.psi_deg,) * 5, theta_deg=((45.0,) * 4,) * 5)
sc = Scenario()
ensure_compiled()
cache = DeploymentCache()
simulate(sc, kg, deployment_cache=cache, **kwargs)  # fills the cache; also the warm-up
walls = [simulate(sc, kg, deployment_cache=cache, **kwargs).wall_time_s for _ in range(repeats)]
print(json.dumps({"median_s": statistics.median(walls), "min_s": min(walls), "max_s": max(walls)}))
"""


def measure(tree: Path, variant: str, repeats: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", CHILD, variant, str(repeats)], capture_output=True, text=True,
                         env=env, cwd=tree, timeout=1200, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7, help="missions per measurement (default 7)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    ap.add_argument("--baseline-tree", type=Path, help="a checkout of the code to compare with")
    args = ap.parse_args()
    variants = [("open_loop", TREE, "open_loop"), ("hook_10hz", TREE, "hook_10hz"), ("plan_5", TREE, "plan_5")]
    if args.baseline_tree is not None:
        variants.insert(0, ("baseline", args.baseline_tree.resolve(), "open_loop"))
    rounds: dict[str, list[float]] = {name: [] for name, _, _ in variants}
    for _ in range(args.rounds):
        for name, tree, variant in variants:
            rounds[name].append(measure(tree, variant, args.repeats)["median_s"])
    out = {"machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                       "cpus": os.cpu_count(), "python": platform.python_version()},
           "repeats": args.repeats, "rounds": args.rounds,
           "median_s": {name: statistics.median(v) for name, v in rounds.items()}, "per_round_s": rounds}
    if args.baseline_tree is not None:
        base = out["median_s"]["baseline"]
        out["overhead_vs_baseline"] = {name: out["median_s"][name] / base - 1.0 for name in rounds if name != "baseline"}
        out["baseline_tree"] = str(args.baseline_tree)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
